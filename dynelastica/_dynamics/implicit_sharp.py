"""The implicit midpoint step with a sharp boundary's internal variables as unknowns (implicit.py, issue 13).

The split element's z (dynelastica/_beam/sharp.py) is a massless coordinate. The unknowns are q1 and
z_mid, with z1 = 2 z_mid − z0 (ξ kept in its element), and the equations are

    R_q = (2/h + γ) M Δq − 2 p0 + h (∇_q U(x_mid) + g MΔq − F_ext) = 0,    R_z = ∇_z U(q_mid, z_mid) = 0,

with g = (U(q1, z1) − U(q0, z0) − ∇_q U(x_mid)·Δq)/(ΔqᵀMΔq): Gonzalez's discrete gradient in the
mass metric. By the definition of g, Δq·(∇_q U + g MΔq) = U(q1, z1) − U(q0, z0) whatever z is, so the
energy audit closes exactly as without the boundary. R_z = 0 is the energetic law's f = 0 at the
boundary (and the internal node's equilibrium) at mid-step.
After the step z1 is moved to the least energy at q1 (dynelastica/_beam/sharp.py,
:func:`boundary_events`), so the midpoint rule's alternating error in an algebraic variable
does not build up. That move releases U(q1, 2 z_mid − z0) − U(q1, z1*) ≥ 0, which is booked.
z lives in one element, so Newton condenses it there: that element's 8×8 block of J becomes
c M_e + (h/2)(K_qq − K_qz K_zz⁻¹ K_zq), J stays block tridiagonal (O(N)), and the 12×12 Hessian of
that element is the one extra piece of an iteration.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .._beam.sharp import (
    X_MIN,
    SharpBoundary,
    branch_element_stiffness,
    element_dofs,
    sharp_energy,
    split_energy,
)
from .banded import FACTORISATIONS
from .newton import _Attempt, _Residual


class _SharpResidual(_Residual):
    rm: Array  # ∇_z U(q_mid, z_mid), aJ per unit of each z (held components 0)
    free_m: Array  # 1 where a component of z_mid is free, 0 where ξ is held at a bound
    w_m: Array  # ∂g/∂z_mid: the discrete gradient's rank-one part in z


class _SharpFactors(eqx.Module):
    factors: object  # the condensed J's factorisation
    coupling: Array  # K_qz (8, 4) of the split element at x_mid (held columns zeroed)
    inverse: Array  # K_zz⁻¹ (4, 4) there (the identity without a boundary)


#: within NEAR h of a node, ξ moves only by the least energy after each step (:func:`_held`)
NEAR = 0.02


def _held(z, grad, z0, stuck):
    """1 where z is free, 0 where it is held. ξ is held for the whole step where it starts within NEAR
    of a bound (measured: Newton failed from ξ = 2e-4 and 2.5e-3, where the split element's energy is
    concave in ξ):
    a boundary waiting at a node enters an element by :func:`boundary_events`' least energy after the
    step, with its internal node free, which has no barrier (measured, dE/dξ = −7.6 aJ at ξ = 1e-4
    on the 19.5 nm clamp element), where a Newton iteration from the bound measured stalling, its
    direction in ξ outwards while the energy pulled inwards. It is held from the iteration where it
    reaches a bound on (``stuck``: a held set that only grows, so that the iteration converges; the
    boundary then passes the node after the step). With ξ, the internal node is held: at x̄ → 0 it
    barely acts (measured: u swung to 20 at ξ = 1e-5 and Newton crawled)."""
    start = (z0[0] <= NEAR) | (z0[0] >= 1.0 - NEAR)
    pushed = ((z[0] <= X_MIN) & (grad[0] > 0)) | ((z[0] >= 1.0 - X_MIN) & (grad[0] < 0))
    return jnp.where(start | pushed | stuck, 0.0, 1.0) * jnp.ones(4)


def _scaled_inverse(k):
    """|K|⁻¹ by Jacobi scaling, the eigenvalues in modulus. Scaling: the internal node's axial
    stiffness falls as ξ³ towards a node (1.6e-2 against 6.6e2 for ξ at ξ = 1e-4) while the scaled
    matrix keeps a condition of ~14. Modulus: near a node the split element's energy is concave in ξ
    (measured: the exact direction took ξ from 2.5e-3 to the node while the energy pulled it inwards,
    and the line search stalled), so z's Newton direction is made to descend in z."""
    d = 1.0 / jnp.sqrt(jnp.maximum(jnp.abs(jnp.diag(k)), 1e-300))
    w, v = jnp.linalg.eigh(d[:, None] * k * d[None, :])
    w = jnp.maximum(jnp.abs(w), 1e-12 * jnp.max(jnp.abs(w)))
    return d[:, None] * ((v / w[None, :]) @ v.T) * d[None, :]


def _clip(z):
    return z.at[0].set(jnp.clip(z[0], X_MIN, 1.0 - X_MIN))


class _SharpAttempt(_Attempt):
    """One attempt with the unknown x1 = (q1, z_mid) (and whether ξ is stuck at a bound)."""

    def _energy(self, q, z):
        b = self.phase0
        return sharp_energy(self.step.system.beam, q, SharpBoundary(b.active, b.element, z))

    def _end(self, z_mid):
        return _clip(2.0 * z_mid - self.phase0.z)

    def start(self, predictor):
        return predictor, self.phase0.z, jnp.array(False)

    def split(self, x):
        b = self.phase0
        return x[0], SharpBoundary(b.active, b.element, self._end(x[1]))

    def advance(self, x, alpha, delta):
        # x = (q1, z_mid, ξ stuck at a bound); ξ sticks once a step takes it to a bound
        z = x[1] + alpha * delta[1]
        stuck = x[2] | (z[0] <= X_MIN) | (z[0] >= 1.0 - X_MIN)
        return x[0] + alpha * self.step.layout.free(delta[0]), _clip(z), stuck

    def size(self, delta):
        # nm per unit of z: ξ h, and what the internal node moves, u x̄² and (turn v x̄) × h, at the
        # step's start (a constant of the iteration)
        h = self.step.system.beam.mesh.element_length
        z = self.phase0.z
        bar = z[0] * (1 - z[0]) * h
        weight = jnp.array([h, bar**2, bar**2, bar * h])
        return jnp.maximum(super().size(delta[0]), jnp.max(jnp.abs(delta[1] * weight)))

    def scale(self, x):
        return super().scale(x[0])

    def evaluate(self, x1) -> _SharpResidual:
        q1, z_mid, stuck = x1
        system, layout, mass = self.step.system, self.step.layout, self.step.mass
        q0 = self.q0
        on = self.phase0.on

        def gonzalez(q1, z_mid):
            # g = (U(q1, z1) − U(q0, z0) + F_int(x_mid)·Δq)/(ΔqᵀMΔq), z1 = 2 z_mid − z0
            q_mid, dq = 0.5 * (q0 + q1), q1 - q0
            grad_q, grad_z = jax.grad(self._energy, argnums=(0, 1))(q_mid, z_mid)
            m_dq = layout.free(mass.matvec(layout.nodal(dq)))
            norm2 = m_dq @ dq
            e = self._energy(q1, self._end(z_mid)) - self.u0 - grad_q @ dq
            g = jnp.where(norm2 > 0, e / jnp.where(norm2 > 0, norm2, 1.0), 0.0)
            return g, (-grad_q, m_dq, grad_z)

        (g, (internal, m_dq, rm)), (dg, dg_m) = jax.value_and_grad(gonzalez, (0, 1), has_aux=True)(q1, z_mid)
        free_m = _held(z_mid, rm, self.phase0.z, stuck)
        rm = jnp.where(on, rm * free_m, 0.0)
        fields = self._momentum_residual(q1, internal, g, m_dq, dg)
        length = system.beam.mesh.element_length
        fields["merit"] = fields["merit"] + 0.5 * jnp.sum((rm / length) ** 2)
        fields["floor"] = fields["floor"] * (fields["r"].size + 4) / fields["r"].size
        return _SharpResidual(**fields, rm=rm, free_m=free_m, w_m=jnp.where(on, dg_m * free_m, 0.0))

    def factorise(self, x1, res: _SharpResidual):
        q1, z_mid, _ = x1
        system, layout, h, b = self.step.system, self.step.layout, self.h, self.phase0
        beam = system.beam
        q_mid = 0.5 * (self.q0 + q1)
        dofs = element_dofs(beam, q_mid, b.index)
        local = jax.hessian(lambda y: split_energy(beam, y[:8].reshape(2, 4), y[8:]))(
            jnp.concatenate([dofs.reshape(-1), z_mid])
        )
        free = res.free_m
        k_zz = local[8:, 8:] * (free[:, None] * free[None, :])
        k_zz = k_zz + jnp.diag((1.0 - free) * jnp.maximum(jnp.abs(jnp.diag(local[8:, 8:])), 1.0))
        inverse = _scaled_inverse(jnp.where(b.on, k_zz, jnp.eye(4)))
        k_qz = jnp.where(b.on, local[:8, 8:] * free[None, :], 0.0)
        ke = branch_element_stiffness(beam, q_mid, b)
        ke = ke.at[b.index].set(jnp.where(b.on, local[:8, :8] - k_qz @ inverse @ k_qz.T, ke[b.index]))
        jacobian = layout.tangent_of(ke, self.c + h * res.g, h)
        if system.loads:
            jacobian = jacobian + (-0.5 * h) * layout.load_jacobian(system, self.t_mid, q_mid, res.external)
        factors = FACTORISATIONS[self.step.solver.linear_solver](layout.constrain(jacobian))
        return _SharpFactors(factors, k_qz, inverse)

    def _element_rows(self, vector8):
        """An element's (8,) vector placed at its two nodes, nodal (nodes, 4)."""
        nodes = self.step.layout.nodes
        placed = jax.lax.dynamic_update_slice_in_dim(
            jnp.zeros((nodes, 4)), vector8.reshape(2, 4), self.phase0.index, 0
        )
        return placed * self.step.layout.mask

    def direction(self, factors: _SharpFactors, res: _SharpResidual):
        # rows, with u = h MΔq and v, w_m the derivatives of g:
        #   J δq + h K_qz δz + u (vᵀδq + w_mᵀδz) = −R_q,   K_zz δz + ½ K_zq δq = −R_z;
        # eliminating δz: (J − (h/2) K_qz K_zz⁻¹ K_zq + u v'ᵀ) δq = −R_q', with
        #   v' = v − ½ K_qz K_zz⁻¹ w_m,   R_q' = R_q − h K_qz K_zz⁻¹ R_z − u w_mᵀ K_zz⁻¹ R_z
        # (the rank-one part by Sherman–Morrison, as without the boundary).
        k_qz, inverse = factors.coupling, factors.inverse
        solved = inverse @ res.rm
        shifted = res.r - self._element_rows(self.h * (k_qz @ solved)) - res.u * (res.w_m @ solved)
        v = res.v - self._element_rows(0.5 * (k_qz @ (inverse @ res.w_m)))
        dq = super().direction(factors.factors, eqx.tree_at(lambda r: (r.r, r.v), res, (shifted, v)))
        dq_e = jax.lax.dynamic_slice_in_dim(dq, self.phase0.index, 2, 0).reshape(-1)
        dz = -(inverse @ (res.rm + 0.5 * (k_qz.T @ dq_e)))
        return dq, jnp.where(self.phase0.on, dz, 0.0), None
