"""The implicit midpoint step with a sharp boundary's internal variables as unknowns (implicit.py, issue 13).

The split element's z (dynelastica/_beam/sharp.py) is a massless coordinate: with x = (q, z) and the
mass metric diag(M, 0), Gonzalez's discrete gradient of U(q, z) is ∇U(x_mid) + g (MΔq, 0) with
g = (U(x1) − U(x0) − ∇U(x_mid)·Δx)/(ΔqᵀMΔq), so the step's equations are

    R_q = (2/h + γ) M Δq − 2 p0 + h (∇_q U(x_mid) + g MΔq − F_ext) = 0,    R_z = ∇_z U(x_mid) = 0,

x_mid = (q_mid, (z0 + z1)/2). Then Δq·(∇_q U + g MΔq) = U(x1) − U(x0) − Δz·R_z = U(x1) − U(x0): the
energy audit closes exactly as without the boundary, and R_z = 0 is the energetic law's f = 0 at the
boundary (and the internal node's equilibrium) at mid-step. z lives in one element, so Newton
condenses it there: that element's 8×8 block of J becomes (h/2)(K_qq − K_qz K_zz⁻¹ K_zq) + c M_e,
and J stays block tridiagonal (O(N)); the 12×12 Hessian of that element is the only extra work of an
iteration. The rank-one part of the discrete gradient is kept for q only (its z part is the
quasi-Newton approximation ∂g/∂z1 ≈ 0, exact at the solution where R_z = 0).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .._beam.sharp import X_MIN, SharpBoundary, element_dofs, sharp_energy, split_energy
from .banded import FACTORISATIONS
from .newton import _Attempt, _Residual


class _SharpResidual(_Residual):
    rm: Array  # ∇_z U(q_mid, z_mid), aJ per unit of each z (held components 0)
    r1: Array  # ∇_z U(q1, z1)
    free_m: Array  # 1 where a component of z_mid is free, 0 where ξ is held at a bound
    free_1: Array


class _SharpFactors(eqx.Module):
    factors: object  # the condensed J's factorisation
    coupling: Array  # K_qz (8, 4) of the split element at x_mid (held rows of z zeroed)
    inverse: Array  # K_zz⁻¹ (4, 4) there (the identity without a boundary)
    coupling1: Array  # the same at (q1, z1)
    inverse1: Array


def _held(z, grad):
    """1 where z is free, 0 where ξ is at a bound that the energy pushes it against: then the whole
    internal node is held (at x̄ = X_MIN h it barely acts and its variables are ill-determined:
    measured, u swung by ±60 between iterations and the update test never passed); the boundary goes
    onto the node after the step (:func:`boundary_events`)."""
    held = ((z[0] <= X_MIN) & (grad[0] > 0)) | ((z[0] >= 1.0 - X_MIN) & (grad[0] < 0))
    return jnp.where(held, 0.0, 1.0) * jnp.ones(4)


class _SharpAttempt(_Attempt):
    """One attempt with the unknown x1 = (q1, z_mid, z1)."""

    def _energy(self, q, z):
        b = self.phase0
        return sharp_energy(self.step.system.beam, q, SharpBoundary(b.active, b.element, z))

    def start(self, predictor):
        return predictor, self.phase0.z, self.phase0.z

    def split(self, x):
        b = self.phase0
        return x[0], SharpBoundary(b.active, b.element, x[2])

    def advance(self, x, alpha, delta):
        def clip(z):
            return z.at[0].set(jnp.clip(z[0], X_MIN, 1.0 - X_MIN))

        layout = self.step.layout
        return (
            x[0] + alpha * layout.free(delta[0]),
            clip(x[1] + alpha * delta[1]),
            clip(x[2] + alpha * delta[2]),
        )

    def _z_weight(self):
        h = self.step.system.beam.mesh.element_length
        # nm per unit z: ξ h; the internal node's displacement u x̄² and turn v x̄ (x̄ ≤ h/4)
        return jnp.array([h, h**2 / 16, h**2 / 16, h**2 / 4])

    def size(self, delta):
        w = self._z_weight()
        return jnp.maximum(
            super().size(delta[0]), jnp.max(jnp.abs(jnp.concatenate([delta[1] * w, delta[2] * w])))
        )

    def scale(self, x):
        return super().scale(x[0])

    def evaluate(self, x1) -> _SharpResidual:
        q1, z_mid, z1 = x1
        system, layout, mass = self.step.system, self.step.layout, self.step.mass
        q0, p0, h, c, row_weight = self.q0, self.p0, self.h, self.c, self.step.weight
        on = self.phase0.on

        def gonzalez(q1):
            # g on the condensed energy: U(q1, z1) − U(q0, z0) + F_int(x_mid)·Δq, z at their minima
            q_mid, dq = 0.5 * (q0 + q1), q1 - q0
            grad_q, grad_z = jax.grad(self._energy, argnums=(0, 1))(q_mid, z_mid)
            m_dq = layout.free(mass.matvec(layout.nodal(dq)))
            norm2 = m_dq @ dq
            e = self._energy(q1, z1) - self.u0 - grad_q @ dq
            g = jnp.where(norm2 > 0, e / jnp.where(norm2 > 0, norm2, 1.0), 0.0)
            return g, (-grad_q, m_dq, grad_z)

        (g, (internal, m_dq, rm)), dg = jax.value_and_grad(gonzalez, has_aux=True)(q1)
        r1 = jax.grad(self._energy, argnums=1)(q1, z1)
        free_m, free_1 = _held(z_mid, rm), _held(z1, r1)
        rm, r1 = jnp.where(on, rm * free_m, 0.0), jnp.where(on, r1 * free_1, 0.0)
        external = system.external_force(self.t_mid, 0.5 * (q0 + q1))
        forces = 2.0 * p0 + h * (internal - g * m_dq + external)
        r = layout.nodal(c * m_dq - forces) * layout.mask
        floor = 64.0 * jnp.finfo(float).eps * jnp.max(jnp.abs(layout.nodal(forces) / row_weight))
        length = system.beam.mesh.element_length
        return _SharpResidual(
            r=r,
            external=external,
            g=g,
            u=layout.nodal(h * m_dq) * layout.mask,
            v=layout.nodal(dg) * layout.mask,
            merit=0.5 * jnp.sum((r / row_weight) ** 2)
            + 0.5 * jnp.sum((rm / length) ** 2 + (r1 / length) ** 2),
            floor=(r.size + 8) * floor**2,
            rm=rm,
            r1=r1,
            free_m=free_m,
            free_1=free_1,
        )

    def _local(self, q, z, free):
        """(K_qq, K_qz, K_zz⁻¹) of the split element at (q, z), the held rows and columns of z
        replaced by the identity."""
        beam, b = self.step.system.beam, self.phase0
        dofs = element_dofs(beam, q, b.index)
        local = jax.hessian(lambda y: split_energy(beam, y[:8].reshape(2, 4), y[8:]))(
            jnp.concatenate([dofs.reshape(-1), z])
        )
        mask = free[:, None] * free[None, :]
        k_zz = jnp.where(b.on, local[8:, 8:] * mask + jnp.diag(1.0 - free), jnp.eye(4))
        k_qz = jnp.where(b.on, local[:8, 8:] * free[None, :], 0.0)
        return local[:8, :8], k_qz, jnp.linalg.inv(k_zz)

    def factorise(self, x1, res: _SharpResidual):
        q1, z_mid, z1 = x1
        system, layout, h, b = self.step.system, self.step.layout, self.h, self.phase0
        q_mid = 0.5 * (self.q0 + q1)
        k_qq, k_qz, inverse = self._local(q_mid, z_mid, res.free_m)
        _, k_qz1, inverse1 = self._local(q1, z1, res.free_1)
        ke = system.beam.element_stiffness(q_mid)
        ke = ke.at[b.index].set(jnp.where(b.on, k_qq - k_qz @ inverse @ k_qz.T, ke[b.index]))
        jacobian = layout.tangent_of(ke, self.c + h * res.g, h)
        if system.loads:
            jacobian = jacobian + (-0.5 * h) * layout.load_jacobian(system, self.t_mid, q_mid, res.external)
        factors = FACTORISATIONS[self.step.solver.linear_solver](layout.constrain(jacobian))
        return _SharpFactors(factors, k_qz, inverse, k_qz1, inverse1)

    def _element_rows(self, vector8):
        """An element's (8,) vector placed at its two nodes, nodal (nodes, 4)."""
        nodes = self.step.layout.nodes
        placed = jax.lax.dynamic_update_slice_in_dim(
            jnp.zeros((nodes, 4)), vector8.reshape(2, 4), self.phase0.index, 0
        )
        return placed * self.step.layout.mask

    def direction(self, factors: _SharpFactors, res: _SharpResidual):
        # rows: J δq + h K_qz δz_m = −R_q, K_zz δz_m + ½ K_zq δq = −R_m, K_zz¹ δz_1 + K_zq¹ δq = −R_1
        # ⇒ (J − (h/2) K_qz K_zz⁻¹ K_zq) δq = −(R_q − h K_qz K_zz⁻¹ R_m)
        k_qz, inverse = factors.coupling, factors.inverse
        shifted = res.r - self._element_rows(self.h * (k_qz @ (inverse @ res.rm)))
        dq = super().direction(factors.factors, eqx.tree_at(lambda r: r.r, res, shifted))
        dq_e = jax.lax.dynamic_slice_in_dim(dq, self.phase0.index, 2, 0).reshape(-1)
        dz_m = -(inverse @ (res.rm + 0.5 * (k_qz.T @ dq_e)))
        dz_1 = -(factors.inverse1 @ (res.r1 + factors.coupling1.T @ dq_e))
        on = self.phase0.on
        return dq, jnp.where(on, dz_m, 0.0), jnp.where(on, dz_1, 0.0)
