"""The Newton iteration of one implicit-midpoint attempt: its residual, Jacobian, direction and line
search (implicit.py's module docstring has the scheme; implicit_sharp.py extends it)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .banded import FACTORISATIONS


class _Residual(eqx.Module):
    r: Array  # R(q1), nodal
    external: Array  # F_ext(t_mid, q_mid), free DOFs
    g: Array  # Gonzalez coefficient e/(ΔᵀMΔ), 1/ps² (0 for the plain midpoint rule)
    u: Array  # h MΔ, nodal
    v: Array  # ∂g/∂q1, nodal
    merit: Array  # ½|R|² with slope rows divided by the element length
    floor: Array  # roundoff level of ``merit``


class _Attempt(eqx.Module):
    """One attempt of size h from (q0, p0): the residual R(q1) (module docstring), its Jacobian, the
    Newton direction and the line search."""

    step: object  # the _Step of implicit.py: what the attempts of one step share
    q0: Array
    p0: Array
    phase0: object  # the phase of the step (a phase state, held fixed), or None
    h: Array
    t_mid: Array  # t0 + h/2
    c: Array  # 2/h + γ
    u0: Array  # U(q0, λ0)
    # the predictor's residual evaluated in the Newton loop, not before it (:func:`_newton`): a
    # residual dear to compile (implicit_sharp.py); the plain residual keeps it before the loop
    # (measured, scratch A/B of the 8-element cells step: a first version in the loop, its trial
    # behind a lax.cond, took 1.12× and 1.20× the step's run time)
    first_in_loop = False

    def evaluate(self, q1) -> _Residual:
        """R(q1) and the pieces of its Jacobian beyond J_mid (fixed DOFs: rows 0)."""
        system, layout, mass, phase0 = self.step.system, self.step.layout, self.step.mass, self.phase0
        q0, u0 = self.q0, self.u0
        energy_conserving = self.step.solver.energy_conserving

        def gonzalez(q1):
            # e = U(q1) − U(q0) + F_int(q_mid)·Δ, the midpoint rule's energy defect; g = e/(ΔᵀMΔ)
            q_mid, dq = 0.5 * (q0 + q1), q1 - q0
            internal = system.internal_force(q_mid, phase0)
            m_dq = layout.free(mass.matvec(layout.nodal(dq)))
            norm2 = m_dq @ dq
            g = (system.elastic_energy(q1, phase0) - u0 + internal @ dq) / jnp.where(norm2 > 0, norm2, 1.0)
            return jnp.where(norm2 > 0, g, 0.0) if energy_conserving else 0.0 * g, (internal, m_dq)

        if energy_conserving:
            (g, (internal, m_dq)), dg = jax.value_and_grad(gonzalez, has_aux=True)(q1)
        else:
            (g, (internal, m_dq)), dg = gonzalez(q1), jnp.zeros_like(q1)
        return _Residual(**self._momentum_residual(q1, internal, g, m_dq, dg))

    def _momentum_residual(self, q1, internal, g, m_dq, dg) -> dict:
        """The fields of :class:`_Residual` from the midpoint force, g, MΔ and ∂g/∂q1."""
        layout, h, c, row_weight = self.step.layout, self.h, self.c, self.step.weight
        external = self.step.system.external_force(self.t_mid, 0.5 * (self.q0 + q1))
        # F̄_int = F_int(q_mid) − g MΔ: Gonzalez's discrete gradient in the mass metric (F̄·Δ = U0 − U1)
        forces = 2.0 * self.p0 + h * (internal - g * m_dq + external)
        r = layout.nodal(c * m_dq - forces) * layout.mask
        floor = 64.0 * jnp.finfo(float).eps * jnp.max(jnp.abs(layout.nodal(forces) / row_weight))
        return dict(
            r=r,
            external=external,
            g=g,
            u=layout.nodal(h * m_dq) * layout.mask,
            v=layout.nodal(dg) * layout.mask,
            merit=0.5 * jnp.sum((r / row_weight) ** 2),
            floor=r.size * floor**2,
        )

    def factorise(self, q1, res: _Residual):
        system, layout, h = self.step.system, self.step.layout, self.h
        q_mid = 0.5 * (self.q0 + q1)
        # h g M inside the modulus (tangent)
        jacobian = layout.tangent(q_mid, self.c + h * res.g, h, self.phase0)
        if system.loads:  # static: a system without loads skips the 12 force evaluations
            jacobian = jacobian + (-0.5 * h) * layout.load_jacobian(system, self.t_mid, q_mid, res.external)
        return FACTORISATIONS[self.step.solver.linear_solver](layout.constrain(jacobian))

    def solve(self, predictor):
        """Newton's iteration from ``predictor`` (:func:`_newton`'s outputs) and the energy a phase
        boundary's move dissipated in it, aJ (0 here: a phase state is updated after the step)."""
        return _newton(self, self.start(predictor)), jnp.zeros(())

    # the unknown x of the Newton iteration: here q1 (free DOFs); _SharpAttempt adds z1
    def start(self, predictor):
        return predictor

    def split(self, x):
        """(q1, the phase after the step) from the unknown."""
        return x, self.phase0

    def advance(self, x, alpha, delta):
        return x + alpha * self.step.layout.free(delta)

    def size(self, delta):
        """The update's norm (nm: slopes × element length)."""
        return jnp.max(jnp.abs(delta * self.step.weight))

    def scale(self, x):
        """The displacement scale of the convergence test, max |q1 − q_rest| (same weights)."""
        return jnp.max(jnp.abs(self.step.layout.nodal(x - self.step.rest) * self.step.weight))

    def direction(self, factors, res: _Residual):
        # J = J_mid + h g M + u vᵀ (u = h MΔ, v = ∂g/∂q1): the rank-one part by Sherman–Morrison
        y = factors.solve(res.r)
        if self.step.solver.energy_conserving:
            z = factors.solve(res.u)
            denominator = 1.0 + jnp.sum(res.v * z)
            y = y - z * jnp.where(jnp.abs(denominator) > 1e-12, jnp.sum(res.v * y) / denominator, 0.0)
        return -y

    def line_search(self, q1, delta, res: _Residual, initial=False, evaluate=None):
        # Armijo backtracking on ½|R|² (slope rows in nN): stops the overshoot when Gauss points
        # cross a kink of the relaxed law (measured: full Newton steps diverge on the Maxwell
        # plateau, where w'' = 0, in the quasi-static test). The accepted trial's residual is the
        # next iteration's, so a full step costs one evaluation: (α, the new unknown, its residual).
        # ``initial``: no residual yet, ``delta`` 0: one trial, the zero update of ``q1`` (:func:`_newton`).
        evaluate = self.evaluate if evaluate is None else evaluate

        def shrink(state):
            alpha = 0.5 * state[0]
            x = self.advance(q1, alpha, delta)
            return alpha, x, evaluate(x)

        def too_long(state):
            alpha, _, trial = state
            decrease = trial.merit <= (1.0 - 2e-4 * alpha) * res.merit + trial.floor
            return (alpha > 1.0) | (jnp.logical_not(initial) & (alpha > 1e-3) & ~decrease)

        return jax.lax.while_loop(too_long, shrink, (jnp.array(2.0), q1, _no_residual(res)))


def _zeros(shapes):
    """Zero arrays of the shapes and dtypes of ``shapes`` (arrays or ``jax.eval_shape``'s structs)."""
    return jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), shapes)


def _no_residual(shapes):
    """A residual of ``shapes`` that stands for none yet: zeros, an infinite merit."""
    return eqx.tree_at(lambda r: r.merit, _zeros(shapes), jnp.array(jnp.inf, shapes.merit.dtype))


def _when(flag, then, otherwise, *args):
    """``then(*args)`` where ``flag`` is True, else ``otherwise(*args)``: a Python bool at trace
    time picks one (no cond in the graph), a traced one a ``lax.cond``."""
    if flag is True:
        return then(*args)
    return jax.lax.cond(flag, then, otherwise, *args)


def traced_once(fun, *example):
    """``fun`` traced once, at the shapes of ``example``: a function of the same arguments that
    replays its jaxpr (``jax.closure_convert``; the values it closes over ride along). Each further
    call, and ``jax.eval_shape`` of it, rebinds the traced operations instead of tracing ``fun``
    again through its derivatives: the sharp step's residual, factorisation and direction are
    each used twice (a shape and the loop's body). Measured (scratch, ``jit(...).lower()`` of
    200 implicit steps, cache off, bitwise the same runs): the frictional sharp step 15–23 → 9–17 s
    on 3 and 8 elements; under ``simulate`` its trace was ~20 s both ways (docs/benchmarks.md,
    "Newton's pieces traced once")."""
    converted, consts = jax.closure_convert(lambda *args: fun(*args), *example)
    return lambda *args: converted(*args, *consts)


def _newton(attempt: _Attempt, predictor):
    """Newton's iteration on R(q1) = 0 from ``predictor``, each update shortened by the line search:
    (q1, its residual, iterations, converged, diverged).

    With the attempt's ``first_in_loop`` the predictor's residual is the loop's first pass, the line
    search's one trial of a zero update (no factorisation, no direction), so that the residual's code
    is in the graph once, not twice; else it is evaluated before the loop. The residual, the
    factorisation and the direction are each traced once (:func:`traced_once`), for their shapes and
    the loop alike."""
    solver, folded = attempt.step.solver, attempt.first_in_loop
    offset = 1 if folded else 0  # passes before the first Newton iteration

    evaluate = traced_once(attempt.evaluate, predictor)
    first = _no_residual(jax.eval_shape(evaluate, predictor)) if folded else evaluate(predictor)
    factorise_once = traced_once(attempt.factorise, predictor, first)

    def factorise(q1, res, factors):  # a function, not the bound method: lax.cond hashes its branches
        return factorise_once(q1, res)

    def keep(q1, res, factors):
        return factors

    # The first iteration factorises (stale = True): one copy of the Jacobian code in the graph.
    factors = _zeros(jax.eval_shape(factorise, predictor, first, None))
    direction = traced_once(attempt.direction, factors, first)

    def none(factors, res):
        return _zeros(directions)

    def body(carry):
        q1, res, k, previous, _, _, factors, stale = carry
        started = (k > 0) if folded else True
        # exact_newton: J at every iteration; else the step's J reused while Newton contracts fast
        refresh = started if solver.exact_newton else started & stale
        factors = _when(refresh, factorise, keep, q1, res, factors)
        delta = _when(started, direction, none, factors, res)
        alpha, q1, res = attempt.line_search(
            q1, delta, res, initial=jnp.logical_not(started), evaluate=evaluate
        )
        norm = alpha * attempt.size(delta)
        tol = solver.rtol * attempt.scale(q1) + solver.atol
        rate = norm / previous
        full = (alpha == 1.0) & (k > offset) & (rate < 1.0)
        small = started & ((norm <= tol) | (full & (rate / (1.0 - rate) * norm <= tol)))
        stale = (alpha < 1.0) | (rate > solver.refresh_rate)
        bad = ~jnp.isfinite(norm)
        if folded:  # the first pass: no update yet, the first iteration factorises
            stale, bad, norm = stale | ~started, bad & started, jnp.where(started, norm, jnp.inf)
        return q1, res, k + 1, norm, small, bad, factors, stale

    def cond(carry):
        _, _, k, _, small, bad, *_ = carry
        return (k < solver.max_iterations + offset) & ~small & ~bad

    directions = jax.eval_shape(direction, factors, first) if folded else None
    false = jnp.array(False)
    init = (predictor, first, jnp.array(0), jnp.array(jnp.inf), false, false, factors, jnp.array(True))
    q1, res, count, _, converged, bad, _, _ = jax.lax.while_loop(cond, body, init)
    return q1, res, count - offset, converged, bad
