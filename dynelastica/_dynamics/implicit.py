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

from .._beam.sharp import SharpBoundary
from .banded import BlockTridiagonal
from .implicit_sharp import _SharpAttempt
from .layout import NodalLayout
from .newton import _Attempt
from .system import AbstractMechanicalSolver, MechanicalSystem, State, system_of, traced_once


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
        )
        h_full = t1 - t0
        q1, p1, phase, work, damped, moved, ok, bad, count = _substeps(
            step, y0.q, y0.p, y0.phase, v_before, t0, h_full
        )
        dq = q1 - y0.q
        # exact: U(q1, λ0) − U(q1, λ1); a sharp boundary's z1 = 2 z_mid − z0 came from the Newton
        # iteration, its least energy at q1 and its moves across nodes come here
        phase1, released = system.update_phase(q1, phase, h_full)
        y1 = State(
            q=q1,
            p=p1,
            work=y0.work + work,
            dissipated=y0.dissipated + damped,
            phase=phase1,
            phase_dissipated=None if y0.phase is None else y0.phase_dissipated + released + moved,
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

    def attempt(self, q0, p0, phase0, v_before, t0, h):
        """One implicit-midpoint step of size h from (q0, p0) at the phase ``phase0`` (a phase state
        is held fixed through the mechanical step and updated after it; a sharp boundary's z is an
        unknown of the step): (q1, p1, phase1, work, damping, the energy a sharp boundary's move
        dissipated, converged, diverged, Newton iterations)."""
        t_mid, c = t0 + 0.5 * h, 2.0 / h + self.system.damping
        u0 = self.system.elastic_energy(q0, phase0)
        kind = _SharpAttempt if isinstance(phase0, SharpBoundary) else _Attempt
        attempt = kind(step=self, q0=q0, p0=p0, phase0=phase0, h=h, t_mid=t_mid, c=c, u0=u0)
        # Predictor q0 + Δ of the step before last: the undamped stiff (axial) modes, at ω h ≫ 1, turn
        # by nearly π a step, so their part of Δ alternates in sign and Δ_{n−2} predicts it, where
        # q0 + h M⁻¹p0 multiplied it by ~ω h (measured, energetic law 22.5 nm, L = 150 nm, 200
        # steps/period: 8.9 → 4.7 Newton iterations/step and no failed step in 10 periods).
        (x1, res, count, converged, bad), moved = attempt.solve(q0 + h * v_before)
        q1, phase1 = attempt.split(x1)
        dq = q1 - q0
        p_mid = self.layout.free(self.mass.matvec(self.layout.nodal(dq))) / h
        return (
            q1,
            2.0 * p_mid - p0,
            phase1,
            res.external @ dq,  # F_ext(t_mid, q_mid) of the last line search
            self.system.damping * (p_mid @ dq),
            moved,
            converged,
            bad,
            count,
        )


def _substeps(step: _Step, q0, p0, phase0, v_before, t0, h_full):
    """The step of size h_full from (q0, p0, phase0), retried as substeps where Newton fails: (q1, p1,
    phase1, work, damping, boundary dissipation, converged, diverged, Newton iterations of all
    attempts)."""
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
            q, p, phase, vb, work, damped, moved, ok, bad, count = state
            q1, p1, phase1, dw, dd, dm, c1, b1, n1 = step.attempt(q, p, phase, vb, t0 + i * h, h)
            good = c1 & ~b1 & ok
            return (
                jnp.where(good, q1, q),
                jnp.where(good, p1, p),
                jax.tree_util.tree_map(lambda new, old: jnp.where(good, new, old), phase1, phase),
                jnp.where(good, (q1 - q) / h, vb),
                work + jnp.where(good, dw, 0.0),
                damped + jnp.where(good, dd, 0.0),
                moved + jnp.where(good, dm, 0.0),
                good,
                bad | b1,
                count + n1,
            )

        start = (q0, p0, phase0, v_before, zero, zero, zero, jnp.array(True), jnp.array(False), carry[-1])
        out = jax.lax.fori_loop(0, n, sub, start)
        return (k + 1, *out)

    def again(carry):
        k, *_, ok, _, _ = carry
        return (k <= step.solver.substep_levels) & ~ok

    false = jnp.array(False)
    init = (jnp.array(0), q0, p0, phase0, v_before, zero, zero, zero, false, false, jnp.array(0))
    _, q1, p1, phase1, _, work, damped, moved, ok, bad, count = jax.lax.while_loop(again, level, init)
    return q1, p1, phase1, work, damped, moved, ok, bad, count
