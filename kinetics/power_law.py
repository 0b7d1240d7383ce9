"""A power-law drag f = η |ṡ|^n sign ṡ (the example of docs/kinetics.md §4: a law in one file)."""

from __future__ import annotations

import jax.numpy as jnp

from dynelastica._custom_types import Scalar
from dynelastica._errors import check_positive

from .base import AbstractRateDependentLaw


class PowerLaw(AbstractRateDependentLaw):
    """Drag growing as a power of the boundary speed, no thresholds.

    Attributes:
        eta: drag coefficient η > 0, aJ/nm · (ps/nm)^n.
        exponent: n > 0 (n = 1 is the pure viscous law; n < 1 is shear-thinning-like).
    """

    name = "power-law"
    eta: Scalar
    exponent: Scalar

    def __init__(self, eta, exponent=0.5):
        check_positive("kinetics.eta", eta, unit="aJ/nm·(ps/nm)^n")
        check_positive("kinetics.exponent", exponent)
        self.eta = jnp.asarray(eta, dtype=float)
        self.exponent = jnp.asarray(exponent, dtype=float)

    def static_driving_forces(self, bending):
        zero = jnp.zeros(())
        return zero, zero

    def velocity(self, driving_force, bending):
        f = jnp.asarray(driving_force, dtype=float)
        return jnp.sign(f) * (jnp.abs(f) / self.eta) ** (1.0 / self.exponent)

    def drag(self, velocity, bending):
        v = jnp.asarray(velocity, dtype=float)
        return jnp.sign(v) * self.eta * jnp.abs(v) ** self.exponent

    def dissipation_potential(self, velocity, bending):
        v = jnp.asarray(velocity, dtype=float)
        return self.eta * jnp.abs(v) ** (self.exponent + 1.0) / (self.exponent + 1.0)
