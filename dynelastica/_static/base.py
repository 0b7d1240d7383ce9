"""The abstract static problem and the solution of a whole load path."""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any, ClassVar

import equinox as eqx
from jaxtyping import Array, Bool, Float

from .._custom_types import PathArray
from .._material import QuasiStaticMaterial
from .path import LoadPath


class PathSolution(eqx.Module):
    """Equilibria along a load path (docs/results.md, group ``/path``).

    Attributes:
        force: nN. Cantilever: the applied force; three-point: the TOTAL central force; tip-load:
            the tip force magnitude; forest: the total vertical indenter force; uniform moment: 0.
        deflection: nm. Deflection of the load point relative to the clamp or the supports
            (forest: penetration depth; uniform moment: transverse tip deflection of the arc).
        rippled_length: nm of tube (arc length) in the rippled phase, summed over the tube(s).
        extras: further per-point datasets, name → array (first axis = path points).
        units: name → unit string for every entry of ``extras``.
    """

    force: PathArray
    deflection: PathArray
    rippled_length: PathArray
    extras: dict[str, Array]
    units: dict[str, str] = eqx.field(static=True)


class Shapes(eqx.Module):
    """Deformed centrelines at selected path points (docs/results.md, group ``/shape``).

    Attributes:
        path_index: which path points, shape (k,).
        x, y: node coordinates, nm, shape (k, nodes); x along the undeformed axis.
        rippled: whether each node lies in the rippled phase, shape (k, nodes).
    """

    path_index: Array
    x: Float[Array, "k nodes"]
    y: Float[Array, "k nodes"]
    rippled: Bool[Array, "k nodes"]


#: scene name → static problem class: every concrete problem with a ``scene_name`` is registered on
#: definition (as ``kinetics.REGISTRY`` does for laws); the scene layer looks problems up here.
STATIC_PROBLEMS: dict[str, type[AbstractStaticProblem]] = {}


class AbstractStaticProblem(eqx.Module):
    """A quasi-static boundary-value problem solved along a load path.

    Concrete problems are final eqx.Modules holding the geometry (nm). ``solve`` is pure JAX: it
    can be jitted, vmapped over materials, and differentiated with respect to B, C̄, a.

    Class attributes (what a scene may say about the problem; docs/scenes.md):
        scene_name: the scene's ``problem`` value (registered in ``STATIC_PROBLEMS``).
        geometry_keys: the keys its ``[geometry]`` table accepts; ``required_keys`` must be there.
        path_controls: the control keys its ``[path]`` table accepts.

    Adding a problem is one new class with these attributes, ``solve`` and ``shapes`` (and
    ``from_tables`` where the scene's keys are not the constructor's arguments).
    """

    scene_name: ClassVar[str | None] = None
    geometry_keys: ClassVar[tuple[str, ...]] = ()
    required_keys: ClassVar[tuple[str, ...]] = ()
    path_controls: ClassVar[tuple[str, ...]] = ()
    #: what a failed path point means for this problem, and what to change (in the result's message)
    failure_hint: ClassVar[str] = (
        "the boundary-value solve did not converge; lower the largest load or refine [path] points"
    )

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("scene_name")
        if isinstance(name, str):
            STATIC_PROBLEMS[name] = cls

    @classmethod
    def from_tables(cls, geometry: Mapping[str, Any], path: LoadPath | None = None) -> AbstractStaticProblem:
        """The problem of a scene's ``[geometry]`` table (its keys are the constructor's arguments)."""
        return cls(**geometry)

    @abc.abstractmethod
    def solve(self, material: QuasiStaticMaterial, path: LoadPath) -> PathSolution:
        """Equilibria at every point of ``path`` (the phase state is carried along it)."""

    @abc.abstractmethod
    def shapes(
        self, material: QuasiStaticMaterial, path: LoadPath, solution: PathSolution, indices: Array
    ) -> Shapes:
        """Deformed shapes at ``indices`` of a solved path (for figures)."""
