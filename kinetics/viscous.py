"""The viscous family: f − f_c(sign ṡ) = η ṡ beyond the thresholds (docs/model.md §4)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from dynelastica._custom_types import Scalar
from dynelastica._errors import DynelasticaError, check_positive

from .base import AbstractRateDependentLaw

#: The thresholds a viscous law may take.
THRESHOLDS = ("none", "frictional")


class Viscous(AbstractRateDependentLaw):
    """A boundary drag η on top of thresholds f_c: mobility ṡ = (f − f_c⁺)₊/η − (f_c⁻ − f)₊/η.

    Attributes:
        eta: boundary drag η > 0, aJ·ps/nm² (a driving force of 1 aJ/nm above the threshold moves the
            boundary at 1/η nm/ps).
        thresholds: ``"none"`` (f_c = 0 both ways: pure viscous, whose rate → 0 limit is the energetic
            law) or ``"frictional"`` (f_c⁻ = f_m, f_c⁺ = f_M: viscoplastic, whose limits are the
            frictional law).

    η → 0 recovers the energetic (``"none"``) or frictional (``"frictional"``) law; use those laws
    themselves for η = 0. With ``"frictional"`` thresholds the overstress f − f_M needs |M| > M_M,
    where the smooth well no longer exists; since well destruction always wins, the beam then
    transforms at once and the law acts as the frictional one (docs/kinetics.md §2).
    """

    name = "viscous"
    eta: Scalar
    thresholds: str = eqx.field(static=True, default="none")

    def __init__(self, eta, thresholds: str = "none"):
        check_positive("kinetics.eta (boundary drag)", eta, unit="aJ·ps/nm²")
        if thresholds not in THRESHOLDS:
            raise DynelasticaError(
                f"kinetics.thresholds must be one of {', '.join(map(repr, THRESHOLDS))}; got {thresholds!r}"
            )
        self.eta = jnp.asarray(eta, dtype=float)
        self.thresholds = thresholds

    def static_driving_forces(self, bending):
        if self.thresholds == "none":
            zero = jnp.zeros(())
            return zero, zero
        return bending.min_driving_force, bending.max_driving_force

    def velocity(self, driving_force, bending):
        f_retreat, f_advance = self.static_driving_forces(bending)
        f = jnp.asarray(driving_force, dtype=float)
        return (jnp.maximum(f - f_advance, 0.0) - jnp.maximum(f_retreat - f, 0.0)) / self.eta

    def drag(self, velocity, bending):
        f_retreat, f_advance = self.static_driving_forces(bending)
        v = jnp.asarray(velocity, dtype=float)
        return jnp.where(v > 0, f_advance, f_retreat) + self.eta * v

    def dissipation_potential(self, velocity, bending):
        f_retreat, f_advance = self.static_driving_forces(bending)
        v = jnp.asarray(velocity, dtype=float)
        return jnp.where(v > 0, f_advance, f_retreat) * v + 0.5 * self.eta * v**2
