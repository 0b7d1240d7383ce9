"""The beam's operators in nodal block form: the free-DOF vector ↔ the padded (nodes, 4) layout, the
block-tridiagonal mass and stiffness, and the Newton matrix of the implicit solver (implicit.py).

Used by the mechanical system (an O(N) M⁻¹p on fine meshes) and by the implicit solver; it imports
neither of them (``load_jacobian`` takes any object with ``external_force(t, q)``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._beam.beam import Beam
from .._beam.mesh import HermiteMesh
from .._beam.small import positive_definite
from .banded import BlockTridiagonal


class NodalLayout:
    """Maps between the free-DOF vector and the padded nodal (nodes, 4) layout, where the fixed DOFs
    of node 0 are zero in vectors and identity rows/columns in matrices, so every block is 4×4."""

    def __init__(self, beam: Beam):
        self.beam, self.nodes = beam, beam.mesh.nodes
        self.free0 = [i for i in range(4) if i not in beam.fixed]
        mask = np.ones((self.nodes, 4))
        mask[0, list(beam.fixed)] = 0.0
        self.mask = mask
        # Norms of updates in nm: slopes r' (dimensionless) weighted by the element length.
        self.weight = np.array([1.0, 1.0, beam.mesh.element_length, beam.mesh.element_length])

    def nodal(self, v: Float[Array, " dofs"]) -> Float[Array, "nodes 4"]:
        k = len(self.free0)
        node0 = jnp.zeros(4, dtype=v.dtype).at[np.array(self.free0, dtype=int)].set(v[:k])
        return jnp.concatenate([node0[None], v[k:].reshape(self.nodes - 1, 4)])

    def free(self, x: Float[Array, "nodes 4"]) -> Float[Array, " dofs"]:
        return jnp.concatenate([x[0, np.array(self.free0, dtype=int)], x[1:].reshape(-1)])

    def constrain(self, a: BlockTridiagonal) -> BlockTridiagonal:
        m = self.mask
        outer = m[:, :, None] * m[:, None, :]
        identity = np.eye(4)[None] * (1.0 - m)[:, None, :]
        return BlockTridiagonal(
            a.diagonal * outer + identity,
            a.lower * (m[1:, :, None] * m[:-1, None, :]),
            a.upper * (m[:-1, :, None] * m[1:, None, :]),
        )

    def mass(self) -> BlockTridiagonal:
        """The consistent mass matrix (zg) in block form: built once per trace from the mesh's constant
        dense matrix (numpy, at trace time) — the banded copy, not the dense one, is used per step."""
        with jax.ensure_compile_time_eval():
            m = np.asarray(self.beam.mesh.mass_matrix(1.0)).reshape(self.nodes, 4, self.nodes, 4)
        i = np.arange(self.nodes)
        blocks = BlockTridiagonal(m[i, :, i, :], m[i[1:], :, i[:-1], :], m[i[:-1], :, i[1:], :])
        return jax.tree_util.tree_map(lambda a: jnp.asarray(a) * self.beam.mass_per_length, blocks)

    def assemble(self, ke: Float[Array, "elements 8 8"]) -> BlockTridiagonal:
        diagonal = jnp.zeros((self.nodes, 4, 4)).at[:-1].add(ke[:, :4, :4]).at[1:].add(ke[:, 4:, 4:])
        return BlockTridiagonal(diagonal, ke[:, 4:, :4], ke[:, :4, 4:])

    def stiffness(self, q: Float[Array, " dofs"], phase=None) -> BlockTridiagonal:
        """Elastic tangent stiffness (nN/nm on positions) assembled from the 8×8 element Hessians
        (at the rippled fractions ``phase`` of a phase state, held fixed)."""
        return self.assemble(self.beam.element_stiffness(q, phase))

    def tangent(self, q: Float[Array, " dofs"], c, h, phase=None) -> BlockTridiagonal:
        """Σ_e |c M_e + (h/2) K_e| (|·|: eigenvalues in absolute value), the Newton matrix of the elastic
        part. Where an element's matrix is positive definite this is the exact Jacobian; where it is not
        (on the Maxwell plateau w'' = 0, so the moment × ∂²κ coupling of stretch and curvature makes
        the element energy indefinite, and large steps let (h/2)K_e beat c M_e) the exact Newton
        direction ascends Φ and the line search stalls (measured: energetic free vibration, 22.5 nm on
        L = 150 nm, 200 steps/period) — the modulus keeps J SPD and the direction a descent one.
        ``c`` includes the discrete gradient's h·g (``step``): for the C¹ relaxed law the midpoint
        energy defect e is O(|Δ|²) where Gauss points cross κ_1, κ_2, not O(|Δ|³), so g = e/ΔᵀMΔ stays
        O(1) as h → 0 (measured g ≈ −0.2 1/ps² against 2/h² = 0.19 at h = 3.2 ps: c + h g ≈ 0) and
        adding h g M after the modulus left J indefinite and Newton stagnating (same run)."""
        return self.tangent_of(self.beam.element_stiffness(q, phase), c, h)

    def tangent_of(self, ke: Float[Array, "elements 8 8"], c, h, exact=None) -> BlockTridiagonal:
        """:meth:`tangent` from given element stiffnesses ``ke`` (a sharp boundary's element condensed);
        the elements where ``exact`` (elements,) is true keep their matrix as it is (not symmetric)."""
        with jax.ensure_compile_time_eval():
            unit = np.asarray(HermiteMesh(self.beam.mesh.element_length, 1).mass_matrix(1.0))
        je = (c * self.beam.mass_per_length) * unit[None] + (0.5 * h) * ke
        keep = jax.vmap(positive_definite)(je)  # |J_e| = J_e
        if exact is not None:
            keep = keep | exact

        def modulus(je):
            w, v = jnp.linalg.eigh(je)
            return jnp.where(keep[:, None, None], je, jnp.einsum("eik,ek,ejk->eij", v, jnp.abs(w), v))

        # LAPACK's eigendecompositions only where an element is not positive definite (under vmap a cond
        # computes both branches: no gain there). Measured (energetic ring-down, 25 nm, 8 elements,
        # T₁/100, warm, one process, alternated): with them at every Newton iteration the cells' step
        # took 1896 µs and the sharp one 7249; with this 1157 and 6349, the same iterations, q within
        # 1.2e-12 nm (docs/benchmarks.md, "the Newton matrix without LAPACK")
        return self.assemble(jax.lax.cond(jnp.all(keep), lambda je: je, modulus, je))

    def load_jacobian(self, system, t, q: Float[Array, " dofs"], base) -> BlockTridiagonal:
        """∂F_ext/∂q by 12 colored forward differences (3 node colors × 4 DOF components), exact for
        loads that couple only neighbouring nodes (all of loads.py). Differences, not JVPs: the loads
        at a moving material point locate it under ``stop_gradient``, so a JVP misses the coupling of
        the contact force to the axial DOFs (∼ k tanθ for a penalty spring); measured on the stiff
        penalty path (k = 3e3 nN/nm, midpoint rule): 8.6 Newton iterations/step with JVPs, 6.5 with
        differences."""
        n = self.nodes
        color = np.arange(n) % 3
        seeds = np.zeros((12, n, 4))
        for s in range(12):
            seeds[s, color == s // 4, s % 4] = 1.0
        # steps: 1e-7 of an element length on positions, 1e-7 on slopes (relative FD error ~1e-7)
        eps = 1e-7 * self.beam.mesh.element_length / self.weight[np.arange(12) % 4]

        def column(seed, h):
            return self.nodal(system.external_force(t, q + h * self.free(seed)) - base) / h

        g = jax.lax.map(lambda a: column(*a), (jnp.asarray(seeds), jnp.asarray(eps)))
        g = jnp.moveaxis(g, 0, -1)  # (n, 4 rows, 12)
        index = 4 * color[:, None] + np.arange(4)[None, :]  # seed holding column c of node j

        def take(rows, cols):
            return jnp.take_along_axis(rows, jnp.asarray(cols)[:, None, :], axis=2)

        return BlockTridiagonal(take(g, index), take(g[1:], index[:-1]), take(g[:-1], index[1:]))
