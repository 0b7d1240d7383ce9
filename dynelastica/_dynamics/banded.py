"""Block-tridiagonal linear algebra for the implicit solver's O(N) Newton solve (implicit.py).

A :class:`BlockTridiagonal` matrix of small (here 4×4 node) blocks, factorised without pivoting by
block cyclic reduction (:class:`CyclicReduction`) or block Thomas scans (:class:`BlockThomas`); both O(N).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float


# --- block-tridiagonal linear algebra ---------------------------------------------------------------
# 4×4 products written as broadcast-multiply-sum: XLA fuses them, where batched dot_general of tiny
# matrices (and LAPACK calls per block) measured 3–4× slower on CPU.
def _mm(a, b):
    return jnp.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)


def _mv(a, x):
    return jnp.sum(a * x[..., None, :], axis=-1)


def _inverse(a):
    """Batched inverse of small blocks by unrolled Gauss–Jordan without pivoting (the pivot blocks of
    an SPD or diagonally dominant matrix are SPD / dominant; elimination is scaling-invariant)."""
    n = a.shape[-1]
    m = jnp.concatenate([a, jnp.broadcast_to(jnp.eye(n), a.shape)], axis=-1)
    for k in range(n):
        row = m[..., k, :] / m[..., k, k : k + 1]
        m = m - m[..., :, k, None] * row[..., None, :]
        m = m.at[..., k, :].set(row)
    return m[..., n:]


class BlockTridiagonal(eqx.Module):
    """A block-tridiagonal matrix: ``diagonal`` (n, b, b), ``lower`` (n−1, b, b) = block (i+1, i),
    ``upper`` (n−1, b, b) = block (i, i+1). Vectors are (n, b)."""

    diagonal: Float[Array, "n b b"]
    lower: Float[Array, "n1 b b"]
    upper: Float[Array, "n1 b b"]

    def __add__(self, other: BlockTridiagonal) -> BlockTridiagonal:
        return jax.tree_util.tree_map(jnp.add, self, other)

    def __mul__(self, scalar) -> BlockTridiagonal:
        return jax.tree_util.tree_map(lambda a: scalar * a, self)

    __rmul__ = __mul__

    def matvec(self, x: Float[Array, "n b"]) -> Float[Array, "n b"]:
        y = _mv(self.diagonal, x)
        y = y.at[1:].add(_mv(self.lower, x[:-1]))
        return y.at[:-1].add(_mv(self.upper, x[1:]))

    def dense(self) -> Float[Array, "nb nb"]:
        n, b = self.diagonal.shape[0], self.diagonal.shape[1]
        out = jnp.zeros((n, b, n, b))
        i = jnp.arange(n)
        out = out.at[i, :, i, :].set(self.diagonal)
        out = out.at[i[1:], :, i[:-1], :].set(self.lower).at[i[:-1], :, i[1:], :].set(self.upper)
        return out.reshape(n * b, n * b)


class CyclicReduction(eqx.Module):
    """Block cyclic reduction of a :class:`BlockTridiagonal` (no pivoting: for SPD or block diagonally
    dominant matrices). O(N) work in log₂N vectorised levels, which avoids the per-row loop overhead of
    the :class:`BlockThomas` scan (measured 1.5× faster per step at 128 elements) but compiles slower."""

    levels: tuple[tuple[Array, ...], ...]
    last_inverse: Array
    size: int = eqx.field(static=True)
    padded: int = eqx.field(static=True)

    def __init__(self, a: BlockTridiagonal):
        n, b = a.diagonal.shape[0], a.diagonal.shape[1]
        padded = 1
        while padded < n:
            padded = 2 * padded + 1  # 2^k − 1 blocks: every level keeps the odd ones
        pad, zero = padded - n, jnp.zeros((1, b, b))
        lower = jnp.concatenate([zero, a.lower, jnp.zeros((pad, b, b))])  # row i: block (i, i−1)
        upper = jnp.concatenate([a.upper, zero, jnp.zeros((pad, b, b))])  # row i: block (i, i+1)
        diagonal = jnp.concatenate([a.diagonal, jnp.broadcast_to(jnp.eye(b), (pad, b, b))])
        levels = []
        while diagonal.shape[0] > 1:
            even_inv = _inverse(diagonal[0::2])
            lo_e, up_e = lower[0::2], upper[0::2]
            alpha = -_mm(lower[1::2], even_inv[:-1])
            beta = -_mm(upper[1::2], even_inv[1:])
            diagonal = diagonal[1::2] + _mm(alpha, up_e[:-1]) + _mm(beta, lo_e[1:])
            lower, upper = _mm(alpha, lo_e[:-1]), _mm(beta, up_e[1:])
            levels.append((even_inv, lo_e, up_e, alpha, beta))
        self.levels, self.last_inverse, self.size, self.padded = tuple(levels), _inverse(diagonal), n, padded

    def solve(self, rhs: Float[Array, "n b"]) -> Float[Array, "n b"]:
        b = rhs.shape[-1]
        r, evens = jnp.concatenate([rhs, jnp.zeros((self.padded - self.size, b))]), []
        for _, _, _, alpha, beta in self.levels:
            evens.append(r[0::2])
            r = r[1::2] + _mv(alpha, r[0::2][:-1]) + _mv(beta, r[0::2][1:])
        x = _mv(self.last_inverse, r)
        for (even_inv, lo_e, up_e, _, _), r_e in zip(reversed(self.levels), reversed(evens), strict=True):
            neighbours = jnp.concatenate([jnp.zeros((1, b)), x, jnp.zeros((1, b))])
            x_e = _mv(even_inv, r_e - _mv(lo_e, neighbours[:-1]) - _mv(up_e, neighbours[1:]))
            x = jnp.concatenate([jnp.stack([x_e[:-1], x], axis=1).reshape(-1, b), x_e[-1:]])
        return x[: self.size]


class BlockThomas(eqx.Module):
    """Block Thomas (block LU without pivoting) of a :class:`BlockTridiagonal`: the factorisation and
    each of the two substitution sweeps are a ``jax.lax.scan`` over the n block rows, O(N)."""

    pivot_inverses: Array
    multipliers: Array
    upper: Array

    def __init__(self, a: BlockTridiagonal):
        def eliminate(pivot_inv, row):
            diagonal, lower, upper_prev = row
            multiplier = _mm(lower, pivot_inv)
            pivot_inv = _inverse(diagonal - _mm(multiplier, upper_prev))
            return pivot_inv, (pivot_inv, multiplier)

        first = _inverse(a.diagonal[0])
        _, (pivots, self.multipliers) = jax.lax.scan(eliminate, first, (a.diagonal[1:], a.lower, a.upper))
        self.pivot_inverses, self.upper = jnp.concatenate([first[None], pivots]), a.upper

    def solve(self, rhs: Float[Array, "n b"]) -> Float[Array, "n b"]:
        def forward(y, row):
            multiplier, r = row
            y = r - _mv(multiplier, y)
            return y, y

        _, ys = jax.lax.scan(forward, rhs[0], (self.multipliers, rhs[1:]))
        ys = jnp.concatenate([rhs[:1], ys])
        last = _mv(self.pivot_inverses[-1], ys[-1])

        def backward(x_next, row):
            pivot_inv, upper, y = row
            x = _mv(pivot_inv, y - _mv(upper, x_next))
            return x, x

        _, xs = jax.lax.scan(backward, last, (self.pivot_inverses[:-1], self.upper, ys[:-1]), reverse=True)
        return jnp.concatenate([xs, last[None]])


FACTORISATIONS = {"cyclic": CyclicReduction, "thomas": BlockThomas}


def solve_block_tridiagonal(a: BlockTridiagonal, rhs: Float[Array, "n b"], method: str = "cyclic") -> Array:
    """Solve a x = rhs by cyclic reduction (``"cyclic"``) or the block-Thomas scans (``"thomas"``)."""
    return FACTORISATIONS[method](a).solve(rhs)
