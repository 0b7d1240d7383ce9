"""``dynelastica.load``: a results file read back into the result it was written from (docs/results.md,
"Reading a results file back").

One tiny static solve and one tiny dynamic solve go through ``save`` and ``load`` (the dynamic run's
static reference is the static scene's harmonic reference: the same path, so it compiles once); a
dynamic result with a phase state, resonance results and a size-effect study are built by hand, as in
tests/test_io.py, to reach every branch of the reader without a slow solve.
"""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest
from catalogue import cantilever, dynamic_cantilever, resonance, resonance_result, stopped_early, study_result

import dynelastica as d
from dynelastica._beam.mesh import GAUSS_WEIGHTS
from dynelastica._dynamics.simulate import Trajectory
from dynelastica._resonance.sweep_record import peak

#: the cantilever's static scene, and the same tube driven along its path on two elements for a short
#: time (no [modal] table: the modal frequencies are read back in the hand-built phase-state result)
STATIC = cantilever(points=2)
DYNAMIC = dynamic_cantilever("harmonic", 2, 50.0, path_points=2, dynamics={"damping": 4e-3, "saves": 6})
#: a law with a phase state, free vibration: only parsed, its result is built by hand
PHASE = dynamic_cantilever("frictional", 2, 50.0, path_points=None)
STATIC_TEXT = d.parse_scene(STATIC).text


def _same(loaded, original) -> None:
    """Equal arrays (NaN equal to NaN), the loaded one a numpy array."""
    assert isinstance(loaded, np.ndarray), type(loaded)
    np.testing.assert_array_equal(loaded, np.asarray(original))


def _same_path(loaded: d.PathSolution, original: d.PathSolution) -> None:
    for name in ("force", "deflection", "rippled_length"):
        _same(getattr(loaded, name), getattr(original, name))
    extras = {k: v for k, v in original.extras.items() if k != "converged"}  # not written
    assert set(loaded.extras) == set(extras)
    for name, values in extras.items():
        _same(loaded.extras[name], values)
        assert loaded.units[name] == ("1" if original.units[name] == "-" else original.units[name])


def _same_header(loaded, original) -> None:
    assert type(loaded) is type(original)
    assert loaded.status is original.status and isinstance(loaded.status, d.Status)
    assert loaded.message == original.message
    assert loaded.scene.text == original.scene.text
    assert loaded.scene == original.scene


def _round_trip(result, tmp_path):
    """(loaded, loaded again after saving the loaded result): a loaded result can be saved again."""
    loaded = d.load(d.save(result, tmp_path / "first.h5"))
    return loaded, d.load(d.save(loaded, tmp_path / "second.h5"))


@pytest.fixture(scope="module")
def static_result():
    return d.solve_scene(d.parse_scene(STATIC))


@pytest.fixture(scope="module")
def static_file(static_result, tmp_path_factory):
    return d.save(static_result, tmp_path_factory.mktemp("load") / "static.h5")


def test_static_round_trip(static_result, tmp_path):
    original = static_result
    assert original.harmonic is not None and original.shapes is not None
    for loaded in _round_trip(original, tmp_path):
        _same_header(loaded, original)
        assert loaded.path.control == original.path.control
        np.testing.assert_array_equal(loaded.path.values, original.path.values)
        _same_path(loaded.solution, original.solution)
        _same_path(loaded.harmonic, original.harmonic)
        for name in ("path_index", "x", "y", "rippled"):
            _same(getattr(loaded.shapes, name), getattr(original.shapes, name))
        assert loaded.shapes.rippled.dtype == bool
        assert d.summary(loaded) == d.summary(original)


def test_failed_static_run_round_trip(static_result, tmp_path):
    """A run stopped early: its status, message and shorter arrays come back; no harmonic, no shapes."""
    short = stopped_early(static_result, 2, "stopped at point 2")
    solution = short.solution
    loaded = d.load(d.save(short, tmp_path / "short.h5"))
    _same_header(loaded, short)
    _same_path(loaded.solution, solution)
    assert loaded.harmonic is None and loaded.shapes is None
    assert d.summary(loaded)[-1] == "status: failed: stopped at point 2"


def test_dynamic_round_trip(tmp_path):
    original = d.solve_scene(d.parse_scene(DYNAMIC))
    assert original.status is d.Status.COMPLETE and original.path is not None
    for loaded in _round_trip(original, tmp_path):
        _same_header(loaded, original)
        traj, orig = loaded.trajectory, original.trajectory
        _same(traj.time, orig.time)
        stored = set(orig.outputs) - {"path_force", "path_deflection"}
        assert set(traj.outputs) == stored
        for name in stored:
            _same(traj.outputs[name], orig.outputs[name])
        assert int(traj.steps) == int(orig.steps) and float(traj.final_time) == float(orig.final_time)
        assert traj.final is None and traj.result is None
        assert loaded.modal_angular_frequency is None
        assert set(loaded.path) == set(original.path)
        for name, values in original.path.items():
            _same(loaded.path[name], values)
        _same_path(loaded.static, original.static)
        assert (loaded.dt, loaded.solver, loaded.wall_time) == (
            original.dt,
            original.solver,
            original.wall_time,
        )
        assert loaded.element_length == original.element_length
        assert d.summary(loaded) == d.summary(original)


def _phase_result() -> d.DynamicResult:
    """A diverged run of a law with a phase state (cell fractions, boundary dissipation), by hand."""
    n, elements, gauss = 5, 2, len(GAUSS_WEIGHTS)
    rng = np.random.default_rng(0)
    time = np.linspace(0.0, 40.0, n)
    outputs = {name: rng.random(n) for name in ("kinetic", "elastic", "external_work", "dissipated")}
    outputs.update(
        tip_displacement=rng.random((n, 2)),
        rippled_length=rng.random(n),
        phase_dissipated=rng.random(n),
        phase=np.clip(rng.random((n, elements, gauss)) * 2 - 0.5, 0.0, 1.0),
    )
    trajectory = Trajectory(time, outputs, None, np.asarray(45.0), np.asarray(17), None)
    return d.DynamicResult(
        scene=d.parse_scene(PHASE),
        trajectory=trajectory,
        modal_angular_frequency=np.array([2e-3, 1.2e-2]),
        path=None,
        dt=0.01,
        solver="verlet",
        wall_time=0.5,
        status=d.Status.DIVERGED,
        message="the integration diverged by t = 45 ps",
        element_length=75.0,
    )


def test_dynamic_phase_state_round_trip(tmp_path):
    original = _phase_result()
    for loaded in _round_trip(original, tmp_path):
        _same_header(loaded, original)
        assert set(loaded.trajectory.outputs) == set(original.trajectory.outputs)
        for name, values in original.trajectory.outputs.items():
            _same(loaded.trajectory.outputs[name], values)
        assert np.isnan(loaded.trajectory.final_time)  # not stored: where a stopped run ended
        assert int(loaded.trajectory.steps) == 17 and loaded.element_length == 75.0
        _same(loaded.modal_angular_frequency, original.modal_angular_frequency)
        assert loaded.path is None and loaded.static is None
        summary = d.summary(loaded)
        assert summary[-1] == "status: diverged: the integration diverged by t = 45 ps"
    with h5py.File(tmp_path / "first.h5") as f, h5py.File(tmp_path / "second.h5") as g:
        np.testing.assert_array_equal(f["phase/boundaries"][()], g["phase/boundaries"][()])


def _modal_result() -> d.ResonanceResult:
    return d.ResonanceResult(
        scene=d.parse_scene(resonance(resonance={"method": "modal", "biases": [0.0, 0.01]})),
        amplitude=np.zeros(0),
        angular_frequency=np.zeros(0),
        damping_ratio=None,
        method="modal",
        point_method=(),
        linear_angular_frequency=2e-3,
        euler_bernoulli=2.1e-3,
        rippling_amplitude=np.nan,
        harmonic=None,
        bias=np.array([0.0, 0.01]),
        bias_angular_frequency=np.array([2e-3, 1.8e-3]),
        bias_deflection=np.array([0.0, 3.0]),
        sweep=None,
        wall_time=0.2,
    )


_RESONANCE_ARRAYS = ("amplitude", "angular_frequency", "damping_ratio", "bias")
_RESONANCE_ARRAYS += ("bias_angular_frequency", "bias_deflection")
_RESONANCE_VALUES = ("method", "point_method", "linear_angular_frequency", "euler_bernoulli", "wall_time")


@pytest.mark.parametrize("build", [resonance_result, _modal_result], ids=["backbone+sweep", "modal"])
def test_resonance_round_trip(build, tmp_path):
    original = build()
    for loaded in _round_trip(original, tmp_path):
        _same_header(loaded, original)
        for name in _RESONANCE_ARRAYS:
            if getattr(original, name) is None:
                assert getattr(loaded, name) is None, name
            else:
                _same(getattr(loaded, name), getattr(original, name))
        for name in _RESONANCE_VALUES:
            assert getattr(loaded, name) == getattr(original, name), name
        np.testing.assert_array_equal(loaded.rippling_amplitude, original.rippling_amplitude)
        lines = d.summary(loaded)
        assert lines[:-2] == d.summary(original)[:-2]  # all but the sweep peaks (not stored) and status
        assert lines[-1] == d.summary(original)[-1]


def test_resonance_harmonic_and_sweep_placeholders(tmp_path):
    original = resonance_result()
    loaded = d.load(d.save(original, tmp_path / "resonance.h5"))
    h, oh = loaded.harmonic, original.harmonic
    _same(h.amplitude, oh.amplitude)
    _same(h.angular_frequency, oh.angular_frequency)
    _same(h.converged, oh.converged)
    assert h.linear_angular_frequency == original.linear_angular_frequency and h.method == "shooting"
    assert h.initial is None and np.isnan(h.peak_curvature).all() and (h.iterations == 0).all()
    s, os_ = loaded.sweep, original.sweep
    for name in ("drive_frequency", "amplitude_up", "amplitude_down"):
        _same(getattr(s, name), getattr(os_, name))
    for name in ("force_amplitude", "frequency_range", "sweep_rate", "duration", "solver", "start", "status"):
        assert getattr(s, name) == getattr(os_, name), name
    assert s.cycle_amplitude_up.size == 0 and s.steps == 0 and np.isnan(s.dt)
    assert np.isnan(peak(s).up).all()  # the per-cycle values are not stored


def test_size_effect_round_trip(tmp_path):
    original = study_result(("20-walled", "10-walled"))  # the scene's order, not the file's alphabetical one
    entries = original.entries
    for loaded in _round_trip(original, tmp_path):
        _same_header(loaded, original)
        assert [e.tube for e in loaded.entries] == [e.tube for e in entries]
        for e, o in zip(loaded.entries, entries, strict=True):
            for name in ("deflection", "force", "harmonic_force", "rippled_length"):
                _same(getattr(e, name), getattr(o, name))
            assert (e.half_span, e.nucleation_deflection, e.nucleation_force) == (
                o.half_span,
                o.nucleation_deflection,
                o.nucleation_force,
            )
        assert d.summary(loaded) == d.summary(original)


# --- errors --------------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.h5"
    with pytest.raises(d.DynelasticaError, match="no results file at") as error:
        d.load(path)
    assert str(path) in str(error.value)


def test_not_an_hdf5_file(tmp_path):
    path = tmp_path / "scene.h5"
    path.write_text(STATIC_TEXT)
    with pytest.raises(d.DynelasticaError, match="is not an HDF5 file") as error:
        d.load(path)
    assert str(path) in str(error.value)


def test_not_a_results_file(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["data"] = np.arange(3)
        f.attrs["scene"] = STATIC_TEXT  # but no problem
    with pytest.raises(d.DynelasticaError, match="not a dynelastica results file.*problem") as error:
        d.load(path)
    assert str(path) in str(error.value)


def _drop_force(f):
    del f["path/force"]


def _drop_path(f):
    del f["path"]


def _old_status(f):
    f.attrs["status"] = "failed: an older layout"


def _bad_scene(f):
    f.attrs["scene"] = STATIC_TEXT.replace("20-walled", "25-walled")


@pytest.mark.parametrize(
    "corrupt, match",
    [
        (_drop_force, "incompatible layout.*force"),
        (_drop_path, "incompatible layout.*needs /path"),
        (_old_status, "incompatible layout.*status"),
        (_bad_scene, "scene does not parse"),
    ],
    ids=["dataset", "group", "status", "scene"],
)
def test_incompatible_layout(static_file, tmp_path, corrupt, match):
    path = tmp_path / "changed.h5"
    shutil.copy(static_file, path)
    with h5py.File(path, "r+") as f:
        corrupt(f)
    with pytest.raises(d.DynelasticaError, match=match) as error:
        d.load(path)
    assert str(path) in str(error.value)
