"""Settings read from the environment, without importing JAX (the command line reads them before
JAX starts). Applied by dynelastica/_jax.py."""

from __future__ import annotations

import os
import pathlib
import sys

#: environment variable: the persistent compilation cache's folder, or off / 0 / false / no
CACHE_ENV = "DYNELASTICA_CACHE"
_OFF = ("off", "0", "false", "no")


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
