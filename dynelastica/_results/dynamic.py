"""Result of a dynamic scene: the saved time series, the path at its points, the static reference
(docs/results.md, "Dynamic runs")."""

from __future__ import annotations

import dataclasses

import numpy as np

from .._dynamics.simulate import Trajectory
from .._scene.schema import Scene
from .._static.base import PathSolution
from .._status import Status


@dataclasses.dataclass(frozen=True)
class DynamicResult:
    """Everything a dynamic scene produced.

    Attributes:
        scene: the scene run.
        trajectory: the saves (``time`` ps, ``outputs``), the final state, steps and diffrax result.
        modal_angular_frequency: transverse natural frequencies of the initial state (rad/ps), or None.
        path: at the times the load path passes its points, the same quantities as a static run
            (force, deflection, rippled_length, time), so dynamic and static files compare directly.
        dt: the step, ps; solver: its name; wall_time: s.
        static: the static (rate → 0) solution of the same path, or None.
        status, message: how the run ended (:class:`Status`) and where/why.
        element_length: of the beam, nm (three-point: of the half model, arc length from the centre).
        solver_reason: why ``dynamics.solver = "auto"`` picked ``solver`` ("" when the scene named it).
    """

    scene: Scene
    trajectory: Trajectory
    modal_angular_frequency: np.ndarray | None
    path: dict[str, np.ndarray] | None
    dt: float
    solver: str
    wall_time: float
    static: PathSolution | None = None
    status: Status = Status.COMPLETE
    message: str = ""
    element_length: float = float("nan")
    solver_reason: str = ""
