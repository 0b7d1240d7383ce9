"""Velocity Verlet with exact damping substeps, as a diffrax solver (docs/dynamics.md §4).

Why a solver of our own: diffrax's symplectic ``SemiImplicitEuler`` splits the state in two halves
whose vector fields see only the other half, which cannot carry q-dependent loads (a contact at a
fixed abscissa), velocity-proportional damping, or the work and dissipation integrals of the energy
audit. This is the standard kick–drift–kick scheme (second order, symplectic when γ = 0) plugged into
diffrax, which still runs the loop, saving, events and progress meter.

One step of size h (F = F_int + F_ext):
    p ← e^{−γh/2} p                        (dissipated += ΔKE)
    p ← p + h/2 F(t0, q0);  q ← q + h M⁻¹p;  p ← p + h/2 F(t1, q1)
    p ← e^{−γh/2} p                        (dissipated += ΔKE)
and the external work increment is h/2 (F_ext(t0, q0) + F_ext(t1, q1)) · M⁻¹p_half, the discrete
counterpart of ∫F_ext·q̇ dt that makes the discrete energy balance close to O(h²).

With a phase state, the whole kick–drift–kick sees λ0 and the phase is updated at q1 afterwards
(λ0 → λ1, the energy released U(q1, λ0) − U(q1, λ1) added to the boundary dissipation); the next
step's first kick needs F_int(q1, λ1), one more force evaluation per step. (Updating between the drift
and the second kick saves it, but the trapezoidal work of that step then mixes λ0 and λ1: measured
audit 1.1e-4 of the peak energy on a power-law cycle, against the O(h²) of the split scheme.)
"""

from __future__ import annotations

import diffrax
import jax.numpy as jnp

from .system import AbstractMechanicalSolver, State, system_of, traced_once


class VelocityVerlet(AbstractMechanicalSolver):
    """Kick–drift–kick Verlet for :class:`MechanicalTerm` (fixed steps: use ``ConstantStepSize``)."""

    def init(self, terms, t0, t1, y0, args):
        system = system_of(terms)
        return (system.internal_force(y0.q, y0.phase), system.external_force(t0, y0.q), system.velocity(y0.p))

    @traced_once
    def step(self, terms, t0, t1, y0: State, args, solver_state, made_jump):
        system = system_of(terms)
        internal0, external0, velocity0 = solver_state
        h = t1 - t0
        decay = jnp.exp(-0.5 * system.damping * h)
        loss = 1.0 - decay**2  # fraction of kinetic energy removed by one damping half-step

        # Two M⁻¹ products per step: the drift velocity, and the end velocity (kept for the next step).
        dissipated = y0.dissipated + loss * 0.5 * (y0.p @ velocity0)
        p_half = decay * y0.p + 0.5 * h * (internal0 + external0)
        v_half = system.velocity(p_half)
        q1 = y0.q + h * v_half
        internal1, external1 = system.internal_force(q1, y0.phase), system.external_force(t1, q1)
        p1 = p_half + 0.5 * h * (internal1 + external1)
        work = y0.work + 0.5 * h * (external0 + external1) @ v_half
        v1 = system.velocity(p1)
        dissipated = dissipated + loss * 0.5 * (p1 @ v1)
        # phase update after the mechanical step, at q1 (the kicks of this step saw λ0 only)
        phase1, released = system.update_phase(q1, y0.phase, h)
        if y0.phase is not None:
            internal1 = system.internal_force(q1, phase1)  # the next step's first kick

        phase_dissipated = None if y0.phase_dissipated is None else y0.phase_dissipated + released
        y1 = State(
            q=q1,
            p=decay * p1,
            work=work,
            dissipated=dissipated,
            phase=phase1,
            phase_dissipated=phase_dissipated,
        )
        dense_info = dict(y0=y0, y1=y1)
        return y1, None, dense_info, (internal1, external1, decay * v1), diffrax.RESULTS.successful
