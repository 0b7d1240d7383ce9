"""Settings read from the environment, without importing JAX (the command line reads them before
JAX starts). Applied by dynelastica/_jax.py."""

from __future__ import annotations

import os
import pathlib
import sys

#: environment variable: the persistent compilation cache's folder, or off / 0 / false / no
CACHE_ENV = "DYNELASTICA_CACHE"
_OFF = ("off", "0", "false", "no")


#: environment variable: off / 0 / false / no keeps XLA's CPU small-loop threshold at its default
SMALL_LOOPS_ENV = "DYNELASTICA_XLA_SMALL_LOOPS"
#: XLA's CPU backend compiles a while loop that moves fewer bytes an iteration than this as one
#: kernel instead of one thunk per HLO kernel (its default: 1024 bytes)
SMALL_LOOPS_OPTION = "xla_cpu_small_while_loop_byte_threshold=1000000000"


def xla_flags(flags: str, small_loops: str | None) -> str:
    """``XLA_FLAGS`` as dynelastica sets it before JAX starts: ``flags`` with the small-loop threshold
    raised (SMALL_LOOPS_OPTION), unless ``flags`` already sets backend options of its own or
    ``small_loops`` ($DYNELASTICA_XLA_SMALL_LOOPS) is off. Measured (energetic ring-down, 25 nm,
    8 elements, T₁/100, warm, one process each, alternated twice): the cells' implicit step 602 and
    548 µs without it, 364 and 363 with it; the sharp step 2065 and 1896 against 1109 and 1134
    (docs/benchmarks.md, "XLA's small loops")."""
    if "xla_backend_extra_options" in flags or (small_loops or "").strip().lower() in _OFF:
        return flags
    return f"{flags} --xla_backend_extra_options={SMALL_LOOPS_OPTION}".strip()


def default_cache_dir() -> pathlib.Path:
    """The user's cache folder for compiled code: ``<user cache>/dynelastica/jax``."""
    if sys.platform == "win32":
        base = pathlib.Path(os.environ.get("LOCALAPPDATA", pathlib.Path.home() / "AppData" / "Local"))
    elif sys.platform == "darwin":
        base = pathlib.Path.home() / "Library" / "Caches"
    else:
        base = pathlib.Path(os.environ.get("XDG_CACHE_HOME") or pathlib.Path.home() / ".cache")
    return base / "dynelastica" / "jax"


def requested_cache() -> str | None:
    """What ``$DYNELASTICA_CACHE`` asks for: a folder, ``"off"``, or None (not set)."""
    setting = os.environ.get(CACHE_ENV, "").strip()
    if not setting:
        return None
    return "off" if setting.lower() in _OFF else setting
