"""The rate-independent frictional law: boundaries move only when a well is destroyed."""

from __future__ import annotations

from typing import ClassVar

from .base import AbstractRateIndependentLaw


class Frictional(AbstractRateIndependentLaw):
    """f = f_M when a boundary advances, f = f_m when it retreats, f ∈ [f_m, f_M] at rest.

    Equivalently each material point keeps its phase until its well disappears: L → H where
    |M| > M_M, H → L where |M| < M_m (docs/model.md §4). The phase of every point must be carried
    along the load history, which produces hysteresis. In the beam its mobility is zero: the phase
    fraction of a cell changes only by well destruction (docs/kinetics.md §2).
    """

    name = "frictional"
    has_phase_state: ClassVar[bool] = True

    def static_driving_forces(self, bending):
        return bending.min_driving_force, bending.max_driving_force
