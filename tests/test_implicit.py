"""Implicit midpoint (dynelastica/_dynamics/implicit.py): linear algebra, free vibration, energy audit,
the energetic law, quasi-static paths and stiff penalty springs.

Compile time dominates (≈10–35 s per distinct system structure on the shared 2-core machine), so the
cantilever tests below share one system structure (energetic law, L = 150 nm, 12 elements, the same
three loads — unused ones at zero stiffness/magnitude — and the same save grid): one compilation.
"""

# ruff: noqa: I001  (dynelastica first: it enables float64)
import dynelastica  # noqa: F401  (first: enables float64)

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dynelastica import HarmonicBending, PhaseTransformingBending, Tube
from dynelastica._beam.beam import Beam
from dynelastica._beam.modal import stiffness_matrix
from dynelastica._dynamics.banded import BlockTridiagonal, solve_block_tridiagonal
from dynelastica._dynamics.implicit import ImplicitMidpoint
from dynelastica._dynamics.layout import NodalLayout
from dynelastica._dynamics.initial import mode_state, transverse_modes
from dynelastica._loads.loads import (
    NodeSpring,
    PointForceAtAbscissa,
    PrescribedDeflectionAtAbscissa,
    deflection_at_abscissa,
)
from dynelastica._dynamics.simulate import initial_state, simulate
from dynelastica._dynamics.system import MechanicalSystem
from dynelastica._loads.time_functions import PiecewiseLinear

TUBE = Tube.from_preset("20-walled")


# --- (1) linear algebra ----------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["thomas", "cyclic"])
def test_block_tridiagonal_solve_matches_dense(method):
    rng = np.random.default_rng(0)
    n = 13  # not 2^k − 1: exercises the cyclic-reduction padding
    # SPD: L Lᵀ + I with L block lower bidiagonal is block tridiagonal
    diag, sub = rng.standard_normal((n, 4, 4)), rng.standard_normal((n - 1, 4, 4))
    low = np.zeros((4 * n, 4 * n))
    for i in range(n):
        low[4 * i : 4 * i + 4, 4 * i : 4 * i + 4] = diag[i]
        if i:
            low[4 * i : 4 * i + 4, 4 * i - 4 : 4 * i] = sub[i - 1]
    dense = low @ low.T + np.eye(4 * n)
    blocks = dense.reshape(n, 4, n, 4)
    i = np.arange(n)
    a = BlockTridiagonal(
        jnp.asarray(blocks[i, :, i, :]),
        jnp.asarray(blocks[i[1:], :, i[:-1], :]),
        jnp.asarray(blocks[i[:-1], :, i[1:], :]),
    )
    np.testing.assert_array_equal(np.asarray(a.dense()), dense)
    rhs = rng.standard_normal((n, 4))
    reference = np.asarray(jnp.linalg.solve(jnp.asarray(dense), jnp.asarray(rhs.ravel())))
    x = np.asarray(solve_block_tridiagonal(a, jnp.asarray(rhs), method)).ravel()
    assert np.max(np.abs(x - reference)) <= 1e-12 * np.max(np.abs(reference))
    product = np.asarray(a.matvec(jnp.asarray(rhs))).ravel()
    np.testing.assert_allclose(product, dense @ rhs.ravel(), atol=1e-12)


def test_banded_stiffness_and_mass_match_dense():
    beam = Beam.from_tube(TUBE, PhaseTransformingBending.from_tube(TUBE), 150.0, 6, relaxed=True)
    # a stretched arc whose curvature lies on the Maxwell plateau κ_1 < κ < κ_2
    k1, k2 = (float(k) for k in beam.bending.maxwell_curvatures)
    kappa, s = 0.5 * (k1 + k2), np.asarray(beam.mesh.node_positions)
    nodal = np.stack(
        [
            np.sin(kappa * s) / kappa,
            (1 - np.cos(kappa * s)) / kappa,
            1.001 * np.cos(kappa * s),
            1.001 * np.sin(kappa * s),
        ],
        axis=-1,
    )
    q = beam.coordinates(jnp.asarray(nodal))
    layout = NodalLayout(beam)
    free = np.flatnonzero(layout.mask.ravel())
    k = np.asarray(layout.constrain(layout.stiffness(q)).dense())[np.ix_(free, free)]
    k_ref = np.asarray(jax.jit(stiffness_matrix)(beam, q))
    assert np.max(np.abs(k - k_ref)) <= 1e-12 * np.max(np.abs(k_ref))
    m = np.asarray(layout.constrain(layout.mass()).dense())[np.ix_(free, free)]
    np.testing.assert_allclose(m, np.asarray(beam.mass_matrix()), rtol=0, atol=1e-12 * float(np.max(m)))


# --- (2) free vibration, harmonic law ------------------------------------------------------------------
def _zero_crossing_frequency(t, y):
    i = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    crossings = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return np.pi / np.polyfit(np.arange(crossings.size), crossings, 1)[0]


def test_free_vibration_energy_and_phase_error():
    beam = Beam.from_tube(TUBE, HarmonicBending.from_tube(TUBE), 200.0, 8)
    omega = float(transverse_modes(beam)[0][0])
    period = 2 * np.pi / omega
    system = MechanicalSystem(beam)
    y0 = initial_state(system, mode_state(beam, 1, 1.0))
    # one save grid (the steps of the finest run) for all runs: one compilation; each run is read at
    # its own step times only (between steps the saved state is diffrax's linear interpolation)
    save_times = np.linspace(0.0, 100 * period, 40_001)
    steps_per_period = np.array([100, 200, 400])
    errors, predicted = [], []
    for n in steps_per_period:
        h = period / n
        # the plain (symplectic) midpoint rule, whose phase error is checked; for this nearly quadratic
        # energy the default discrete gradient gives the same trajectory at a higher cost per step
        solver = ImplicitMidpoint(energy_conserving=False, exact_newton=False)
        run = simulate(system, y0, 100 * period, solver=solver, dt=h, save_times=save_times, progress=False)
        assert run.time.shape == save_times.shape
        at_steps = slice(None, None, 400 // int(n))
        energy = np.asarray(run.outputs["kinetic"] + run.outputs["elastic"])[at_steps]
        # measured max|E − E0|/E0: 5.7e-8 (100 steps/period), 1.2e-8 (200), 3.0e-9 (400)
        assert np.max(np.abs(energy - energy[0])) / energy[0] <= 1e-6
        frequency = _zero_crossing_frequency(
            np.asarray(run.time)[at_steps], np.asarray(run.outputs["tip_displacement"][:, 1])[at_steps]
        )
        errors.append(frequency / omega - 1.0)
        # midpoint: ω_h h = 2 arctan(ωh/2), i.e. −(ωh)²/12 to leading order
        predicted.append(2.0 / (omega * h) * np.arctan(omega * h / 2) - 1.0)
    errors, predicted = np.array(errors), np.array(predicted)
    # measured −3.284e-4, −8.18e-5, −2.01e-5 against −3.288e-4, −8.22e-5, −2.06e-5: the ≈ +4e-7 offset
    # is the amplitude (geometric) shift of the 1 nm vibration, which the linear ω_1 does not have
    np.testing.assert_allclose(errors, predicted, rtol=0, atol=1e-6)
    np.testing.assert_allclose(predicted, -((omega * period / steps_per_period) ** 2) / 12, rtol=2e-3)
    order = -np.polyfit(np.log(steps_per_period), np.log(-errors), 1)[0]  # fitted slope in h
    richardson = np.log2((errors[0] - errors[1]) / (errors[1] - errors[2]))  # free of the offset
    assert 1.95 < order < 2.05 and 1.95 < richardson < 2.05


# --- the shared cantilever: energetic law, L = 150 nm, 12 elements ------------------------------------
LOAD_AT, LENGTH = 112.0, 150.0
SAVES = 401


def _cantilever(
    force=(0.0, 0.0, 0.0),
    deflection=(0.0, 0.0, 0.0),
    node_target=(0.0, 0.0, 0.0),
    duration=1.0,
    contact_stiffness=0.0,
    node_stiffness=0.0,
    damping=0.0,
):
    beam = Beam.from_tube(TUBE, PhaseTransformingBending.from_tube(TUBE), LENGTH, 12, relaxed=True)
    path = lambda values: PiecewiseLinear.path(values, duration)  # noqa: E731
    loads = (
        PointForceAtAbscissa(LOAD_AT, path(force)),
        PrescribedDeflectionAtAbscissa(LOAD_AT, path(deflection), contact_stiffness),
        NodeSpring(path(node_target), node_stiffness, node=-1),
    )
    return MechanicalSystem(beam, loads=loads, damping=damping)


def _probe(system, t, y):
    return {
        "deflection": deflection_at_abscissa(system.beam, y.q, LOAD_AT),
        "contact": system.loads[1].contact_force(system.beam, t, y.q),
        "node": system.loads[2].spring_force(system.beam, t, y.q),
    }


def _run(system, y0, duration, steps_per_period):
    """At least ``steps_per_period`` steps per mode-1 period, with the saves on step times (between
    steps diffrax saves a linear interpolation, whose kinetic energy is off by O(h²))."""
    period = 2 * np.pi / float(transverse_modes(system.beam)[0][0])
    spacing = duration / (SAVES - 1)
    dt = spacing / np.ceil(spacing * steps_per_period / period)
    run = simulate(
        system,
        y0,
        duration,
        solver=ImplicitMidpoint(),
        dt=dt,
        save_times=np.linspace(0.0, duration, SAVES),
        progress=False,
        outputs=_probe,
    )
    assert run.time.shape == (SAVES,), run.result
    return period, {k: np.asarray(v) for k, v in run.outputs.items()}


def _audit(out):
    energy = out["kinetic"] + out["elastic"]
    balance = energy + out["dissipated"] - out["external_work"]
    return np.max(np.abs(balance - balance[0])) / np.max(energy), energy


# --- (3) energy audit with damping and a load ---------------------------------------------------------
def test_energy_audit_with_damping_and_load():
    # a 2 nm vibration plus a force ramp 0 → 15 nN → 0 at x = 112 nm over ~15 periods, ζ_1 ≈ 0.1:
    # the root moment stays below M_0, where the law is smooth
    system = _cantilever(force=(0.0, 15.0, 0.0), duration=10_000.0, damping=2e-3)
    _, out = _run(system, initial_state(system, mode_state(system.beam, 1, 2.0)), 10_000.0, 100)
    closure, energy = _audit(out)
    assert out["external_work"].max() > 0.5 * energy.max() and out["dissipated"][-1] > 0.05 * energy.max()
    assert closure <= 1e-6  # measured 7.8e-13 (plain midpoint rule, harmonic law: 2.8e-6 at 100 steps/period)
    # through the transformation (30 nN, 5 nm): the discrete gradient keeps the balance exact there too
    # (measured 1.9e-9; the plain midpoint rule: 6.9e-5 / 2.7e-5 / 6.8e-6 at 100 / 200 / 400)
    system = _cantilever(force=(0.0, 30.0, 0.0), duration=10_000.0, damping=2e-3)
    _, out = _run(system, initial_state(system, mode_state(system.beam, 1, 5.0)), 10_000.0, 100)
    assert _audit(out)[0] <= 1e-6


def test_failed_newton_step_is_retried_in_substeps():
    """At 26 steps per period through the transformation (30 nN ramp + 5 nm), Newton fails to converge
    in one step at ~6.3e3 ps (measured; it cycles where a Gauss point sits at a plateau end). With the
    default substep retry (4, then 16 substeps) the run completes and its energy audit still closes."""
    system = _cantilever(force=(0.0, 30.0, 0.0), duration=10_000.0, damping=2e-3)
    y0 = initial_state(system, mode_state(system.beam, 1, 5.0))
    kwargs = dict(dt=25.0, save_times=np.linspace(0.0, 10_000.0, SAVES), progress=False, outputs=_probe)
    stopped = simulate(system, y0, 10_000.0, solver=ImplicitMidpoint(substep_levels=0), **kwargs)
    assert (
        stopped.result == diffrax.RESULTS.nonlinear_max_steps_reached and float(stopped.final_time) < 10_000.0
    )
    run = simulate(system, y0, 10_000.0, solver=ImplicitMidpoint(), **kwargs)
    assert run.result == diffrax.RESULTS.successful and run.time.shape == (SAVES,)
    closure, _ = _audit({k: np.asarray(v) for k, v in run.outputs.items()})
    assert closure <= 1e-6  # measured 2.5e-11


# --- (4) energetic law past the Maxwell moment -----------------------------------------------------------
def test_energetic_free_vibration_past_maxwell_moment():
    system = _cantilever()
    beam = system.beam
    # 22.5 nm on L = 150 nm (the root curvature of 40 nm on L = 200 nm): root moment well past
    # M_0 ≈ 2278 aJ (14 nm already gives ≈ 3040 aJ), Gauss points crossing κ_1 and κ_2 every swing.
    # Before the two-steps-back predictor and h g M inside the tangent's modulus (implicit.py) a Newton
    # solve failed to converge in 30 iterations after 1.8–5 periods (8.9 iterations/step; now 4.7–5.2).
    q0 = mode_state(beam, 1, 22.5)
    root_moment = float(beam.bending.bending_stiffness * jnp.abs(beam.strains(q0)[1][0, 0]))
    assert root_moment > float(beam.bending.maxwell_moment)
    period, out = _run(system, initial_state(system, q0), 10 * 645.0, 200)  # 10 periods, every step converged
    assert np.all(np.isfinite(out["elastic"])) and np.all(np.isfinite(out["kinetic"]))
    energy = out["kinetic"] + out["elastic"]
    # measured 1.9e-11 over 10 periods, 3.1e-11 over 20 (the discrete gradient conserves energy to the
    # Newton tolerance; the plain midpoint rule gained 11× its energy in 4 periods at 22.5 nm and 3.4×
    # at 16 nm: Simo & Tarnow's instability)
    assert np.max(np.abs(energy - energy[0])) / energy[0] <= 1e-6


# --- (5) quasi-static path vs the static Monge solution ----------------------------------------------------
def test_quasi_static_path_converges_to_static_solution():
    path = dynelastica.LoadPath.piecewise_linear("force", [0, 40, 0], 20)
    static = dynelastica.Cantilever(LOAD_AT, LENGTH).solve(dynelastica.material(TUBE, "energetic"), path)
    target = np.asarray(static.deflection)  # 41 path points, at t = duration · i/40
    errors = []
    for duration in (2e4, 1e5):
        system = _cantilever(force=(0.0, 40.0, 0.0), duration=duration, damping=2e-3)
        _, out = _run(system, initial_state(system), duration, 30)
        errors.append(np.max(np.abs(out["deflection"][::10] - target)))
    errors = np.array(errors)
    assert errors[1] < 0.2 * errors[0] and errors[1] < 0.02 * np.max(np.abs(target))


# --- (6) stiff penalty springs converge --------------------------------------------------------------------
def test_stiff_penalty_springs_converge():
    stiffness = 3 * float(TUBE.bending_stiffness) / LOAD_AT**3  # the cantilever's own, ≈ 3 nN/nm
    duration = 2e4
    system = _cantilever(
        deflection=(0.0, 40.0, 0.0), contact_stiffness=1e3 * stiffness, duration=duration, damping=2e-3
    )
    _, out = _run(system, initial_state(system), duration, 30)  # a failed Newton solve stops it early
    target = 40.0 * (1.0 - np.abs(np.linspace(-1.0, 1.0, SAVES)))
    assert np.max(np.abs(out["deflection"] - target)) < 0.05  # 1 nm of spring stretch is ≈ 3e3 nN
    system = _cantilever(
        node_target=(0.0, 60.0, 0.0),
        node_stiffness=1e3 * 3 * float(TUBE.bending_stiffness) / LENGTH**3,
        duration=duration,
        damping=2e-3,
    )
    _, out = _run(system, initial_state(system), duration, 30)
    assert np.all(np.isfinite(out["node"]))
