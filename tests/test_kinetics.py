"""The kinetic-law catalogue, the mixture energy of a partly rippled cell, and the phase update."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dynelastica as d
import kinetics
from dynelastica._beam.beam import Beam
from dynelastica._beam.mesh import GAUSS_WEIGHTS
from dynelastica._beam.phase import PhaseKinetics, cell_lengths, phase_boundaries, update_phase
from dynelastica._bending import mixture

TUBE = d.Tube.from_preset("20-walled")
BENDING = d.PhaseTransformingBending.from_tube(TUBE)
KD = float(BENDING.transition_curvature)


def catalogue():
    """One instance of every registered law (parameters where needed) plus user-function laws."""
    params = {
        "viscous": [{"eta": 2.0}, {"eta": 0.5, "thresholds": "frictional"}],
        "power-law": [{"eta": 1.0, "exponent": 0.5}, {"eta": 3.0, "exponent": 2.0}],
    }
    laws = []
    for name, cls in kinetics.REGISTRY.items():
        for p in params.get(name, [{}]):
            laws.append(cls(**p))
    laws.append(kinetics.UserLaw(mobility=lambda f: f / 3.0))
    laws.append(kinetics.UserLaw(drag=lambda v: 2.0 * v + v**3))
    return laws


@pytest.mark.parametrize("law", catalogue(), ids=lambda law: type(law).__name__)
def test_every_law_is_admissible(law):
    """Dissipation f·ṡ ≥ 0 both ways round (φ(ṡ)·ṡ and f·v(f)), v non-decreasing, thresholds in the
    band [f_m, f_M] (well destruction wins)."""
    v = jnp.linspace(-2.0, 2.0, 81)
    v = v[v != 0]
    assert bool(jnp.all(law.drag(v, BENDING) * v >= 0))
    f = jnp.linspace(2 * float(BENDING.min_driving_force), 2 * float(BENDING.max_driving_force), 201)
    speed = law.velocity(f, BENDING)
    assert bool(jnp.all(f * speed >= 0)) and bool(jnp.all(jnp.diff(speed) >= -1e-12))
    f_retreat, f_advance = law.static_driving_forces(BENDING)
    assert float(BENDING.min_driving_force) <= float(f_retreat) <= 0.0 <= float(f_advance)
    assert float(f_advance) <= float(BENDING.max_driving_force)
    if isinstance(law, kinetics.AbstractRateDependentLaw):
        # φ and v are inverse to each other where the velocity is non-zero
        moving = jnp.abs(speed) > 1e-3
        np.testing.assert_allclose(law.drag(speed, BENDING)[moving], f[moving], rtol=1e-8, atol=1e-9)


@pytest.mark.parametrize(
    "law",
    [law for law in catalogue() if isinstance(law, kinetics.AbstractRateDependentLaw)],
    ids=lambda law: type(law).__name__,
)
def test_the_dissipation_potential_is_the_drag_s_integral(law):
    """Ψ(0) = 0, Ψ' = φ away from ṡ = 0 (exact: the closed forms, or the default quadrature's own
    derivative rule), and Ψ against a fine trapezoidal integral of φ (the default: 16 Gauss points)."""
    v = jnp.linspace(-1.5, 1.5, 31)
    v = v[v != 0]
    psi = lambda s: law.dissipation_potential(s, BENDING)  # noqa: E731
    assert float(psi(0.0)) == 0.0
    np.testing.assert_allclose(jax.vmap(jax.grad(psi))(v), law.drag(v, BENDING), rtol=1e-12, atol=1e-12)
    for s in (-1.5, 0.7):
        grid = jnp.linspace(0.0, s, 20001)
        drag = law.drag(grid, BENDING).at[0].set(law.drag(grid[1] * 1e-9, BENDING))  # φ(0⁺ sign s)
        integral = float(jnp.sum(0.5 * (drag[1:] + drag[:-1]) * jnp.diff(grid)))
        assert float(psi(s)) == pytest.approx(integral, rel=1e-6, abs=1e-9)


def test_the_default_dissipation_potential_is_differentiable_in_what_the_drag_closes_over():
    """A user drag φ = η ṡ (1 + ṡ²) with η traced: ∂Ψ/∂η = ṡ²/2 + ṡ⁴/4 (as a closure inside the
    custom derivative, jax.grad in η raised UnexpectedTracerError), and Ψ' = φ, Ψ'' = φ' still."""

    def psi(eta, v):
        return kinetics.UserLaw(drag=lambda s: eta * s * (1 + s**2)).dissipation_potential(v, BENDING)

    v = 0.7
    assert float(jax.grad(psi, 0)(2.0, v)) == pytest.approx(v**2 / 2 + v**4 / 4, rel=1e-13)
    assert float(jax.jit(jax.grad(psi, 1))(2.0, v)) == pytest.approx(2.0 * v * (1 + v**2), rel=1e-13)
    assert float(jax.grad(jax.grad(psi, 1), 1)(2.0, v)) == pytest.approx(2.0 * (1 + 3 * v**2), rel=1e-13)


def test_viscous_limits_and_bad_input():
    law = kinetics.Viscous(2.0, "frictional")
    assert float(law.velocity(0.5 * float(BENDING.max_driving_force), BENDING)) == 0.0  # sticks inside
    assert float(law.velocity(float(BENDING.max_driving_force) + 1.0, BENDING)) == pytest.approx(0.5)
    with pytest.raises(d.DynelasticaError, match="eta"):
        kinetics.Viscous(0.0)
    with pytest.raises(d.DynelasticaError, match="thresholds"):
        kinetics.Viscous(1.0, "plastic")
    with pytest.raises(d.DynelasticaError, match="exactly one"):
        kinetics.UserLaw()
    # the static limit of each viscous law is the energetic / frictional material
    assert float(d.material(TUBE, "viscous", {"eta": 1.0}).advance_moment) == pytest.approx(
        float(BENDING.maxwell_moment), rel=1e-12
    )
    assert float(d.material(TUBE, "viscous", {"eta": 1.0, "thresholds": "frictional"}).advance_moment) == (
        pytest.approx(float(BENDING.max_smooth_moment), rel=1e-9)
    )


@jax.jit
def _moment_and_gradients(k, lam):
    dk, dl = jax.vmap(jax.grad(lambda a, b: mixture.mixture_energy(BENDING, a, b), argnums=(0, 1)))(k, lam)
    return mixture.mixture_moment(BENDING, k, lam), dk, dl


def test_mixture_energy_identities():
    k = jnp.asarray(np.geomspace(1e-2, 50, 40) * KD)
    for lam in (0.0, 0.3, 0.7, 1.0):
        lam = jnp.full_like(k, lam)
        m, dk, dl = _moment_and_gradients(k, lam)
        # (M1) holds, and ∂W/∂κ = M, ∂W/∂λ = −f(M)
        kl, kh = m / BENDING.bending_stiffness, BENDING.rippled_curvature(m)
        np.testing.assert_allclose((1 - lam) * kl + lam * kh, k, rtol=1e-13)
        np.testing.assert_allclose(dk, m, rtol=1e-12)
        np.testing.assert_allclose(dl, -mixture.extended_driving_force(BENDING, m), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(
        mixture.mixture_energy(BENDING, k, 0.0), 0.5 * BENDING.bending_stiffness * k**2, rtol=1e-14
    )
    # minimising over λ gives the relaxed energy w** (eq. (12))
    lams = jnp.linspace(0.0, 1.0, 4001)
    for kk in (0.8 * KD, 1.5 * KD, 4.0 * KD):
        best = float(jnp.min(mixture.mixture_energy(BENDING, jnp.full_like(lams, kk), lams)))
        assert best == pytest.approx(float(BENDING.relaxed_energy(kk)), rel=1e-7)
    # second derivative (the beam's tangent stiffness) against finite differences
    k0, lam0 = 1.7 * KD, 0.4
    stiff = jax.grad(lambda a: mixture.mixture_moment(BENDING, a, lam0))(k0)
    h = 1e-6 * k0
    fd = (mixture.mixture_moment(BENDING, k0 + h, lam0) - mixture.mixture_moment(BENDING, k0 - h, lam0)) / (
        2 * h
    )
    assert float(stiff) == pytest.approx(float(fd), rel=1e-7)


BEAM = Beam.from_tube(TUBE, BENDING, 100.0, 4)


def _moments(curvature, fraction):
    return np.abs(np.asarray(mixture.mixture_moment(BENDING, curvature, fraction)))


def test_frictional_update_is_well_destruction():
    """Frictional: a cell keeps its fraction while M ∈ [M_m, M_M] and is pushed back to the band edge
    otherwise; the energy released is f_M (or |f_m|) per nm of rippled length gained (lost)."""
    kin = PhaseKinetics(kinetics.Frictional())
    mm, m_max = float(BENDING.min_rippled_moment), float(BENDING.max_smooth_moment)
    shape = (BEAM.mesh.elements, 4)
    kappa = jnp.full(shape, 0.5 * (mm + m_max) / float(BENDING.bending_stiffness))
    lam, released = update_phase(BEAM, kin, kappa, jnp.zeros(shape), 1.0)
    assert float(jnp.max(lam)) == 0.0 and float(released) == 0.0  # sticks
    kappa = jnp.full(shape, 1.3 * KD)  # smooth cells beyond M_M: destroyed well
    lam, released = update_phase(BEAM, kin, kappa, jnp.zeros(shape), 1.0)
    np.testing.assert_allclose(_moments(kappa, lam), m_max, rtol=1e-10)
    gained = float(jnp.sum(cell_lengths(BEAM) * lam))
    # released = ∫ f dλ ℓ over f from f(M(κ, 0)) down to f_M: ≥ f_M · gained, and close to it
    assert float(released) >= float(BENDING.max_driving_force) * gained * (1 - 1e-12)
    again, second = update_phase(BEAM, kin, kappa, lam, 1.0)
    np.testing.assert_allclose(again, lam, atol=1e-14)
    assert abs(float(second)) < 1e-9
    # rippled cells whose moment falls below M_m revert to the band edge, releasing energy
    kappa = jnp.full(shape, 0.95 * KD)  # fully rippled there: M = aCκ^(a−1) < M_m
    lam2, released = update_phase(BEAM, kin, kappa, jnp.ones(shape), 1.0)
    np.testing.assert_allclose(_moments(kappa, lam2), mm, rtol=1e-10)
    assert float(released) > 0 and float(jnp.min(lam2)) < 1.0


def test_viscous_update_solves_backward_euler_on_the_front_only():
    eta = 0.2
    kin = PhaseKinetics(kinetics.Viscous(eta))
    shape = (BEAM.mesh.elements, 4)
    # a moment falling slowly along the tube, between M_0 and M_M (f > 0): the first cell rippled
    # (on the H branch), the others smooth; the cell next to it is the only front
    m = 0.5 * (float(BENDING.maxwell_moment) + float(BENDING.max_smooth_moment))
    moment = m * jnp.linspace(1.0, 0.99, shape[0] * shape[1]).reshape(shape)
    kappa = (moment / float(BENDING.bending_stiffness)).at[0, 0].set(BENDING.rippled_curvature(moment[0, 0]))
    lam0 = jnp.zeros(shape).at[0, 0].set(1.0)
    dt = 0.5
    lam1, released = update_phase(BEAM, kin, kappa, lam0, dt)
    moved = np.flatnonzero(np.abs(np.asarray(lam1 - lam0)).reshape(-1) > 1e-12)  # round-off elsewhere
    assert list(moved) == [1]  # the cell next to the rippled one, no other
    ell = float(cell_lengths(BEAM)[0, 1])
    m1 = float(_moments(kappa, lam1)[0, 1])
    f1 = float(mixture.extended_driving_force(BENDING, m1))
    assert float(lam1[0, 1]) == pytest.approx(dt * f1 / eta / ell, rel=1e-10)  # backward Euler
    assert float(released) > 0
    # nucleation: with no rippled cell, only the local maximum of |M| (here the first cell, by a
    # small gradient) starts to transform
    kappa = moment / float(BENDING.bending_stiffness)
    lam1, _ = update_phase(BEAM, kin, kappa, jnp.zeros(shape), dt)
    assert list(np.flatnonzero(np.asarray(lam1).reshape(-1) > 1e-12)) == [0]


def test_boundaries_of_a_sharp_profile():
    lam = np.zeros((4, 4))
    lam[0] = 1.0
    lam[1, 0] = 0.5
    h = 10.0
    weights = np.asarray(GAUSS_WEIGHTS) * h
    b = phase_boundaries(lam, h)
    assert b[0] == pytest.approx(h + 0.5 * weights[0]) and np.all(np.isnan(b[1:]))


@pytest.mark.parametrize("drop", [0.0, 100.0, 300.0, 1e4])
def test_well_destruction_band_is_smeared_over_the_cell(drop):
    """The band of fractions a cell may hold when its moment falls by ΔM across it: λ ≥ the fraction
    of the cell above M_M, λ ≤ the fraction above M_m, each a fixed point in M(κ, λ). With ΔM > 0 the
    cell's moment along the band rises with κ (a stable response under force control: no snap);
    with ΔM = 0 it is the pointwise rule, M = M_M on the plateau. A cell never advances where
    M < M_0 nor retreats where M > M_0 (ΔM capped), so the released energy is never negative."""
    from dynelastica._beam.phase import _band

    b = BENDING
    m_m, m_big, m_0 = float(b.min_rippled_moment), float(b.max_smooth_moment), float(b.maxwell_moment)
    k = jnp.linspace(0.8, 1.8, 2001) * m_big / float(b.bending_stiffness)
    lam_min, lam_max, m_lo, m_hi = (np.asarray(x) for x in _band(b, k, jnp.full_like(k, drop)))
    assert np.all((0 <= lam_min) & (lam_min <= lam_max) & (lam_max <= 1))
    eff = min(drop, m_big - m_0, m_0 - m_m)
    for lam, edge, moment in ((lam_min, m_big, m_hi), (lam_max, m_m, m_lo)):
        inside = (lam > 1e-9) & (lam < 1 - 1e-9)
        assert inside.sum() > 10
        m = _moments(k, jnp.asarray(lam))
        np.testing.assert_allclose(moment[inside], m[inside], rtol=1e-10)
        if eff == 0.0:
            np.testing.assert_allclose(m[inside], edge, rtol=1e-10)
        else:
            np.testing.assert_allclose(lam[inside], (m[inside] - edge) / eff + 0.5, atol=1e-9)
    m = _moments(k, jnp.asarray(lam_min))
    inside = (lam_min > 1e-9) & (lam_min < 1 - 1e-9)
    if eff > 0:
        assert np.all(np.diff(m[inside]) > 0)
    assert np.all(m[lam_min > 1e-9] > m_0)
    m = _moments(k, jnp.asarray(lam_max))
    assert np.all(m[lam_max < 1 - 1e-9] < m_0)
