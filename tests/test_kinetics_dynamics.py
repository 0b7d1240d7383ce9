"""Kinetic laws with a phase state in the dynamic beam: scenes, energy audit, rate limits, new laws.

One small scene structure (20-walled cantilever cycle 0 → 40 → 0 nN at ℓ = 112 nm, 150 nm tube,
6 elements, implicit solver at T₁/20) serves every test: durations and law parameters are data, so
each law compiles once. The accuracy study at finer meshes and slower rates is
analysis/kinetics_rate_limit.py (docs/benchmarks.md).
"""

import h5py
import numpy as np
import pytest

import dynelastica as d
from dynelastica._dynamics.simulate import energy_balance
from dynelastica._scene.run_dynamic import run_dynamic

SCENE = """
mode = "dynamic"
problem = "cantilever"
law = "{law}"
[tube]
preset = "20-walled"
[geometry]
load_at = 112.0
length = 150.0
[discretisation]
elements = 6
[dynamics]
duration = {duration}
solver = "implicit"
dt = 31.25  # divides the save spacing of both durations: saves on step times, where the audit is exact
damping = 4.0e-3
progress = false
saves = 41
[path]
force = [0.0, 40.0, 0.0]
points = 20
"""


def scene(law, duration, kinetics="", auto=False):
    """The cycle of ``law`` over ``duration`` ps; ``auto``: without naming the solver."""
    text = SCENE.format(law=law, duration=duration)
    return d.parse_scene((text.replace('solver = "implicit"\n', "") if auto else text) + kinetics)


def deviation(result):
    """(deflection error of the peak, rippled-length error of ℓ) against the static solution."""
    static, path = result.static, result.path
    peak = np.max(np.abs(static.deflection))
    return (
        np.max(np.abs(path["deflection"] - np.asarray(static.deflection))) / peak,
        np.max(np.abs(path["rippled_length"] - np.asarray(static.rippled_length))) / 112.0,
    )


def audit(result):
    out = result.trajectory.outputs
    peak = np.max(np.asarray(out["kinetic"]) + np.asarray(out["elastic"]))
    return np.max(np.abs(energy_balance(out))) / peak


@pytest.fixture(scope="module")
def frictional():
    # the slow cycle names no solver: "auto" must take the implicit one (the same run)
    return {1e4: run_dynamic(scene("frictional", 1e4)), 4e4: run_dynamic(scene("frictional", 4e4, auto=True))}


def test_frictional_cycle_tends_to_the_static_loop(frictional):
    assert frictional[4e4].solver == "implicit" and "quasi-static" in frictional[4e4].solver_reason
    slow, fast = deviation(frictional[4e4]), deviation(frictional[1e4])
    # measured (deflection, rippled length): (0.185, 0.095) at 1e4 ps, (0.068, 0.049) at 4e4 ps (6
    # elements of 25 nm: the rippled length also carries a spatial error, see docs/benchmarks.md)
    assert slow[0] < 0.6 * fast[0] and slow[1] < 0.6 * fast[1]
    assert slow[0] < 0.08 and slow[1] < 0.06
    r = frictional[4e4]
    up, down = r.path["rippled_length"][:21], r.path["rippled_length"][20:][::-1]
    assert np.all(down >= up - 1e-9) and np.max(down - up) > 10.0  # hysteresis
    assert r.path["rippled_length"][-1] == 0.0


def test_frictional_dissipation_is_the_loop_area(frictional):
    r = frictional[4e4]
    out = r.trajectory.outputs
    phase = np.asarray(out["phase_dissipated"])
    assert np.all(np.diff(phase) >= -1e-12) and phase[0] == 0.0  # never negative
    # static loop: every nm of rippled length gained costs f_M and lost costs |f_m|
    bending = d.PhaseTransformingBending.from_tube(d.Tube.from_preset("20-walled"))
    area = float(bending.max_driving_force - bending.min_driving_force) * float(
        np.max(r.static.rippled_length)
    )
    # measured 52.8 aJ against 51.1 (+3.4 %: the dynamic front overshoots the static one)
    assert phase[-1] == pytest.approx(area, rel=0.05)
    assert audit(r) < 1e-9  # discrete gradient + exact phase bookkeeping: measured 7e-14


def test_frictional_results_file(frictional, tmp_path):
    file = d.save(frictional[1e4], tmp_path / "fr.h5")
    with h5py.File(file) as f:
        n = f["time"].shape[0]
        assert f["phase/element_fraction"].shape == (n, 6)
        assert f["phase/boundaries"].shape[0] == n
        assert f["energy/phase_dissipated"].attrs["units"] == "aJ"
        np.testing.assert_allclose(f["energy/dissipated"][-1] >= f["energy/phase_dissipated"][-1], True)
        b = f["phase/boundaries"][np.argmax(f["phase/rippled_length"][:])]
        # one boundary, at the rippled length from the clamp (cells fill from s = 0)
        assert np.isfinite(b[0]) and np.all(np.isnan(b[1:]))
        assert b[0] == pytest.approx(float(np.max(f["phase/rippled_length"][:])), abs=1e-6)


def test_viscous_law_between_energetic_and_frictional(frictional):
    """At the same (slow) loading the viscous law's boundary dissipation lies between the energetic
    0 and the frictional loop, and falls with η (measured 4.9 aJ at η = 5, 1.9 aJ at η = 0.2, against
    52.8 aJ frictional)."""
    results = {eta: run_dynamic(scene("viscous", 4e4, f"[kinetics]\neta = {eta}\n")) for eta in (5.0, 0.2)}
    fr = frictional[4e4]
    dissipated = {eta: float(r.trajectory.outputs["phase_dissipated"][-1]) for eta, r in results.items()}
    frictional_loss = float(fr.trajectory.outputs["phase_dissipated"][-1])
    assert 0 < dissipated[0.2] < dissipated[5.0] < frictional_loss
    for r in results.values():
        assert audit(r) < 1e-9


def test_a_law_from_one_file_runs_in_a_scene():
    """kinetics/power_law.py is the docs' example: registered by its file alone. A fast 2e3 ps cycle
    (3.1 mode-1 periods) naming no solver: "auto" takes Verlet, the other phase-state solver."""
    text = SCENE.format(law="power-law", duration=2e3).replace('solver = "implicit"\n', "")
    text = text.replace("dt = 31.25", "") + "[kinetics]\neta = 1.0\nexponent = 0.5\n"
    r = run_dynamic(d.parse_scene(text))
    assert r.status == "complete" and r.solver == "verlet"
    assert r.solver_reason.startswith("auto → verlet: the load path spans 3.1 mode-1 periods")
    # Verlet's audit closes to O(h²): measured 1.6e-7 of the peak energy
    assert audit(r) < 1e-6
    assert float(r.trajectory.outputs["phase_dissipated"][-1]) > 0


def test_phase_state_scene_errors():
    with pytest.raises(d.SceneError, match="dynamics.solver"):
        d.parse_scene(SCENE.format(law="frictional", duration=1e3).replace('"implicit"', '"tsit5"'))
    with pytest.raises(d.SceneError, match="eta"):
        scene("viscous", 1e3, "[kinetics]\neta = -1.0\n")
    with pytest.raises(d.SceneError, match="nucleation"):
        scene("viscous", 1e3, '[kinetics]\neta = 1.0\nnucleation = "sometimes"\n')
    with pytest.raises(d.SceneError, match="kinetics"):
        d.parse_scene(SCENE.format(law="harmonic", duration=1e3) + "[kinetics]\neta = 1.0\n")
    # the static limit of a viscous scene is a static scene too
    static = d.parse_scene(
        'problem = "cantilever"\nlaw = "viscous"\n[tube]\npreset = "20-walled"\n'
        "[geometry]\nload_at = 112.0\n[path]\nforce = [0.0, 40.0]\n[kinetics]\neta = 1.0\n"
    )
    assert static.kinetics == {"eta": 1.0} and static.mode == "static"
