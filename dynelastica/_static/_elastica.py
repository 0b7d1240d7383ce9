"""Tip-loaded elastica by its first integral (docs/model.md §5), used by the forest indentation.

A cantilever of length L clamped along +x carries a dead tip force P in the fixed direction ψ (from +x).
Along the tube θ increases monotonically from 0 to the tip angle θ_L < ψ, and the moment obeys
dM/dθ = −P sin(ψ − θ)/κ(M), so the complementary energy w*(M) = ∫κ dM integrates exactly:

    w*(M(θ)) = P [cos(ψ − θ_L) − cos(ψ − θ)]      (smooth branch, θ ∈ [θ_b, θ_L]),

and on the rippled part θ ∈ [0, θ_b], w*_H(M) = w*_H(M_b) + P [cos(ψ − θ_b) − cos(ψ − θ)]. Arc length
and position are quadratures, ds = dθ/κ(M(θ)): Gauss–Legendre on each phase piece, with θ = θ_L − Δv²
on the smooth piece to absorb the 1/√(θ_L − θ) singularity at the tip (κ → 0 there). The unknowns
(α = PL²/B, θ_L, θ_b) are found by Newton (optimistix) from the conditions s(θ_L) = L, a condition on the
tip displacement, and the quasi-static phase condition of docs/model.md §4 written as a
Fischer–Burmeister complementarity (boundary stuck, advancing at M_advance or retreating at M_retreat).

This is a second, independent method for the tip-loaded cantilever (the shooting solver of
``tip_load.py`` integrates the ODEs instead); the two are compared in the tests.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._bending.phase_transforming import PhaseTransformingBending
from .._material import QuasiStaticMaterial
from .._numerics.complementarity import fischer_burmeister

NODES = 24
_X, _W = np.polynomial.legendre.leggauss(NODES)
_X, _W = 0.5 * (_X + 1.0), 0.5 * _W
_MOMENT_CAP = 1e6  # non-dimensional moment standing for +inf (a single-phase law never ripples)
_FB_EPS = 1e-14


def _rippled_moment(bending, wstar):
    """Inverse of the rippled complementary energy w*_H(M) = (M/aC)^p M/(p+1)."""
    p = 1.0 / (bending.exponent - 1.0)
    ac = bending.exponent * bending.rippling_prefactor
    return ((p + 1.0) * jnp.maximum(wstar, 0.0) * ac**p) ** (1.0 / (p + 1.0))


def _profile(material: QuasiStaticMaterial, length, psi, alpha, theta_l, theta_b):
    """Arc length of the rippled part, total arc length, tip (x, y), all in nm, for the unknowns."""
    bending = material.bending
    b_stiff = bending.branch_moment(1.0)  # B
    force = alpha * b_stiff / length**2
    span = theta_l - theta_b
    # smooth piece: θ = θ_L − Δ v², M/v finite at v = 0 (the tip)
    v = _X
    theta = theta_l - span * v**2
    half = 0.5 * span * v**2
    g_over_v2 = 2.0 * jnp.sin(psi - 0.5 * (theta_l + theta)) * 0.5 * span * jnp.sinc(half / jnp.pi)
    m_over_v = jnp.sqrt(jnp.maximum(2.0 * b_stiff * force * g_over_v2, 1e-300))
    ds_dv = 2.0 * b_stiff * span / m_over_v
    smooth_len = jnp.sum(_W * ds_dv)
    smooth_x = jnp.sum(_W * ds_dv * jnp.cos(theta))
    smooth_y = jnp.sum(_W * ds_dv * jnp.sin(theta))
    # rippled piece θ ∈ [0, θ_b]
    th = theta_b * _X
    m_b = jnp.sqrt(
        jnp.maximum(2.0 * b_stiff * force * (jnp.cos(psi - theta_l) - jnp.cos(psi - theta_b)), 0.0)
    )
    if isinstance(bending, PhaseTransformingBending):
        wstar = bending.complementary_energy(m_b, True) + force * (jnp.cos(psi - theta_b) - jnp.cos(psi - th))
        kappa = bending.rippled_curvature(_rippled_moment(bending, wstar))
        ds = theta_b / jnp.maximum(kappa, 1e-300)
    else:
        ds = jnp.zeros_like(th)
    rip_len = jnp.sum(_W * ds)
    x = smooth_x + jnp.sum(_W * ds * jnp.cos(th))
    y = smooth_y + jnp.sum(_W * ds * jnp.sin(th))
    return rip_len, rip_len + smooth_len, x, y, m_b


def _residual(unknowns, args):
    material, length, psi, target, control, boundary_old = args
    alpha, theta_l, theta_b = unknowns
    rip, total, x, y, m_b = _profile(material, length, psi, alpha, theta_l, theta_b)
    b_stiff = material.bending.branch_moment(1.0)
    scale = b_stiff / length

    def norm(m):
        finite = jnp.isfinite(m)
        return jnp.where(finite, jnp.where(finite, m, 0.0) / scale, _MOMENT_CAP)

    sigma, sigma_old = rip / length, boundary_old / length
    g = m_b / scale
    phase = fischer_burmeister(
        theta_b / psi,
        jnp.clip(sigma - sigma_old, norm(material.retreat_moment) - g, norm(material.advance_moment) - g),
        _FB_EPS,
    )
    if control == "projected":  # tip displacement along the force direction = target (nm)
        condition = ((x - length) * jnp.cos(psi) + y * jnp.sin(psi) - target) / length
    elif control == "transverse":  # transverse tip deflection = target (nm)
        condition = (y - target) / length
    else:  # "force": α = target (non-dimensional force PL²/B)
        condition = alpha - target
    return jnp.stack([total / length - 1.0, condition, phase])


def solve_point(material, length, psi, target, boundary_old, guess, control: str = "projected"):
    """Newton for (α, θ_L, θ_b) at one displacement ``target`` (nm); returns (unknowns, converged)."""
    args = (material, length, psi, target, control, boundary_old)
    sol = optx.root_find(
        _residual, optx.Newton(rtol=1e-10, atol=1e-11), guess, args=args, max_steps=100, throw=False
    )
    return sol.value, sol.result == optx.RESULTS.successful


def linear_guess(length, psi, target, control: str = "projected"):
    """Small-deflection estimate: y = P sinψ L³/(3B), θ_L = P sinψ L²/(2B), δ_n ≈ y sinψ."""
    if control == "force":
        alpha = target
    elif control == "transverse":
        alpha = 3.0 * target / (length * jnp.sin(psi))
    else:
        alpha = 3.0 * target / (length * jnp.sin(psi) ** 2)
    return jnp.stack([alpha, 0.5 * alpha * jnp.sin(psi), 0.0])


def solve_path(material: QuasiStaticMaterial, length, psi, targets, control: str = "projected"):
    """Equilibria along a history of displacements (scan, warm starts, phase state carried).

    Returns (α, θ_L, rippled arc length, x_tip, y_tip, converged, θ_b) per point; targets ≤ 0 give
    the unloaded state.
    """

    def step(carry, target):
        boundary_old, previous = carry
        target_safe = jnp.maximum(target, 1e-12)
        fresh = linear_guess(length, psi, target_safe, control)
        guess = jnp.where(previous[0] > 0, previous, fresh)
        unknowns, ok = solve_point(material, length, psi, target_safe, boundary_old, guess, control)
        # Newton on the complementarity can stall where the rippled phase vanishes (the corner of
        # the Fischer–Burmeister function); restart from the small-deflection guess then.
        unknowns, ok = jax.lax.cond(
            ok,
            lambda: (unknowns, ok),
            lambda: solve_point(material, length, psi, target_safe, boundary_old, fresh, control),
        )
        loaded = target > 0
        unknowns = jnp.where(loaded, unknowns, jnp.zeros(3))
        rip, _, x, y, _ = _profile(
            material,
            length,
            psi,
            jnp.maximum(unknowns[0], 1e-12),
            jnp.maximum(unknowns[1], 1e-12),
            unknowns[2],
        )
        rip = jnp.where(loaded, rip, 0.0)
        x, y = jnp.where(loaded, x, length), jnp.where(loaded, y, 0.0)
        out = (unknowns[0], unknowns[1], rip, x, y, ok | ~loaded, unknowns[2])
        return (rip, jnp.where(loaded, unknowns, previous)), out

    init = (jnp.zeros(()), jnp.zeros(3))
    _, out = jax.lax.scan(step, init, targets)
    return out


def _curvature_along(material, psi, force, theta_l, theta_b, theta):
    """κ(θ) of the equilibrium: rippled for θ < θ_b, smooth beyond (first integral above)."""
    bending = material.bending
    b_stiff = bending.branch_moment(1.0)
    m_smooth = jnp.sqrt(
        jnp.maximum(2 * b_stiff * force * (jnp.cos(psi - theta_l) - jnp.cos(psi - theta)), 0.0)
    )
    kappa = bending.smooth_curvature(m_smooth)
    if isinstance(bending, PhaseTransformingBending):
        m_b = jnp.sqrt(
            jnp.maximum(2 * b_stiff * force * (jnp.cos(psi - theta_l) - jnp.cos(psi - theta_b)), 0.0)
        )
        wstar = bending.complementary_energy(m_b, True) + force * (
            jnp.cos(psi - theta_b) - jnp.cos(psi - theta)
        )
        kappa = jnp.where(theta < theta_b, bending.rippled_curvature(_rippled_moment(bending, wstar)), kappa)
    return kappa


def centreline(material, length, psi, alpha, theta_l, theta_b, nodes: int = 101):
    """Centreline (x, y, rippled) at ``nodes`` points for figures (midpoint rule on a graded θ grid,
    θ = θ_L(1 − (1 − u)²), which keeps ds/du finite at the tip)."""
    force = alpha * material.bending.branch_moment(1.0) / length**2
    u = (jnp.arange(8 * nodes) + 0.5) / (8 * nodes)
    theta = theta_l * (1 - (1 - u) ** 2)
    ds = (
        2
        * theta_l
        * (1 - u)
        / jnp.maximum(_curvature_along(material, psi, force, theta_l, theta_b, theta), 1e-300)
    )
    ds = ds / (8 * nodes)
    x = jnp.concatenate([jnp.zeros(1), jnp.cumsum(ds * jnp.cos(theta))])
    y = jnp.concatenate([jnp.zeros(1), jnp.cumsum(ds * jnp.sin(theta))])
    th = jnp.concatenate([jnp.zeros(1), theta])
    pick = jnp.linspace(0, 8 * nodes, nodes).astype(int)
    return x[pick], y[pick], th[pick] < theta_b
