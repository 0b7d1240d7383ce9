"""Size effect: geometrically self-similar three-point bending across tubes (docs/model.md §5)."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from .._jax import compiled
from .._material import material as make_material
from .._tube import Tube
from . import _monge
from .cantilever import ThreePoint
from .path import LoadPath


@dataclasses.dataclass(frozen=True)
class SizeEffectEntry:
    """One tube of the study. Forces are total central forces (nN), deflections central (nm).

    ``nucleation_deflection`` and ``nucleation_force`` mark where the rippled phase first appears:
    under the central load, where the moment is largest, when ℓF reaches M_advance.
    """

    tube: Tube
    half_span: float
    deflection: np.ndarray
    force: np.ndarray
    harmonic_force: np.ndarray
    rippled_length: np.ndarray
    nucleation_deflection: float
    nucleation_force: float

    @property
    def force_ratio(self) -> np.ndarray:
        """Force of the phase-transforming law over the harmonic one at equal deflection."""
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = self.force / self.harmonic_force
        ratio[0] = 1.0 if self.harmonic_force[0] == 0 else ratio[0]
        return ratio


@compiled
def _solve(problem, material, path):
    return problem.solve(material, path)


def size_effect(
    tubes,
    law: str = "energetic",
    span_ratio: float = 8.0,
    max_deflection_ratio: float = 0.3,
    points: int = 200,
    parameters: dict | None = None,
) -> list[SizeEffectEntry]:
    """Three-point bending with half-span ℓ = span_ratio·b up to central deflection
    max_deflection_ratio·ℓ, for each tube, under ``law`` (with its kinetic ``parameters``) and the
    harmonic law."""
    entries = []
    for tube in tubes:
        half_span = span_ratio * float(tube.diameter)
        problem = ThreePoint(half_span)
        path = LoadPath.piecewise_linear("deflection", [0.0, max_deflection_ratio * half_span], points)
        mat = make_material(tube, law, parameters)
        sol = _solve(problem, mat, path)
        harm = _solve(problem, make_material(tube, "harmonic"), path)
        nucleation_half_force = mat.advance_moment / half_span
        nucleation_deflection = _monge.deflection(
            mat, jnp.asarray(half_span), nucleation_half_force, 0.0, jnp.asarray(half_span)
        )
        entries.append(
            SizeEffectEntry(
                tube=tube,
                half_span=half_span,
                deflection=np.asarray(path.values),
                force=np.asarray(sol.force),
                harmonic_force=np.asarray(harm.force),
                rippled_length=np.asarray(sol.rippled_length),
                nucleation_deflection=float(nucleation_deflection),
                nucleation_force=float(2 * nucleation_half_force),
            )
        )
    return entries
