"""Fuzz the command line with scenes whose values are drawn across and beyond their documented ranges
(Hypothesis). Every scene must end one of two honest ways:

- exit 2 with an ``error:`` naming a scene field, and no file; or
- a results file whose ``status`` matches the exit code, and which, when it says ``complete``, holds
  only finite numbers and (dynamic runs) an energy audit within its tolerance.

Anything else (a traceback, a NaN in a "complete" file, a file after exit 2) fails the test. The draw
is fixed (``derandomize``) and small in CI; ``DYNELASTICA_FUZZ_EXAMPLES=200`` draws more. Meshes,
path lengths and durations are fixed so that compiled solvers are reused: the fuzz is over the
values a user types, not over the mesh.
"""

from __future__ import annotations

import itertools
import os
import re

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from dynelastica._cli import main
from dynelastica._scene.toml import to_toml

CASES = itertools.count()  # one folder per drawn scene
EXAMPLES = int(os.environ.get("DYNELASTICA_FUZZ_EXAMPLES", "12"))
FIELD = re.compile(
    r"\b(problem|law|mode|tube|geometry|path|dynamics|discretisation|initial|output|kinetics)\b|"
    r"\b(a|b|B|Cbar|walls|preset|load_at|length|force|deflection|moment|points|elements|duration|dt)\b"
)

# Valid values include the edges of the documented ranges; a drawn scene then has, half of the time,
# one field replaced by a value beyond its range (NaN and inf cannot be written in TOML).
tubes = st.one_of(
    st.sampled_from([{"preset": "20-walled"}, {"preset": "30-walled"}]),
    st.builds(
        lambda a: {"walls": 20, "b": 14.0, "B": 1.4e6, "Cbar": 450.0, "a": a},
        st.sampled_from([1.42, 1.001, 1.99]),
    ),
)
laws = st.sampled_from(["harmonic", "energetic", "frictional"])
BEYOND = {
    "static": [
        ("law", "elastic"),
        ("tube", {"preset": "7-walled"}),
        ("tube", {"walls": 20, "b": 14.0, "B": 1.4e6, "Cbar": 450.0, "a": 1.0001}),
        ("tube", {"walls": 20, "b": 14.0, "B": 1.4e6, "Cbar": 450.0, "a": 2.0}),
        ("tube", {"walls": 20, "b": -1.0, "B": 1.4e6, "Cbar": 450.0, "a": 1.42}),
        ("geometry.length", -10.0),
        ("geometry.load_at", 400.0),
        ("path.points", 0),
        ("path.force", []),
    ],
    "dynamic": [
        ("law", "elastic"),
        ("tube", {"preset": "7-walled"}),
        ("geometry.length", 0.0),
        ("discretisation.elements", 0),
        ("discretisation.elements", 2000),
        ("dynamics.duration", -1.0),
        ("dynamics.damping", -1e-3),
        ("dynamics.dt", 0.0),
        ("dynamics.dt", 50.0),  # beyond the Verlet stability limit: refused
        ("initial.shape", "bent"),
    ],
}


def _break(draw, scene: dict, kind: str) -> dict:
    if draw(st.booleans()):
        key, value = draw(st.sampled_from(BEYOND[kind]))
        *tables, name = key.split(".")
        target = scene
        for table in tables:
            target = target.setdefault(table, {})
        target[name] = value
    return scene


@st.composite
def static_scene(draw) -> dict:
    problem = draw(st.sampled_from(["cantilever", "three-point"]))
    key = "force" if problem == "cantilever" else "deflection"
    scene = {
        "problem": problem,
        "law": draw(laws),
        "tube": draw(tubes),
        "geometry": {"load_at": draw(st.sampled_from([112.0, 139.9])), "length": 280.0},
        "path": {key: draw(st.sampled_from([[0.0, 30.0], [0.0, 400.0, 0.0], [0.0, -20.0]])), "points": 3},
        "output": {"figures": False},
    }
    if problem == "cantilever":
        scene["geometry"]["length"] = 150.0
    return _break(draw, scene, "static")


@st.composite
def dynamic_scene(draw) -> dict:
    scene = {
        "problem": "cantilever",
        "law": draw(laws),
        "mode": "dynamic",
        "tube": draw(tubes),
        "geometry": {"length": 150.0},
        "discretisation": {"elements": 2},
        "dynamics": {
            "duration": 2e3,
            "damping": draw(st.sampled_from([0.0, 1e-3])),
            "progress": False,
        },
        "initial": {"shape": "mode", "tip_amplitude": draw(st.sampled_from([10.0, 60.0, -5.0]))},
        "output": {"figures": False},
    }
    dt = draw(st.sampled_from([None, 0.2]))
    if dt is not None:
        scene["dynamics"]["dt"] = dt
    return _break(draw, scene, "dynamic")


def _finite(group) -> bool:
    ok = True

    def visit(name, item):
        nonlocal ok
        if isinstance(item, h5py.Dataset) and item.dtype.kind == "f":
            ok &= bool(np.all(np.isfinite(item[()])))

    group.visititems(visit)
    return ok


def _check(scene: dict, directory, capsys) -> None:
    directory.mkdir(parents=True)
    path, out = directory / "scene.toml", directory / "out.h5"
    path.write_text(to_toml(scene), encoding="utf-8")
    code = main(["run", str(path), "-o", str(out), "--no-plot"])
    captured = capsys.readouterr()
    event(f"exit {code}")
    if code == 2:
        assert captured.err.startswith("error:") and FIELD.search(captured.err), (scene, captured.err)
        assert not out.exists() and not list(directory.glob("*.partial"))
        return
    assert code in (0, 1), (scene, code, captured.err)
    with h5py.File(out) as f:
        status = f.attrs["status"]
        assert (status == "complete") == (code == 0), (scene, status, f.attrs["status_message"])
        if status == "complete":
            assert _finite(f), (scene, "a complete file with non-finite data")
            if "energy" in f:
                energy = f["energy"].attrs
                assert energy["relative_imbalance"] <= energy["tolerance"], scene
        else:
            assert f.attrs["status_message"], scene


@pytest.mark.slow
@settings(
    max_examples=EXAMPLES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(scene=st.one_of(static_scene(), dynamic_scene()))
def test_every_scene_is_solved_honestly_or_refused_naming_a_field(scene, tmp_path, capsys):
    _check(scene, tmp_path / f"case-{next(CASES)}", capsys)
