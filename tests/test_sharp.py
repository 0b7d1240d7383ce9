"""The sharp phase boundary of the energetic, frictional and viscoplastic laws (dynelastica/_beam/sharp.py, _dynamics/implicit_sharp.py)."""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_kinetics_dynamics import SCENE, audit, deviation

import dynelastica as d
from dynelastica._beam import sharp, sharp_terms, small
from dynelastica._dynamics.implicit import ImplicitMidpoint
from dynelastica._dynamics.initial import mode_state, transverse_modes
from dynelastica._scene.run_dynamic import run_dynamic
from kinetics import Frictional

TUBE = d.Tube.from_preset("20-walled")


@functools.cache
def sharp_system(elements: int = 4):
    return d.dynamic_beam(TUBE, "energetic", 200.0, elements, boundaries="sharp")


def bent_element(system):
    """Element 0's DOFs in the 25 nm mode-1 shape (its clamp past M₀)."""
    beam = system.beam
    return sharp.element_dofs(beam, mode_state(beam, 1, 25.0), 0)


def test_split_element_tends_to_the_branch_elements_at_its_nodes():
    system = sharp_system()
    beam = system.beam
    q = mode_state(beam, 1, 25.0)
    smooth, rippled = sharp.branch_element_energies(beam, q)
    dofs = bent_element(system)
    at_start = sharp.split_energy(beam, dofs, jnp.array([1e-7, 0.0, 0.0, 0.0]))
    at_end = sharp.split_energy(beam, dofs, jnp.array([1.0 - 1e-7, 0.0, 0.0, 0.0]))
    # the other branch's sub-element of 1e-7 h: measured 1.0e-7 and 4e-8 relative
    assert abs(at_start / smooth[0] - 1) < 1e-6
    assert abs(at_end / rippled[0] - 1) < 1e-6


def test_split_energy_is_translation_invariant_on_short_sub_elements():
    # the sub-elements take differences of relative positions: a rigid shift of 1e3 nm leaves the
    # energy of a boundary 5e-5 nm from a node unchanged (absolute positions: ~eps |r| / ℓ² in κ)
    system = sharp_system()
    beam = system.beam
    dofs = bent_element(system)
    shifted = dofs.at[:, 0:2].add(jnp.array([1e3, -2e3]))
    for xi in (1e-6, 0.3, 1.0 - 1e-6):
        z = jnp.array([xi, 2e-3, -1e-3, 5e-4])
        a, b = sharp.split_energy(beam, dofs, z), sharp.split_energy(beam, shifted, z)
        assert abs(b / a - 1) < 1e-12


def test_a_save_between_steps_across_a_node_splits_the_element_of_the_interpolated_position():
    # diffrax saves the linear interpolation of two steps' states: element and ξ interpolated
    # apart (element 0.5, read as 0; ξ 0.5) would put this boundary at 0.5 h, where the two steps
    # have it at 0.9 h and 1.1 h
    system = sharp_system()
    beam = system.beam
    h = beam.mesh.element_length
    q = mode_state(beam, 1, 25.0)
    before = sharp.SharpBoundary(1.0, 0, jnp.array([0.9, 0.0, 0.0, 0.0]))
    after = sharp.SharpBoundary(1.0, 1, jnp.array([0.1, 0.0, 0.0, 0.0]))
    blend = jax.tree.map(lambda a, b: 0.5 * (a + b), before, after)
    saved = sharp.between_steps(beam, q, blend)
    assert int(saved.index) == 1  # the element of the interpolated position, 1.0 h
    # there z is at its least energy at q, as at a step's end: this q's boundary lies in element 0
    # (18.8 nm), so in element 1 ξ is held at X_MIN, pushed against it, the internal node free
    dofs = sharp.element_dofs(beam, q, 1)
    grad = np.asarray(jax.grad(lambda z: sharp.split_energy(beam, dofs, z))(saved.z))
    assert float(saved.z[0]) == sharp.X_MIN and grad[0] > 0
    assert np.max(np.abs(grad[1:])) < 1e-9 * float(sharp.split_energy(beam, dofs, saved.z)) / h
    # within one element the interpolated boundary is kept as it is
    inside = jax.tree.map(
        lambda a, b: 0.5 * (a + b), before, eqx.tree_at(lambda b: b.z, before, before.z * 0.5)
    )
    kept = sharp.between_steps(beam, q, inside)
    np.testing.assert_array_equal(np.asarray(kept.z), np.asarray(inside.z))  # to the last bit
    assert int(kept.index) == 0


def test_a_crossing_keeps_the_boundary_on_its_node_and_a_node_pushed_from_both_sides_holds_it():
    # this q's least energy lies in element 0 (18.8 nm of 50): from element 1's first node the
    # boundary passes into element 0 onto the same node, ξ = 1 − X_MIN, the internal node alone
    # placed; placing ξ too (the earlier version) moved it to 0.15 h at fixed q and booked that
    system = sharp_system()
    beam = system.beam

    @jax.jit  # one compilation: 19 s on a fresh cache, against 42 s with the pieces called apart
    def crossings(q):
        start = sharp.SharpBoundary(1.0, 1, jnp.array([sharp.X_MIN, 0.0, 0.0, 0.0]))
        moved, released = sharp.boundary_events(beam, q, start)
        dofs = sharp.element_dofs(beam, q, 0)
        grad = jax.grad(lambda z: sharp.split_energy(beam, dofs, z))(moved.z)
        kept, released_back = sharp.boundary_events(beam, q, moved)
        return moved, released, grad, sharp.sharp_energy(beam, q, moved), kept, released_back

    moved, released, grad, energy, kept, released_back = crossings(mode_state(beam, 1, 25.0))
    assert int(moved.index) == 0 and float(moved.z[0]) == 1.0 - sharp.X_MIN
    grad, energy = np.asarray(grad), float(energy)
    assert grad[0] > 0  # element 0 pulls it on (down): the next step moves it
    assert np.max(np.abs(grad[1:])) < 1e-9 * energy / beam.mesh.element_length
    # what the X_MIN h sub-elements and the internal node give up: measured 1.9e-6 of U
    assert 0 < float(released) < 1e-5 * energy
    # back up: element 1 pushes it back onto the node (∂U/∂ξ > 0 at its X_MIN), so it stays
    assert int(kept.index) == 0
    np.testing.assert_array_equal(np.asarray(kept.z), np.asarray(moved.z))
    assert float(released_back) == 0.0


def test_sharp_ring_down_closes_its_energy_audit_and_annihilates_at_the_clamp():
    system = sharp_system()
    beam = system.beam
    period = 2 * np.pi / float(transverse_modes(beam)[0][0])
    y0 = d.initial_state(system, mode_state(beam, 1, 25.0))
    assert float(y0.phase.active) == 1.0 and 0 < float(y0.phase.z[0]) < 1
    run = d.simulate(
        system, y0, 0.4 * period, saves=41, solver=ImplicitMidpoint(), dt=period / 100, progress=False
    )
    assert run.status == d.Status.COMPLETE
    assert run.relative_imbalance < 1e-9  # measured 1.3e-12 (first version), the booked energy included
    out = {k: np.asarray(v) for k, v in run.outputs.items()}
    # the rippled length is the boundary's position itself, inside element 0 while it exists
    np.testing.assert_array_equal(out["rippled_length"], out["boundary"])
    assert 5.0 < out["boundary"].max() < beam.mesh.element_length
    # past M(0) = M₀ (at ~0.12 of a period: a tip amplitude 0.74 of the start) it has left: it waits
    # at X_MIN h of the clamp element (the clamp's moment fluctuates with the higher modes, so a
    # boundary may come back later in the run)
    h = beam.mesh.element_length
    assert np.all(out["boundary"][14:20] <= 1.0001 * sharp.X_MIN * h)
    # z1 is the least energy at q1 at the end of every step, and this boundary never leaves element
    # 0, so nothing is booked: measured −1.2e-14 aJ (the first version, which solved for z at
    # mid-step and moved it after each step, booked 0.177 aJ here, 1.06e-3 of U₀)
    assert abs(out["phase_dissipated"][-1]) < 1e-12 * out["elastic"][0]


def test_a_sharp_frictional_boundary_is_pinned_after_the_peak_and_books_what_it_dissipates():
    """The frictional law's boundary by the step's return mapping (implicit_sharp.py ``solve``): at
    rest (ξ held) until the driving force it leaves passes f_M or f_m, then moving at that threshold,
    f_threshold Δs_b booked in phase_dissipated."""
    r = sharp_cycle("frictional")
    assert r.status == d.Status.COMPLETE
    rippled = np.asarray(r.path["rippled_length"])
    # unloading from the peak (path point 20) the boundary stays on its material point, exactly,
    # until the driving force falls to f_m; it then retreats to the clamp, where it waits at X_MIN h
    assert np.ptp(rippled[21:26]) == 0.0 and rippled[21] > 40.0
    h = 150.0 / 6
    assert np.all(np.diff(rippled[26:]) <= 0.0) and rippled[-1] <= 1.0001 * sharp.X_MIN * h
    # measured (deflection of the peak, rippled length of ℓ): (0.048, 0.020), the cells on this
    # mesh and rate (0.068, 0.049) (test_kinetics_dynamics.py); at 12 elements and 1.28e6 ps
    # (0.0030, 0.0084) against (0.0081, 0.020): docs/benchmarks.md
    deflection, length = deviation(r)
    assert deflection < 0.06 and length < 0.025
    out = r.trajectory.outputs
    booked = np.asarray(out["phase_dissipated"])
    assert np.all(np.diff(booked) >= 0.0)
    bending = d.PhaseTransformingBending.from_tube(TUBE)
    area = float(bending.max_driving_force - bending.min_driving_force) * float(
        np.max(r.static.rippled_length)
    )
    # measured 0.987 of the static loop area here, 0.9998 at 12 elements and 1.28e6 ps; audit 7e-11
    assert booked[-1] == pytest.approx(area, rel=0.02)
    assert audit(r) < 1e-9


@functools.cache
def sharp_cycle(law: str, kinetics: str = ""):
    """The cantilever cycle of test_kinetics_dynamics.py over 4e4 ps with a sharp boundary."""
    text = SCENE.format(law=law, duration=4e4).replace("saves = 41", 'saves = 41\nboundaries = "sharp"')
    return run_dynamic(d.parse_scene(text + kinetics))


def test_a_viscous_law_with_the_wells_thresholds_moves_a_sharp_boundary_as_the_frictional_law():
    """Its overstress f − f_M > 0 would need |M| > M_M at the boundary, where well destruction wins
    (system.py ``sharp_kinetics``): the frictional law's step, the same run to every bit (the cells,
    which see a cell's mean moment, differ by O(h): docs/benchmarks.md)."""
    viscoplastic = sharp_cycle("viscous", '\n[kinetics]\neta = 1.0\nthresholds = "frictional"\n')
    reference = sharp_cycle("frictional")
    assert viscoplastic.status == reference.status == d.Status.COMPLETE
    assert viscoplastic.scene.law == "viscous"  # the result keeps the user's law
    for key in ("deflection", "rippled_length", "force"):
        np.testing.assert_array_equal(viscoplastic.path[key], reference.path[key])
    np.testing.assert_array_equal(
        viscoplastic.trajectory.outputs["phase_dissipated"], reference.trajectory.outputs["phase_dissipated"]
    )
    system = d.dynamic_beam(
        TUBE, "viscous", 200.0, 4, boundaries="sharp", parameters={"eta": 1.0, "thresholds": "frictional"}
    )
    assert isinstance(system.kinetics.law, Frictional)


def test_sharp_boundaries_are_refused_where_they_are_not_implemented():
    with pytest.raises(d.DynelasticaError, match="phase-transforming"):
        d.dynamic_beam(TUBE, "harmonic", 200.0, 4, boundaries="sharp")
    with pytest.raises(d.DynelasticaError, match="own threshold"):
        d.dynamic_beam(TUBE, "frictional", 200.0, 4, boundaries="sharp", nucleation="well-destruction")
    with pytest.raises(d.DynelasticaError, match="must be"):
        d.dynamic_beam(TUBE, "energetic", 200.0, 4, boundaries="sharpest")
    system = sharp_system()
    y0 = d.initial_state(system, mode_state(system.beam, 1, 25.0))
    with pytest.raises(d.DynelasticaError, match="needs the implicit solver"):
        d.simulate(system, y0, 10.0, saves=2, progress=False)


def test_the_step_terms_of_the_split_element_are_the_whole_energy_s_derivatives():
    # midpoint_terms splits U into the elements outside the split one and the split element's own
    # (one vmapped pass, its Hessians kept for the Jacobian); against AD of the whole sharp energy
    # (the step's formulation before): measured 1e-14 of each term's largest entry or less (9.8e-15,
    # ∇_qU at x_mid; the Hessian 6.4e-16)
    beam = sharp_system().beam
    q0 = mode_state(beam, 1, 25.0)
    b = sharp.SharpBoundary(1.0, 0, jnp.array([0.547, 6e-6, -1.6e-4, 3e-4]))  # near its least energy
    q1 = q0 + 1e-2 * jnp.sin(jnp.arange(q0.size))
    z0, z1 = b.z, b.z + jnp.array([2e-3, 1e-6, -2e-6, 1e-6])

    @jax.jit
    def both(q0, q1, z0, z1):
        def energy(q, z):
            return sharp.sharp_energy(beam, q, sharp.SharpBoundary(b.active, b.element, z))

        q_mid, dq = 0.5 * (q0 + q1), q1 - q0
        gradient = jax.grad(energy, (0, 1))
        (grad_q, _), (k_dq, kz_dq) = jax.jvp(gradient, (q_mid, 0.5 * (z0 + z1)), (dq, 0 * z0))
        u1, (grad_q1, rz) = jax.value_and_grad(energy, (0, 1))(q1, z1)
        dofs = sharp.element_dofs(beam, q1, b.index).reshape(-1)
        hess = jax.hessian(lambda y: sharp.split_energy(beam, y[:8].reshape(2, 4), y[8:]))(
            jnp.concatenate([dofs, z1])
        )
        whole = (grad_q, k_dq, kz_dq, u1, grad_q1, rz, hess)
        return sharp_terms.midpoint_terms(beam, b, (q0, z0), (q1, z1)), whole

    terms, whole = both(q0, q1, z0, z1)
    for got, want in zip(terms, whole, strict=True):
        got = got[1] if got.ndim == 3 else got  # the Hessians: the one at x1
        scale = float(jnp.max(jnp.abs(want)))
        assert scale > 0
        assert float(jnp.max(jnp.abs(got - want))) < 1e-13 * scale


def test_small_symmetric_solves_take_cholesky_where_positive_definite_and_the_modulus_elsewhere():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(4, 4))
    spd = a @ a.T + 0.5 * np.eye(4)
    indefinite = spd - 3.0 * np.eye(4)  # some eigenvalues negative
    for m in (spd, indefinite):
        scale = 1.0 / np.sqrt(np.abs(np.diag(m)))
        m = scale[:, None] * m * scale[None, :]  # unit diagonal in modulus, as the callers pass it
        b = rng.normal(size=4)
        w, v = np.linalg.eigh(m)
        want = v @ ((v.T @ b) / np.abs(w))  # |m|⁻¹ b
        got = np.asarray(jax.jit(small.modulus_solve)(jnp.asarray(m), jnp.asarray(b)))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
    x, ok = small.cholesky_solve(jnp.asarray(indefinite / np.max(np.abs(np.diag(indefinite)))), jnp.ones(4))
    assert not bool(ok)  # an indefinite matrix is reported, not solved
