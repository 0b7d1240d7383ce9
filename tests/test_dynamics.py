"""The inertial beam in time: ring-down frequency, conservation, energy audit, failures, stress."""

import diffrax
import jax
import numpy as np
import pytest

import dynelastica as d
from dynelastica._beam.beam import Beam
from dynelastica._beam.modal import modal_analysis
from dynelastica._dynamics.implicit import ImplicitMidpoint
from dynelastica._dynamics.initial import mode_state, relax_axial, relaxed_axial, transverse_modes
from dynelastica._dynamics.simulate import (
    STABILITY_FRACTION,
    energy_balance,
    initial_state,
    simulate,
    stable_step,
)
from dynelastica._dynamics.system import MechanicalSystem
from dynelastica._errors import DynelasticaError
from dynelastica._loads.loads import DistributedForce, NodalForce
from dynelastica._loads.time_functions import Harmonic, PiecewiseLinear
from dynelastica._resonance.signal import zero_crossing_frequency

TUBE = d.Tube.from_preset("20-walled")


def beam(law="harmonic", length=200.0, elements=4):
    if law == "harmonic":
        return Beam.from_tube(TUBE, d.HarmonicBending.from_tube(TUBE), length, elements)
    return Beam.from_tube(TUBE, d.PhaseTransformingBending.from_tube(TUBE), length, elements, relaxed=True)


def free_vibration(b, amplitude, periods, saves_per_period=100, **kw):
    system = MechanicalSystem(b, (), kw.pop("damping", 0.0))
    omega = float(transverse_modes(b, count=1)[0][0])
    duration = periods * 2 * np.pi / omega
    y0 = initial_state(system, mode_state(b, 1, amplitude))
    traj = simulate(system, y0, duration, saves=int(periods * saves_per_period) + 1, progress=False, **kw)
    return omega, traj


def energy(traj):
    return np.asarray(traj.outputs["kinetic"]) + np.asarray(traj.outputs["elastic"])


def relative_energy_error(traj):
    e = energy(traj)
    return np.max(np.abs(e - e[0])) / e[0]


def relative_energy_drift(traj, saves_per_period):
    """Secular change: mean energy over the last period minus over the first, over E0."""
    e = energy(traj)
    return abs(np.mean(e[-saves_per_period:]) - np.mean(e[:saves_per_period])) / e[0]


def test_ring_down_frequency_equals_modal_frequency():
    omega, traj = free_vibration(beam(elements=6), 0.5, 10, saves_per_period=64)
    measured = zero_crossing_frequency(traj.time, traj.outputs["tip_displacement"][:, 1])
    # Verlet's phase error (ω₁h)²/24 is ~1e-8 at the default step; geometric nonlinearity at
    # 0.25% amplitude shifts the frequency by ~1e-7.
    assert abs(measured / omega - 1) < 1e-6


def test_harmonic_energy_conserved_over_100_periods_verlet():
    b = beam("harmonic", elements=2)
    period = 2 * np.pi / float(transverse_modes(b, count=1)[0][0])
    # Verlet's energy error oscillates with relative amplitude ≈ (ω₁h)²/4 and does not drift:
    # 4000 steps per period give (2π/4000)²/4 ≈ 6e-7 (measured 6.6e-7 at 20 % amplitude).
    omega, traj = free_vibration(b, 5.0, 100, saves_per_period=20, dt=period / 4000)
    assert traj.result == diffrax.RESULTS.successful and int(traj.steps) == 400_000
    assert relative_energy_error(traj) < 1e-6
    assert relative_energy_drift(traj, 20) < 1e-8


def test_energetic_energy_conserved_over_100_periods_implicit():
    """Energetic law through the Maxwell plateau with both signs of curvature, 100 periods, 10⁴ steps
    of the implicit discrete-gradient solver (Newton tolerance rtol 1e-10): no NaN, no drift.

    (The relaxed energy w** is only C¹: fixed-step Verlet loses its bounded energy error there —
    measured drift ~5e-5 in 20 periods at 4000 steps per period — and Dopri8 at rtol 1e-10 needed
    ~40 s for this run; the discrete gradient conserves U + KE to the Newton tolerance.)"""
    b = beam("energetic", elements=2)
    period = 2 * np.pi / float(transverse_modes(b, count=1)[0][0])
    omega, traj = free_vibration(
        b, 40.0, 100, saves_per_period=20, solver=ImplicitMidpoint(), dt=period / 100
    )
    assert traj.result == diffrax.RESULTS.successful and int(traj.steps) == 10_000
    assert np.all(np.isfinite(np.asarray(traj.final.q)))
    assert float(np.max(traj.outputs["rippled_length"])) > 5.0  # the root crosses the Maxwell plateau
    y = np.asarray(traj.outputs["tip_displacement"][:, 1])
    assert y.min() < -30 and y.max() > 30  # … with both signs of curvature
    # saves fall on step times (20 per period, 5 steps apart): measured drift and error ~1e-11
    assert relative_energy_drift(traj, 20) < 1e-6
    assert relative_energy_error(traj) < 1e-6


def test_energy_audit_closes_with_damping_and_external_work():
    b = beam("energetic", elements=6)
    omega = float(transverse_modes(b, count=1)[0][0])
    drive = DistributedForce((0.0, 1.0), Harmonic(0.02, 0.9 * omega))  # nN/nm, near resonance
    system = MechanicalSystem(b, (drive,), damping=0.05 * omega)
    duration = 30 * 2 * np.pi / omega
    traj = simulate(system, initial_state(system), duration, saves=3001, progress=False)
    out = traj.outputs
    assert float(out["external_work"][-1]) > 0 and float(out["dissipated"][-1]) > 0
    peak = np.max(np.asarray(out["kinetic"]) + np.asarray(out["elastic"]))
    assert np.max(np.abs(energy_balance(out))) / peak < 1e-6


def test_unstable_step_is_refused_and_a_forced_one_stops_as_diverged():
    b = beam(elements=4)
    system = MechanicalSystem(b)
    limit = stable_step(system, 1.0)  # 2/ω_max
    dt = 1.1 * limit
    y0 = initial_state(system, mode_state(b, 1, 1.0))
    with pytest.raises(DynelasticaError, match=r"dynamics.dt = .* exceeds the stability limit .* 2/ω_max"):
        simulate(system, y0, 200000.0, dt=dt, saves=2001, progress=False)
    traj = simulate(system, y0, 200000.0, dt=dt, saves=2001, progress=False, allow_unstable_step=True)
    assert traj.status == "diverged" and traj.message.startswith("the run diverged at t = ")
    assert "(step " in traj.message and "kinetic energy" in traj.message and "stability limit" in traj.message
    assert traj.result == diffrax.RESULTS.event_occurred and float(traj.final_time) < 200000.0
    assert 0 < len(traj.time) < 2001 and float(traj.time[-1]) <= float(traj.final_time)
    out = traj.outputs
    assert all(np.all(np.isfinite(np.asarray(v))) for v in out.values())
    # stopped where it left the energy bound, not at overflow: the kept energies stay within
    # 10× (the test's factor) times the Gershgorin slack of the initial energy
    energy = np.asarray(out["kinetic"]) + np.asarray(out["elastic"])
    assert np.max(energy) < 1e3 * energy[0]


@pytest.mark.parametrize("save_times", [[0.0, 2000.0], [50.0, 10.0], [], [-1.0, 0.0]])
def test_save_times_outside_the_run_are_refused(save_times):
    system = MechanicalSystem(beam(elements=4))
    with pytest.raises(DynelasticaError, match=r"save_times must be a non-empty, non-decreasing list"):
        simulate(system, initial_state(system), 1000.0, save_times=save_times, progress=False)


def test_max_steps_exhausted_names_the_time():
    b = beam(elements=4)
    system = MechanicalSystem(b)
    traj = simulate(system, initial_state(system), 1000.0, dt=0.1, max_steps=100, saves=11, progress=False)
    assert traj.status == "failed" and "max_steps (100)" in traj.message and "t = 10 ps" in traj.message
    assert int(traj.steps) == 100 and float(traj.final_time) == pytest.approx(10.0)


def test_large_tip_rotation_settles_on_the_elastica():
    # Dead tip load perpendicular to the clamp, α = PL²/B = 5: tip rotation ≈ 75°, Mattiasson's
    # y/L = 0.71379, shortening 0.38763. L = 1000 nm keeps the axial strain (P/EA ≈ 6e-5) small.
    # Measured: y/L − 0.71379 = −1.17e-4 / +4.36e-5 / +4.70e-5 on 10 / 20 / 40 elements (the axial
    # strain's +4.7e-5 is what stays), the shortening −1.30e-4 / −1.58e-5 / −1.33e-5
    length, alpha = 1000.0, 5.0
    b = beam(length=length, elements=20)
    force = alpha * float(TUBE.bending_stiffness) / length**2
    omega = float(transverse_modes(b, count=1)[0][0])
    period = 2 * np.pi / omega
    load = PiecewiseLinear([0.0, 2 * period, 100 * period], [0.0, force, force])
    system = MechanicalSystem(b, (NodalForce((0.0, 1.0), load),), damping=1.0 * omega)
    traj = simulate(system, initial_state(system), 8 * period, saves=11, progress=False)
    tip = np.asarray(traj.outputs["tip_displacement"][-1])
    nodal = np.asarray(b.assemble(traj.final.q))
    assert np.degrees(np.arctan2(nodal[-1, 3], nodal[-1, 2])) > 60
    assert tip[1] / length == pytest.approx(0.71379, abs=1e-4)
    assert -tip[0] / length == pytest.approx(0.38763, abs=1e-4)


@pytest.mark.parametrize("law, elements", [("harmonic", 4), ("energetic", 16)])
def test_axial_relaxation_converges_and_says_when_it_does_not(law, elements):
    """The mode shape imposed at 25 nm, before its relaxation, stretches the centreline; relaxed, it
    is an axial equilibrium, and the flag says so (optimistix's own flag was False for every
    relaxation: its termination also asks for a residual below atol = 1e-15, under the round-off
    floor). A shape without one (NaN) raises a SolverError instead of coming back as a state."""
    b = beam(law, elements=elements)
    omega, shapes = transverse_modes(b)
    tip = int(np.flatnonzero(b.free == 4 * b.mesh.elements + 1)[0])
    q = b.rest() + shapes[:, 0] * (25.0 / shapes[tip, 0])
    axial = np.isin(b.free % 4, (0, 2))

    def force(q):
        return np.max(np.abs(np.asarray(jax.grad(b.elastic_energy)(q))[axial])) / b.axial_stiffness

    assert force(q) > 1e-3  # measured 1.5e-2 (harmonic, 4 elements), 1.4e-2 (energetic, 16)
    relaxed, converged = relaxed_axial(b, q)
    assert bool(converged)
    assert force(relaxed) < 1e-12  # round-off floor 1.4e-15 to 6e-15 on 4–16 elements (measured)
    np.testing.assert_array_equal(np.asarray(relaxed)[~axial], np.asarray(q)[~axial])
    # the public function runs the compiled entry: the same state to round-off (another compilation)
    np.testing.assert_allclose(np.asarray(relax_axial(b, q)), np.asarray(relaxed), rtol=0, atol=1e-12)
    with pytest.raises(d.SolverError, match="relax_axial"):
        relax_axial(b, q.at[0].set(np.nan))


def test_bad_duration_and_step():
    system = MechanicalSystem(beam())
    with pytest.raises(d.DynelasticaError, match="duration"):
        simulate(system, initial_state(system), -1.0, progress=False)
    with pytest.raises(d.DynelasticaError, match="dt"):
        simulate(system, initial_state(system), 1.0, dt=0.0, progress=False)


@pytest.mark.slow
def test_256_element_mesh():
    """Modes of a 256-element mesh match Euler–Bernoulli, and a Verlet run at its (tiny) stable
    step stays finite (the 10⁴-step implicit run is the energetic test above)."""
    big = beam(length=1000.0, elements=256)
    modes = modal_analysis(big)  # one eigen-solve for the check, the mode shape and the stable step
    shapes, frequency = np.asarray(modes.shapes), np.asarray(modes.angular_frequency)
    transverse = np.isin(big.free % 4, (1, 3))
    m = np.asarray(big.mass_matrix())
    weight = np.einsum("im,ij,jm->m", shapes * transverse[:, None], m, shapes * transverse[:, None])
    omega = frequency[weight > 0.5][:3]
    eb = np.array([1.8751041, 4.6940911, 7.8547574]) ** 2 * np.sqrt(
        float(TUBE.bending_stiffness) / (float(TUBE.mass_per_length) * 1000.0**4)
    )
    assert np.all(np.abs(omega / eb - 1) < 1e-6)
    system = MechanicalSystem(big)  # above 128 elements M⁻¹p is a block-Thomas solve
    dt = STABILITY_FRACTION * 2.0 / np.nanmax(frequency)
    traj = simulate(
        system,
        initial_state(system, mode_state(big, 1, 10.0)),
        200 * dt,
        dt=dt,
        saves=11,
        progress=False,
    )
    assert np.all(np.isfinite(np.asarray(traj.final.q)))


def test_banded_mass_solve_matches_dense():
    """Above BANDED_MASS_ELEMENTS, M⁻¹p is a block-Thomas solve: the same numbers as the dense solve."""
    from dynelastica._dynamics.system import BANDED_MASS_ELEMENTS

    b = beam(length=1000.0, elements=BANDED_MASS_ELEMENTS + 1)
    system = MechanicalSystem(b)
    assert system.inverse_mass is None
    p = np.random.default_rng(3).normal(size=b.dofs)
    np.testing.assert_allclose(
        system.velocity(p),
        np.linalg.solve(np.asarray(b.mass_matrix()), p),
        rtol=1e-11,
        atol=1e-11 * np.max(np.abs(np.linalg.solve(np.asarray(b.mass_matrix()), p))),
    )
