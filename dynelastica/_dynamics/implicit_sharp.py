"""The implicit midpoint step with a sharp boundary's internal variables as unknowns (implicit.py, issue 13).

The split element's z (dynelastica/_beam/sharp.py) is a massless coordinate. The unknowns are q1 and
z1 (ξ kept in its element), and the equations are

    R_q = (2/h + γ) M Δq − 2 p0 + h (∇_q U(x_mid) + g MΔq − F_ext) = 0,    R_z = ∇_z U(q1, z1) = 0,

with x_mid = (x0 + x1)/2 and g = (U(q1, z1) − U(q0, z0) − ∇_q U(x_mid)·Δq)/(ΔqᵀMΔq): Gonzalez's
discrete gradient in the mass metric. By the definition of g, Δq·(∇_q U + g MΔq) = U(q1, z1) −
U(q0, z0) whatever z is, so the energy audit closes exactly as without the boundary. R_z = 0 is the
energetic law's f = 0 at the boundary (and the internal node's equilibrium) at the step's end, so
z1 is where the boundary is at q1 and nothing is left to move (or book) after the step. (The first
version solved R_z at mid-step, z1 = 2 z_mid − z0, and moved z1 to its least energy after each step:
that alternating error booked 4.6 % of U₀ in the 8-element 25 nm ring-down, nothing now.)

Each iterate's z1 is the least energy of the split element at its q1 (:func:`place`, started from
the lower-energy of the linearised update of z and the last internal node with the update's ξ), the
predictor's too (z0 placed at its q1: the Newton loop's first pass, ``first_in_loop``), so every
iterate lies on z1 = z*(q1) and Newton solves R_q(q1, z*(q1)) = 0; measured: with z1 updated
by the linearised step alone, the internal node's prediction near a node (u by −4e2 in one step)
put Newton off the branch and it stalled, and placing only within 0.05 h of a node took 4.63
Newton iterations a step against 3.71 (8 elements, 25 nm). Where ξ reaches a bound its element's
end pushes against, ξ is held and the internal node stays at its least energy (the boundary waits
on the node; boundary_events moves it into the next element after the step).
z lives in one element, so Newton condenses it there: that element's 8×8 block of J becomes
c M_e + (h/2)(K_qq(x_mid) − K_qz(x_mid) K_zz(x1)⁻¹ K_zq(x1)) (not symmetric, so kept exact, not in
modulus as the other elements' blocks: measured, the modulus there left Newton's linearisation 43 %
off and its convergence linear), J stays block tridiagonal (O(N)); the residual's 12×12 Hessians
of that element at x_mid and x1 are the extra pieces of an iteration.

A rate-dependent law's boundary (a drag φ continuous through φ(0) = 0) moves by f1 = φ(ṡ1), ṡ1
the BDF2 speed at the step's end (:meth:`_SharpAttempt._bdf2`; the last step's mean speed rides in
the boundary's state): the least of U + Φ in z, Φ = (Δt/a) Ψ(ṡ1) with Ψ' = φ, Φ'' added to K_zz,
D = φ(Δs/Δt) Δs booked. Left on its element's end, it is carried on into the next element at fixed
q1 (:meth:`_SharpAttempt._carried_on`). Against backward Euler and the trapezoidal rule (scratch
runs): docs/benchmarks.md, "the rate-dependent laws' sharp boundary".
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from kinetics import AbstractRateIndependentLaw

from .._beam.sharp import (
    X_MIN,
    SharpBoundary,
    branch_element_stiffness,
    driving_force,
    element_dofs,
    energy_released,
    place,
    split_energy,
)
from .._beam.sharp_terms import midpoint_terms
from .._beam.small import scaled_modulus_inverse, small_product
from .banded import FACTORISATIONS
from .newton import _Attempt, _newton, _Residual, traced_once


class _SharpResidual(_Residual):
    rz: Array  # ∇_z U(q1, z1), aJ per unit of each z (held components 0)
    free: Array  # 1 where a component of z1 is free, 0 where it is held at a bound
    w: Array  # ∂g/∂z1: the discrete gradient's rank-one part in z
    hess: Array  # (2, 12, 12): the split element's Hessian in (its 8 DOFs, z) at x_mid and x1


class _SharpFactors(eqx.Module):
    factors: object  # the condensed J's factorisation
    coupling: Array  # K_qz (8, 4) of the split element at x_mid (held columns zeroed)
    coupling_z: Array  # K_zq (4, 8) at x1 (held rows zeroed)
    inverse: Array  # K_zz⁻¹ (4, 4) at x1 (the identity without a boundary)


def _held(z, grad):
    """1 where z is free, 0 where it is held: ξ where it is at a bound its element's end pushes it
    against (the boundary waits on the node). The internal node stays free: its least energy there
    is the driving force's (measured, the 12-element slow ramp: with the internal node held at the
    clamp as it was left, the boundary there never nucleated, 0 nm rippled at 35 nN against the
    static 47.8 nm)."""
    pushed = ((z[0] <= X_MIN) & (grad[0] > 0)) | ((z[0] >= 1.0 - X_MIN) & (grad[0] < 0))
    return jnp.ones(4).at[0].set(jnp.where(pushed, 0.0, 1.0))


def _clip(z):
    return z.at[0].set(jnp.clip(z[0], X_MIN, 1.0 - X_MIN))


class _SharpAttempt(_Attempt):
    """One attempt with the unknown x1 = (q1, z1).

    The boundary's law picks the equation of ξ: f = −∂U/∂s_b = ``target`` (the energetic law's 0, or
    a frictional threshold f_m or f_M while it moves), or ξ1 = ξ0 (``pinned``: a frictional boundary
    at rest). :meth:`solve` chooses between them (a return mapping)."""

    target: Array = 0.0  # aJ/nm: the driving force at which the boundary moves in this attempt
    pinned: Array = False  # ξ held at ξ0 (the internal node still free)
    # the residual (its 12×12 Hessians) once in the graph: the predictor's is the Newton loop's first
    # pass, with z placed at the predictor's q1 as every later iterate's (measured, scratch A/B of the
    # energetic ring-down, 200 steps: XLA compiled in 0.79–0.94× the time on 8 and 16 elements, 1.05×
    # on 4; 3.14 / 3.63 / 5.04 Newton iterations a step on 4 / 8 / 16 elements against 3.245 / 3.715 /
    # 5.55 from (q1, z0), the 16-element runs parting at one step: docs/benchmarks.md)
    first_in_loop = True

    def _rate_law(self):
        """The kinetic law where it is rate dependent (its boundary moves at ṡ = v(f)), else None."""
        kinetics = self.step.system.kinetics
        if kinetics is None or isinstance(kinetics.law, AbstractRateIndependentLaw):
            return None
        return kinetics.law

    def _speed(self, xi1):
        """ṡ = h (ξ1 − ξ0)/Δt, nm/ps, the boundary's mean speed over the step (in its element)."""
        return self.step.system.beam.mesh.element_length * (xi1 - self.phase0.z[0]) / self.h

    def _bdf2(self):
        """(a, b) of the speed at the step's end, ṡ1 = a Δs/Δt − b ṡ_last (BDF2 with the step ratio
        ω = Δt/Δt_last: a = (1 + 2ω)/(1 + ω), b = ω/(1 + ω); backward Euler, a = 1 and b = 0,
        without a last step or past BDF2's zero-stability bound ω < 1 + √2: the step after substeps)."""
        last = self.phase0.step
        omega = jnp.where(last > 0, self.h / jnp.where(last > 0, last, 1.0), 0.0)
        omega = jnp.where(omega < 1.0 + jnp.sqrt(2.0), omega, 0.0)
        return (1.0 + 2.0 * omega) / (1.0 + omega), omega / (1.0 + omega)

    def _drag_potential_of_move(self, moved):
        """Φ, aJ, of a move of ``moved`` nm over the step: (Δt/a) Ψ(ṡ1), so that Φ' = φ(ṡ1) per nm
        and the least of U + Φ at q1 holds the law's f1 = φ(ṡ1) (module docstring)."""
        law, bending = self._rate_law(), self.step.system.beam.bending
        a, b = self._bdf2()
        return (self.h / a) * law.dissipation_potential(a * moved / self.h - b * self.phase0.speed, bending)

    def _drag_potential(self, xi1):
        """Φ(ξ1), aJ: :meth:`_drag_potential_of_move` of the move in the element."""
        return self._drag_potential_of_move(
            self.step.system.beam.mesh.element_length * (xi1 - self.phase0.z[0])
        )

    def _drag_dissipation(self, xi1):
        """D = φ(ṡ) h (ξ1 − ξ0), aJ: the dissipation f ṡ Δt of the move at f = φ(ṡ) (≥ 0)."""
        law, bending = self._rate_law(), self.step.system.beam.bending
        length = self.step.system.beam.mesh.element_length
        return law.drag(self._speed(xi1), bending) * length * (xi1 - self.phase0.z[0])

    def start(self, predictor):
        # z0 is at its least energy at q0 (boundary_events); every iterate's z1, the first one's
        # included, at its q1 (``advance`` of a zero update in the Newton loop's first pass)
        return predictor, self.phase0.z

    def _placed(self, q1, guess):
        """z1 at the least energy at q1 from ``guess`` (at a bound its element's end pushes ξ
        against, ξ held there and the internal node at its least energy; with a ``target`` force,
        the least of U + f x_b; a pinned ξ stays at ξ0)."""
        beam, b = self.step.system.beam, self.phase0
        dofs = element_dofs(beam, q1, b.index)
        if self.step.system.kinetics is None:  # the energetic law: f = 0, ξ free
            z1, _ = place(beam, dofs, _clip(guess), early=True)
        elif self._rate_law() is not None:  # ṡ by the drag: the least of U + Φ(ξ)
            z1, _ = place(beam, dofs, _clip(guess), potential=self._drag_potential, early=True)
        else:
            guess = jnp.where(self.pinned, guess.at[0].set(b.z[0]), guess)
            z1, _ = place(beam, dofs, _clip(guess), hold=self.pinned, force=self.target, early=True)
        return jnp.where(b.on, z1, b.z)

    def dissipation(self, x1):
        """The energy the boundary's move dissipated, f (ξ1 − ξ0) h, aJ (0 at f = 0 or pinned)."""
        if self._rate_law() is not None:
            return jnp.where(self.phase0.on, self._drag_dissipation(x1[1][0]), 0.0)
        h = self.step.system.beam.mesh.element_length
        return jnp.where(self.pinned, 0.0, self.target * h * (x1[1][0] - self.phase0.z[0]))

    def solve(self, predictor):
        """Newton's iteration (:func:`_newton`'s outputs) and the energy the boundary's move
        dissipated (aJ). A frictional boundary by a return mapping: the step with the boundary at
        rest, and where the driving force that leaves at the boundary is past a threshold, the step
        again (from there) with the boundary moving at that threshold. A boundary the last step
        moved is tried moving first, and solved at rest only where it moved against its threshold's
        direction. The passes run one copy of the Newton iteration in a loop (measured: two copies
        made the 6-element frictional test compile in ~160 s)."""
        kinetics = self.step.system.kinetics
        if kinetics is None:  # the energetic law: f = 0, ξ free
            return _newton(self, self.start(predictor)), jnp.zeros(())
        beam, b = self.step.system.beam, self.phase0
        if self._rate_law() is not None:  # ṡ by the drag, continuous through 0: one pass
            out = _newton(self, self.start(predictor))
            (q1, z1), dissipated = out[0], self.dissipation(out[0])
            element, z1, moved, released = self._carried_on(q1, z1)
            return (((q1, z1, element, moved / self.h), *out[1:])), dissipated + released
        f_m, f_M = self.step.system.boundary_thresholds()

        def attempt(pinned, target):
            return eqx.tree_at(lambda a: (a.pinned, a.target), self, (pinned, target))

        at_rest = (jnp.array(True), jnp.zeros(()))
        start = attempt(*at_rest).start(predictor)
        newton = traced_once(lambda pinned, target, x: _newton(attempt(pinned, target), x), *at_rest, start)

        def solved(carry):
            _, pinned, target, out, passes = carry
            x1, res, count, converged, bad = newton(pinned, target, out[0])
            dofs = element_dofs(beam, x1[0], b.index)
            force = driving_force(beam, dofs, x1[1])
            moved = x1[1][0] - b.z[0]
            # at rest it starts where the force it leaves is past a threshold; moving (a first pass)
            starts = pinned & b.on & ((force > f_M) | (force < f_m))
            back = ((target == f_M) & (moved < 0)) | ((target == f_m) & (moved > 0))
            stops = ~pinned & (passes == 0) & back  # it stops where it moved against its threshold
            out = (x1, res, count + out[2], converged, bad)
            target = jnp.where(starts, jnp.where(force > f_M, f_M, f_m), target)
            return starts | stops, pinned ^ (starts | stops), target, out, passes + 1

        shapes = jax.eval_shape(newton, *at_rest, start)
        out = jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype), shapes)
        out = (start, *out[1:])
        # a boundary the last step moved is tried moving at its threshold first: one solve, not two
        moving = b.on & (b.speed != 0)
        target = jnp.where(moving, jnp.where(b.speed > 0, f_M, f_m), 0.0)
        carry = (jnp.array(True), ~moving, target, out, jnp.array(0))
        _, pinned, target, out, _ = jax.lax.while_loop(lambda c: c[0], solved, carry)
        (q1, z1) = out[0]
        x1 = (q1, z1, b.element, self._speed(z1[0]))
        return (x1, *out[1:]), attempt(pinned, target).dissipation(out[0])

    def _carried_on(self, q1, z1):
        """A rate-dependent boundary the step left on its element's end, moved on into the next
        element at fixed q1 by the Φ of the whole step's move: (element, z1, nm moved, energy
        released aJ, booked). Without it, the boundary waited on the node for the rest of the step,
        and the lag made the rippled length first order in Δt past a crossing (docs/benchmarks.md)."""
        beam, b = self.step.system.beam, self.phase0
        k, xi, length = b.index, z1[0], beam.mesh.element_length
        up = (xi >= 1.0 - X_MIN) & (k < beam.mesh.elements - 1)
        down = (xi <= X_MIN) & (k > 0)
        k1 = k + up.astype(int) - down.astype(int)
        entry = jnp.where(up, X_MIN, 1.0 - X_MIN)
        before = self._speed(xi) * self.h  # nm moved in the old element
        kept = (b.element, z1, before, jnp.zeros((), z1.dtype))

        def moved(xi_new):  # nm from the step's start, s_b = (element + ξ) h
            return length * ((k1 - k) + xi_new - b.z[0])

        def cross(_):
            dofs = element_dofs(beam, q1, k1)
            z = place(beam, dofs, jnp.array([0.0, 0.0, 0.0, 0.0]).at[0].set(entry), hold=True)[0]
            z = place(beam, dofs, z, potential=lambda x: self._drag_potential_of_move(moved(x)))[0]
            # only where the next element pulls it on (as boundary_events crosses)
            on = jnp.where(up, z[0] > entry, z[0] < entry)
            old, new = SharpBoundary(b.active, b.element, z1), SharpBoundary(b.active, k1, z)
            released = energy_released(beam, q1, old, new)
            return jax.tree_util.tree_map(
                lambda a, c: jnp.where(on, a, c), (k1.astype(float), z, moved(z[0]), released), kept
            )

        return jax.lax.cond(b.on & (up | down), cross, lambda _: kept, None)

    def split(self, x):
        # x = (q1, z1), or (q1, z1, element, mean speed) for a rate-dependent law's boundary
        b = self.phase0
        if len(x) > 2:
            return x[0], SharpBoundary(b.active, x[2], x[1], x[3], self.h)
        return x[0], SharpBoundary(b.active, b.element, x[1], b.speed, b.step)

    def advance(self, x, alpha, delta):
        # q1 by the Newton update, z1 at the least energy at the new q1 (:meth:`_placed`) from the
        # lower-energy of the linearised update of z and the old internal node with the update's ξ
        # (measured, 8-element 25 nm ring-down, 50 steps: 2.07 local iterations per placement against
        # 2.63 from the second alone, 2.16 from the first alone, with longer tails)
        q1 = x[0] + alpha * self.step.layout.free(delta[0])
        beam, b = self.step.system.beam, self.phase0
        dofs = element_dofs(beam, q1, b.index)
        linear, moved = _clip(x[1] + alpha * delta[1]), _clip(x[1].at[0].add(alpha * delta[1][0]))
        # both energies in one vmapped evaluation (one copy of split_energy in the graph, not two)
        energies = jax.vmap(lambda z: split_energy(beam, dofs, z))(jnp.stack([linear, moved]))
        return q1, self._placed(q1, jnp.where(energies[0] <= energies[1], linear, moved))

    def size(self, delta):
        # nm per unit of z: ξ h, and what the internal node moves, u_t x̄, u_n x̄² and (turn v x̄) × h,
        # at the step's start (a constant of the iteration)
        h = self.step.system.beam.mesh.element_length
        z = self.phase0.z
        bar = z[0] * (1 - z[0]) * h
        weight = jnp.array([h, bar, bar**2, bar * h])
        return jnp.maximum(super().size(delta[0]), jnp.max(jnp.abs(delta[1] * weight)))

    def scale(self, x):
        return super().scale(x[0])

    def evaluate(self, x1) -> _SharpResidual:
        q1, z1 = x1
        system, layout, mass = self.step.system, self.step.layout, self.step.mass
        q0, z0 = self.q0, self.phase0.z
        on = self.phase0.on

        # g = e/(ΔqᵀMΔq), e = U(q1, z1) − U(q0, z0) − ∇_qU(x_mid)·Δq, and its derivatives, with
        # ∂e/∂q1 = ∇_qU(x1) − ∇_qU(x_mid) − ½ K_qq(x_mid) Δq, ∂e/∂z1 = ∇_zU(x1) − ½ K_zq(x_mid) Δq
        dq = q1 - q0
        terms = midpoint_terms(system.beam, self.phase0, (q0, z0), (q1, z1))
        grad_q, k_dq, kz_dq, u1, grad_q1, rz, hess = terms
        # a boundary moving at a driving force f dissipates f Δs_b: U1 + D in the energy balance, and
        # R_z = ∂(U1 + D)/∂z1 (ξ: f = −∂U/∂s_b); 0 for the energetic law and a pinned boundary
        length = system.beam.mesh.element_length
        rate_law = self._rate_law() is not None
        thresholds = system.kinetics is not None and not rate_law  # at trace time
        du1_dz = rz  # ∂(U1 + D)/∂z1
        if thresholds:
            pull = jnp.where(self.pinned, 0.0, self.target * length)
            rz = rz.at[0].add(pull)
            du1_dz = rz
            u1 = u1 + pull * (z1[0] - z0[0])
        if rate_law:  # R_z = ∂(U1 + Φ)/∂z1, and D(ξ1) booked; D' = h (φ + ṡ φ'), 0 · ∞ → 0 at ṡ = 0
            du1_dz = rz.at[0].add(
                jnp.nan_to_num(jax.grad(self._drag_dissipation)(z1[0]), posinf=0.0, neginf=0.0)
            )
            rz = rz.at[0].add(jax.grad(self._drag_potential)(z1[0]))
            u1 = u1 + self._drag_dissipation(z1[0])
        m_dq = layout.free(mass.matvec(layout.nodal(dq)))
        norm2 = m_dq @ dq
        positive = norm2 > 0
        inverse_norm2 = jnp.where(positive, 1.0 / jnp.where(positive, norm2, 1.0), 0.0)
        g = (u1 - self.u0 - grad_q @ dq) * inverse_norm2
        dg = (grad_q1 - grad_q - 0.5 * k_dq - 2.0 * g * m_dq) * inverse_norm2
        dg_z = (du1_dz - 0.5 * kz_dq) * inverse_norm2
        internal = -grad_q
        free = _held(z1, rz)
        if thresholds:
            free = free.at[0].multiply(jnp.where(self.pinned, 0.0, 1.0))
        rz = jnp.where(on, rz * free, 0.0)
        fields = self._momentum_residual(q1, internal, g, m_dq, dg)
        fields["merit"] = fields["merit"] + 0.5 * jnp.sum((rz / length) ** 2)
        fields["floor"] = fields["floor"] * (fields["r"].size + 4) / fields["r"].size
        return _SharpResidual(**fields, rz=rz, free=free, w=jnp.where(on, dg_z * free, 0.0), hess=hess)

    def factorise(self, x1, res: _SharpResidual):
        q1, z1 = x1
        system, layout, h, b = self.step.system, self.step.layout, self.h, self.phase0
        beam = system.beam
        q_mid = 0.5 * (self.q0 + q1)

        # the q rows see z_mid = (z0 + z1)/2 at q_mid, the z rows z1 at q1 (:meth:`evaluate`)
        mid, end = res.hess[0], res.hess[1]
        free = res.free
        k_zz = end[8:, 8:]
        if self._rate_law() is not None:  # + Φ''(ξ1) = a h² φ'(ṡ1)/Δt (∞ at ṡ1 = 0 for φ ∝ |ṡ|^n, n < 1)
            curvature = jax.grad(jax.grad(self._drag_potential))(z1[0])
            big = 1e12 * jnp.maximum(jnp.abs(k_zz[0, 0]), 1.0)
            k_zz = k_zz.at[0, 0].add(jnp.minimum(jnp.nan_to_num(curvature, nan=big, posinf=big), big))
        k_zz = k_zz * (free[:, None] * free[None, :])
        k_zz = k_zz + jnp.diag((1.0 - free) * jnp.maximum(jnp.abs(jnp.diag(end[8:, 8:])), 1.0))
        inverse = scaled_modulus_inverse(jnp.where(b.on, k_zz, jnp.eye(4)))
        k_qz = jnp.where(b.on, mid[:8, 8:] * free[None, :], 0.0)
        k_zq = jnp.where(b.on, end[8:, :8] * free[:, None], 0.0)
        ke = branch_element_stiffness(beam, q_mid, b)
        # the q rows carry (h/2) K_qz δz, the z rows K_zq δq: the block is (h/2)(K_qq − K_qz K_zz⁻¹ K_zq)
        coupled = small_product(small_product(k_qz, inverse), k_zq)
        ke = ke.at[b.index].set(jnp.where(b.on, mid[:8, :8] - coupled, ke[b.index]))
        own = jnp.arange(beam.mesh.elements) == b.index
        jacobian = layout.tangent_of(ke, self.c + h * res.g, h, exact=own & b.on)
        if system.loads:
            jacobian = jacobian + (-0.5 * h) * layout.load_jacobian(system, self.t_mid, q_mid, res.external)
        factors = FACTORISATIONS[self.step.solver.linear_solver](layout.constrain(jacobian))
        return _SharpFactors(factors, k_qz, k_zq, inverse)

    def _element_rows(self, vector8):
        """An element's (8,) vector placed at its two nodes, nodal (nodes, 4)."""
        nodes = self.step.layout.nodes
        placed = jax.lax.dynamic_update_slice_in_dim(
            jnp.zeros((nodes, 4)), vector8.reshape(2, 4), self.phase0.index, 0
        )
        return placed * self.step.layout.mask

    def direction(self, factors: _SharpFactors, res: _SharpResidual):
        # rows, with u = h MΔq and v, w = ∂g/∂q1, ∂g/∂z1:
        #   J δq + (h/2) K_qz δz + u (vᵀδq + wᵀδz) = −R_q,   K_zq δq + K_zz δz = −R_z;
        # eliminating δz: (J − (h/2) K_qz K_zz⁻¹ K_zq + u v'ᵀ) δq = −R_q', with
        #   v' = v − K_zqᵀ K_zz⁻¹ w,   R_q' = R_q − (h/2) K_qz K_zz⁻¹ R_z − u wᵀ K_zz⁻¹ R_z
        # (the rank-one part by Sherman–Morrison, as without the boundary).
        k_qz, k_zq, inverse = factors.coupling, factors.coupling_z, factors.inverse
        solved = small_product(inverse, res.rz)
        rows = self._element_rows(0.5 * self.h * small_product(k_qz, solved))
        shifted = res.r - rows - res.u * jnp.sum(res.w * solved)
        v = res.v - self._element_rows(small_product(small_product(inverse, res.w), k_zq))
        dq = super().direction(factors.factors, eqx.tree_at(lambda r: (r.r, r.v), res, (shifted, v)))
        dq_e = jax.lax.dynamic_slice_in_dim(dq, self.phase0.index, 2, 0).reshape(-1)
        dz = -small_product(inverse, res.rz + small_product(k_zq, dq_e))
        return dq, jnp.where(self.phase0.on, dz, 0.0), None
