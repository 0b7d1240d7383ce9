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

import math

import equinox as eqx
import jax
import jax.flatten_util
import jax.numpy as jnp

from .._custom_types import Scalar, ScalarLike
from .._errors import DynelasticaError, _concrete
from .._jax import compiled
from .._material import QuasiStaticMaterial
from ._tip_load_ode import (
    _FAST,
    _SIGMA_ZERO,
    MAX_STEPS,
    _evaluate,
    _extrapolate,
    _integrate,
    _Law,
    _newton,
    _Problem,
    _problem,
    _start,
    _valid,
)
from .base import AbstractStaticProblem, PathSolution, Shapes
from .path import LoadPath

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


_solve_path_jit = compiled(solve_path)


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


@compiled
def _profiles_jit(law: _Law, length, angle, alpha, m0, sigma, steps, nodes: int):
    def one(a, m, s):
        return profile(law, length, angle, a, m, s, steps, nodes)

    return jax.vmap(one)(alpha, m0, sigma)
