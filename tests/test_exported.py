"""Traced entry points kept between processes (dynelastica/_exported/): the same numbers as
``filter_jit``, one stored export per key, never one for another key, and a fresh process that
loads it instead of tracing."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dynelastica import _exported
from dynelastica._jax import compiled


@compiled
def _scaled(x, factor, *, shift=0.0):
    """x · factor + shift; ``factor`` and ``shift`` (Python floats) are static, as under filter_jit."""
    return {"value": x * factor + shift, "factor": factor}


@compiled
def _with_callback(x):
    jax.debug.callback(lambda v: None, x)  # a host callback: not exportable
    return x + 1.0


@pytest.fixture
def store(tmp_path, monkeypatch):
    folder = tmp_path / "exported"
    monkeypatch.setattr(_exported, "_folder", lambda: folder)
    monkeypatch.setattr(_exported, "_LOADED", {})
    return folder


def test_exported_calls_match_filter_jit_and_are_keyed_by_their_static_arguments(store):
    x = jnp.linspace(0.0, 1.0, 5)
    two = _scaled(x, 2.0)
    assert two["factor"] == 2.0 and isinstance(two["factor"], float)  # a static output, kept
    np.testing.assert_array_equal(two["value"], _scaled.jitted(x, 2.0)["value"])
    assert len(list(store.glob("*.bin"))) == 1
    np.testing.assert_array_equal(_scaled(x, 3.0)["value"], 3.0 * x)  # another key, not the 2.0 one
    np.testing.assert_array_equal(_scaled(x, 2.0, shift=1.0)["value"], 2.0 * x + 1.0)
    np.testing.assert_array_equal(_scaled(x.astype(jnp.float32), 2.0)["value"], 2.0 * x.astype(jnp.float32))
    assert len(list(store.glob("*.bin"))) == 4
    assert _scaled(x.astype(jnp.float32), 2.0)["value"].dtype == jnp.float32
    _exported._LOADED.clear()  # as a fresh process would: read back from the files
    np.testing.assert_array_equal(_scaled(x, 3.0)["value"], 3.0 * x)
    assert len(list(store.glob("*.bin"))) == 4
    inside = jax.jit(lambda y: _scaled(y, 2.0)["value"])(x)  # called under a trace: filter_jit
    np.testing.assert_array_equal(inside, two["value"])


def test_damaged_and_unexportable_entries_fall_back_to_filter_jit(store):
    x = jnp.arange(3.0)
    _scaled(x, 5.0)
    (path,) = store.glob("*.bin")
    path.write_bytes(b"not an export")
    _exported._LOADED.clear()
    np.testing.assert_array_equal(_scaled(x, 5.0)["value"], 5.0 * x)  # exported again, over it
    assert path.read_bytes() != b"not an export"
    np.testing.assert_array_equal(_with_callback(x), x + 1.0)
    assert "_with_callback" in "".join(_exported._NOT_EXPORTED)
    empty = [p for p in store.glob("*.bin") if p.stat().st_size == 0]
    assert len(empty) == 1  # later processes do not try again
    _exported._LOADED.clear()
    np.testing.assert_array_equal(_with_callback(x), x + 1.0)
    local = compiled(lambda y: y * 2.0)  # a closure is never exported
    np.testing.assert_array_equal(local(x), 2.0 * x)
    assert len(list(store.glob("*.bin"))) == 2


def test_no_store_without_a_cache_folder(monkeypatch):
    monkeypatch.setattr(_exported, "_folder", lambda: None)
    monkeypatch.setattr(_exported, "_LOADED", {})
    np.testing.assert_array_equal(_scaled(jnp.ones(2), 2.0)["value"], 2.0 * jnp.ones(2))
    assert not _exported._LOADED


FRESH = """
import collections, jax.monitoring
traced = collections.Counter()
jax.monitoring.register_event_duration_secs_listener(
    lambda event, d, **k: traced.update([k.get("fun_name")]) if event.endswith("jaxpr_trace_duration") else None
)
import dynelastica as d
system = d.dynamic_beam(d.Tube.from_preset("20-walled"), "energetic", 150.0, 2)
modes = d.modal_analysis(system.beam)
print(traced["modal_analysis"], repr(float(modes.angular_frequency[0])), repr(float(modes.angular_frequency[-1])))
"""


def test_a_fresh_process_loads_the_export_instead_of_tracing(tmp_path):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env["DYNELASTICA_CACHE"] = str(tmp_path / "cache")

    def run():
        done = subprocess.run(
            [sys.executable, "-c", FRESH], env=env, capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, done.stderr
        return done.stdout.split()

    first, second = run(), run()
    assert first[0] != "0" and second[0] == "0"  # traced in the first process only
    assert first[1:] == second[1:]  # the same numbers, to the last bit
    assert any((tmp_path / "cache" / _exported.FOLDER).glob("*.bin"))


@compiled
def _apply(law, x):
    return law.apply(x)


def test_user_sources_key_the_export(store, tmp_path, monkeypatch):
    """A user's law file and the helper it imports are in the key; a file changed after the process
    started is not exported at all (the code running may be older than the file)."""
    import importlib
    import os
    import sys

    helper, law = tmp_path / "user_helper_for_export.py", tmp_path / "user_law_for_export.py"
    helper.write_text("FACTOR = 2.0\n")
    law.write_text(
        "import equinox as eqx\nimport user_helper_for_export as h\n\n\n"
        "class Law(eqx.Module):\n    def apply(self, x):\n        return x * h.FACTOR\n"
    )
    before = _exported._STARTED - 100.0  # as if both existed before the process started
    for f in (helper, law):
        os.utime(f, (before, before))
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        module = importlib.import_module("user_law_for_export")
        x = jnp.arange(3.0)
        np.testing.assert_array_equal(_apply(module.Law(), x), 2.0 * x)
        assert len(list(store.glob("*.bin"))) == 1
        helper.write_text("FACTOR = 30.0\n")  # the helper edited before another process started
        os.utime(helper, (before + 1.0, before + 1.0))
        importlib.reload(sys.modules["user_helper_for_export"])
        np.testing.assert_array_equal(_apply(module.Law(), x), 30.0 * x)
        assert len(list(store.glob("*.bin"))) == 2  # a new key, not the stored export
        helper.write_text("FACTOR = 7.0\n")  # edited while this process runs: not exported
        importlib.reload(sys.modules["user_helper_for_export"])
        np.testing.assert_array_equal(_apply(module.Law(), x), 7.0 * x)
        assert len(list(store.glob("*.bin"))) == 2
    finally:
        sys.modules.pop("user_law_for_export", None)
        sys.modules.pop("user_helper_for_export", None)


_double = compiled(lambda x: x * 2.0)
_triple = compiled(lambda x: x * 3.0)


def test_two_functions_of_one_name_are_never_exported(store):
    x = jnp.arange(3.0)
    np.testing.assert_array_equal(_double(x), 2.0 * x)
    np.testing.assert_array_equal(_triple(x), 3.0 * x)  # not the lambda above's export
    assert not list(store.glob("*.bin"))
