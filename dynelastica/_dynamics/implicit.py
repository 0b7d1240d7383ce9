"""Implicit midpoint with an O(N) banded Newton solve, as a diffrax solver (docs/dynamics.md §4).

Why: explicit Verlet is stability-limited by the axial and high bending modes (ω_max/ω_1 ≈ 1e3–1e4),
so a slowly loaded (quasi-static) run costs ~1e3–1e4 steps per period of mode 1. An implicit,
A-stable scheme takes a step set by accuracy on the slow motion instead (~20–400 per period).

Why our own solver: diffrax's implicit solvers (Kvaerno*, ImplicitEuler) Newton-solve the first-order
system (q, p) with a dense Jacobian of the vector field, which is dense anyway because it contains M⁻¹;
measured 0.3 ms (20 elements) to 20 ms (160) per step (/work/shared/NOTES-numerics.md), O(N³). Here
the unknown is q1 alone, and its Jacobian (2/h + γ) M + (h/2) K is block tridiagonal in 4×4 node blocks
(M and K couple only the two nodes of an element), solved in O(N).

The scheme, one step of size h, F = F_int + F_ext, γ = damping (1/ps), unknowns q1:
    q1 − q0 = h M⁻¹ p_mid,   p1 − p0 = h F̄ − h γ p_mid,   p_mid = (p0 + p1)/2 = M (q1 − q0)/h
  ⇒ R(q1) = (2/h + γ) M (q1 − q0) − 2 p0 − h F̄ = 0,   p1 = 2 p_mid − p0,
with F̄ = F(q_mid, t0 + h/2) (implicit midpoint: symplectic for γ = 0, phase error
ω_h/ω − 1 = (2/(ωh)) arctan(ωh/2) − 1 ≈ −(ωh)²/12; Verlet's is +(ωh)²/24), or, by default, F_int
replaced by Gonzalez's discrete gradient F̄_int = F_int(q_mid) − e M Δ/(ΔᵀMΔ), e = U(q1) − U(q0) +
F_int(q_mid)·Δ, Δ = q1 − q0, so that F̄_int·Δ = U(q0) − U(q1) exactly (energy-conserving, second
order, identical to the midpoint rule when U is quadratic). Why the default: measured on the energetic
law past M_0 (L = 150 nm, 12 elements, 200 steps/period), the plain midpoint rule gained 3.4× (16 nm)
and 11× (22.5 nm) its energy in four periods — the nonlinear instability of the midpoint rule in stiff
elastodynamics (Simo & Tarnow 1992; axial modes at ω h ≈ 77); with the discrete gradient the energy
stayed within 2e-7. Trapezoidal/Newmark average acceleration shares the instability.
Energy audit: work += F_ext(q_mid)·Δ, dissipated += γ p_mid·Δ; with the discrete gradient
KE + U + D − W is then constant to the Newton tolerance (measured ≤ 2e-9 of the peak energy).
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .banded import FACTORISATIONS, BlockTridiagonal
from .layout import NodalLayout
from .system import AbstractMechanicalSolver, MechanicalSystem, State, system_of, traced_once


class _Residual(eqx.Module):
    r: Array  # R(q1), nodal
    external: Array  # F_ext(t_mid, q_mid), free DOFs
    g: Array  # Gonzalez coefficient e/(ΔᵀMΔ), 1/ps² (0 for the plain midpoint rule)
    u: Array  # h MΔ, nodal
    v: Array  # ∂g/∂q1, nodal
    merit: Array  # ½|R|² with slope rows divided by the element length
    floor: Array  # roundoff level of ``merit``


class ImplicitMidpoint(AbstractMechanicalSolver):
    """Implicit midpoint / discrete gradient for :class:`MechanicalTerm`, fixed steps (use
    ``ConstantStepSize``), order 2, A-stable: the step is set by the accuracy wanted on the slow modes,
    not by ω_max. Each step Newton-solves R(q1) = 0 (module docstring) with the block-tridiagonal
    J = Σ_e |(2/h + γ) M_e + (h/2) K_e(q_mid)| − (h/2) ∂F_ext/∂q (+ the discrete gradient's h g M and,
    by Sherman–Morrison, its rank-one term), an Armijo line search on |R|², O(N) per iteration.

    Attributes:
        rtol: Newton stops when the last update (positions in nm, slopes × element length) is at most
            ``rtol`` × the displacement scale max|q1 − q_rest| (same weights) + ``atol``, or when the
            contraction-rate estimate θ/(1 − θ)·|update| of the remaining error is.
        atol: absolute part of that test, nm.
        max_iterations: Newton iterations per step (per substep); beyond, the step fails with
            ``RESULTS.nonlinear_max_steps_reached`` (``nonlinear_divergence`` if non-finite), the run
            stops cleanly there and the state returned for it is the last converged one.
        exact_newton: rebuild J at every iteration (default: measured the more robust on the stiff
            penalty and plateau runs); else reuse it while Newton contracts faster than
            ``refresh_rate`` with full steps (dynamic scenes with a phase state do: there the energy
            at fixed λ has no plateau, and it was 1.3–1.7× faster with the same results).
        substep_levels: a step whose Newton iteration fails is retried as 4, 16, … substeps, up to
            4**substep_levels (default 2: 16); 0 stops the run at the first failed step.
        energy_conserving: Gonzalez's discrete gradient (default) instead of F_int(q_mid).
        linear_solver: ``"thomas"`` (block-Thomas ``lax.scan``, default: compiles ~2 s faster) or
            ``"cyclic"`` (block cyclic reduction, faster per step for N ≳ 32); both O(N).
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    max_iterations: int = eqx.field(static=True, default=30)
    exact_newton: bool = eqx.field(static=True, default=True)
    refresh_rate: float = 0.25
    substep_levels: int = eqx.field(static=True, default=2)
    energy_conserving: bool = eqx.field(static=True, default=True)
    linear_solver: str = eqx.field(static=True, default="thomas")

    def init(self, terms, t0, t1, y0: State, args):
        # Solver state: the mean velocities Δ/h (nm/ps) of the last two steps, for the predictor, and
        # the running count of Newton iterations (read it with ``SaveAt(solver_state=True)``); before
        # the first step both are M⁻¹p0. Once per run, so the system's dense M⁻¹ is fine here.
        v = system_of(terms).velocity(y0.p)
        return (v, v), jnp.array(0)

    @traced_once
    def step(self, terms, t0, t1, y0: State, args, solver_state, made_jump):
        system = system_of(terms)
        layout = NodalLayout(system.beam)
        ((v_last, v_before), iterations) = solver_state
        step = _Step(
            solver=self,
            system=system,
            layout=layout,
            mass=layout.mass(),
            weight=jnp.asarray(layout.weight)[None, :],
            rest=system.beam.rest(),
            phase0=y0.phase,
        )
        h_full = t1 - t0
        q1, p1, work, damped, ok, bad, count = _substeps(step, y0.q, y0.p, v_before, t0, h_full)
        dq = q1 - y0.q
        phase1, released = system.update_phase(q1, step.phase0, h_full)  # exact: U(q1, λ0) − U(q1, λ1)
        y1 = State(
            q=q1,
            p=p1,
            work=y0.work + work,
            dissipated=y0.dissipated + damped,
            phase=phase1,
            phase_dissipated=None if step.phase0 is None else y0.phase_dissipated + released,
        )
        result = diffrax.RESULTS.where(
            ok,
            diffrax.RESULTS.successful,
            diffrax.RESULTS.where(
                bad, diffrax.RESULTS.nonlinear_divergence, diffrax.RESULTS.nonlinear_max_steps_reached
            ),
        )
        y1 = jax.tree_util.tree_map(lambda new, old: jnp.where(ok, new, old), y1, y0)
        velocities = (jnp.where(ok, dq / h_full, v_last), jnp.where(ok, v_last, v_before))
        return y1, None, dict(y0=y0, y1=y1), (velocities, iterations + count), result


class _Step(eqx.Module):
    """What the attempts (the step and its substeps) of one :meth:`ImplicitMidpoint.step` share."""

    solver: ImplicitMidpoint
    system: MechanicalSystem
    layout: NodalLayout
    mass: BlockTridiagonal
    # (1, 1, h_e, h_e): the weights of update norms (nm) and of the residual rows
    weight: Array  # residual rows: nN on positions, aJ on slopes → divide slopes by h_e
    rest: Array
    phase0: Array | None  # held fixed through the mechanical step, updated after it

    def attempt(self, q0, p0, v_before, t0, h):
        """One implicit-midpoint step of size h from (q0, p0): (q1, p1, work, damping, converged,
        diverged, Newton iterations)."""
        t_mid, c = t0 + 0.5 * h, 2.0 / h + self.system.damping
        u0 = self.system.elastic_energy(q0, self.phase0)
        attempt = _Attempt(step=self, q0=q0, p0=p0, h=h, t_mid=t_mid, c=c, u0=u0)
        # Predictor q0 + Δ of the step before last: the undamped stiff (axial) modes, at ω h ≫ 1, turn
        # by nearly π a step, so their part of Δ alternates in sign and Δ_{n−2} predicts it, where
        # q0 + h M⁻¹p0 multiplied it by ~ω h (measured, energetic law 22.5 nm, L = 150 nm, 200
        # steps/period: 8.9 → 4.7 Newton iterations/step and no failed step in 10 periods).
        q1, res, count, converged, bad = _newton(attempt, q0 + h * v_before)
        dq = q1 - q0
        p_mid = self.layout.free(self.mass.matvec(self.layout.nodal(dq))) / h
        return (
            q1,
            2.0 * p_mid - p0,
            res.external @ dq,  # F_ext(t_mid, q_mid) of the last line search
            self.system.damping * (p_mid @ dq),
            converged,
            bad,
            count,
        )


class _Attempt(eqx.Module):
    """One attempt of size h from (q0, p0): the residual R(q1) (module docstring), its Jacobian, the
    Newton direction and the line search."""

    step: _Step
    q0: Array
    p0: Array
    h: Array
    t_mid: Array  # t0 + h/2
    c: Array  # 2/h + γ
    u0: Array  # U(q0, λ0)

    def evaluate(self, q1) -> _Residual:
        """R(q1) and the pieces of its Jacobian beyond J_mid (fixed DOFs: rows 0)."""
        system, layout, mass, phase0 = self.step.system, self.step.layout, self.step.mass, self.step.phase0
        q0, p0, h, c, u0, row_weight = self.q0, self.p0, self.h, self.c, self.u0, self.step.weight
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
        external = system.external_force(self.t_mid, 0.5 * (q0 + q1))
        # F̄_int = F_int(q_mid) − g MΔ: Gonzalez's discrete gradient in the mass metric (F̄·Δ = U0 − U1)
        forces = 2.0 * p0 + h * (internal - g * m_dq + external)
        r = layout.nodal(c * m_dq - forces) * layout.mask
        floor = 64.0 * jnp.finfo(float).eps * jnp.max(jnp.abs(layout.nodal(forces) / row_weight))
        return _Residual(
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
        jacobian = layout.tangent(q_mid, self.c + h * res.g, h, self.step.phase0)
        if system.loads:  # static: a system without loads skips the 12 force evaluations
            jacobian = jacobian + (-0.5 * h) * layout.load_jacobian(system, self.t_mid, q_mid, res.external)
        return FACTORISATIONS[self.step.solver.linear_solver](layout.constrain(jacobian))

    def direction(self, factors, res: _Residual):
        # J = J_mid + h g M + u vᵀ (u = h MΔ, v = ∂g/∂q1): the rank-one part by Sherman–Morrison
        y = factors.solve(res.r)
        if self.step.solver.energy_conserving:
            z = factors.solve(res.u)
            denominator = 1.0 + jnp.sum(res.v * z)
            y = y - z * jnp.where(jnp.abs(denominator) > 1e-12, jnp.sum(res.v * y) / denominator, 0.0)
        return -y

    def line_search(self, q1, delta, res: _Residual):
        # Armijo backtracking on ½|R|² (slope rows in nN): stops the overshoot when Gauss points
        # cross a kink of the relaxed law (measured: full Newton steps diverge on the Maxwell
        # plateau, where w'' = 0, in the quasi-static test). The accepted trial's residual is the
        # next iteration's, so a full step costs one evaluation.
        step = self.step.layout.free(delta)

        def shrink(state):
            alpha = 0.5 * state[0]
            return alpha, self.evaluate(q1 + alpha * step)

        def too_long(state):
            alpha, trial = state
            decrease = trial.merit <= (1.0 - 2e-4 * alpha) * res.merit + trial.floor
            return (alpha > 1.0) | ((alpha > 1e-3) & ~decrease)

        first = jax.tree_util.tree_map(jnp.zeros_like, res)
        first = eqx.tree_at(lambda x: x.merit, first, jnp.array(jnp.inf))
        return jax.lax.while_loop(too_long, shrink, (jnp.array(2.0), first))


def _newton(attempt: _Attempt, predictor):
    """Newton's iteration on R(q1) = 0 from ``predictor``, each update shortened by the line search:
    (q1, its residual, iterations, converged, diverged)."""
    step = attempt.step
    solver, layout, weight, rest = step.solver, step.layout, step.weight, step.rest

    def factorise(q1, res):  # a function, not the bound method: lax.cond hashes its branches
        return attempt.factorise(q1, res)

    def body(carry):
        q1, res, k, previous, _, _, factors, stale = carry
        if solver.exact_newton:
            factors = factorise(q1, res)
        else:  # reuse the step's Jacobian while Newton contracts fast with full steps
            factors = jax.lax.cond(stale, factorise, lambda *_: factors, q1, res)
        delta = attempt.direction(factors, res)
        alpha, res = attempt.line_search(q1, delta, res)
        q1 = q1 + alpha * layout.free(delta)
        norm = alpha * jnp.max(jnp.abs(delta * weight))
        tol = solver.rtol * jnp.max(jnp.abs(layout.nodal(q1 - rest) * weight)) + solver.atol
        rate = norm / previous
        full = (alpha == 1.0) & (k > 0) & (rate < 1.0)
        small = (norm <= tol) | (full & (rate / (1.0 - rate) * norm <= tol))
        stale = (alpha < 1.0) | (rate > solver.refresh_rate)
        return q1, res, k + 1, norm, small, ~jnp.isfinite(norm), factors, stale

    def cond(carry):
        _, _, k, _, small, bad, *_ = carry
        return (k < solver.max_iterations) & ~small & ~bad

    first = attempt.evaluate(predictor)
    # The first iteration factorises (stale = True): one copy of the Jacobian code in the graph.
    factors = jax.eval_shape(factorise, predictor, first)
    factors = jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), factors)
    false = jnp.array(False)
    init = (predictor, first, jnp.array(0), jnp.array(jnp.inf), false, false, factors, jnp.array(True))
    q1, res, count, _, converged, bad, _, _ = jax.lax.while_loop(cond, body, init)
    return q1, res, count, converged, bad


def _substeps(step: _Step, q0, p0, v_before, t0, h_full):
    """The step of size h_full from (q0, p0), retried as substeps where Newton fails: (q1, p1, work,
    damping, converged, diverged, Newton iterations of all attempts)."""
    # A step whose Newton iteration fails (or diverges) is retried as 4, then 16 substeps (one
    # compiled attempt, in loops; level 0 is the step itself). Why: with the energetic law Newton can cycle when a Gauss point sits at
    # an end of the Maxwell plateau, where w'' jumps (measured: the 24-element cantilever cycle,
    # 3.2e5 ps, stopped at t = 2.28e5 ps with max_iterations 30 or 100 and rtol 1e-8 or 1e-10).
    zero = jnp.zeros((), dtype=q0.dtype)

    def level(carry):
        k, *_ = carry
        n = 4**k
        h = h_full / n

        def sub(i, state):
            q, p, vb, work, damped, ok, bad, count = state
            q1, p1, dw, dd, c1, b1, n1 = step.attempt(q, p, vb, t0 + i * h, h)
            good = c1 & ~b1 & ok
            return (
                jnp.where(good, q1, q),
                jnp.where(good, p1, p),
                jnp.where(good, (q1 - q) / h, vb),
                work + jnp.where(good, dw, 0.0),
                damped + jnp.where(good, dd, 0.0),
                good,
                bad | b1,
                count + n1,
            )

        start = (q0, p0, v_before, zero, zero, jnp.array(True), jnp.array(False), carry[-1])
        out = jax.lax.fori_loop(0, n, sub, start)
        return (k + 1, *out)

    def again(carry):
        k, *_, ok, _, _ = carry
        return (k <= step.solver.substep_levels) & ~ok

    false = jnp.array(False)
    init = (jnp.array(0), q0, p0, v_before, zero, zero, false, false, jnp.array(0))
    _, q1, p1, _, work, damped, ok, bad, count = jax.lax.while_loop(again, level, init)
    return q1, p1, work, damped, ok, bad, count
