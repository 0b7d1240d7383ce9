"""Result of a study: one result (or none) and one status per lane (docs/results.md, "Studies")."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from .._status import Status, worst

if TYPE_CHECKING:
    from .._scene.study import Study


@dataclasses.dataclass(frozen=True)
class StudyRun:
    """What a study produced, lane by lane.

    Attributes:
        study: the :class:`Study` (its axes, lanes and coordinates).
        results: per lane, the lane's result (as :func:`dynelastica.solve_scene` gives it), or None for
            a lane not run (``pending``: the study was interrupted before it) or one that raised
            (``failed``, its message says why).
        statuses: per lane, a :class:`Status`, or None for a pending lane.
        messages: per lane, why it is not complete ("" when it is).
        wall_time: s, this call's (a resumed study's lanes from the file are not counted again).
        status: the study's: ``interrupted`` while lanes are pending, else the worst lane status.
        message: a summary naming the lanes that are not complete.
    """

    study: Study
    results: tuple[Any, ...]
    statuses: tuple[Status | None, ...]
    messages: tuple[str, ...]
    wall_time: float
    status: Status = Status.COMPLETE
    message: str = ""

    def __len__(self) -> int:
        return len(self.results)

    def coordinate(self, key: str) -> np.ndarray:
        """The values of study axis ``key`` lane by lane (an object array for tables)."""
        if key not in self.study.keys:
            raise KeyError(f"{key!r} is not a study axis; the axes are {', '.join(self.study.keys)}")
        values = [c[key] for c in self.study.coordinates]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            return np.asarray(values, dtype=float)
        out = np.empty(len(values), dtype=object)
        out[:] = values
        return out

    def lanes(self, **where) -> list[int]:
        """Indices of the lanes whose coordinates equal ``where`` (axis keys with dots as ``__``:
        ``run.lanes(tube__preset="20-walled")``)."""
        wanted = {key.replace("__", "."): value for key, value in where.items()}
        for key in wanted:
            if key not in self.study.keys:
                raise KeyError(f"{key!r} is not a study axis; the axes are {', '.join(self.study.keys)}")
        return [
            k
            for k, coords in enumerate(self.study.coordinates)
            if all(coords[key] == value for key, value in wanted.items())
        ]

    @property
    def pending(self) -> list[int]:
        return [k for k, s in enumerate(self.statuses) if s is None]


def study_status(statuses, messages, labels) -> tuple[Status, str]:
    """(the study's status, its message) from the lanes'."""
    pending = [k for k, s in enumerate(statuses) if s is None]
    bad = [k for k, s in enumerate(statuses) if s is not None and s != Status.COMPLETE]
    parts = [f"lane {k} ({labels[k]}): {statuses[k].value}: {messages[k]}" for k in bad]
    if pending:
        parts.insert(0, f"{len(pending)} of {len(statuses)} lanes not run (resume to run them)")
        return Status.INTERRUPTED, "; ".join(parts)
    return worst(*(s for s in statuses if s is not None)), "; ".join(parts)
