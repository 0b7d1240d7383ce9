"""The split element of a sharp phase boundary: its internal node and its energy (dynelastica/_beam/sharp.py).

An element split at x_b = ξ h into two Hermite sub-elements, rippled on [0, x_b] and smooth on
[x_b, h], joined C¹ at an internal node placed by z = (ξ, u_t, u_n, v) (sharp.py's module docstring
says why these variables and scalings). Everything here is a function of the element's 8 DOFs and z
alone; sharp.py builds the boundary's state, its placement and its events on it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .mesh import GAUSS_WEIGHTS, GAUSS_XI, hermite_basis, stretch_and_curvature
from .small import small_product

#: the largest shift along the tangent of the internal node, per unit of x̄ (``internal_nodes``)
ALONG = 1e-2

#: the unit Hermite basis's N' and N'' at the Gauss points, (4, 4) each (numpy constants, not traced)
_, _UNIT_DN, _UNIT_D2N = hermite_basis(GAUSS_XI, 1.0)


def _cubic(xi, length):
    """N and dN/ds (4,) of a Hermite element of ``length`` at one local ξ (a traced scalar)."""
    xi2 = xi * xi
    end = xi2 * (3.0 - 2.0 * xi)  # N₂; N₀ = 1 − N₂
    slope = 6.0 * xi * (1.0 - xi) / length  # dN₂/ds; dN₀/ds = −dN₂/ds
    n = jnp.stack([1.0 - end, length * xi * (1.0 - xi) ** 2, end, length * xi2 * (xi - 1.0)])
    dn = jnp.stack([-slope, (1.0 - xi) * (1.0 - 3.0 * xi), slope, xi * (3.0 * xi - 2.0)])
    return n, dn


def internal_nodes(dofs, h, z):
    """The internal node (x, y, x', y') of the split element with nodes ``dofs`` (2, 4), as a (2, 4)
    array: its position relative to the element's first node, and relative to its second. A sub-element of
    length ℓ ≪ h then takes differences of O(ℓ), not of the absolute positions (from absolute ones
    a 5e-5 nm sub-element's curvature would carry a roundoff of ~eps |r| / ℓ², 1 %). With
    d = r₁ − r₀ the cubic's position is N₁r₀' + N₃r₁' + N₂d from node 0 and N₁r₀' + N₃r₁' − N₀d from
    node 1, each O(ℓ) on its short side; its tangent, the turn and the shift are the same for both,
    computed once."""
    d = dofs[1, 0:2] - dofs[0, 0:2]
    n, dn = _cubic(z[0], h)
    slopes = n[1] * dofs[0, 2:4] + n[3] * dofs[1, 2:4]
    t = dn[2] * d + dn[1] * dofs[0, 2:4] + dn[3] * dofs[1, 2:4]  # dN₀/ds = −dN₂/ds
    bar = z[0] * (1 - z[0]) * h
    along = t / jnp.sqrt(jnp.sum(t**2))
    across = jnp.stack([-along[1], along[0]])
    turn = z[3] * bar
    cos, sin = jnp.cos(turn), jnp.sin(turn)
    # the shift along, a difference of stretch between the sub-elements, at most ALONG: a free one
    # let the rippled sub-element fold at a bound (measured, 12-element slow ramp: u_t = −1.44 at
    # ξ = 1e-5, a stretch of −0.44, a local minimum with ∂U/∂ξ = +1.5e5 aJ that held the boundary
    # at the clamp to 35 nN; the least energy there is at ξ = 0.85, u_t = 1.8e-5)
    shift = along * (ALONG * jnp.tanh(z[1] / ALONG) * bar) + across * (z[2] * bar**2)
    tangent = jnp.stack([cos * t[0] - sin * t[1], sin * t[0] + cos * t[1]])
    from_first = jnp.concatenate([slopes + n[2] * d + shift, tangent])
    from_second = jnp.concatenate([slopes - n[0] * d + shift, tangent])
    return jnp.stack([from_first, from_second])


def _sub_element_strains(node_a, node_b, length):
    """Stretch and bending strain at the Gauss points (4,) each of a Hermite sub-element of
    ``length`` nm (positions relative to any origin: only their difference enters). On a
    sub-element of length ℓ the basis is the unit one with each position divided by ℓ:
    r' = Σ N'ᵢ(ξ) cᵢ, r'' = Σ N''ᵢ(ξ) cᵢ / ℓ with c = (0, r'_a, (r_b − r_a)/ℓ, r'_b)."""
    scaled = jnp.stack([node_a[2:4], (node_b[0:2] - node_a[0:2]) / length, node_b[2:4]])
    d1, d2 = small_product(_UNIT_DN[:, 1:], scaled), small_product(_UNIT_D2N[:, 1:], scaled) / length
    return stretch_and_curvature(d1[:, 0], d1[:, 1], d2[:, 0], d2[:, 1])


def split_energy(beam, dofs, z):
    """Energy (aJ) of an element (nodes ``dofs`` (2, 4)) split at ξ = z[0], rippled on [0, x_b] (the
    rippled branch C|κ|^a continued), smooth (½Bκ²) on [x_b, h].

    The two sub-elements are one vmapped evaluation, and the internal node is computed once for
    both (:func:`internal_nodes`): every derivative of U(q, z) in the step (and in ``place``) is
    built from this function, so its size is the sharp step's (measured: 488 → 342 → 330 HLO ops,
    two calls, then a vmap over the node's origin, then this; docs/benchmarks.md, "a smaller split
    element")."""
    h = beam.mesh.element_length
    inner = internal_nodes(dofs, h, z)
    start, end = dofs[0].at[0:2].set(0.0), dofs[1].at[0:2].set(0.0)
    length = jnp.stack([z[0] * h, (1 - z[0]) * h])
    stretch, kappa = jax.vmap(_sub_element_strains)(
        jnp.stack([start, inner[1]]), jnp.stack([inner[0], end]), length
    )
    bending = beam.bending
    w = jnp.stack([bending.continued_rippled_energy(kappa[0]), bending.smooth_energy(kappa[1])])
    density = GAUSS_WEIGHTS[None, :] * (0.5 * beam.axial_stiffness * (stretch - 1.0) ** 2 + w)
    return jnp.sum(length * jnp.sum(density, axis=1))
