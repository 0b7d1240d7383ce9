"""Dynamic problems: the inertial counterparts of the static cantilever, three-point and tip-load
problems (docs/dynamics.md §2, docs/scenes.md "Dynamic scenes").

A problem holds its geometry (nm) and knows how to build its beam (mesh and support), the loads that
drive it along a load path, what to read off a state to compare with the static path, and its rate → 0
reference (the static problem). Concrete problems register under their scene name in
``DYNAMIC_PROBLEMS`` on definition, as the static ones do in ``STATIC_PROBLEMS``; adding one is one
new class here.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any, ClassVar

import equinox as eqx
import numpy as np

from .._beam.beam import Beam
from .._beam.supports import Clamped, SymmetryPlane
from .._errors import DynelasticaError
from .._loads.loads import (
    NodalForce,
    NodeSpring,
    PointForceAtAbscissa,
    PrescribedDeflectionAtAbscissa,
    deflection_at_abscissa,
)
from .._loads.time_functions import Constant, PiecewiseLinear
from .._static.base import AbstractStaticProblem
from .._static.cantilever import Cantilever, ThreePoint
from .._static.path import LoadPath
from .._static.tip_load import TipLoad
from .._tube import Tube
from .build import beam_of

#: Default contact (penalty) stiffness, as a multiple of the beam's own stiffness at the contact.
CONTACT_STIFFNESS_FACTOR = 1e3

#: scene name → dynamic problem class (filled on definition)
DYNAMIC_PROBLEMS: dict[str, type[AbstractDynamicProblem]] = {}


class PathReader(eqx.Module):
    """Reads (force nN, deflection nm) of the load path off a state. A module, not a closure, so
    that every run of one scene structure hits the same compiled integration (durations, loads and
    parameters are its data)."""

    kind: str = eqx.field(static=True)
    ell: float
    history: PiecewiseLinear
    load: object

    def __call__(self, system, t, y):
        beam, q = system.beam, y.q
        if self.kind == "tip-load":
            return self.history(t), beam.tip(q)[1]
        deflection = deflection_at_abscissa(beam, q, self.ell)
        if self.kind.startswith("three-point"):
            deflection = deflection - beam.assemble(q)[0, 1]
        if self.kind.endswith("-force"):
            return self.history(t), deflection
        if self.kind == "cantilever-deflection":
            return self.load.contact_force(beam, t, q), deflection
        return -2.0 * self.load.spring_force(beam, t, q), deflection


def _contact_stiffness(beam: Beam, ell: float, contact_stiffness: float | None) -> float:
    if contact_stiffness is not None:
        return contact_stiffness
    return CONTACT_STIFFNESS_FACTOR * 3.0 * float(beam.bending.branch_moment(1.0)) / ell**3


class AbstractDynamicProblem(eqx.Module):
    """A dynamic boundary-value problem: beam, supports and the loads of a path.

    Class attributes (what a scene may say about it): ``scene_name``, ``geometry_keys`` (its
    ``[geometry]`` keys), ``required_keys``, ``path_controls``; ``rippled_factor`` scales the beam's
    rippled length to the whole tube's (2 for a symmetric half model).
    """

    scene_name: ClassVar[str | None] = None
    geometry_keys: ClassVar[tuple[str, ...]] = ()
    required_keys: ClassVar[tuple[str, ...]] = ()
    path_controls: ClassVar[tuple[str, ...]] = ("force", "deflection")
    rippled_factor: ClassVar[float] = 1.0

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("scene_name")
        if isinstance(name, str):
            DYNAMIC_PROBLEMS[name] = cls

    @classmethod
    def from_tables(cls, geometry: Mapping[str, Any]) -> AbstractDynamicProblem:
        """The problem of a scene's ``[geometry]`` table (its keys are the constructor's arguments)."""
        return cls(**geometry)

    @abc.abstractmethod
    def beam(self, tube: Tube, law, elements: int, phase_state: bool) -> Beam:
        """The discretised beam (``law``: its name or instance decides the bending energy)."""

    @abc.abstractmethod
    def path_loads(self, beam: Beam, path: LoadPath, duration: float, contact_stiffness: float | None):
        """(loads, :class:`PathReader`) that drive ``beam`` along ``path`` over ``duration`` ps."""

    @abc.abstractmethod
    def static_problem(self) -> AbstractStaticProblem:
        """The static problem of the same geometry: the rate → 0 reference of a path."""

    def check_path(self, path: LoadPath | None) -> None:
        """Raise where this geometry cannot follow ``path`` (None: a free or driven vibration)."""


class DynamicCantilever(AbstractDynamicProblem):
    """A clamped tube of ``length`` nm; a path loads the material point at abscissa x = ``load_at``
    (default: the tip) with a vertical force, or prescribes its deflection through a stiff spring."""

    scene_name = "cantilever"
    geometry_keys = ("length", "load_at")
    required_keys = ("length",)

    length: float = eqx.field(static=True)
    load_at: float = eqx.field(static=True)

    def __init__(self, length: float, load_at: float | None = None):
        self.length = float(length)
        self.load_at = self.length if load_at is None else float(load_at)

    def check_path(self, path):
        if path is not None and self.load_at >= self.length:
            raise DynelasticaError(
                f"geometry.length ({self.length} nm) must exceed geometry.load_at ({self.load_at} nm) in "
                "a dynamic cantilever: the tube must reach the abscissa ℓ as it bends"
            )

    def beam(self, tube, law, elements, phase_state):
        return beam_of(tube, law, self.length, elements, support=Clamped(), phase_state=phase_state)

    def path_loads(self, beam, path, duration, contact_stiffness):
        history = PiecewiseLinear.path(np.asarray(path.values), duration)
        if path.control == "force":
            load = PointForceAtAbscissa(self.load_at, history)
            return [load], PathReader("cantilever-force", self.load_at, history, load)
        k = _contact_stiffness(beam, self.load_at, contact_stiffness)
        load = PrescribedDeflectionAtAbscissa(self.load_at, history, k)
        return [load], PathReader("cantilever-deflection", self.load_at, history, load)

    def static_problem(self):
        return Cantilever(self.load_at, self.length)


class DynamicThreePoint(AbstractDynamicProblem):
    """Three-point bending as its symmetric half: the centre held by :class:`SymmetryPlane`, the tube
    sliding on a support at x = ``load_at`` (a prescribed zero deflection), half the central force on
    node 0 or the central deflection through a spring. ``length`` (default 2.5·load_at) must exceed
    the support span 2·load_at."""

    scene_name = "three-point"
    geometry_keys = ("load_at", "length")
    required_keys = ("load_at",)
    rippled_factor = 2.0

    load_at: float = eqx.field(static=True)
    length: float = eqx.field(static=True)

    def __init__(self, load_at: float, length: float | None = None):
        self.load_at = float(load_at)
        self.length = 2.5 * self.load_at if length is None else float(length)
        if self.length <= 2 * self.load_at:
            raise DynelasticaError(
                f"geometry.length ({self.length} nm) must exceed 2·load_at ({2 * self.load_at} nm) in a "
                "dynamic three-point scene: the tube slides inward on the supports as it bends"
            )

    def beam(self, tube, law, elements, phase_state):
        half = self.length / 2
        return beam_of(tube, law, half, elements, support=SymmetryPlane(), phase_state=phase_state)

    def path_loads(self, beam, path, duration, contact_stiffness):
        history = PiecewiseLinear.path(np.asarray(path.values), duration)
        k = _contact_stiffness(beam, self.load_at, contact_stiffness)
        loads = [PrescribedDeflectionAtAbscissa(self.load_at, Constant(0.0), k)]
        if path.control == "force":  # half the total central force on the half model, downwards
            half = PiecewiseLinear.path(0.5 * np.asarray(path.values), duration)
            loads.append(NodalForce((0.0, -1.0), half, 0))
            return loads, PathReader("three-point-force", self.load_at, history, None)
        centre = NodeSpring(PiecewiseLinear.path(-np.asarray(path.values), duration), k, node=0)
        loads.append(centre)
        return loads, PathReader("three-point-deflection", self.load_at, history, centre)

    def static_problem(self):
        return ThreePoint(self.load_at, self.length)


class DynamicTipLoad(AbstractDynamicProblem):
    """A clamped tube of ``length`` nm under a dead tip force of fixed direction ``load_angle``
    (degrees from the clamp axis, default 90); paths prescribe the force only."""

    scene_name = "tip-load"
    geometry_keys = ("length", "load_angle")
    required_keys = ("length",)
    path_controls = ("force",)

    length: float = eqx.field(static=True)
    load_angle: float = eqx.field(static=True)

    def __init__(self, length: float, load_angle: float = 90.0):
        self.length, self.load_angle = float(length), float(load_angle)

    def check_path(self, path):
        if path is not None and path.control != "force":
            raise DynelasticaError(
                "a dynamic tip-load scene supports path.force only (a dead tip load of fixed direction)"
            )

    def beam(self, tube, law, elements, phase_state):
        return beam_of(tube, law, self.length, elements, support=Clamped(), phase_state=phase_state)

    def path_loads(self, beam, path, duration, contact_stiffness):
        history = PiecewiseLinear.path(np.asarray(path.values), duration)
        angle = np.deg2rad(self.load_angle)
        direction = (float(np.cos(angle)), float(np.sin(angle)))
        return [NodalForce(direction, history, -1)], PathReader("tip-load", self.length, history, None)

    def static_problem(self):
        return TipLoad(length=self.length, load_angle=self.load_angle)
