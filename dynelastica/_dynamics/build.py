"""One call from a tube, a law, a length and a mesh to the mechanical system (docs/dynamics.md §1).

The law decides what the beam carries, so that no flag can contradict it: ``harmonic`` is ½Bκ²;
``energetic`` is the relaxed energy w** of eq. (12) with no phase state; every other law (frictional,
viscous, power law, a user law) is the unrelaxed rippling law with a phase state evolved by that law.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import kinetics
from kinetics.nucleation import AbstractNucleation, nucleation_from_spec

from .._beam.beam import Beam
from .._beam.phase import PhaseKinetics
from .._beam.supports import AbstractSupport
from .._bending.harmonic import HarmonicBending
from .._bending.phase_transforming import PhaseTransformingBending
from .._errors import DynelasticaError, check_type
from .._loads.loads import AbstractLoad
from .._material import kinetic_law
from .._tube import Tube
from .system import MechanicalSystem


def law_kinetics(
    law: str | kinetics.AbstractKineticLaw,
    parameters: Mapping[str, Any] | None = None,
    nucleation: AbstractNucleation | str | float | None = None,
) -> PhaseKinetics | None:
    """The phase kinetics a law needs in the dynamic beam, or None (harmonic, energetic).

    ``law``: ``"harmonic"``, a registered law name (with its ``parameters``, the scene's
    ``[kinetics]``) or a kinetic-law instance; ``nucleation``: an :class:`AbstractNucleation`, or the
    scene value (``"law"``, ``"well-destruction"``, a moment in aJ).
    """
    if isinstance(law, str) and law == "harmonic":
        if parameters:
            raise DynelasticaError("law = 'harmonic' takes no [kinetics] parameters")
        return None
    if isinstance(law, str):
        law = kinetic_law(law, dict(parameters or {}))
    elif not isinstance(law, kinetics.AbstractKineticLaw):
        raise DynelasticaError(
            f"law must be 'harmonic', a law name ({', '.join(sorted(kinetics.REGISTRY))}) or a kinetic "
            f"law instance; got {type(law).__name__}"
        )
    if not law.has_phase_state:
        return None
    if not isinstance(nucleation, AbstractNucleation):
        nucleation = nucleation_from_spec(nucleation)
    return PhaseKinetics(law, nucleation)


def beam_of(
    tube: Tube,
    law: str | kinetics.AbstractKineticLaw,
    length: float,
    elements: int,
    *,
    support: AbstractSupport | None = None,
    phase_state: bool | None = None,
) -> Beam:
    """The discretised beam of ``tube`` under ``law`` (bending energy chosen by the law, see the
    module docstring): ``length`` nm in ``elements`` Hermite elements, held by ``support`` at s = 0.
    ``phase_state``: whether a phase state will be carried (default: as the law says)."""
    check_type("tube", tube, Tube, "a Tube (e.g. Tube.from_preset('20-walled'))")
    if isinstance(law, str) and law == "harmonic":
        return Beam.from_tube(tube, HarmonicBending.from_tube(tube), length, elements, support=support)
    if phase_state is None:
        phase_state = law_kinetics(law) is not None
    bending = PhaseTransformingBending.from_tube(tube)
    return Beam.from_tube(tube, bending, length, elements, relaxed=not phase_state, support=support)


def dynamic_beam(
    tube: Tube,
    law: str | kinetics.AbstractKineticLaw,
    length: float,
    elements: int,
    *,
    support: AbstractSupport | None = None,
    loads: Sequence[AbstractLoad] = (),
    damping: float = 0.0,
    parameters: Mapping[str, Any] | None = None,
    nucleation: AbstractNucleation | str | float | None = None,
    boundaries: str = "cells",
) -> MechanicalSystem:
    """The inertial beam of ``tube`` under ``law``, ready for :func:`simulate` and the resonance API.

    Args:
        tube: a :class:`Tube` (ρA and EA from its walls).
        law: ``"harmonic"``, ``"energetic"``, ``"frictional"``, ``"viscous"``, … (a registered name,
            with ``parameters``) or a kinetic-law instance; it decides the bending energy and whether
            a phase state is carried (module docstring).
        length: reference length, nm.
        elements: cubic Hermite elements.
        support: the boundary condition at s = 0 (default :class:`Clamped`: a cantilever).
        loads: :class:`AbstractLoad` instances (forces, springs, prescribed deflections).
        damping: γ, mass-proportional damping rate, 1/ps (ζ_n = γ/(2ω_n)).
        parameters: the law's constructor arguments (the scene's ``[kinetics]`` table).
        nucleation: nucleation criterion of a law with a phase state (default: the law's own).
        boundaries: ``"cells"`` (default) or ``"sharp"``: the phase boundary of the energetic,
            frictional or a threshold-free rate-dependent law, or of the viscous law with frictional
            thresholds (which moves it as the frictional law), held by splitting the element that
            holds it (:class:`MechanicalSystem`; implicit solver only; a first version,
            docs/dynamics.md §1.1).
    """
    phase = law_kinetics(law, parameters, nucleation)
    beam = beam_of(tube, law, length, elements, support=support, phase_state=phase is not None)
    return MechanicalSystem(beam, loads, damping, phase, boundaries)
