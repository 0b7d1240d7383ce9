"""The phase state of the beam and its kinetic update (docs/kinetics.md §2).

Every Gauss point of the beam is a *cell* of reference length ℓ_g = w_g h (the quadrature weight
times the element length), and carries its rippled fraction λ_g ∈ [0, 1]; its bending energy is
the mixture energy W(κ, λ) (dynelastica/_bending/mixture.py), so ∂W/∂λ = −f(M) and the rippled
length is Σ ℓ_g λ_g. The cells, in order of arc length, form the tube.

One kinetic update, at fixed coordinates (curvatures κ_g) over a time step Δt, per cell:

1. Well destruction (always): λ is confined to the band where both phases of the mixture exist,
   M(κ, λ) ∈ [M_m, M_M]: smooth material cannot carry |M| > M_M, rippled material |M| < M_m.
   At fixed κ, M falls as λ grows, so the band is an interval [λ_lo, λ_hi] of fractions.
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
from .mesh import GAUSS_WEIGHTS

#: |λ − 0| or |λ − 1| below this counts as fully smooth / fully rippled.
_FULL = 1e-12
#: safeguarded Newton iterations of the boundary-motion update. Newton converges in a few where the
#: mobility is smooth; at the viscous law's kink (f = f_c) the bisection fallback needs up to ~40
#: (8 iterations measured a 3.5 % change in a viscous cycle's dissipation).
_NEWTON_ITERATIONS = 40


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
    return jnp.broadcast_to(beam.mesh.element_length * GAUSS_WEIGHTS, (beam.mesh.elements, GAUSS_WEIGHTS.size))


def _neighbours(x, pad):
    """(left, right) neighbours along the cells (flattened in arc length), ``pad`` beyond the ends."""
    flat = x.reshape(-1)
    edge = jnp.full((1,), pad, dtype=flat.dtype)
    left = jnp.concatenate([edge, flat[:-1]])
    right = jnp.concatenate([flat[1:], edge])
    return left.reshape(x.shape), right.reshape(x.shape)


def _band(bending: PhaseTransformingBending, k):
    """(M_lo, M_hi, forced smooth, forced rippled) of the cells at |κ| = k: the moments they may carry,
    with λ(M_lo) = λ_hi and λ(M_hi) = λ_lo, and where they are too little curved to hold rippled
    material or too curved to hold smooth material."""
    b, c, a = bending.bending_stiffness, bending.rippling_prefactor, bending.exponent
    pure_h = a * c * k ** (a - 1.0)  # M of a fully rippled cell
    pure_l = b * k  # M of a fully smooth cell
    lo = jnp.clip(jnp.maximum(bending.min_rippled_moment, pure_h), None, bending.max_smooth_moment)
    hi = jnp.clip(jnp.minimum(bending.max_smooth_moment, pure_l), bending.min_rippled_moment, None)
    return lo, jnp.maximum(hi, lo), pure_l <= bending.min_rippled_moment, pure_h >= bending.max_smooth_moment


def _fraction(bending, k, m):
    return jnp.clip(fraction_at_moment(bending, k, m), 0.0, 1.0)


def update_phase(beam, kinetics: PhaseKinetics, curvature, fraction, dt) -> tuple[Array, Scalar]:
    """One kinetic update at fixed curvature (module docstring): (new fractions, energy released aJ).

    ``curvature`` and ``fraction`` are (elements, gauss) arrays; ``dt`` in ps (0: well destruction only).
    """
    bending = beam.bending
    ell = cell_lengths(beam)
    k = jnp.abs(curvature)
    lo, hi, forced_smooth, forced_rippled = _band(bending, k)
    lam_lo, lam_hi = _fraction(bending, k, hi), _fraction(bending, k, lo)
    confined = jnp.clip(fraction, lam_lo, lam_hi)  # step 1: well destruction
    if not isinstance(kinetics.law, AbstractRateIndependentLaw):
        moving = _kinetic_step(beam, kinetics, k, fraction, lo, hi, ell, dt)
        confined = jnp.where(jnp.isnan(moving), confined, moving)
    new = jnp.where(forced_smooth, 0.0, jnp.where(forced_rippled, 1.0, confined))
    released = jnp.sum(ell * (mixture_energy(bending, curvature, fraction) - mixture_energy(bending, curvature, new)))
    return new, released


def _kinetic_step(beam, kinetics, k, fraction, lo, hi, ell, dt):
    """Step 2 and 3 of the module docstring on the band [lo, hi] of moments."""
    bending, law = beam.bending, kinetics.law
    moment = jnp.abs(mixture_moment(bending, k, fraction))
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
    # (v < 0: [M_c, hi]); where v(M_c) = 0 the cell stays at M_c. Safeguarded Newton on all cells at
    # once (a Newton step where it stays inside the bracket, else bisection). Own loop, not
    # optimistix: vmapping optx.root_find(Bisection) over the cells measured 212 µs per update
    # (12 elements, 48 cells) and a ~7 s compilation, against ~100 µs and ~2 s here (under load).
    m_c = jnp.clip(moment, lo, hi)
    v_c = gated(m_c)
    a, b = jnp.where(v_c > 0, lo, m_c), jnp.where(v_c > 0, m_c, hi)

    def iterate(_, state):
        m, a, b = state
        r, dr = jax.jvp(residual, (m,), (jnp.ones_like(m),))
        a, b = jnp.where(r > 0, m, a), jnp.where(r > 0, b, m)
        newton = m - r / dr
        return jnp.where((newton > a) & (newton < b), newton, 0.5 * (a + b)), a, b

    m, a, b = jax.lax.fori_loop(0, _NEWTON_ITERATIONS, iterate, (m_c, a, b))
    r_a, r_b = residual(a), residual(b)
    m = jnp.where(r_b >= 0, b, jnp.where(r_a <= 0, a, m))  # roots at the bracket ends
    # NaN marks the cells the law does not move: well destruction only
    return jnp.where(v_c != 0, _fraction(bending, k, m), jnp.nan)


def boundaries(fraction: np.ndarray, element_length: float, max_boundaries: int = 8) -> np.ndarray:
    """Phase-boundary positions (nm of reference arc length) from the cell fractions of one state.

    The fractions (elements, gauss) are read as a sharp profile: a partly rippled cell holds one
    boundary, its rippled part on the side of its more rippled neighbour; two adjacent cells, one
    fully rippled and one fully smooth, share a boundary at their common edge. Returns
    ``max_boundaries`` positions, NaN-padded, ascending.
    """
    lam = np.asarray(fraction).reshape(-1)
    weights = np.tile(np.asarray(GAUSS_WEIGHTS), np.asarray(fraction).shape[0]) * element_length
    edges = np.concatenate([[0.0], np.cumsum(weights)])
    out = []
    full_h, full_l = lam >= 1 - 1e-9, lam <= 1e-9
    for i, x in enumerate(lam):
        if full_h[i] or full_l[i]:
            if i + 1 < lam.size and ((full_h[i] and full_l[i + 1]) or (full_l[i] and full_h[i + 1])):
                out.append(edges[i + 1])
            continue
        left = lam[i - 1] if i > 0 else 0.0
        right = lam[i + 1] if i + 1 < lam.size else 0.0
        width = weights[i] * x
        out.append(edges[i] + width if left >= right else edges[i + 1] - width)
    out = sorted(out)[:max_boundaries]
    return np.asarray(out + [np.nan] * (max_boundaries - len(out)))
