"""JAX as dynelastica uses it (docs/api.md §6). Imported by every module that builds arrays (through
``_custom_types``) and before any public name is loaded (``dynelastica.__getattr__``):

- float64 on (``jax_enable_x64``): the accuracy the library claims, and its eigenproblems, need it;
- JAX's persistent compilation cache on, in the user's cache folder, so that a second process that
  compiles the same structure (a second run of a scene, the next lane of a study) reads the compiled
  code instead of compiling it again. Every compilation is cached, however short: a static scene
  makes ~40 small ones, and caching them all took its solve from 2.7 s to 1.1 s on a second run
  (measured, docs/benchmarks.md); caching only those over JAX's default 1 s took it to 2.8 s.

The cache folder is ``$DYNELASTICA_CACHE`` if set (``off``, ``0``, ``false`` or ``no`` turn the cache
off), else the platform's user cache folder (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux) +
``dynelastica/jax``. A cache folder the user gave JAX itself (``JAX_COMPILATION_CACHE_DIR``) is kept. A
named folder that cannot be written is an error; an unwritable default folder leaves the cache off.
:func:`set_compilation_cache` changes it from Python, before the process's first compilation (JAX
decides once per process whether it uses the cache, at its first compilation).
"""

from __future__ import annotations

import contextlib
import os
import pathlib

import equinox as eqx
import jax

from ._settings import CACHE_ENV, default_cache_dir, requested_cache

jax.config.update("jax_enable_x64", True)


def _writable(folder: pathlib.Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


def set_compilation_cache(path: str | os.PathLike | None = "default") -> pathlib.Path | None:
    """Turn JAX's persistent compilation cache on in ``path`` (``"default"``: the user's cache folder,
    ``<user cache>/dynelastica/jax``), or off (``None``). Returns the folder in use (None when off).
    Call it before the process compiles anything: JAX settles whether it uses the cache at its first
    compilation. A folder that cannot be created or written raises a DynelasticaError; the default
    folder in that case (a read-only home) leaves the cache off, as JAX would otherwise warn at every
    compilation."""
    if path is None:
        jax.config.update("jax_enable_compilation_cache", False)
        return None
    default = isinstance(path, str) and path == "default"
    folder = default_cache_dir() if default else pathlib.Path(path)
    if not _writable(folder):
        if default:
            return set_compilation_cache(None)
        from ._errors import DynelasticaError

        raise DynelasticaError(
            f"compilation cache folder {str(folder)!r} cannot be created or written (from {CACHE_ENV} or "
            f"set_compilation_cache); give a writable folder, or {CACHE_ENV}=off"
        )
    jax.config.update("jax_enable_compilation_cache", True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return folder


def compilation_cache_dir() -> pathlib.Path | None:
    """The folder of the persistent compilation cache in use, or None when it is off."""
    folder = jax.config.jax_compilation_cache_dir
    return pathlib.Path(folder) if folder and jax.config.jax_enable_compilation_cache else None


def _configure_cache() -> None:
    request = requested_cache()
    if request == "off":
        set_compilation_cache(None)
    elif request is not None:
        set_compilation_cache(request)
    elif not jax.config.jax_compilation_cache_dir:  # the user's own JAX setting wins
        set_compilation_cache("default")


_configure_cache()


@contextlib.contextmanager
def _checks_as_nan():
    """Within: equinox's runtime checks (``eqx.error_if``: diffrax's argument checks, on traced t1,
    dt0 and save times) compile to a NaN result instead of a host callback. JAX never writes code with
    host callbacks to its persistent cache, so with them the two largest compilations of the main job
    (shooting and the batched ring-down) were compiled again in every process: measured, its second
    run took 0.73× the first with the checks as callbacks, 0.58× without. A check that trips makes the
    result NaN, which every caller reports (a failed or unconverged status); the arguments are
    validated before they get here, so none is expected to. A user's own EQX_ON_ERROR other than
    the default ``raise`` is kept."""
    errors = getattr(eqx, "_errors", None)
    if getattr(errors, "EQX_ON_ERROR", None) != "raise":
        yield
        return
    errors.EQX_ON_ERROR = "nan"
    try:
        yield
    finally:
        errors.EQX_ON_ERROR = "raise"


def compiled(function):
    """``eqx.filter_jit(function)``, traced with equinox's checks as NaN (:func:`_checks_as_nan`), so
    that its compiled code can be stored in the persistent compilation cache."""

    def traced(*args, **kwargs):
        with _checks_as_nan():
            return function(*args, **kwargs)

    # names only, not functools.wraps: its __wrapped__ to a transformed callable (a filter_vmap)
    # makes equinox warn that a JAX-transformed callable is stored on the jit wrapper
    traced.__name__ = getattr(function, "__name__", "compiled")
    traced.__qualname__ = getattr(function, "__qualname__", traced.__name__)
    traced.__doc__ = getattr(function, "__doc__", None)
    from ._exported import ExportedEntry

    return ExportedEntry(eqx.filter_jit(traced), traced, function)
