"""The sharp energy's derivatives that the implicit midpoint step needs (dynelastica/_dynamics/implicit_sharp.py).

U(q, z) is the elements outside the split one (:func:`~dynelastica._beam.sharp.outside_energy`) and
the split element's energy in its 8 DOFs and z. The step's discrete gradient needs ∇_qU and K Δq at
x_mid = (x0 + x1)/2, U and ∇U at x1, and its Jacobian the split element's Hessians at both points.
Outside the split element they are one Hessian-vector product and one gradient; the split
element's value, gradient and Hessian at both points come from one vmapped forward-over-reverse
pass (:func:`split_derivatives`), and the Jacobian reuses its Hessians. Measured (8 elements,
kernels of optimised HLO): the whole energy's Hessian-vector product and gradient apart took 226 +
129 kernels (24 + 22 of them outside the split element), and each of the Jacobian's two Hessians
204 more. With the Cholesky solves of dynelastica/_beam/small.py, the warm energetic ring-down
step (`analysis/bench_sharp.py --parts cost`) took 4.83 / 3.08 / 4.58 cell steps on 4 / 8 / 16
elements against 5.42 / 4.27 / 4.69 before (docs/benchmarks.md, "fewer kernels in the sharp step").
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .sharp import SharpBoundary, element_dofs, outside_energy, split_energy
from .small import small_product


def split_derivatives(beam, dofs, z):
    """(U, ∇U (12,), ∇²U (12, 12)) of the split element in (its 8 DOFs, z), in one forward-over-reverse
    pass over the 12 unit tangents."""
    y = jnp.concatenate([dofs.reshape(-1), z])
    value_and_grad = jax.value_and_grad(lambda y: split_energy(beam, y[:8].reshape(2, 4), y[8:]))
    (e, g), (_, hess) = jax.vmap(lambda t: jax.jvp(value_and_grad, (y,), (t,)), out_axes=((None, None), 0))(
        jnp.eye(12)
    )
    return e, g, hess


def midpoint_terms(beam, boundary: SharpBoundary, x0, x1):
    """The terms of the implicit midpoint step from x0 = (q0, z0) to x1 = (q1, z1), the boundary in
    ``boundary``'s element: (∇_qU(x_mid), K_qq(x_mid) Δq, K_zq(x_mid) Δq, U(x1), ∇_qU(x1), ∇_zU(x1),
    the split element's Hessians (2, 12, 12) at x_mid and x1), z_mid = (z0 + z1)/2. Without a split
    element (``boundary.on`` False) the split element's terms are 0."""
    (q0, z0), (q1, z1) = x0, x1
    on = boundary.on
    q_mid, dq = 0.5 * (q0 + q1), q1 - q0
    outside = functools.partial(outside_energy, beam, boundary=boundary)
    grad_q, k_dq = jax.jvp(jax.grad(outside), (q_mid,), (dq,))
    u1, grad_q1 = jax.value_and_grad(outside)(q1)
    dofs_of = functools.partial(element_dofs, beam, element=boundary.index)
    dq_e = jax.jvp(dofs_of, (q_mid,), (dq,))[1].reshape(-1)
    scatter = jax.vjp(dofs_of, q_mid)[1]  # an element vector onto q (dofs_of is affine)
    energies, grads, hess = jax.vmap(lambda q, z: split_derivatives(beam, dofs_of(q), z))(
        jnp.stack([q_mid, q1]), jnp.stack([0.5 * (z0 + z1), z1])
    )

    def onto_q(vector8):
        return jnp.where(on, scatter(vector8.reshape(2, 4))[0], 0.0)

    return (
        grad_q + onto_q(grads[0, :8]),
        k_dq + onto_q(small_product(hess[0, :8, :8], dq_e)),
        small_product(hess[0, 8:, :8], dq_e),
        u1 + jnp.where(on, energies[1], 0.0),
        grad_q1 + onto_q(grads[1, :8]),
        jnp.where(on, grads[1, 8:], 0.0),
        hess,
    )
