"""The tip-loaded elastica as a shooting problem: the ODE of each phase segment, the residual of
the boundary conditions and the hysteron, and its Newton solve (the problem itself: tip_load.py)."""

from __future__ import annotations

import functools
from typing import ClassVar, NamedTuple

import diffrax
import equinox as eqx
import jax.numpy as jnp
import optimistix as optx

from .._bending.base import AbstractBendingLaw
from .._custom_types import Scalar
from .._material import QuasiStaticMaterial
from .._numerics.complementarity import fischer_burmeister

#: Non-dimensional moment used in place of an infinite threshold (harmonic law: never ripples).
_MOMENT_CAP = 1e6
#: Smoothing of the Fischer–Burmeister function; its error in σ is ~ε²/m ≈ 1e-24 (negligible).
_FB_EPS = 1e-12
# Newton converges quadratically from the extrapolated guess, so stopping when a step is below
# 1e-8 leaves an error ~1e-16.
_NEWTON = optx.Newton(rtol=1e-8, atol=1e-8)
_NEWTON_MAX_STEPS = 40
#: Largest `TipLoad.steps` (a bound for the integrator's while loop, not a cost).
MAX_STEPS = 4096
#: σ below this is reported as exactly 0 (the smoothed FB root of an all-smooth tube is ~1e-24).
_SIGMA_ZERO = 1e-14
# The integrator runs in ForwardMode (plain while loops): Newton needs forward-mode Jacobians only,
# and derivatives w.r.t. the tube parameters go through the custom JVP of `_equilibrium`
# (implicit function theorem), whose Jacobians are forward-mode too (see there).
_FAST = diffrax.ForwardMode()
_TSIT5 = diffrax.Tsit5.tableau  # Tsitouras' 5(4) coefficients; FSAL: last stage row = b


class _UnrolledTsit5(diffrax.AbstractSolver):
    """Fixed-step Tsit5 (5th order) with its stages unrolled at trace time.

    Same tableau and FSAL reuse as ``diffrax.Tsit5``, same results to round-off (checked in the
    tests); diffrax runs the seven stages in a while loop whose overhead (~0.8 µs per stage on
    CPU) is ~10x the cost of this small system's stages. Dense output (``SaveAt(ts=…)``) is the
    cubic Hermite interpolant.
    """

    term_structure: ClassVar = diffrax.AbstractTerm
    interpolation_cls: ClassVar = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        return 5

    def init(self, terms, t0, t1, y0, args):
        return terms.vf(t0, y0, args)  # f at the start of the first step (FSAL)

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        del made_jump  # constant steps, no jumps: the FSAL stage is always valid
        h = t1 - t0
        ks = [solver_state]
        for row, c in zip(_TSIT5.a_lower, _TSIT5.c, strict=True):
            y_stage = y0 + h * sum(float(a) * k for a, k in zip(row, ks, strict=False))
            ks.append(terms.vf(t0 + float(c) * h, y_stage, args))
        y1 = y_stage  # the last stage is evaluated at the new point (b = last row of a)
        dense_info = dict(y0=y0, y1=y1, k=jnp.stack([h * ks[0], h * ks[-1]]))
        return y1, None, dense_info, ks[-1], diffrax.RESULTS.successful

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)


_SOLVER = _UnrolledTsit5()


class _Problem(NamedTuple):
    """A positive-load cantilever in non-dimensional form (one tube, one load direction)."""

    length: Scalar  # L, nm
    angle: Scalar  # φ of the positive-load problem, rad
    direction: tuple[Scalar, Scalar] | None  # c of the constraint c·(x̃ − 1, ỹ) = δ; None: force
    m_retreat: Scalar  # M_retreat L/B (capped)
    m_advance: Scalar  # M_advance L/B (capped)


def _normalised_moment(moment, scale):
    """M/scale, with +inf mapped to the cap (double where keeps gradients finite)."""
    finite = jnp.isfinite(moment)
    return jnp.where(finite, jnp.where(finite, moment, 0.0) / scale, _MOMENT_CAP)


class _Law(eqx.Module):
    """What the solver reads of a :class:`QuasiStaticMaterial`: the branches and the switching
    moments (aJ). Dropping the kinetic law lets the energetic and frictional laws share one
    compilation (their thresholds are data, not structure)."""

    bending: AbstractBendingLaw
    retreat_moment: Scalar
    advance_moment: Scalar

    @classmethod
    def of(cls, material: QuasiStaticMaterial) -> _Law:
        return cls(material.bending, material.retreat_moment, material.advance_moment)


def _problem(material: QuasiStaticMaterial | _Law, length, angle, direction) -> _Problem:
    scale = material.bending.bending_stiffness / length
    return _Problem(
        length,
        angle,
        direction,
        _normalised_moment(material.retreat_moment, scale),
        _normalised_moment(material.advance_moment, scale),
    )


def _half(state, ell, alpha, angle, bending, length, rippled: bool):
    """d(θ, m, x̃, ỹ, v)/dτ of one segment of non-dimensional length ``ell`` (module docstring)."""
    theta, m = state[0], state[1]
    moment = m * bending.bending_stiffness / length
    if rippled:
        # κ_H ∝ |M|^{1/(a−1)}: its derivative w.r.t. a has a log|M| factor, NaN at M = 0 (an empty
        # rippled segment at zero load), so evaluate it away from 0.
        nonzero = moment != 0
        kappa = jnp.where(nonzero, bending.rippled_curvature(jnp.where(nonzero, moment, 1.0)), 0.0)
    else:
        kappa = bending.smooth_curvature(moment)
    # v integrates violations of θ ≤ φ and, on the rippled segment, of M ≥ 0: spurious (looped)
    # roots of the shooting residual have M < 0 inside the rippled segment, which no end-point
    # check sees. (Not on the smooth segment: M → 0 at the tip, where RK stage values may
    # undershoot slightly.)
    violation = jnp.maximum(theta - angle, 0.0)
    if rippled:
        violation = violation + jnp.maximum(-m, 0.0)
    return ell * jnp.stack(
        [length * kappa, -alpha * jnp.sin(angle - theta), jnp.cos(theta), jnp.sin(theta), violation]
    )


def _vector_field(t, state, args):
    """Both segments side by side on τ ∈ [0, 1]: state[:5] rippled on [0, σ], state[5:] smooth."""
    del t
    sigma, alpha, angle, bending, length = args
    common = (alpha, angle, bending, length)
    return jnp.concatenate(
        [_half(state[:5], sigma, *common, True), _half(state[5:], 1.0 - sigma, *common, False)]
    )


_TERM = diffrax.ODETerm(_vector_field)


def _integrate(state0, sigma, alpha, problem: _Problem, bending, steps, adjoint, ts=None):
    """Integrate both segments over τ ∈ [0, 1] with ``steps`` Tsit5 steps; state at 1 (or ``ts``).

    ``steps`` may be traced (a float array): the forward-mode while loop runs that many steps,
    so one compilation serves every resolution (`TipLoad` passes it so).
    """
    saveat = diffrax.SaveAt(t1=True) if ts is None else diffrax.SaveAt(ts=ts)
    sol = diffrax.diffeqsolve(
        _TERM,
        _SOLVER,
        0.0,
        1.0,
        1.0 / steps,
        state0,
        args=(sigma, alpha, problem.angle, bending, problem.length),
        stepsize_controller=diffrax.ConstantStepSize(),
        saveat=saveat,
        adjoint=adjoint,
        max_steps=steps if isinstance(steps, int) else MAX_STEPS,
        throw=False,  # exactly `steps` steps; the error check would cost a host callback
    )
    return sol.ys[-1] if ts is None else sol.ys


def _start(unknowns):
    """Initial states of both segments: (θ, m, x̃, ỹ, v) = (0, m(0), 0, 0, 0) at the clamp and
    (θ_b, m_b, 0, 0, 0) at the boundary (positions of the smooth segment relative to it)."""
    m0, theta_b, m_b = unknowns[0], unknowns[2], unknowns[3]
    zero = jnp.zeros_like(m0)
    return jnp.stack([zero, m0, zero, zero, zero, theta_b, m_b, zero, zero, zero])


def _shoot(unknowns, load, problem: _Problem, bending, steps, adjoint):
    """End states of both segments and α for the unknowns (m(0), σ, θ_b, m_b[, α])."""
    alpha = load if problem.direction is None else unknowns[4]
    end = _integrate(_start(unknowns), unknowns[1], alpha, problem, bending, steps, adjoint)
    return end, alpha


def _evaluate(unknowns, params, steps, adjoint):
    """(residual, outputs) of one shot.

    Residual: continuity of θ and M at s_b, M(L) = 0, the hysteron condition on m_b = M(s_b)L/B
    (module docstring)[, the displacement constraint]. Outputs: (α, θ(L), m(L), x̃(L), ỹ(L),
    violation integral).
    """
    load, sigma_old, problem, bending = params
    end, alpha = _shoot(unknowns, load, problem, bending, steps, adjoint)
    sigma, theta_b, m_b = unknowns[1], unknowns[2], unknowns[3]
    stay = jnp.clip(sigma - sigma_old, problem.m_retreat - m_b, problem.m_advance - m_b)
    x_tip, y_tip = end[2] + end[7], end[3] + end[8]
    residuals = [end[0] - theta_b, end[1] - m_b, end[6], fischer_burmeister(sigma, stay, _FB_EPS)]
    if problem.direction is not None:
        cx, cy = problem.direction
        residuals.append(cx * (x_tip - 1.0) + cy * y_tip - load)
    outputs = jnp.stack([alpha, end[5], end[6], x_tip, y_tip, end[4] + end[9]])
    return jnp.stack(residuals), outputs


def _residual(unknowns, params, steps, adjoint):
    return _evaluate(unknowns, params, steps, adjoint)[0]


def _linear_guess(load, problem: _Problem):
    """Unknowns of the small-load (Euler–Bernoulli, all smooth) solution: m(0) = α sin φ and
    ỹ(L) = α sin φ/3, σ = θ_b = 0, m_b = m(0)."""
    sin = jnp.sin(problem.angle)
    zero = jnp.zeros_like(load)
    if problem.direction is None:
        return jnp.stack([load * sin, zero, zero, load * sin])
    alpha = 3.0 * load / (problem.direction[1] * sin)
    return jnp.stack([alpha * sin, zero, zero, alpha * sin, alpha])


def _newton(steps, guess, params):
    """Newton solve of the shooting residual from ``guess``: (unknowns, outputs, converged)."""
    residual = functools.partial(_residual, steps=steps, adjoint=_FAST)
    load, _, problem, _ = params
    # Keep iterates physical, 0 ≤ M(0) ≤ PL (|M(0)| is at most the force times the tube length),
    # 0 ≤ s_b ≤ L, P ≥ 0: without the box Newton can wander to spurious roots on coarse paths.
    big, one, pi = jnp.full((), _MOMENT_CAP), jnp.ones(()), jnp.full((), jnp.pi)
    if problem.direction is None:
        lower, upper = jnp.zeros(4), jnp.stack([load, one, pi, load])
    else:
        lower, upper = jnp.zeros(5), jnp.stack([big, one, pi, big, big])
    sol = optx.root_find(
        residual,
        _NEWTON,
        jnp.clip(guess, lower, upper),
        args=params,
        max_steps=_NEWTON_MAX_STEPS,
        throw=False,
        options=dict(lower=lower, upper=upper),
    )
    outputs = _evaluate(sol.value, params, steps, _FAST)[1]
    return sol.value, outputs, sol.result == optx.RESULTS.successful


def _extrapolate(x, xs, us, problem: _Problem):
    """Warm start at load x: Lagrange extrapolation through (xs[i], us[i]), i = 0 (latest), 1, 2,
    of lower degree where abscissae coincide, and the linear-theory increment from us[0] where all
    coincide (after a reset, or at the first point)."""
    x0, x1, x2 = xs
    u0, u1, u2 = us

    def safe(d):
        return jnp.where(d != 0, d, 1.0)

    quadratic = (x0 != x1) & (x1 != x2) & (x0 != x2)
    l0 = (x - x1) * (x - x2) / safe((x0 - x1) * (x0 - x2))
    l1 = (x - x0) * (x - x2) / safe((x1 - x0) * (x1 - x2))
    l2 = (x - x0) * (x - x1) / safe((x2 - x0) * (x2 - x1))
    quad = l0 * u0 + l1 * u1 + l2 * u2
    lin = u0 + (u0 - u1) * (x - x0) / safe(x0 - x1)
    increment = u0 + _linear_guess(x - x0, problem)
    guess = jnp.where(quadratic, quad, jnp.where(x0 != x1, lin, increment))
    return guess.at[1].set(jnp.clip(guess[1], 0.0, 0.99))


def _valid(unknowns, outputs, converged, problem: _Problem):
    """Newton converged to the branch assumed here: θ(L) < φ, so M decreases along s, M ≥ 0."""
    # Spurious roots of the shooting residual have M < 0 somewhere (looped shapes); the violation
    # integral ∫ (M⁻ + (θ − φ)⁺) ds catches them (round-off leaves it ~1e-16).
    ok = converged & jnp.all(jnp.isfinite(outputs)) & (outputs[1] < problem.angle)
    return ok & (outputs[5] < 1e-9) & (unknowns[1] < 1.0)
