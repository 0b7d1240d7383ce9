"""Traced entry points kept between processes (``jax.export``), so that a second run of a scene skips
tracing and lowering as the persistent compilation cache lets it skip XLA's compilation.

The persistent cache stores compiled code under a key of the lowered module, so a process must still
trace and lower every jitted function to find it: in the main job's second run that was ~6 s of its
~15 s solve (trace 4.1 s, lowering 1.9 s, JAX's monitoring events; docs/benchmarks.md). An entry
point made with :func:`dynelastica._jax.compiled` is therefore exported once (its jaxpr lowered to
StableHLO and serialised into the cache folder, next to the compiled code) and, in every process,
called through that export: the first process traces it once (as ``filter_jit`` would) and later
processes deserialise it instead.

What makes two calls the same entry point is the key:
- the function, by its module and name (only a module-level function that its module and name lead
  back to: two lambdas, or a function defined twice under one name, are never exported);
- every non-array argument by its pickle (content, not identity: a float to the last bit, a law's
  fields, a function by its module and name), and every array argument's shape, dtype and weak type;
- the sources of dynelastica and kinetics (as imported) and, where an argument's object comes from a
  user's module (a law file), of every user module loaded (the helpers it imports too);
- the versions of JAX, jaxlib, NumPy, equinox, diffrax, optimistix and lineax, the backend and its
  device count, JAX's trace context (the settings ``jit`` keys its own cache on) and equinox's error
  mode.

A call is an ordinary ``filter_jit`` one when an argument cannot be pickled (a closure) or comes from
a module without a source file (a notebook cell), when a source file changed after the process
started (the code running may be older than the file), inside another trace, with inputs committed
to several devices, and for a function that cannot be exported or that warns while it is traced (an
empty file then tells later processes not to try). Not keyed: module-level state that code reads
at trace time and that a program changes while it runs (a constant reassigned); the library has
none, and its entry points depend only on their arguments. The outputs' non-array parts are stored
with the export, pickled, and rebuilt around the arrays it returns.

The numbers are those of ``filter_jit`` (bitwise: the main job's file, tests/test_exported.py). One
difference: the arrays an exported call returns are committed to a device (``filter_jit``'s are
not), which matters only to code that spreads work over several devices; the sharded ring-down
places its rows on its devices itself (``_resonance/ringdown.py``, ``_placed``). Inputs are
committed alike before a call, to the device of those already committed, else the default one.

Off with the persistent cache (``DYNELASTICA_CACHE=off``): the export needs a folder to live in.
"""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import os
import pathlib
import pickle
import sys
import tempfile
import types
import warnings

import equinox as eqx
import jax

from .key import _STARTED, _Array, _key, _Unsupported

__all__ = ["FOLDER", "NOT_EXPORTABLE", "ExportedEntry", "_STARTED"]

#: subfolder of the compilation cache folder that holds the exports
FOLDER = "exported"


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
        self.original, self.home, self.resolved = original, module, False
        for name in ("__module__", "__name__", "__qualname__", "__doc__"):
            if hasattr(original, name):
                setattr(self, name, getattr(original, name))
        with contextlib.suppress(TypeError, ValueError):
            self.__signature__ = inspect.signature(original)

    def __getattr__(self, name):  # lower, trace, …: as filter_jit's
        return getattr(self.__dict__["jitted"], name)

    def _resolve(self) -> None:
        """Keep the identity only if its module and name lead back to this entry point or to its
        function: two functions of one name in a module (lambdas, a function defined again) would
        otherwise share a key."""
        target = sys.modules.get(self.home)
        for part in self.original.__qualname__.split("."):
            target = getattr(target, part, None)
        if target is not self and target is not self.original:
            self.identity = None
        self.resolved = True

    def __call__(self, *args, **kwargs):
        folder = _folder()
        if folder is not None and self.identity is not None and not self.resolved:
            self._resolve()
        if folder is None or self.identity is None:
            return self.jitted(*args, **kwargs)
        leaves, treedef = jax.tree.flatten((args, kwargs))
        if any(isinstance(x, jax.core.Tracer) for x in leaves):
            return self.jitted(*args, **kwargs)
        arrays = [k for k, x in enumerate(leaves) if eqx.is_array(x)]
        try:  # a custom pytree may refuse the specs in place of its arrays
            static = jax.tree.unflatten(treedef, [_Array(x) if eqx.is_array(x) else x for x in leaves])
            key = _key(self.identity, {self.home}, static)
            inputs = _committed([leaves[k] for k in arrays])
        except Exception:  # noqa: BLE001 - _Unsupported, or a pytree that refuses specs: filter_jit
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
        outputs = iter(call(*inputs))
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
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                exported = jax.export.export(jax.jit(flat))(*specs)
            if caught:  # left to filter_jit, which warns (again) as it traces, here and in every process
                raise _Unsupported(f"warned while tracing: {caught[0].message}")
            if exported.nr_devices != 1:
                raise _Unsupported("exported for several devices")
            weak = (
                tuple(a.weak_type for a in exported.in_avals),
                tuple(a.weak_type for a in exported.out_avals),
            )
            skeleton = pickle.dumps(holder["skeleton"], protocol=5)
            blob = pickle.dumps((exported.serialize(), skeleton, weak), protocol=5)
            entry = _entry(blob)  # the deserialised export, as later processes run it: the same bits
        except Exception as error:  # noqa: BLE001 - not exportable (a host callback, an unpicklable output)
            _NOT_EXPORTED[self.identity.decode()] = f"{type(error).__name__}: {error}"[:300]
            entry, blob = NOT_EXPORTABLE, b""  # the empty file tells later processes not to try
        try:
            _write(path, blob)
        except OSError:
            pass
        return entry


def _committed(arrays: list) -> list:
    """The arrays committed to one device: that of the committed ones, else the default device.
    An exported call returns committed arrays, and its compiled code depends on whether its inputs
    are: a chunked run, which passes one call's outputs to the next, compiled twice (measured: 4 XLA
    compilations, 18.6 s, against filter_jit's 2 and 8.3 s) until every input was committed alike.
    Inputs committed to several devices are _Unsupported (filter_jit decides)."""
    devices = set()
    for x in arrays:
        if getattr(x, "committed", False):
            devices |= set(x.sharding.device_set)
    if len(devices) > 1:
        raise _Unsupported("inputs committed to several devices")
    if devices:
        (device,) = devices
    else:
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
