"""Nucleation criteria: when a site away from any boundary starts to change phase (docs/kinetics.md §3).

In the beam a boundary that exists moves by the kinetic law; a *new* rippled region (or a new smooth
one inside a rippled region) starts only where the criterion holds, at a local maximum (minimum) of
|M|. Well destruction (|M| > M_M for smooth material, |M| < M_m for rippled) always transforms,
whatever the criterion.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp

from dynelastica._custom_types import Scalar
from dynelastica._errors import DynelasticaError, check_positive


class AbstractNucleation(eqx.Module):
    @abc.abstractmethod
    def driving_forces(self, law, bending) -> tuple[Scalar, Scalar]:
        """(f_retreat, f_advance), aJ/nm: smooth material nucleates H where f ≥ f_advance, rippled
        material nucleates L where f ≤ f_retreat (both clipped to [f_m, f_M] by well destruction)."""


class LawNucleation(AbstractNucleation):
    """The default: nucleation at the law's own quasi-static thresholds (M_0 for viscous and
    power-law laws without thresholds, M_M / M_m for frictional thresholds)."""

    def driving_forces(self, law, bending):
        return law.static_driving_forces(bending)


class WellDestruction(AbstractNucleation):
    """Nucleation only where a well disappears (|M| = M_M up, M_m down): the most hysteretic."""

    def driving_forces(self, law, bending):
        return bending.min_driving_force, bending.max_driving_force


class MomentNucleation(AbstractNucleation):
    """Nucleation of H where |M| ≥ ``moment`` (aJ, clipped to [M_m, M_M]); L nucleates inside
    rippled material at the law's retreat threshold."""

    moment: Scalar

    def __init__(self, moment):
        check_positive("kinetics.nucleation (moment)", moment, unit="aJ")
        self.moment = jnp.asarray(moment, dtype=float)

    def driving_forces(self, law, bending):
        m = jnp.clip(self.moment, bending.min_rippled_moment, bending.max_smooth_moment)
        return law.static_driving_forces(bending)[0], bending.driving_force(m)


def nucleation_from_spec(spec) -> AbstractNucleation:
    """``"law"`` | ``"well-destruction"`` | a moment in aJ (the scene key ``kinetics.nucleation``)."""
    if spec is None or spec == "law":
        return LawNucleation()
    if spec == "well-destruction":
        return WellDestruction()
    if isinstance(spec, int | float) and not isinstance(spec, bool):
        return MomentNucleation(float(spec))
    raise DynelasticaError(
        f'kinetics.nucleation must be "law", "well-destruction" or a moment in aJ; got {spec!r}'
    )
