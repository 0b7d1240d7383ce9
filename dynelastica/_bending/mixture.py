"""Energy of a partly rippled material point: the phase-fraction form of the rippling law.

A quadrature cell of the beam whose reference length is a fraction λ rippled (H) and 1 − λ smooth
(L), at mean curvature κ, has its two parts at the same moment M (they are in series) with
curvatures κ_L = M/B and κ_H(M) = (M/(aC))^{1/(a−1)} (eq. (5)):

    (1 − λ) κ_L(M) + λ κ_H(M) = |κ|,                                              (M1)
    W(κ, λ) = (1 − λ) ½ B κ_L² + λ C κ_H^a,                                         (M2)

and ∂W/∂κ = M, ∂W/∂λ = −f(M) with f the driving force (11): the energy released per unit of
rippled length gained at fixed curvature. W is jointly convex in (κ, λ) (a perspective of the two
convex branches), min_λ W(κ, λ) = w**(κ) (12), and W(κ, 0) = ½Bκ², W(κ, 1) = C|κ|^a on the extended
branches; which of them are admissible (well destruction) is the kinetic update's business
(dynelastica/_beam/phase.py). Units: κ 1/nm, M aJ, W aJ/nm.

(M1) is solved for M by Newton's method from above: the left side is increasing and convex in M
(p = 1/(a − 1) > 1), so Newton from an upper bound decreases monotonically to the root; derivatives
come from the implicit function theorem (a custom JVP), so W has exact first and second derivatives.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

#: Newton iterations for (M1): from the upper bound, measured ≤ 5 to reach 1e-14 relative on the
#: 10-, 20- and 40-walled laws for λ ∈ [0, 1] and |κ| from 1e-3 to 100 κ_d; 8 leaves a margin.
_NEWTON_ITERATIONS = 8


def _constraint(m, k, lam, b, c, a):
    """(1 − λ) M/B + λ κ_H(M) for M ≥ 0 (left side of (M1))."""
    return (1.0 - lam) * m / b + lam * (m / (a * c)) ** (1.0 / (a - 1.0))


def _slope(m, lam, b, c, a):
    """∂(M1)/∂M > 0."""
    p = 1.0 / (a - 1.0)
    safe = jnp.maximum(m, 1e-300)
    return (1.0 - lam) / b + lam * p * (safe / (a * c)) ** (p - 1.0) / (a * c)


@jax.custom_jvp
def _moment(k, lam, b, c, a):
    """M ≥ 0 solving (M1) for |κ| = k ≥ 0."""
    upper_l = jnp.where(lam < 1.0, b * k / jnp.maximum(1.0 - lam, 1e-300), jnp.inf)
    upper_h = jnp.where(lam > 0.0, a * c * (k / jnp.maximum(lam, 1e-300)) ** (a - 1.0), jnp.inf)

    def newton(_, m):
        step = (_constraint(m, k, lam, b, c, a) - k) / _slope(m, lam, b, c, a)
        return jnp.maximum(m - jnp.where(jnp.isfinite(step), step, 0.0), 0.0)

    # a loop, not unrolled: the beam differentiates the energy twice, and unrolled iterations
    # multiplied the compile time of a dynamic run
    return jax.lax.fori_loop(0, _NEWTON_ITERATIONS, newton, jnp.minimum(upper_l, upper_h))


@_moment.defjvp
def _moment_jvp(primals, tangents):
    m = _moment(*primals)
    k, lam, b, c, a = primals
    # implicit function theorem on g(M; k, λ, B, C, a) = k
    _, dg = jax.jvp(lambda *x: _constraint(m, *x) - x[0], primals, tangents)
    return m, -dg / _slope(m, lam, b, c, a)


def mixture_moment(bending, curvature, fraction):
    """M(κ, λ) of (M1), aJ, odd in κ."""
    m = _moment(
        jnp.abs(curvature), fraction, bending.bending_stiffness, bending.rippling_prefactor, bending.exponent
    )
    return jnp.sign(curvature) * m


def mixture_energy(bending, curvature, fraction):
    """W(κ, λ) of (M2), aJ/nm."""
    m = _moment(
        jnp.abs(curvature), fraction, bending.bending_stiffness, bending.rippling_prefactor, bending.exponent
    )
    smooth = 0.5 * m**2 / bending.bending_stiffness
    rippled = m * bending.rippled_curvature(m) / bending.exponent  # C κ_H^a = M κ_H / a
    return (1.0 - fraction) * smooth + fraction * rippled


def fraction_at_moment(bending, curvature, moment):
    """λ for which the cell at |κ| carries |M| (the inverse of (M1) in λ, explicit):
    λ = (|κ| − M/B)/(κ_H(M) − M/B); not clipped."""
    k, m = jnp.abs(curvature), jnp.abs(moment)
    kl, kh = m / bending.bending_stiffness, bending.rippled_curvature(m)
    return (k - kl) / (kh - kl)


def extended_driving_force(bending, moment):
    """f(M) = P_L(M) − P_H(M) of (11) on the extended branches (no NaN outside [M_m, M_M]; the
    kinetic update only evaluates it inside), aJ/nm."""
    m = jnp.abs(moment)
    return bending.smooth_well_energy(m) - bending.rippled_well_energy(m)
