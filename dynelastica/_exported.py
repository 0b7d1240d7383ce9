"""Traced entry points kept between processes (``jax.export``), so that a second run of a scene skips
tracing and lowering as the persistent compilation cache lets it skip XLA's compilation.

The persistent cache stores compiled code under a key of the lowered module, so a process must still
trace and lower every jitted function to find it: in the main job's second run that was ~6 s of its
~15 s solve (trace 4.1 s, lowering 1.9 s, JAX's monitoring events; docs/benchmarks.md). An entry
point made with :func:`dynelastica._jax.compiled` is therefore exported once (its jaxpr lowered to
StableHLO and serialised into the cache folder, next to the compiled code) and, in every process,
called through that export: the first process traces it once (as ``filter_jit`` would) and later
processes deserialise it instead.

What makes two calls the same entry point is the key: the function's module and name; every
non-array argument, by its pickle (content, not identity: a float to the last bit, a law's fields,
a function by its module and name); every array argument's shape, dtype and weak type; the source of
dynelastica and kinetics and of any other module that defines an object in the arguments (a user's
law file); the versions of JAX, jaxlib, equinox, diffrax, optimistix and lineax; the backend, its
device count and the JAX settings that change tracing. An argument that cannot be pickled (a lambda,
a closure) or whose module has no source file makes the call an ordinary ``filter_jit`` one, as does a
call inside another trace (its arguments are tracers) and any function that cannot be exported
(the first failure is remembered for the process). The outputs' non-array parts are stored with the
export, pickled, and rebuilt around the arrays it returns.

The numbers are those of ``filter_jit`` (bitwise: the main job's file, tests/test_exported.py). One
difference: the arrays an exported call returns are committed to the default device (``filter_jit``'s
are not), which matters only to code that spreads work over several devices; the sharded ring-down
places its rows on its devices itself (``_resonance/ringdown.py``, ``_placed``).

Off with the persistent cache (``DYNELASTICA_CACHE=off``): the export needs a folder to live in.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import importlib.metadata
import importlib.util
import inspect
import io
import os
import pathlib
import pickle
import sys
import tempfile
import types

import equinox as eqx
import jax

#: subfolder of the compilation cache folder that holds the exports
FOLDER = "exported"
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
        module = getattr(obj, "__module__", None) if isinstance(obj, type) else type(obj).__module__
        if callable(obj) and not isinstance(obj, type):
            module = getattr(obj, "__module__", module)
        if module:
            self.modules.add(module)
        return NotImplemented


@functools.cache
def _package_digest(top: str) -> bytes:
    """Every .py file of dynelastica or kinetics, whose functions the traced code calls without their
    being arguments (read once per process)."""
    spec = importlib.util.find_spec(top)  # found without importing it (kinetics may not be)
    root = pathlib.Path(spec.origin).parent
    digest = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        digest.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes())
    return digest.digest()


@functools.cache
def _file_digest(path: str, mtime_ns: int, size: int) -> bytes:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).digest()


def _source_digest(module: str) -> bytes:
    """The digest of the source that defines ``module``'s objects: its package's for dynelastica and
    kinetics, else its file's (read again whenever the file changes, so an edited and reloaded law
    file of a user's is a new key)."""
    top = module.split(".")[0]
    if top in ("dynelastica", "kinetics"):
        return _package_digest(top)
    file = getattr(sys.modules.get(module), "__file__", None)
    if file is None:  # a notebook's __main__, a module made in memory: nothing to key its code by
        raise _Unsupported(f"module {module} has no source file")
    try:
        stat = os.stat(file)
        return _file_digest(file, stat.st_mtime_ns, stat.st_size)
    except OSError as error:
        raise _Unsupported(f"module {module}'s source cannot be read: {error}") from None


@functools.cache
def _installation() -> tuple:
    devices = jax.devices()
    versions = tuple(importlib.metadata.version(p) for p in _PACKAGES)
    return _FORMAT, versions, jax.default_backend(), len(devices), devices[0].device_kind


def _environment() -> bytes:
    """The installation and the JAX settings that change what is traced (read at every call: a
    setting may change between calls)."""
    settings = (
        jax.config.jax_enable_x64,
        jax.config.jax_numpy_rank_promotion,
        str(jax.config.jax_default_matmul_precision),
        os.environ.get("EQX_ON_ERROR", "raise"),
    )
    return repr((_installation(), settings)).encode()


def _key(identity: bytes, modules: set[str], static) -> str:
    buffer = io.BytesIO()
    pickler = _KeyPickler(buffer)
    try:
        pickler.dump((identity, static))
    except (pickle.PicklingError, TypeError, AttributeError) as error:
        raise _Unsupported(f"arguments cannot be pickled: {error}") from None
    digest = hashlib.sha256(_environment())
    digest.update(buffer.getvalue())
    for module in sorted(pickler.modules | modules | {"dynelastica", "kinetics"}):
        if module in sys.builtin_module_names:
            continue
        digest.update(module.encode() + _source_digest(module))
    return digest.hexdigest()


def _write(path: pathlib.Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise


class ExportedEntry:
    """``filter_jit(function)`` (given as ``jitted``) that goes through a stored export where it can
    (module docstring). ``function`` is what is traced; ``original`` is the user-level function whose
    pickle (a module-level function: its module and name) keys it; a closure is never exported."""

    def __init__(self, jitted, function, original):
        self.jitted, self.function = jitted, function
        module = getattr(original, "__module__", None)
        qualname = getattr(original, "__qualname__", "")
        plain = isinstance(original, types.FunctionType) and original.__closure__ is None
        # a module-level function is keyed by its module and name (its code by the module's source);
        # anything else (a closure, a transformed callable) is always an ordinary filter_jit call
        self.identity = (
            f"{module}.{qualname}".encode() if plain and module and "<locals>" not in qualname else None
        )
        self.modules = {module} if self.identity else set()
        for name in ("__module__", "__name__", "__qualname__", "__doc__"):
            if hasattr(original, name):
                setattr(self, name, getattr(original, name))
        with contextlib.suppress(TypeError, ValueError):
            self.__signature__ = inspect.signature(original)

    def __getattr__(self, name):  # lower, trace, …: as filter_jit's
        return getattr(self.__dict__["jitted"], name)

    def __call__(self, *args, **kwargs):
        folder = _folder()
        if folder is None or self.identity is None:
            return self.jitted(*args, **kwargs)
        leaves, treedef = jax.tree.flatten((args, kwargs))
        if any(isinstance(x, jax.core.Tracer) for x in leaves):
            return self.jitted(*args, **kwargs)
        arrays = [k for k, x in enumerate(leaves) if eqx.is_array(x)]
        static = jax.tree.unflatten(treedef, [_Array(x) if eqx.is_array(x) else x for x in leaves])
        try:
            key = _key(self.identity, self.modules, static)
        except _Unsupported:
            return self.jitted(*args, **kwargs)
        entry = _LOADED.get(key)
        if entry is None:
            path = folder / f"{key}.bin"
            entry = _load(path)
            if entry is None:
                entry = self._export(path, leaves, treedef, arrays)
            _LOADED[key] = entry
        if entry is NOT_EXPORTABLE:
            return self.jitted(*args, **kwargs)
        call, skeleton = entry
        outputs = iter(call(*_committed([leaves[k] for k in arrays])))
        out_leaves, out_tree = jax.tree.flatten(skeleton, is_leaf=lambda x: isinstance(x, _Array))
        return jax.tree.unflatten(
            out_tree, [next(outputs) if isinstance(x, _Array) else x for x in out_leaves]
        )

    def _export(self, path, leaves, treedef, arrays):
        holder = {}

        def flat(*dynamic):
            full = list(leaves)
            for k, x in zip(arrays, dynamic, strict=True):
                full[k] = x
            args, kwargs = jax.tree.unflatten(treedef, full)
            out_leaves, out_tree = jax.tree.flatten(self.function(*args, **kwargs))
            holder["skeleton"] = jax.tree.unflatten(
                out_tree, [_Array(x) if eqx.is_array(x) else x for x in out_leaves]
            )
            return [x for x in out_leaves if eqx.is_array(x)]

        flat.__name__ = flat.__qualname__ = getattr(self, "__name__", "flat")  # in JAX's events and logs
        specs = [
            jax.ShapeDtypeStruct(leaves[k].shape, leaves[k].dtype, weak_type=_Array(leaves[k]).weak)
            for k in arrays
        ]
        try:
            exported = jax.export.export(jax.jit(flat))(*specs)
            if exported.nr_devices != 1:
                raise _Unsupported("exported for several devices")
            weak = (
                tuple(a.weak_type for a in exported.in_avals),
                tuple(a.weak_type for a in exported.out_avals),
            )
            skeleton = pickle.dumps(holder["skeleton"], protocol=5)
            blob = pickle.dumps((exported.serialize(), skeleton, weak), protocol=5)
            entry = _entry(blob)
        except Exception as error:  # noqa: BLE001 - not exportable (a host callback, an unpicklable output)
            _NOT_EXPORTED[self.identity.decode()] = f"{type(error).__name__}: {error}"[:300]
            entry, blob = NOT_EXPORTABLE, b""  # the empty file tells later processes not to try
        try:
            _write(path, blob)
        except OSError:
            pass
        return entry


def _committed(arrays: list) -> list:
    """The arrays committed to a device (the default one, for those that are not yet). An exported
    call returns committed arrays, and its compiled code depends on whether its inputs are: a chunked
    run, which passes one call's outputs to the next, compiled twice (measured: 4 XLA compilations,
    18.6 s, against filter_jit's 2 and 8.3 s) until every input was committed alike."""
    chosen = jax.config.jax_default_device  # a Device, a platform name or None
    device = chosen if isinstance(chosen, jax.Device) else jax.devices(chosen)[0]
    return [x if getattr(x, "committed", False) else jax.device_put(x, device) for x in arrays]


def _entry(blob: bytes):
    serialized, skeleton, (weak_in, weak_out) = pickle.loads(blob)
    exported = jax.export.deserialize(serialized)
    # serialisation drops the weak types of the avals; put them back, so that an output is weakly
    # typed exactly where filter_jit's is (a chunked run passes its outputs to the next chunk, and a
    # weak type changed there was a new key at every chunk: measured, 4 exports and 35 s of XLA where
    # filter_jit compiled twice in 16 s)
    exported = dataclasses.replace(
        exported,
        in_avals=tuple(a.update(weak_type=w) for a, w in zip(exported.in_avals, weak_in, strict=True)),
        out_avals=tuple(a.update(weak_type=w) for a, w in zip(exported.out_avals, weak_out, strict=True)),
    )
    return jax.jit(exported.call), pickle.loads(skeleton)


def _load(path: pathlib.Path):
    """The stored entry at ``path``; NOT_EXPORTABLE for an empty file; None if there is none or it
    cannot be read (a damaged or foreign file: exported again, over it)."""
    try:
        blob = path.read_bytes()
    except OSError:
        return None
    if not blob:
        return NOT_EXPORTABLE
    try:
        return _entry(blob)
    except Exception:  # noqa: BLE001
        return None


def _folder() -> pathlib.Path | None:
    folder = jax.config.jax_compilation_cache_dir
    if not folder or not jax.config.jax_enable_compilation_cache:
        return None
    return pathlib.Path(folder) / FOLDER


#: what a call of a function that could not be exported goes through: its filter_jit
NOT_EXPORTABLE = "not exportable"
_LOADED: dict[str, object] = {}  # key → (jitted exported call, output skeleton) or NOT_EXPORTABLE
#: function → why its last export failed, in this process (for debugging)
_NOT_EXPORTED: dict[str, str] = {}
