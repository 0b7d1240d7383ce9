"""Kinetic laws of phase boundaries f = φ(ṡ) (docs/model.md §4, docs/kinetics.md). One file per law.

Every module of this package is imported here, so a law defined in a new file (a subclass of
:class:`AbstractRateDependentLaw` or :class:`AbstractRateIndependentLaw` with a ``name``) is
registered and usable from a scene (``law = "<name>"``) with no other change.
"""

import importlib
import pkgutil

from .base import REGISTRY as REGISTRY
from .base import AbstractKineticLaw as AbstractKineticLaw
from .base import AbstractRateDependentLaw as AbstractRateDependentLaw
from .base import AbstractRateIndependentLaw as AbstractRateIndependentLaw
from .energetic import Energetic as Energetic
from .frictional import Frictional as Frictional
from .nucleation import AbstractNucleation as AbstractNucleation
from .nucleation import LawNucleation as LawNucleation
from .nucleation import MomentNucleation as MomentNucleation
from .nucleation import WellDestruction as WellDestruction
from .power_law import PowerLaw as PowerLaw
from .user import UserLaw as UserLaw
from .viscous import Viscous as Viscous

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

__all__ = [
    "REGISTRY",
    "AbstractKineticLaw",
    "AbstractNucleation",
    "AbstractRateDependentLaw",
    "AbstractRateIndependentLaw",
    "Energetic",
    "Frictional",
    "LawNucleation",
    "MomentNucleation",
    "PowerLaw",
    "UserLaw",
    "Viscous",
    "WellDestruction",
]
