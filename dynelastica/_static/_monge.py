"""Closed-form cantilever under a vertical force at a fixed abscissa (docs/model.md §5, eqs. (13)–(14)).

The moment is M(x) = (ℓ − x)F for x < ℓ and 0 beyond. Because M is linear in x the integral of the
curvature has a closed form through the complementary energy w*(M) = ∫κ dM of each branch:

    sin θ(x) = ∫₀ˣ κ(M(ξ)) dξ = [w*(M(a)) − w*(M(b))]/F   on a single-phase piece [a, b] ⊂ [0, x].

The rippled region is always an interval [0, s] from the clamp (M decreases along x, and the
hysteron of every point is monotone in its input), so one number is the whole phase state: the
rippled arc length, the material interval of tube that is rippled; the boundary abscissa s follows
from it and the load (:func:`boundary_update`). Deflections y(x) = ∫ tan θ need a quadrature:
Gauss–Legendre on each phase piece (the integrand is analytic on each piece; its derivative jumps
at s).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._material import QuasiStaticMaterial

QUADRATURE_NODES = 48
_GL_X, _GL_W = np.polynomial.legendre.leggauss(QUADRATURE_NODES)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def _safe_force(force):
    magnitude = jnp.abs(force)
    return jnp.where(magnitude > 0, magnitude, 1.0), magnitude > 0


def sine_slope(material: QuasiStaticMaterial, load_at, force_magnitude, boundary, x):
    """sin θ(x) for |F| = ``force_magnitude`` ≥ 0 and rippled region [0, ``boundary``] (eq. (14))."""
    bending = material.bending
    f, nonzero = _safe_force(force_magnitude)
    xx = jnp.minimum(x, load_at)
    s = jnp.minimum(boundary, load_at)

    def wstar(pos, rippled):
        return bending.complementary_energy(f * (load_at - pos), rippled)

    x_rip = jnp.minimum(xx, s)
    rippled_part = wstar(0.0, True) - wstar(x_rip, True)
    smooth_part = jnp.where(xx > s, wstar(s, False) - wstar(xx, False), 0.0)
    return jnp.where(nonzero, (rippled_part + smooth_part) / f, 0.0)


def _gl_integral(integrand, a, b):
    """∫_a^b integrand(x) dx by Gauss–Legendre (integrand vectorised over x)."""
    nodes = a + (b - a) * _GL_X
    return (b - a) * jnp.sum(_GL_W * integrand(nodes))


def deflection(material, load_at, force_magnitude, boundary, x):
    """y(x) = ∫₀ˣ tan θ dx' for a positive force (split at the phase boundary). NaN if sin θ ≥ 1."""
    end = jnp.minimum(x, load_at)
    s = jnp.clip(boundary, 0.0, end)

    def tan_theta(xi):
        sine = sine_slope(material, load_at, force_magnitude, boundary, xi)
        return jnp.where(sine < 1.0, sine / jnp.sqrt(jnp.abs(1.0 - sine**2)), jnp.nan)

    straight = jnp.maximum(x - load_at, 0.0) * tan_theta(jnp.full((1,), load_at))[0]
    return _gl_integral(tan_theta, 0.0, s) + _gl_integral(tan_theta, s, end) + straight


def rippled_arclength(material, load_at, force_magnitude, boundary):
    """Arc length of the rippled region, ∫₀ˢ dx / cos θ, nm."""
    s = jnp.clip(boundary, 0.0, load_at)

    def secant(xi):
        sine = sine_slope(material, load_at, force_magnitude, boundary, xi)
        return jnp.where(sine < 1.0, 1.0 / jnp.sqrt(jnp.abs(1.0 - sine**2)), jnp.nan)

    return _gl_integral(secant, 0.0, s)


#: Newton iterations of :func:`abscissa_of_arclength` from the previous path point's abscissa
ARC_NEWTON = 5


def abscissa_of_arclength(material: QuasiStaticMaterial, load_at, force_magnitude, arclength, guess):
    """The abscissa x ∈ [0, ℓ] up to which the rippled region [0, x] holds ``arclength`` nm of tube
    under |F|: where a boundary at rest on its material point is now. The slope on [0, x] is the
    rippled branch's whatever lies beyond x, so the arc length A(x) grows at the rate
    A'(x) = 1/cos θ(x) ≥ 1 and x ≤ ``arclength``. Newton with that exact derivative, ARC_NEWTON
    iterations unrolled from ``guess`` (the previous path point's abscissa, a fraction of a nm
    off); an ``arclength`` beyond what [0, ℓ] holds gives ℓ. Written out because optimistix's root_find there, nested in the
    deflection control's Newton, made a 200-point deflection-controlled frictional curve 45–57 ms
    (loaded machine; the target is 20 ms; 31 ms written out, 12.5 ms where only a boundary at rest
    looks for it, :func:`boundary_update`)."""
    x = jnp.clip(guess, 0.0, jnp.minimum(arclength, load_at))
    for _ in range(ARC_NEWTON):
        sine = sine_slope(material, load_at, force_magnitude, x, x)
        cosine = jnp.sqrt(jnp.maximum(1.0 - sine**2, 1e-30))
        x = jnp.clip(
            x - (rippled_arclength(material, load_at, force_magnitude, x) - arclength) * cosine, 0.0, load_at
        )
    return jnp.where(arclength > 0, x, 0.0)


def boundary_update(material: QuasiStaticMaterial, load_at, force_magnitude, arclength_old, boundary_old):
    """Quasi-static phase update at one path point (docs/model.md §4): the boundary's abscissa.

    Smooth material ripples where |M| > M_advance (x < ℓ − M_advance/|F|); rippled material reverts
    where |M| < M_retreat (x > ℓ − M_retreat/|F|); between the two the boundary stays on its
    material point, ``arclength_old`` nm of tube from the clamp, at the abscissa that now holds that
    much rippled tube (``boundary_old``: the previous abscissa). With M_advance = M_retreat = M_0
    this is the energetic law, with +inf the harmonic one. Holding the abscissa instead (the first version) let a frictional boundary at rest
    run back along the tube as it unbent: 0.95 nm of the 42.97 nm rippled at 40 nN on the 20-walled
    cantilever's unloading, ℓ = 112 nm (docs/benchmarks.md, "the frictional law's sharp boundary").
    """
    f, nonzero = _safe_force(force_magnitude)

    def reach(moment):
        # x where |M(x)| = moment; a single-phase law has moment = +inf (kept out of the gradient).
        finite = jnp.isfinite(moment)
        x = load_at - jnp.where(finite, moment, 0.0) / f
        return jnp.where(nonzero & finite, jnp.clip(x, 0.0, load_at), 0.0)

    advance, retreat = reach(material.advance_moment), reach(material.retreat_moment)
    if not material.has_phase_state:  # energetic, harmonic: the thresholds coincide, the clip decides
        return jnp.clip(0.0, advance, retreat)
    # a boundary that advances (the old abscissa at or below the advance reach) or retreats (at or
    # above the retreat reach) is set by the clip whatever its material point does (that point
    # moves towards the clamp as the tube bends more, away as it unbends), so only a boundary
    # between the two looks for it (measured, 200-point deflection-controlled frictional cantilever,
    # warm: 31 ms with the Newton at every point and every iteration of the force's Newton, 12.5 ms
    # so, 6.8 ms when the abscissa was held; harmonic 2.4 ms in the same session)
    at_rest = jax.lax.cond(
        (advance < boundary_old) & (boundary_old < retreat),
        lambda: abscissa_of_arclength(material, load_at, f, arclength_old, boundary_old),
        lambda: boundary_old,
    )
    return jnp.clip(jnp.where(nonzero, at_rest, 0.0), advance, retreat)


def force_for_deflection(material, load_at, target, arclength_old, boundary_old, guess):
    """|F| such that y(ℓ) = ``target`` ≥ 0 given the previous rippled arc length and boundary
    abscissa (Newton, optimistix).

    y(ℓ) increases strictly with |F| (more force: more curvature and more rippling), so the root
    is unique; it is piecewise smooth (kinks where the boundary starts or stops moving), and Newton
    from the previous path point converges in a few iterations.
    """

    def residual(force, args):
        force = jnp.abs(force)
        boundary = boundary_update(material, load_at, force, arclength_old, boundary_old)
        return deflection(material, load_at, force, boundary, load_at) - target

    solver = optx.Newton(rtol=1e-13, atol=1e-12 * jnp.maximum(target, 1e-3))
    sol = optx.root_find(residual, solver, guess, max_steps=64, throw=False)
    ok = sol.result == optx.RESULTS.successful
    return jnp.where(target > 0, jnp.abs(sol.value), 0.0), ok | (target <= 0)


def solve_path(material: QuasiStaticMaterial, load_at, control: str, values):
    """Equilibria along a path of forces or load-point deflections (signed; odd symmetry).

    Returns (force, deflection, boundary, rippled_arclength, converged), each shaped like ``values``.
    """
    bending = material.bending
    stiffness_guess = 3.0 * bending.branch_moment(1.0) / load_at**3  # 3B/ℓ³, nN/nm

    def step(carry, value):
        # the phase state: the rippled arc length [0, S] from the clamp (a material interval)
        arclength_old, boundary_old, previous_value, previous_force = carry
        sign_flip = value * previous_value < 0
        arclength_old = jnp.where(sign_flip, 0.0, arclength_old)
        boundary_old = jnp.where(sign_flip, 0.0, boundary_old)
        if control == "force":
            magnitude, converged = jnp.abs(value), jnp.array(True)
        else:
            guess = jnp.where(previous_force > 0, previous_force, stiffness_guess * jnp.abs(value))
            magnitude, converged = force_for_deflection(
                material, load_at, jnp.abs(value), arclength_old, boundary_old, guess
            )
        boundary = boundary_update(material, load_at, magnitude, arclength_old, boundary_old)
        y = deflection(material, load_at, magnitude, boundary, load_at)
        rip = rippled_arclength(material, load_at, magnitude, boundary)
        sign = jnp.where(value < 0, -1.0, 1.0)
        out = (sign * magnitude, sign * y, boundary, rip, converged)
        return (rip, boundary, value, magnitude), out

    init = (jnp.zeros(()), jnp.zeros(()), jnp.zeros(()), jnp.zeros(()))
    _, out = jax.lax.scan(step, init, jnp.asarray(values, dtype=float))
    return out


def shape(material, load_at, length, force, boundary, nodes: int = 101):
    """Centreline (x, y, rippled) of the cantilever at one equilibrium; x from 0 to ``length``."""
    x = jnp.linspace(0.0, length, nodes)
    magnitude = jnp.abs(force)
    y = jax.vmap(lambda xi: deflection(material, load_at, magnitude, boundary, xi))(x)
    return x, jnp.sign(force) * y, x < boundary
