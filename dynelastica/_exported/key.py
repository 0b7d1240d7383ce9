"""The key of an exported entry point (docs in ``dynelastica/_exported/__init__.py``): what makes two
calls the same traced program, and the digests of the sources it may run."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.metadata
import importlib.util
import io
import os
import pathlib
import pickle
import sys
import time

import jax

_FORMAT = 2  # bump when what is stored changes
_PACKAGES = ("jax", "jaxlib", "numpy", "equinox", "diffrax", "optimistix", "lineax")


class _Array:
    """An array argument in a key or an output skeleton: its shape, dtype and weak type only."""

    __slots__ = ("shape", "dtype", "weak")

    def __init__(self, x):
        self.shape, self.dtype = tuple(x.shape), str(x.dtype)
        self.weak = bool(getattr(getattr(x, "aval", None), "weak_type", False))

    def __reduce__(self):
        return (_spec, (self.shape, self.dtype, self.weak))


def _spec(shape, dtype, weak):
    spec = _Array.__new__(_Array)
    spec.shape, spec.dtype, spec.weak = shape, dtype, weak
    return spec


class _Unsupported(Exception):
    pass


class _KeyPickler(pickle.Pickler):
    """Pickles a call's non-array arguments and notes the module of every class and function in
    them, whose source then goes into the key."""

    def __init__(self, file):
        super().__init__(file, protocol=5)
        self.modules: set[str] = set()

    def reducer_override(self, obj):
        # an instance's class module, and a class's or function's own module
        self.modules.update(m for m in (type(obj).__module__, getattr(obj, "__module__", None)) if m)
        return NotImplemented


_STARTED = time.time()  # a source file changed after this may not be the code this process runs
_OURS = ("dynelastica", "kinetics")


@functools.cache
def _package_root(top: str) -> pathlib.Path:
    spec = importlib.util.find_spec(top)  # found without importing it (kinetics may not be)
    return pathlib.Path(spec.origin).parent


@functools.cache
def _package_files(top: str) -> tuple[pathlib.Path, ...]:
    return tuple(sorted(_package_root(top).rglob("*.py")))


@functools.cache
def _package_digest(top: str) -> bytes:
    """Every .py file of dynelastica or kinetics, whose functions the traced code calls without their
    being arguments. Taken when this module is imported (with the package), not at a later call."""
    root = _package_root(top)
    digest = hashlib.sha256()
    for p in _package_files(top):
        digest.update(str(p.relative_to(root.parent)).encode() + b"\0" + p.read_bytes())
    return digest.digest()


def _unchanged_since_start(paths) -> None:
    """_Unsupported if a file changed after this process started: the code it runs may be older."""
    try:
        newest = max((os.stat(p).st_mtime for p in paths), default=0.0)
    except OSError as error:
        raise _Unsupported(f"source cannot be read: {error}") from None
    if newest > _STARTED:
        raise _Unsupported("a source file changed after the process started")


@functools.cache
def _file_digest(path: str, mtime_ns: int, size: int) -> bytes:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).digest()


def _installed(path: str) -> bool:
    """A file of the standard library or of an installed package (keyed by the versions)."""
    real = os.path.realpath(path)
    return any(real.startswith(root + os.sep) for root in _INSTALLED_ROOTS)


_INSTALLED_ROOTS = tuple(
    {os.path.realpath(p) for p in (sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix)}
)


def _user_modules() -> list[tuple[str, str]]:
    """(name, file) of every loaded module that is neither installed nor dynelastica's or kinetics':
    a user's law file and whatever it imports from the user's own folders."""
    found = []
    for name, module in list(sys.modules.items()):
        file = getattr(module, "__file__", None)
        if file and name.split(".")[0] not in _OURS and not _installed(file):
            found.append((name, file))
    return sorted(found)


def _source_digests(modules: set[str]) -> list[bytes]:
    """Digests of the code the traced function may run, for the modules that define the call's
    objects: dynelastica's and kinetics' packages; and, where any of them is a user's module, every
    user module loaded (a law file and the helpers it imports). _Unsupported for a module without a
    source file (a notebook's __main__) or one changed since the process started."""
    digests = []
    for top in _OURS:
        _unchanged_since_start(_package_files(top))
        digests.append(_package_digest(top))
    user = False
    for module in sorted(modules):
        mod = sys.modules.get(module)
        top = module.split(".")[0]
        if module in sys.builtin_module_names or top in _OURS:
            continue
        file = getattr(mod, "__file__", None)
        if file is None:
            raise _Unsupported(f"module {module} has no source file")
        user = user or not _installed(file)
    for name, file in _user_modules() if user else []:
        _unchanged_since_start([file])
        stat = os.stat(file)
        digests.append(name.encode() + _file_digest(file, stat.st_mtime_ns, stat.st_size))
    return digests


@functools.cache
def _installation() -> tuple:
    devices = jax.devices()
    versions = tuple(importlib.metadata.version(p) for p in _PACKAGES)
    return _FORMAT, versions, jax.default_backend(), len(devices), devices[0].device_kind


def _setting(value) -> str:
    text = repr(value)
    return type(value).__name__ if " at 0x" in text else text  # an object without a stable repr


def _environment() -> bytes:
    """The installation and the JAX settings that change what is traced, read at every call: JAX's
    own trace context (what jit keys its cache on: x64, promotion, PRNG, precision, …) and
    equinox's error mode."""
    try:
        from jax._src.config import trace_context

        settings = tuple(_setting(v) for v in trace_context())
    except (ImportError, AttributeError):  # another JAX: the settings that matter here
        settings = (
            jax.config.jax_enable_x64,
            jax.config.jax_numpy_rank_promotion,
            jax.config.jax_numpy_dtype_promotion,
            str(jax.config.jax_default_matmul_precision),
            jax.config.jax_threefry_partitionable,
        )
    return repr((_installation(), settings, os.environ.get("EQX_ON_ERROR", "raise"))).encode()


def _key(identity: bytes, modules: set[str], static) -> str:
    buffer = io.BytesIO()
    pickler = _KeyPickler(buffer)
    try:
        pickler.dump((identity, static))
    except (pickle.PicklingError, TypeError, AttributeError) as error:
        raise _Unsupported(f"arguments cannot be pickled: {error}") from None
    digest = hashlib.sha256(_environment())
    digest.update(buffer.getvalue())
    for part in _source_digests(pickler.modules | modules):
        digest.update(part)
    return digest.hexdigest()


for _top in _OURS:  # the packages' sources as this process imported them
    with contextlib.suppress(Exception):
        _package_digest(_top)
