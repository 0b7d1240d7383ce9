"""The energetic (Maxwell) limit: f = 0 at every boundary (docs/model.md §4)."""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from .base import AbstractRateIndependentLaw


class Energetic(AbstractRateIndependentLaw):
    """Boundaries sit where the two wells have equal energy, |M| = M_0; no hysteresis, no dissipation.

    Equivalent to replacing w by its convex envelope w** (eq. (12) of docs/model.md), so a solver
    needs no phase state.
    """

    name = "energetic"
    has_phase_state: ClassVar[bool] = False

    def static_driving_forces(self, bending):
        zero = jnp.zeros(())
        return zero, zero
