"""Natural frequencies and mode shapes of the linearised beam about an equilibrium (docs/dynamics.md §3)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from .._jax import compiled
from .beam import Beam


class Modes(eqx.Module):
    """Result of :func:`modal_analysis`.

    Attributes:
        angular_frequency: ω_n, rad/ps, ascending.
        shapes: mass-normalised mode shapes as columns over the free DOFs (φᵀ M φ = 1).
    """

    angular_frequency: Float[Array, " modes"]
    shapes: Float[Array, "dofs modes"]


def stiffness_matrix(beam: Beam, q: Float[Array, " dofs"]) -> Float[Array, "dofs dofs"]:
    """Exact Hessian of the discrete elastic energy at ``q`` (jax.hessian)."""
    return jax.hessian(beam.elastic_energy)(q)


@compiled
def modal_analysis(
    beam: Beam,
    q: Float[Array, " dofs"] | None = None,
    modes: int | None = None,
    stiffness_shift: Float[Array, "dofs dofs"] | None = None,
) -> Modes:
    """Frequencies and mode shapes of small oscillations about the equilibrium ``q`` (default: rest).

    Solves K φ = ω² M φ with K the exact Hessian of the discrete energy (plus ``stiffness_shift``,
    e.g. the load stiffness of a follower force) and M the consistent mass matrix, through the
    Cholesky factor of M. Negative eigenvalues (an unstable equilibrium) give ω = NaN.
    """
    q = beam.rest() if q is None else q
    k = stiffness_matrix(beam, q)
    if stiffness_shift is not None:
        k = k + stiffness_shift
    m = beam.mass_matrix()
    chol = jnp.linalg.cholesky(m)
    a = jax.scipy.linalg.solve_triangular(chol, k, lower=True)
    a = jax.scipy.linalg.solve_triangular(chol, a.T, lower=True).T
    a = 0.5 * (a + a.T)
    eigenvalues, vectors = jnp.linalg.eigh(a)
    shapes = jax.scipy.linalg.solve_triangular(chol.T, vectors, lower=False)
    omega = jnp.where(eigenvalues >= 0, jnp.sqrt(jnp.abs(eigenvalues)), jnp.nan)
    if modes is not None:
        omega, shapes = omega[:modes], shapes[:, :modes]
    return Modes(angular_frequency=omega, shapes=shapes)
