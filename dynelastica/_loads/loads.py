"""Loads on the beam, each giving a generalised force vector on the free DOFs (docs/dynamics.md §2).

All are functions of (t, q), pure and jit-able. Forces in nN, distributed forces in nN/nm.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._beam.beam import Beam, _basis_values
from .._beam.mesh import hermite_basis
from .._custom_types import Scalar
from .._errors import DynelasticaError
from .time_functions import AbstractTimeFunction


class AbstractLoad(eqx.Module):
    """A load: ``generalised_force(beam, t, q)`` is its virtual-work-consistent force on the free DOFs."""

    @abc.abstractmethod
    def generalised_force(self, beam: Beam, t: Scalar, q: Float[Array, " dofs"]) -> Float[Array, " dofs"]: ...


def _unit(direction) -> Array:
    d = np.asarray(direction, dtype=float)
    if d.shape != (2,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
        raise DynelasticaError(f"a load direction must be a non-zero 2-vector; got {direction!r}")
    return jnp.asarray(d / np.linalg.norm(d))


def _nodal_to_free(beam: Beam, nodal: Float[Array, "nodes 4"]) -> Float[Array, " dofs"]:
    return nodal.reshape(-1)[beam.free]


class NodalForce(AbstractLoad):
    """A dead force of fixed direction on a node: magnitude(t) · direction (nN). ``node = -1`` is the
    free end (a dead tip load); ``node = 0`` the first node (e.g. the centre of a three-point half model)."""

    direction: Array
    magnitude: AbstractTimeFunction
    node: int = eqx.field(static=True)

    def __init__(self, direction, magnitude: AbstractTimeFunction, node: int = -1):
        self.direction = _unit(direction)
        self.magnitude = magnitude
        self.node = node

    def generalised_force(self, beam, t, q):
        nodal = jnp.zeros((beam.mesh.nodes, 4)).at[self.node, 0:2].set(self.magnitude(t) * self.direction)
        return _nodal_to_free(beam, nodal)


class NodeSpring(AbstractLoad):
    """Prescribe y = target(t) (nm) at a node through a stiff spring (nN/nm), e.g. displacement
    control of a three-point centre; the spring force is the reaction a displacement-controlled
    indenter would measure."""

    target: AbstractTimeFunction
    stiffness: Scalar
    node: int = eqx.field(static=True)

    def __init__(self, target: AbstractTimeFunction, stiffness, node: int = 0):
        self.target = target
        self.stiffness = jnp.asarray(stiffness, dtype=float)
        self.node = node

    def spring_force(self, beam, t, q) -> Scalar:
        return -self.stiffness * (beam.assemble(q)[self.node, 1] - self.target(t))

    def generalised_force(self, beam, t, q):
        nodal = jnp.zeros((beam.mesh.nodes, 4)).at[self.node, 1].set(self.spring_force(beam, t, q))
        return _nodal_to_free(beam, nodal)


class DistributedForce(AbstractLoad):
    """A uniform force per reference length, magnitude(t) · direction (nN/nm), e.g. an electrostatic drive."""

    direction: Array
    magnitude: AbstractTimeFunction

    def __init__(self, direction, magnitude: AbstractTimeFunction):
        self.direction = _unit(direction)
        self.magnitude = magnitude

    def generalised_force(self, beam, t, q):
        h = beam.mesh.element_length
        xi, w = np.polynomial.legendre.leggauss(3)
        n, _, _ = hermite_basis(0.5 * (xi + 1), h)
        local = h * np.einsum("g,gk->k", 0.5 * w, n)  # ∫ N ds: (value_a, slope_a, value_b, slope_b)
        unit = np.zeros((beam.mesh.nodes, 2))  # per node (value, slope) weights
        for e in range(beam.mesh.elements):
            unit[e] += local[0:2]
            unit[e + 1] += local[2:4]
        unit = jnp.asarray(unit)
        force = self.magnitude(t) * self.direction
        nodal = jnp.concatenate([unit[:, 0:1] * force[None, :], unit[:, 1:2] * force[None, :]], axis=1)
        return _nodal_to_free(beam, nodal)


def point_at_abscissa(beam: Beam, q: Float[Array, " dofs"], abscissa) -> tuple[Array, Array]:
    """(element, ξ) of the material point whose current x equals ``abscissa`` (nm).

    The element is found from the nodal x (assumed increasing along the tube), then ξ by Newton on
    the cubic x(ξ) from the linear estimate. Not differentiated: loads apply at that point.
    """
    nodal = jax.lax.stop_gradient(beam.assemble(q))
    h = beam.mesh.element_length
    x = nodal[:, 0]
    e = jnp.clip(jnp.searchsorted(x, abscissa) - 1, 0, beam.mesh.elements - 1)
    a, b = nodal[e], nodal[e + 1]
    xi = jnp.clip((abscissa - a[0]) / jnp.where(b[0] > a[0], b[0] - a[0], 1.0), 0.0, 1.0)

    def newton(_, xi):
        n = _basis_values(xi, h)
        value = n[0] * a[0] + n[1] * a[2] + n[2] * b[0] + n[3] * b[2]
        slope = (
            (-6 * xi + 6 * xi**2) / h * a[0]
            + (1 - 4 * xi + 3 * xi**2) * a[2]
            + (6 * xi - 6 * xi**2) / h * b[0]
            + (-2 * xi + 3 * xi**2) * b[2]
        ) * h
        return jnp.clip(xi - (value - abscissa) / jnp.where(slope != 0, slope, 1.0), 0.0, 1.0)

    return e, jax.lax.fori_loop(0, 8, newton, xi)


def _point_force(beam: Beam, e, xi, force) -> Float[Array, " dofs"]:
    n = _basis_values(xi, beam.mesh.element_length)
    nodal = jnp.zeros((beam.mesh.nodes, 4))
    nodal = nodal.at[e, 0:2].add(n[0] * force).at[e, 2:4].add(n[1] * force)
    nodal = nodal.at[e + 1, 0:2].add(n[2] * force).at[e + 1, 2:4].add(n[3] * force)
    return _nodal_to_free(beam, nodal)


def deflection_at_abscissa(beam: Beam, q, abscissa) -> Scalar:
    """y of the material point currently at x = ``abscissa``, nm."""
    e, xi = point_at_abscissa(beam, q, abscissa)
    s = (e + xi) * beam.mesh.element_length
    return beam.position(q, s)[1]


class PointForceAtAbscissa(AbstractLoad):
    """A vertical force magnitude(t) (nN) on whichever material point is at x = ``abscissa``.

    The dynamic counterpart of the static cantilever/three-point load (docs/model.md §5): a frictionless
    point contact that the tube slides along, the force kept vertical as in Arroyo & Arias 2008.
    """

    abscissa: Scalar
    magnitude: AbstractTimeFunction

    def __init__(self, abscissa, magnitude: AbstractTimeFunction):
        self.abscissa = jnp.asarray(abscissa, dtype=float)
        self.magnitude = magnitude

    def generalised_force(self, beam, t, q):
        e, xi = point_at_abscissa(beam, q, self.abscissa)
        return _point_force(beam, e, xi, self.magnitude(t) * jnp.array([0.0, 1.0]))


class PrescribedDeflectionAtAbscissa(AbstractLoad):
    """Prescribe y = deflection(t) (nm) at x = ``abscissa`` through a stiff vertical spring (nN/nm).

    The contact force −k (y − deflection(t)) is what a displacement-controlled tip exerts; results report
    the measured y and this force, so the spring's compliance does not bias force–deflection curves.
    """

    abscissa: Scalar
    deflection: AbstractTimeFunction
    stiffness: Scalar

    def __init__(self, abscissa, deflection: AbstractTimeFunction, stiffness):
        self.abscissa = jnp.asarray(abscissa, dtype=float)
        self.deflection = deflection
        self.stiffness = jnp.asarray(stiffness, dtype=float)

    def contact_force(self, beam, t, q) -> Scalar:
        return -self.stiffness * (deflection_at_abscissa(beam, q, self.abscissa) - self.deflection(t))

    def generalised_force(self, beam, t, q):
        e, xi = point_at_abscissa(beam, q, self.abscissa)
        return _point_force(beam, e, xi, self.contact_force(beam, t, q) * jnp.array([0.0, 1.0]))
