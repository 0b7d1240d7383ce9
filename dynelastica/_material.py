"""A tube's constitutive behaviour as the static solvers see it: a bending law plus a kinetic law.

The scene key ``law`` names ``harmonic`` (w = ½Bκ², one phase) or a registered kinetic law paired
with the rippling law (docs/model.md §3–4, docs/kinetics.md):

- ``energetic``: boundaries at |M| = M_0 (the relaxed law);
- ``frictional``: switching at M_M and M_m;
- ``viscous``, ``power-law``, and any law added to the ``kinetics`` package: their quasi-static
  limit here, their kinetics in the dynamic beam. Parameters come from the scene's ``[kinetics]``.
"""

from __future__ import annotations

import inspect

import equinox as eqx
import jax.numpy as jnp

import kinetics
from kinetics import AbstractKineticLaw, Energetic

from ._bending.base import AbstractBendingLaw
from ._bending.harmonic import HarmonicBending
from ._bending.phase_transforming import PhaseTransformingBending
from ._custom_types import Scalar
from ._errors import DynelasticaError
from ._tube import Tube


def law_names() -> tuple[str, ...]:
    """Every value the scene key ``law`` accepts: ``harmonic`` and the registered kinetic laws."""
    return ("harmonic", *sorted(kinetics.REGISTRY))


#: The three laws of the paper (static benchmarks and studies iterate over these).
LAW_NAMES: tuple[str, ...] = ("harmonic", "energetic", "frictional")


class QuasiStaticMaterial(eqx.Module):
    """What a rate → 0 solver needs of a law: the two branches and the two switching moments.

    Attributes:
        bending: the bending law.
        kinetics: the kinetic law (its quasi-static limit is used).
        retreat_moment: rippled material reverts to smooth where |M| < this, aJ.
        advance_moment: smooth material ripples where |M| > this, aJ.
    """

    bending: AbstractBendingLaw
    kinetics: AbstractKineticLaw
    retreat_moment: Scalar
    advance_moment: Scalar

    def __init__(self, bending: AbstractBendingLaw, kinetics: AbstractKineticLaw):
        self.bending = bending
        self.kinetics = kinetics
        self.retreat_moment, self.advance_moment = kinetics.static_moments(bending)

    @property
    def has_phase_state(self) -> bool:
        return self.kinetics.has_phase_state

    def curvature(self, moment, rippled):
        """κ(M) on the branch selected by ``rippled`` (bool array), 1/nm."""
        return jnp.where(
            rippled, self.bending.rippled_curvature(moment), self.bending.smooth_curvature(moment)
        )


def kinetic_law(name: str, parameters: dict | None = None) -> AbstractKineticLaw:
    """The registered kinetic law ``name`` built from ``parameters`` (the scene's ``[kinetics]``)."""
    parameters = dict(parameters or {})
    cls = kinetics.REGISTRY.get(name)
    if cls is None:
        raise DynelasticaError(f"law = {name!r} is unknown; choose one of {', '.join(law_names())}")
    accepted = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    extra = sorted(set(parameters) - set(accepted))
    if extra:
        raise DynelasticaError(
            f"kinetics.{extra[0]} is not a parameter of law = {name!r}; allowed: {', '.join(accepted) or 'none'}"
        )
    try:
        return cls(**parameters)
    except TypeError as error:  # a required parameter is missing
        raise DynelasticaError(
            f"law = {name!r} needs [kinetics] parameters {', '.join(accepted)}: {error}"
        ) from None


def material(
    tube: Tube, law: str | AbstractKineticLaw, parameters: dict | None = None
) -> QuasiStaticMaterial:
    """The :class:`QuasiStaticMaterial` of ``tube`` under ``law``: ``"harmonic"``, a registered law
    name (with its ``parameters``), or a kinetic-law instance (see module docstring)."""
    if isinstance(law, AbstractKineticLaw):
        return QuasiStaticMaterial(PhaseTransformingBending.from_tube(tube), law)
    if law == "harmonic":
        if parameters:
            raise DynelasticaError("law = 'harmonic' takes no [kinetics] parameters")
        return QuasiStaticMaterial(HarmonicBending.from_tube(tube), Energetic())
    return QuasiStaticMaterial(PhaseTransformingBending.from_tube(tube), kinetic_law(law, parameters))
