"""The phase state of the beam and its kinetic update (docs/kinetics.md §2).

Every Gauss point of the beam is a *cell* of reference length ℓ_g = w_g h (the quadrature weight
times the element length), and carries its rippled fraction λ_g ∈ [0, 1]; its bending energy is
the mixture energy W(κ, λ) (dynelastica/_bending/mixture.py), so ∂W/∂λ = −f(M) and the rippled
length is Σ ℓ_g λ_g. The cells, in order of arc length, form the tube.

One kinetic update, at fixed coordinates (curvatures κ_g) over a time step Δt, per cell:

1. Well destruction (always): smooth material cannot carry |M| > M_M, rippled material |M| < M_m.
   The moment is read as linear across the cell, falling by ΔM_g = |d|M|/ds| ℓ_g (the slope from
   the neighbouring cells), with the rippled part on the high side; so λ must be at least the
   fraction of the cell above M_M and at most the fraction above M_m (``_band``). At fixed κ, M
   falls as λ grows, so the band is an interval [λ_lo, λ_hi] of fractions. Why not the pointwise
   rule M(κ, λ) ∈ [M_m, M_M] (the limit ΔM = 0): under force control a cell's moment is set by the
   load, and a cell pinned at M_M has no stiffness left, so each cell transformed in one snap
   that rang the beam (measured, 20-walled cantilever cycle, 12 elements, 3.2e5 ps: deflection
   error 2.5 % → 1.9 %, rippled length 3.0 % → 2.1 % of ℓ, boundary dissipation 1.068 → 1.043 of
   the static loop area with the band smeared).
2. Boundary motion by the kinetic law, backward Euler: λ₁ = λ₀ + Δt ṡ(f(M(κ, λ₁)))/ℓ_g,
   where ṡ = v(f) is the law's mobility (0 for the frictional law, which thus moves only by step 1).
   It is solved for M on the band (λ(M) is explicit and decreasing, ṡ(f(M)) increasing: a unique
   root, by bisection).
3. Fronts and nucleation (mesh consistency): a cell may advance (λ ↑) only if it is already partly
   rippled, or a neighbour is fully rippled (a front enters it), or it nucleates — it is a local
   maximum of |M| and f ≥ the nucleation threshold. Retreat likewise with fully smooth neighbours,
   local minima and the retreat threshold. So one boundary sweeps one cell at a time at ṡ, and
   the rippled length grows at ṡ whatever the mesh, instead of every cell transforming at once.

The energy released, Σ ℓ_g (W(κ, λ₀) − W(κ, λ₁)) ≥ 0 (W is convex in λ and the update moves λ
downhill, never past the minimum f = 0), is the dissipation of the boundaries, f·ṡ, over the step.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from kinetics import AbstractKineticLaw, AbstractNucleation, AbstractRateIndependentLaw, LawNucleation

from .._bending.mixture import extended_driving_force, fraction_at_moment, mixture_energy, mixture_moment
from .._bending.phase_transforming import PhaseTransformingBending
from .._custom_types import Scalar
from .._errors import DynelasticaError
from .mesh import GAUSS_WEIGHTS, GAUSS_XI

#: |λ − 0| or |λ − 1| below this counts as fully smooth / fully rippled.
_FULL = 1e-12
#: safeguarded Newton iterations of the boundary-motion update. Newton converges in a few where the
#: mobility is smooth; at the viscous law's kink (f = f_c) the bisection fallback needs up to ~40
#: (8 iterations measured a 3.5 % change in a viscous cycle's dissipation).
_NEWTON_ITERATIONS = 40
#: Illinois iterations of the well-destruction band (``_band``): λ to ~1e-15 in 8 (measured, 20-walled
#: law, ΔM = 0…400 aJ, |κ| from 0.5 to 3 κ_M)
_BAND_ITERATIONS = 8


class PhaseKinetics(eqx.Module):
    """What the beam needs to evolve its phase fractions.

    Attributes:
        law: the kinetic law (any law with a phase state).
        nucleation: the nucleation criterion (default: the law's own thresholds).
    """

    law: AbstractKineticLaw
    nucleation: AbstractNucleation

    def __init__(self, law: AbstractKineticLaw, nucleation: AbstractNucleation | None = None):
        if not law.has_phase_state:
            raise DynelasticaError(
                f"{type(law).__name__} carries no phase state: run it with the relaxed energy instead"
            )
        self.law = law
        self.nucleation = LawNucleation() if nucleation is None else nucleation


def cell_lengths(beam) -> Float[Array, "elements gauss"]:
    """ℓ_g = w_g h, nm."""
    return jnp.broadcast_to(
        beam.mesh.element_length * GAUSS_WEIGHTS, (beam.mesh.elements, GAUSS_WEIGHTS.size)
    )


def _neighbours(x, pad):
    """(left, right) neighbours along the cells (flattened in arc length), ``pad`` beyond the ends."""
    flat = x.reshape(-1)
    edge = jnp.full((1,), pad, dtype=flat.dtype)
    left = jnp.concatenate([edge, flat[:-1]])
    right = jnp.concatenate([flat[1:], edge])
    return left.reshape(x.shape), right.reshape(x.shape)


def cell_centres(beam) -> Float[Array, "elements gauss"]:
    """Reference arc length of each cell's Gauss point, nm."""
    h = beam.mesh.element_length
    return (jnp.arange(beam.mesh.elements)[:, None] + jnp.asarray(GAUSS_XI)[None, :]) * h


def moment_drop(beam, moment) -> Array:
    """ΔM_g: how much |M| changes across each cell, |d|M|/ds| ℓ_g, with the slope from the
    neighbouring cells (central differences; one-sided at the ends), aJ."""
    s = cell_centres(beam).reshape(-1)
    m = jnp.abs(moment).reshape(-1)
    if m.size < 2:
        return jnp.zeros_like(moment)
    slope = jnp.gradient(m, s)
    return (jnp.abs(slope) * cell_lengths(beam).reshape(-1)).reshape(moment.shape)


def _band(bending: PhaseTransformingBending, k, drop):
    """The fractions a cell at |κ| = k may hold (well destruction, module docstring step 1), and the
    moments they carry: (λ_min, λ_max, M(λ_max), M(λ_min)).

    The moment falls by ``drop`` (ΔM ≥ 0) across the cell, linearly, its rippled part on the high
    side. Smooth material cannot carry more than M_M and rippled material less than M_m at any point
    of the cell, so with M the cell's (mean) moment

        λ ≥ t_M(M) = clip((M − M_M)/ΔM + ½, 0, 1),    λ ≤ t_m(M) = clip((M − M_m)/ΔM + ½, 0, 1),

    each a fixed point since M = M(κ, λ) falls as λ grows: solved by bisection on M over the cell's
    range [M(κ, 1), M(κ, 0)], where λ(M) is explicit and decreasing. ΔM = 0 is the pointwise rule
    (M(κ, λ) ∈ [M_m, M_M]). ΔM is capped at min(M_M − M_0, M_0 − M_m), so a cell advances only
    where M > M_0 (f > 0) and retreats only where M < M_0: the update never releases negative
    energy, on any mesh.
    """
    m_m, m_big, m_0 = bending.min_rippled_moment, bending.max_smooth_moment, bending.maxwell_moment
    drop = jnp.clip(drop, 1e-12 * m_big, jnp.minimum(m_big - m_0, m_0 - m_m))
    pure_h = bending.exponent * bending.rippling_prefactor * k ** (bending.exponent - 1.0)  # M(κ, 1)
    pure_l = bending.bending_stiffness * k  # M(κ, 0)
    both = pure_h < pure_l  # else κ is below the branches' crossing: no rippled material possible

    def threshold(m, edge):
        return jnp.clip((m - edge) / drop + 0.5, 0.0, 1.0)

    def solve(edge):
        # root of λ(M) − t(M), decreasing in M, on [pure_h, pure_l]
        def residual(m):
            return fraction_at_moment(bending, k, m) - threshold(m, edge)

        # outside edge ± ΔM/2 the threshold is 0 or 1, where λ(M) only meets it at the branch ends
        lo, hi = jnp.where(both, pure_h, 0.0), jnp.where(both, pure_l, 1.0)
        a, b = jnp.clip(edge - 0.5 * drop, lo, hi), jnp.clip(edge + 0.5 * drop, lo, hi)
        m = _bracketed_root(residual, a, b, _BAND_ITERATIONS)
        m = jnp.where(threshold(pure_l, edge) <= 0.0, pure_l, m)  # smooth at its own moment: λ = 0
        m = jnp.where(threshold(pure_h, edge) >= 1.0, pure_h, m)  # rippled at its own moment: λ = 1
        m = jnp.where(both, m, pure_l)
        return m, jnp.where(both, _fraction(bending, k, m), 0.0)

    m_hi, lam_min = solve(m_big)
    m_lo, lam_max = solve(m_m)
    return lam_min, jnp.maximum(lam_max, lam_min), m_lo, jnp.maximum(m_hi, m_lo)


def _decreasing_root(residual, m, a, b, iterations):
    """Root of the elementwise decreasing ``residual`` in [a, b] from ``m``: safeguarded Newton on
    all cells at once (a Newton step where it stays inside the bracket, else bisection); a root at a
    bracket end is returned exactly. Own loop, not optimistix: vmapping optx.root_find(Bisection)
    over the cells measured 212 µs per update (12 elements, 48 cells) and a ~7 s compilation,
    against ~100 µs and ~2 s here (under load)."""

    def iterate(_, state):
        m, a, b = state
        r, dr = jax.jvp(residual, (m,), (jnp.ones_like(m),))
        a, b = jnp.where(r > 0, m, a), jnp.where(r > 0, b, m)
        newton = m - r / dr
        return jnp.where((newton > a) & (newton < b), newton, 0.5 * (a + b)), a, b

    m, a, b = jax.lax.fori_loop(0, iterations, iterate, (m, a, b))
    r_a, r_b = residual(a), residual(b)
    return jnp.where(r_b >= 0, b, jnp.where(r_a <= 0, a, m))


def _bracketed_root(residual, a, b, iterations):
    """Root of the elementwise decreasing ``residual`` in [a, b] by the Illinois method (regula falsi
    that halves the weight of an end kept twice): superlinear without derivatives, and never leaves
    the bracket. Measured on the band (``_band``, 20-walled law, ΔM = 0…400 aJ): λ to round-off in 8
    iterations, where safeguarded Newton from M_M kept bisecting (λ still 2e-2 off after 12)."""
    fa, fb = residual(a), residual(b)

    def iterate(_, state):
        a, b, fa, fb, side = state
        c = jnp.where(fa != fb, (a * fb - b * fa) / (fb - fa), 0.5 * (a + b))
        c = jnp.where((c > a) & (c < b), c, 0.5 * (a + b))
        fc = residual(c)
        right = fc < 0  # the root is left of c: c replaces b
        fa = jnp.where(right & (side == 1), 0.5 * fa, fa)
        fb = jnp.where(~right & (side == -1), 0.5 * fb, fb)
        a, fa = jnp.where(right, a, c), jnp.where(right, fa, fc)
        b, fb = jnp.where(right, c, b), jnp.where(right, fc, fb)
        return a, b, fa, fb, jnp.where(right, 1, -1)

    a, b, fa, fb, _ = jax.lax.fori_loop(0, iterations, iterate, (a, b, fa, fb, jnp.zeros(jnp.shape(a), int)))
    return jnp.where(jnp.abs(fa) < jnp.abs(fb), a, b)


def _fraction(bending, k, m):
    return jnp.clip(fraction_at_moment(bending, k, m), 0.0, 1.0)


def update_phase(beam, kinetics: PhaseKinetics, curvature, fraction, dt) -> tuple[Array, Scalar]:
    """One kinetic update at fixed curvature (module docstring): (new fractions, energy released aJ).

    ``curvature`` and ``fraction`` are (elements, gauss) arrays; ``dt`` in ps (0: well destruction only).
    """
    bending = beam.bending
    ell = cell_lengths(beam)
    k = jnp.abs(curvature)
    moment = mixture_moment(bending, k, fraction)  # ≥ 0, as k = |κ|
    lam_lo, lam_hi, lo, hi = _band(bending, k, moment_drop(beam, moment))
    new = jnp.clip(fraction, lam_lo, lam_hi)  # step 1: well destruction
    if not isinstance(kinetics.law, AbstractRateIndependentLaw):
        moving = _kinetic_step(beam, kinetics, k, fraction, moment, lo, hi, ell, dt)
        new = jnp.where(jnp.isnan(moving), new, moving)
    released = jnp.sum(
        ell * (mixture_energy(bending, curvature, fraction) - mixture_energy(bending, curvature, new))
    )
    return new, released


def _kinetic_step(beam, kinetics, k, fraction, moment, lo, hi, ell, dt):
    """Step 2 and 3 of the module docstring on the band [lo, hi] of moments (``moment``: the cells'
    |M| before the update)."""
    bending, law = beam.bending, kinetics.law
    force = extended_driving_force(bending, moment)
    f_retreat, f_advance = kinetics.nucleation.driving_forces(law, bending)
    partial = (fraction > _FULL) & (fraction < 1.0 - _FULL)
    left, right = _neighbours(fraction, 0.5)  # beyond the ends: neither fully smooth nor rippled
    rippled_next = (left >= 1.0 - _FULL) | (right >= 1.0 - _FULL)
    smooth_next = (left <= _FULL) | (right <= _FULL)
    m_left, m_right = _neighbours(moment, -jnp.inf)
    peak = (moment >= m_left) & (moment >= m_right)
    m_left, m_right = _neighbours(moment, jnp.inf)
    trough = (moment <= m_left) & (moment <= m_right)
    advance = partial | rippled_next | (peak & (force >= f_advance))
    retreat = partial | smooth_next | (trough & (force <= f_retreat))

    def gated(m):
        v = law.velocity(extended_driving_force(bending, m), bending)
        return jnp.where(v > 0, jnp.where(advance, v, 0.0), jnp.where(retreat, v, 0.0))

    def residual(m):  # decreasing in m (elementwise); its root is the backward-Euler update
        return fraction_at_moment(bending, k, m) - fraction - dt * gated(m) / ell

    # Start from the well-destruction state M_c; the law moves λ up (v > 0: root in [lo, M_c]) or down
    # (v < 0: [M_c, hi]); where v(M_c) = 0 the cell stays at M_c.
    m_c = jnp.clip(moment, lo, hi)
    v_c = gated(m_c)
    a, b = jnp.where(v_c > 0, lo, m_c), jnp.where(v_c > 0, m_c, hi)
    m = _decreasing_root(residual, m_c, a, b, _NEWTON_ITERATIONS)
    # NaN marks the cells the law does not move: well destruction only
    return jnp.where(v_c != 0, _fraction(bending, k, m), jnp.nan)


def phase_boundaries(fraction: np.ndarray, element_length: float, max_boundaries: int = 8) -> np.ndarray:
    """Phase-boundary positions (nm of reference arc length) from the cell fractions of one state.

    The fractions (elements, gauss) are read as a sharp profile. A run of partly rippled cells (a
    boundary smeared over one or two cells by the well-destruction band) holds one boundary, its
    rippled length Σ λ ℓ_g on the side of the fully rippled neighbour (at a tube end with no
    neighbour: from the end); between a fully rippled and a fully smooth neighbour on the same side
    it holds an island, two boundaries centred on the run. Adjacent fully rippled and fully smooth
    cells share a boundary at their common edge. Returns ``max_boundaries`` positions, NaN-padded,
    ascending.
    """
    lam = np.asarray(fraction).reshape(-1)
    weights = np.tile(np.asarray(GAUSS_WEIGHTS), np.asarray(fraction).shape[0]) * element_length
    edges = np.concatenate([[0.0], np.cumsum(weights)])
    state = np.where(lam >= 1 - 1e-9, 1, np.where(lam <= 1e-9, 0, -1))  # 1 H, 0 L, −1 partly
    out = []
    i, n = 0, lam.size
    while i < n:
        if state[i] != -1:
            if i + 1 < n and state[i + 1] != -1 and state[i + 1] != state[i]:
                out.append(edges[i + 1])
            i += 1
            continue
        j = i
        while j + 1 < n and state[j + 1] == -1:
            j += 1
        left = state[i - 1] if i > 0 else None
        right = state[j + 1] if j + 1 < n else None
        rippled = float(np.sum(lam[i : j + 1] * weights[i : j + 1]))
        smooth = float(np.sum(weights[i : j + 1])) - rippled
        centre = 0.5 * (edges[i] + edges[j + 1])
        if left == 1 and right == 1:  # a smooth island
            out += [centre - 0.5 * smooth, centre + 0.5 * smooth]
        elif left == 0 and right == 0:  # a rippled island
            out += [centre - 0.5 * rippled, centre + 0.5 * rippled]
        elif left == 1 or (left is None and right != 1):
            out.append(edges[i] + rippled)
        else:
            out.append(edges[j + 1] - rippled)
        i = j + 1
    out = sorted(out)[:max_boundaries]
    return np.asarray(out + [np.nan] * (max_boundaries - len(out)))
