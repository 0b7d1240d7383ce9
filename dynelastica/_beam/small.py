"""Linear algebra on the few-by-few arrays of a split element (dynelastica/_beam/sharp.py).

XLA's CPU backend runs every HLO kernel as a thunk, and on arrays of 4 to 12 entries the thunk
costs far more than its arithmetic (perf of the warm 8-element energetic sharp step, 2026-12-24:
55 % of the samples in XLA's thunk runtime, 27 % in the kernels). The products here are broadcast
sums that XLA fuses with what is around them, and the symmetric solves are unrolled on scalars
(a 4×4 solve: 17 kernels of optimised HLO, measured, and no LAPACK call) instead of LAPACK's
eigendecomposition (the same profile: 10 % in OpenBLAS, its largest entries the tridiagonal QR of
the 4×4 eigendecompositions).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

#: a pivot of the Jacobi-scaled matrix (unit diagonal) at or below which :func:`cholesky_solve`
#: reports failure and the caller falls back to an eigendecomposition
PIVOT_MIN = 1e-8


def small_product(a, b):
    """a @ b for the few-by-few arrays of the split element, as a broadcast product and a sum (a
    vector is a row on the left, a column on the right). XLA's CPU backend hands each dot to a YNN
    kernel whose call costs far more than such a product; as products the sums fuse with what is
    around them. Measured (viscous law, 6 elements, 1280 steps, warm): the sharp run 3.73 → 1.66 s
    (2.01 s with the dots kept and every YNN fusion off, where the cells' run took 0.77 s, 0.75 s
    with them); docs/benchmarks.md, "the sharp step without YNN dot kernels"."""
    if a.ndim == 1:
        return jnp.sum(a * b) if b.ndim == 1 else jnp.sum(a[:, None] * b, axis=0)
    if b.ndim == 1:
        return jnp.sum(a * b[None, :], axis=1)
    return jnp.sum(a[:, :, None] * b[None, :, :], axis=1)


def cholesky_solve(a, b):
    """(x, ok): a x = b for a symmetric n×n ``a`` with unit diagonal in modulus (Jacobi-scaled) and
    ``b`` (n,) or (n, m), by a Cholesky factorisation unrolled on scalars (n static and small). ``ok``
    is False where a pivot is at most PIVOT_MIN (``a`` not positive definite, or nearly singular);
    x is then finite but meaningless."""
    n = a.shape[0]
    low = [[None] * n for _ in range(n)]
    ok = jnp.array(True)
    for j in range(n):
        pivot = a[j, j] - sum((low[j][k] ** 2 for k in range(j)), jnp.zeros((), a.dtype))
        ok = ok & (pivot > PIVOT_MIN)
        low[j][j] = jnp.sqrt(jnp.where(pivot > PIVOT_MIN, pivot, 1.0))
        for i in range(j + 1, n):
            dot = sum((low[i][k] * low[j][k] for k in range(j)), jnp.zeros((), a.dtype))
            low[i][j] = (a[i, j] - dot) / low[j][j]
    y = []
    for i in range(n):  # L y = b
        y.append((b[i] - sum((low[i][k] * y[k] for k in range(i)), jnp.zeros_like(b[i]))) / low[i][i])
    x = [None] * n
    for i in reversed(range(n)):  # Lᵀ x = y
        rest = sum((low[k][i] * x[k] for k in range(i + 1, n)), jnp.zeros_like(b[i]))
        x[i] = (y[i] - rest) / low[i][i]
    return jnp.stack(x), ok


def positive_definite(a):
    """Whether the symmetric few-by-few ``a`` is positive definite: its diagonal positive and the
    pivots of its Jacobi-scaled Cholesky factorisation (:func:`cholesky_solve`, whose solve XLA
    removes as unused) all past PIVOT_MIN."""
    diagonal = jnp.diag(a)
    scale = 1.0 / jnp.sqrt(jnp.where(diagonal > 0, diagonal, 1.0))
    _, ok = cholesky_solve(scale[:, None] * a * scale[None, :], jnp.zeros(a.shape[0], a.dtype))
    return jnp.all(diagonal > 0) & ok


def modulus_solve(a, b, floor: float = 1e-12):
    """|a|⁻¹ b for a symmetric few-by-few ``a`` with unit diagonal in modulus: the eigenvalues in
    modulus, each at least ``floor`` × the largest. Where ``a`` is positive definite (its pivots past
    PIVOT_MIN) that is a⁻¹ b, by :func:`cholesky_solve`; elsewhere by an eigendecomposition (a
    ``lax.cond``: the LAPACK call runs only there)."""

    def by_eigh(_):
        w, v = jnp.linalg.eigh(a)
        w = jnp.maximum(jnp.abs(w), floor * jnp.max(jnp.abs(w)))
        inverse_w = 1.0 / w if b.ndim == 1 else 1.0 / w[:, None]
        return small_product(v, inverse_w * small_product(v.T, b))

    x, ok = cholesky_solve(a, b)
    return jax.lax.cond(ok, lambda _: x, by_eigh, None)


def saddle_free_step(g, hess, free):
    """Newton step in Jacobi-scaled variables with the Hessian's eigenvalues in modulus (so it descends
    also where the element energy is not convex in z), the variables where ``free`` is 0 held."""
    g = g * free
    hess = hess * free[:, None] * free[None, :] + jnp.diag(1.0 - free) * jnp.max(jnp.abs(jnp.diag(hess)))
    scale = 1.0 / jnp.sqrt(jnp.maximum(jnp.abs(jnp.diag(hess)), 1e-300))
    return -scale * modulus_solve(scale[:, None] * hess * scale[None, :], scale * g), g


def scaled_modulus_inverse(k):
    """|K|⁻¹ of the split element's K_zz (dynelastica/_dynamics/implicit_sharp.py) by Jacobi scaling,
    the eigenvalues in modulus. Scaling: the internal node's stiffnesses fall towards a node as
    powers of x̄, while the scaled matrix at the least energy keeps
    eigenvalues 0.13–1.87 down to ξ = 1e-5 (8 elements, 20 nm). Modulus: a safeguard where z1 is
    not at a minimum (the first version measured its exact direction taking ξ out of the element
    while the energy pulled it in); at the least energy, where every iterate's z1 now is, K_zz is
    positive definite and this is K_zz⁻¹."""
    d = 1.0 / jnp.sqrt(jnp.maximum(jnp.abs(jnp.diag(k)), 1e-300))
    return d[:, None] * modulus_solve(d[:, None] * k * d[None, :], jnp.eye(4)) * d[None, :]
