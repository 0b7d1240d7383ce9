"""Results of static scenes: a load path, and the size-effect study (docs/results.md)."""

from __future__ import annotations

import dataclasses

from .._scene.schema import Scene
from .._static.base import PathSolution, Shapes
from .._static.path import LoadPath
from .._static.size_effect import SizeEffectEntry
from .._status import Status


@dataclasses.dataclass(frozen=True)
class StaticResult:
    """Everything a static scene produced (written by :func:`dynelastica.save`).

    Attributes:
        scene: the scene solved.
        path: the load path.
        solution: the equilibria along it; after a failure, the path points solved before it.
        harmonic: the harmonic (linear elastic) reference of the same path, or None; it may end
            earlier than ``solution`` (its own failure: then ``status`` is ``incomplete``).
        shapes: deformed shapes at selected path points, or None.
        status: how the solve ended (:class:`Status`); ``message`` says where and why.
    """

    scene: Scene
    path: LoadPath
    solution: PathSolution
    harmonic: PathSolution | None
    shapes: Shapes | None
    status: Status = Status.COMPLETE
    message: str = ""


@dataclasses.dataclass(frozen=True)
class StudyResult:
    """A size-effect study: one :class:`SizeEffectEntry` per tube."""

    scene: Scene
    entries: list[SizeEffectEntry]
    status: Status = Status.COMPLETE
    message: str = ""
