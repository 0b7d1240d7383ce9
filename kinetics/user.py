"""A kinetic law from a user's function: the mobility v(f) or the drag φ(ṡ) (docs/kinetics.md §4)."""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp
import optimistix as optx

from dynelastica._errors import DynelasticaError

from .base import AbstractRateDependentLaw

#: Bracket for inverting a drag: |ṡ| ≤ this (nm/ps), far above any boundary speed in these tubes
#: (the longitudinal sound speed of a 20-walled tube is ~17 nm/ps).
MAX_SPEED = 1e3


class UserLaw(AbstractRateDependentLaw):
    """A rate-dependent law from a monotone function, given either way round.

    Attributes:
        mobility: ṡ = mobility(f), nm/ps from aJ/nm; non-decreasing, zero at f = 0.
        drag: f = drag(ṡ), aJ/nm from nm/ps; increasing, zero at ṡ = 0 (inverted by bisection on
            |ṡ| ≤ ``MAX_SPEED`` when the mobility is not given).

    Functions must be written with ``jax.numpy`` (they run inside the integration). The quasi-static
    limit is the energetic law (no thresholds): a law with thresholds is better written as a class
    (docs/kinetics.md has a one-file example).
    """

    mobility: Callable | None = eqx.field(static=True, default=None)
    drag_function: Callable | None = eqx.field(static=True, default=None)

    def __init__(self, mobility: Callable | None = None, drag: Callable | None = None):
        if (mobility is None) == (drag is None):
            raise DynelasticaError("UserLaw takes exactly one of mobility= or drag=")
        if not callable(mobility if mobility is not None else drag):
            raise DynelasticaError("UserLaw: mobility / drag must be a function")
        self.mobility = mobility
        self.drag_function = drag

    def static_driving_forces(self, bending):
        zero = jnp.zeros(())
        return zero, zero

    def velocity(self, driving_force, bending):
        f = jnp.asarray(driving_force, dtype=float)
        if self.mobility is not None:
            return self.mobility(f)
        return _inverse(self.drag_function, f, MAX_SPEED)

    def drag(self, velocity, bending):
        v = jnp.asarray(velocity, dtype=float)
        if self.drag_function is not None:
            return self.drag_function(v)
        return _inverse(self.mobility, v, jnp.abs(bending.max_driving_force) * 1e6)


def _inverse(function, targets, bound):
    """x with function(x) = target for each target, by bisection on [−bound, bound] (monotone function)."""
    solver = optx.Bisection(rtol=1e-12, atol=1e-12, expand_if_necessary=False)

    def invert(target):
        sol = optx.root_find(
            lambda x, _: function(x) - target,
            solver,
            jnp.zeros(()),
            options=dict(lower=-bound, upper=bound),
            max_steps=200,
            throw=False,
        )
        return sol.value

    return jnp.vectorize(invert)(targets) if targets.ndim else invert(targets)
