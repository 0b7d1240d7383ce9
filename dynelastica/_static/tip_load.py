"""Cantilever with a dead load of fixed direction at its moving tip (docs/model.md §5, Mattiasson 1981).

Clamped at s = 0 along +x. The tip force P (nN) keeps the direction φ (``load_angle``) from +x, so
P = P (cos φ, sin φ) and the bending moment satisfies

    θ' = κ(M),  M' = −P sin(φ − θ),  x' = cos θ,  y' = sin θ,   θ(0) = 0, M(L) = 0, x(0) = y(0) = 0

(the elastica of eqs. (S4)–(S5) with a moving-tip, non-follower load). For these loads M ≥ 0 and
decreases along s, so the rippled region is one interval [0, s_b] from the clamp and the phase
state is the single number s_b. The problem is solved by shooting, in non-dimensional variables
s̃ = s/L, m = ML/B, α = PL²/B, x̃ = x/L: the unknowns (m(0), σ = s_b/L) [and α under deflection
control] are found by ``optimistix.root_find`` with Newton; each residual integrates the rippled
segment [0, σ] and the smooth segment [σ, 1] with fixed-step Tsit5 (diffrax) on τ ∈ [0, 1]
(s̃ = στ, then s̃ = σ + (1 − σ)τ), so σ is a smooth unknown and the 5th-order accuracy of the
scheme is kept across the curvature jump at the boundary.

The boundary condition is the quasi-static hysteron of §4: with g = m(σ) and thresholds
m_adv ≥ m_ret (advance/retreat moments, M_0 and M_0 for the energetic law, M_M and M_m for the
frictional law) the new boundary is clip(σ_old, σ_adv, σ_ret), which is the root of

    FB(σ, clip(σ − σ_old, m_ret − g, m_adv − g)) = 0,     FB(a, b) = a + b − √(a² + b² + ε²),

(Fischer–Burmeister: σ ≥ 0, the clip ≥ 0, one of them 0). The clip is 0 either when the boundary
stays (σ = σ_old, m_ret ≤ g ≤ m_adv), advances (σ > σ_old, g = m_adv) or retreats (σ < σ_old,
g = m_ret); σ = 0 requires g ≤ m_ret (or ≤ m_adv from an all-smooth state). One Newton solve per
path point therefore serves every law; with m_adv = m_ret it is the energetic condition.
"""

from __future__ import annotations

import functools
import math
from typing import ClassVar, NamedTuple

import diffrax
import equinox as eqx
import jax
import jax.flatten_util
import jax.numpy as jnp
import optimistix as optx

from .._bending.base import AbstractBendingLaw
from .._custom_types import Scalar, ScalarLike
from .._errors import DynelasticaError, _concrete
from .._material import QuasiStaticMaterial
from .base import AbstractStaticProblem, PathSolution, Shapes
from .path import LoadPath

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


def _fischer_burmeister(a, b):
    """a + b − √(a² + b² + ε²), as (2ab − ε²)/(a + b + √…) where a + b > 0 (no cancellation)."""
    root = jnp.sqrt(a * a + b * b + _FB_EPS**2)
    total = a + b
    positive = total > 0
    return jnp.where(
        positive, (2 * a * b - _FB_EPS**2) / jnp.where(positive, total + root, 1.0), total - root
    )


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
    residuals = [end[0] - theta_b, end[1] - m_b, end[6], _fischer_burmeister(sigma, stay)]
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


_MAX_ATTEMPTS = 40


@jax.custom_jvp
def _equilibrium(history, params):
    """Equilibrium at the load of ``params`` = (load, σ_old, problem, bending).

    ``history`` = (xs, us, steps): the loads and unknowns of the last three solved points (latest
    first) and the resolution; data without derivatives (steps may be traced, which rules out
    ``nondiff_argnums``).
    The first attempt is a full step from the extrapolated guess, which is all that a well
    sampled path needs. If it fails (coarse paths), the load step from xs[0] is halved until
    Newton converges and doubled after each success (adaptive continuation). The intermediate
    loads lie on one monotone piece of the path, so the hysteron result is unchanged (the play
    operator is rate independent) and the final root also solves the residual with the σ_old of
    ``params``, which is what the implicit-function JVP below uses.
    Returns (unknowns, outputs (see `_evaluate`), valid as 0./1.).
    """
    xs, us, steps = history
    x_target, sigma_old, problem, bending = params
    x_start = xs[0]

    def cond(c):
        lam, dlam, _, _, _, attempts, _ = c
        return (lam < 1.0) & (dlam > 1e-6) & (attempts < _MAX_ATTEMPTS)

    def body(c):
        lam, dlam, xs, us, sigma, attempts, _ = c
        lam_try = jnp.minimum(lam + dlam, 1.0)
        x_try = x_start + lam_try * (x_target - x_start)
        guess = _extrapolate(x_try, xs, us, problem)
        u, outputs, converged = _newton(steps, guess, (x_try, sigma, problem, bending))
        ok = _valid(u, outputs, converged, problem)

        def push(new, old):
            return tuple(jnp.where(ok, a, b) for a, b in zip((new, *old[:2]), old, strict=True))

        return (
            jnp.where(ok, lam_try, lam),
            jnp.where(ok, 2.0 * dlam, 0.5 * dlam),
            push(x_try, xs),
            push(u, us),
            jnp.where(ok, u[1], sigma),
            attempts + 1,
            jnp.where(ok, outputs, c[-1]),
        )

    init = (
        jnp.zeros(()),
        jnp.ones(()),
        xs,
        us,
        sigma_old,
        jnp.zeros((), int),
        jnp.full(us[0].shape[:-1] + (6,), jnp.nan),
    )
    lam, _, _, us, _, _, outputs = jax.lax.while_loop(cond, body, init)
    reached = lam >= 1.0
    return us[0], outputs, reached.astype(outputs.dtype)


@_equilibrium.defjvp
def _equilibrium_jvp(primals, tangents):
    # Implicit function theorem: J du = −∂r/∂p dp at the root, then d(outputs) by the chain rule.
    # The history only seeds the search, so its tangent is dropped.
    history, params = primals
    _, t_params = tangents
    unknowns, outputs, valid = _equilibrium(history, params)
    steps = history[2]
    # All Jacobians are primal quantities, computed in (fast) forward mode through the integrator;
    # the tangent map is then plain linear algebra, which reverse mode can transpose (the
    # integrator's while loops never have to be).
    flat, unravel = jax.flatten_util.ravel_pytree(params)
    t_flat, _ = jax.flatten_util.ravel_pytree(t_params)

    def evaluate(u, p):
        return _evaluate(u, unravel(p), steps, _FAST)

    (jr_u, jr_p), (jo_u, jo_p) = jax.jacfwd(evaluate, argnums=(0, 1))(unknowns, flat)
    t_unknowns = -jnp.linalg.solve(jr_u, jr_p @ t_flat)
    t_outputs = jo_p @ t_flat + jo_u @ t_unknowns
    return (unknowns, outputs, valid), (t_unknowns, t_outputs, jnp.zeros_like(valid))


def solve_path(material: QuasiStaticMaterial | _Law, length, angle, loads, direction, steps):
    """Scan the quasi-static equilibria along ``loads`` (non-dimensional α or δ, signed).

    ``direction`` None: ``loads`` are α = PL²/B; otherwise δ = c·(x̃ − 1, ỹ) with c = ``direction``.
    A negative load is the mirror image (y, θ, M → −) of the positive load with φ → π − φ; the
    rippled region is reset to 0 whenever the load reaches or crosses 0 (the other sign ripples
    the other side of the tube). Returns a dict of per-point arrays: signed α, tip (θ, m, x̃, ỹ)
    with θ, m, ỹ signed, m(0) signed, σ, converged (NaN where no solution was found).
    """
    n_unknowns = 4 if direction is None else 5
    zeros, zero = jnp.zeros(n_unknowns), jnp.zeros(())

    def step(carry, load):
        us, xs, sigma_old, sign_prev = carry
        sign = jnp.sign(load)
        reset = (sign != sign_prev) | (sign == 0)
        negative = sign < 0
        magnitude = jnp.abs(load)
        # Mirror image y → −y: the force direction φ becomes π − φ and the constraint
        # c·(x̃ − 1, ỹ) = δ < 0 becomes (−c_x, c_y)·(x̃ − 1, ỹ) = |δ|.
        mirrored = (
            None if direction is None else (jnp.where(negative, -1.0, 1.0) * direction[0], direction[1])
        )
        problem = _problem(material, length, jnp.where(negative, jnp.pi - angle, angle), mirrored)
        # After a reset the history restarts from the unloaded, all-smooth state.
        us = tuple(jnp.where(reset, zeros, u) for u in us)
        xs = tuple(jnp.where(reset, zero, x) for x in xs)
        sigma_old = jnp.where(reset, 0.0, sigma_old)
        history = jax.lax.stop_gradient((xs, us, steps))
        u, outputs, valid = _equilibrium(history, (magnitude, sigma_old, problem, material.bending))
        good = valid > 0
        flip = jnp.where(negative, -1.0, 1.0)
        nan = jnp.where(good, 1.0, jnp.nan)
        tip = outputs[1:5] * jnp.stack([flip, flip, 1.0, flip]) * nan
        sigma = jnp.where(u[1] > _SIGMA_ZERO, u[1], 0.0)
        out = dict(
            alpha=flip * outputs[0] * nan, tip=tip, m0=flip * u[0] * nan, sigma=sigma * nan, converged=good
        )
        return ((u, us[0], us[1]), (magnitude, xs[0], xs[1]), u[1], sign), out

    carry = ((zeros, zeros, zeros), (zero, zero, zero), zero, zero)
    _, out = jax.lax.scan(step, carry, loads)
    return out


_solve_path_jit = eqx.filter_jit(solve_path)


def profile(material, length, angle, alpha, m0, sigma, steps, nodes: int):
    """Centreline (x, y, rippled) at ``nodes`` equally spaced arc lengths of a solved point (nm).

    Takes the signed α, m(0) and σ of :func:`solve_path`; re-integrates the rippled segment (its
    end gives θ_b, m_b), then the smooth one, and reads them at the nodes through Tsit5's dense
    output.
    """
    sign = jnp.where(alpha < 0, -1.0, 1.0)
    problem = _Problem(length, jnp.where(alpha < 0, jnp.pi - angle, angle), None, jnp.inf, jnp.inf)
    s = jnp.linspace(0.0, 1.0, nodes)
    safe_sigma = jnp.where(sigma > 0, sigma, 1.0)
    ts1 = jnp.where(sigma > 0, jnp.clip(s / safe_sigma, 0.0, 1.0), 1.0)
    ts2 = jnp.clip((s - sigma) / (1.0 - sigma), 0.0, 1.0)
    a, bending = jnp.abs(alpha), material.bending
    zero = jnp.zeros(())
    first = _integrate(
        _start(jnp.stack([jnp.abs(m0), sigma, zero, zero])), sigma, a, problem, bending, steps, _FAST, ts=ts1
    )
    boundary = first[-1]
    second = _integrate(
        _start(jnp.stack([zero, sigma, boundary[0], boundary[1]])),
        sigma,
        a,
        problem,
        bending,
        steps,
        _FAST,
        ts=ts2,
    )
    rippled = s < sigma
    x = jnp.where(rippled, first[:, 2], boundary[2] + second[:, 7])
    y = jnp.where(rippled, first[:, 3], boundary[3] + second[:, 8])
    return x * length, sign * y * length, rippled


_CONTROLS = ("force", "deflection")


class TipLoad(AbstractStaticProblem):
    """Cantilever clamped at s = 0 along +x with a dead tip load of fixed direction (module docstring).

    Attributes:
        length: L, nm.
        load_angle: φ, degrees from the clamp axis +x to the force, in (0, 180); 90 is the
            perpendicular load of Mattiasson 1981 (docs/model.md §5).
        steps: Tsit5 steps per phase segment (the rippled one [0, s_b] and the smooth one
            [s_b, L]); the global error falls like steps⁻⁵.

    Paths prescribe the tip force P (``force``, nN, signed along the fixed direction) or the
    transverse tip deflection y(L) (``deflection``, nm). Extras: ``tip_shortening`` L − x(L) (nm),
    ``tip_rotation`` θ(L) (rad), ``boundary_arclength`` s_b (nm), ``clamp_moment`` M(0) (aJ),
    ``converged``. Points where Newton did not converge are NaN.
    """

    scene_name = "tip-load"
    geometry_keys = ("length", "load_angle")
    required_keys = ("length",)
    path_controls = _CONTROLS

    length: Scalar
    load_angle: Scalar
    steps: int = eqx.field(static=True)

    def __init__(self, length: ScalarLike, load_angle: ScalarLike = 90.0, steps: int = 16):
        self.length = jnp.asarray(length, dtype=float)
        self.load_angle = jnp.asarray(load_angle, dtype=float)
        self.steps = steps

    def __check_init__(self):
        v = _concrete(self.length) if self.length.ndim == 0 else None
        if v is not None and not (math.isfinite(v) and v > 0):
            raise DynelasticaError(f"geometry.length must be a finite number > 0 nm; got {v!r}")
        v = _concrete(self.load_angle) if self.load_angle.ndim == 0 else None
        if v is not None and not (math.isfinite(v) and 0.0 < v < 180.0):
            raise DynelasticaError(
                f"geometry.load_angle must lie in the open interval (0, 180) degrees; got {v!r}"
            )
        st = self.steps
        if isinstance(st, bool) or not isinstance(st, int) or not 1 <= st <= MAX_STEPS:
            raise DynelasticaError(f"geometry.steps must be an integer in [1, {MAX_STEPS}]; got {st!r}")

    @property
    def _angle(self):
        return jnp.deg2rad(self.load_angle)

    def solve(self, material: QuasiStaticMaterial, path: LoadPath) -> PathSolution:
        if path.control not in _CONTROLS:
            raise DynelasticaError(
                f"path: a tip-load path must prescribe {' or '.join(_CONTROLS)}; got path.{path.control}"
            )
        L = self.length
        force_scale = material.bending.bending_stiffness / L**2  # nN per unit α
        if path.control == "force":
            loads, direction = path.values / force_scale, None
        else:
            loads, direction = path.values / L, (jnp.zeros(()), jnp.ones(()))
        # steps travels as data: every resolution shares one compilation
        out = _solve_path_jit(
            _Law.of(material), L, self._angle, loads, direction, jnp.asarray(self.steps, dtype=float)
        )
        tip = out["tip"]
        ripples = jnp.isfinite(material.advance_moment)
        sigma = jnp.where(ripples, out["sigma"], 0.0 * out["sigma"])
        return PathSolution(
            force=out["alpha"] * force_scale,
            deflection=tip[:, 3] * L,
            rippled_length=sigma * L,
            extras={
                "tip_shortening": (1.0 - tip[:, 2]) * L,
                "tip_rotation": tip[:, 0],
                "boundary_arclength": sigma * L,
                "clamp_moment": out["m0"] * force_scale * L,
                "converged": out["converged"],
            },
            units={
                "tip_shortening": "nm",
                "tip_rotation": "rad",
                "boundary_arclength": "nm",
                "clamp_moment": "aJ",
                "converged": "-",
            },
        )

    def shapes(
        self, material: QuasiStaticMaterial, path: LoadPath, solution: PathSolution, indices, nodes: int = 101
    ) -> Shapes:
        """Centrelines at ``indices`` (re-integrated from the stored P, M(0), s_b), nm."""
        indices = jnp.asarray(indices)
        L = self.length
        force_scale = material.bending.bending_stiffness / L**2
        alpha = solution.force[indices] / force_scale
        m0 = solution.extras["clamp_moment"][indices] / (force_scale * L)
        sigma = solution.extras["boundary_arclength"][indices] / L

        x, y, rippled = _profiles_jit(
            _Law.of(material), L, self._angle, alpha, m0, sigma, jnp.asarray(self.steps, dtype=float), nodes
        )
        return Shapes(path_index=indices, x=x, y=y, rippled=rippled)


@eqx.filter_jit
def _profiles_jit(law: _Law, length, angle, alpha, m0, sigma, steps, nodes: int):
    def one(a, m, s):
        return profile(law, length, angle, a, m, s, steps, nodes)

    return jax.vmap(one)(alpha, m0, sigma)
