"""Scalar functions of time that drive loads: constant, piecewise-linear paths, harmonic, linear chirp
(time in ps)."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._custom_types import Scalar
from .._errors import DynelasticaError, check_positive


class AbstractTimeFunction(eqx.Module):
    """g(t), dimensionless or in the units of the load it scales."""

    @abc.abstractmethod
    def __call__(self, t: Scalar) -> Scalar: ...


class Constant(AbstractTimeFunction):
    value: Scalar

    def __init__(self, value):
        self.value = jnp.asarray(value, dtype=float)

    def __call__(self, t):
        return self.value


class PiecewiseLinear(AbstractTimeFunction):
    """Linear interpolation through (times, values); constant beyond the ends."""

    times: Scalar
    values: Scalar

    def __init__(self, times, values):
        times, values = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
        if times.shape != values.shape or times.ndim != 1 or times.size < 1:
            raise DynelasticaError("a piecewise-linear time function needs equal-length 1-D times and values")
        if np.any(np.diff(times) <= 0):
            raise DynelasticaError("piecewise-linear times must increase strictly")
        self.times, self.values = jnp.asarray(times), jnp.asarray(values)

    @classmethod
    def path(cls, vertices, duration) -> PiecewiseLinear:
        """Traverse ``vertices`` at a constant rate of the path parameter over ``duration`` ps."""
        vertices = np.asarray(vertices, dtype=float)
        return cls(np.linspace(0.0, float(duration), vertices.size), vertices)

    def __call__(self, t):
        return jnp.interp(t, self.times, self.values)


class Harmonic(AbstractTimeFunction):
    """offset + amplitude · sin(ω t + phase), ω in rad/ps."""

    amplitude: Scalar
    angular_frequency: Scalar
    phase: Scalar
    offset: Scalar

    def __init__(self, amplitude, angular_frequency, phase=0.0, offset=0.0):
        self.amplitude = jnp.asarray(amplitude, dtype=float)
        self.angular_frequency = jnp.asarray(angular_frequency, dtype=float)
        self.phase = jnp.asarray(phase, dtype=float)
        self.offset = jnp.asarray(offset, dtype=float)

    def __call__(self, t):
        return self.offset + self.amplitude * jnp.sin(self.angular_frequency * t + self.phase)


def _check_finite(field: str, value) -> None:
    """Raise unless ``value`` is a finite scalar (skipped for tracers)."""
    if isinstance(value, jax.core.Tracer):
        return
    v = np.asarray(value, dtype=float)
    if v.shape != () or not np.isfinite(v):
        raise DynelasticaError(f"{field} must be a finite scalar; got {value!r}")


class Chirp(AbstractTimeFunction):
    """A linear chirp: offset + amplitude · sin(φ(t) + phase), for frequency sweeps.

    The instantaneous angular frequency ω(t) = dφ/dt (rad/ps) runs linearly from ``start_frequency``
    at t = 0 to ``end_frequency`` at t = ``duration`` (ps) and is **held** at its end values outside
    [0, duration] (φ stays continuous and C¹):

        φ(t) = ω_s t + ½ (ω_e − ω_s) t² / duration,                 0 ≤ t ≤ duration,
        φ(t) = φ(duration) + ω_e (t − duration),  t > duration;      φ(t) = ω_s t,  t < 0.

    Holding (rather than extrapolating the ramp) keeps ω(t) > 0 and bounded for any t, so a run that
    goes past the sweep is a steady drive at ω_e. Both frequencies must be > 0 (a down sweep has
    ω_e < ω_s). Every field is an array, so sweeps with other numbers reuse the compiled integration.
    """

    amplitude: Scalar
    start_frequency: Scalar
    end_frequency: Scalar
    duration: Scalar
    phase: Scalar
    offset: Scalar

    def __init__(self, amplitude, start_frequency, end_frequency, duration, phase=0.0, offset=0.0):
        _check_finite("chirp amplitude", amplitude)
        check_positive("chirp start_frequency", start_frequency, unit="rad/ps")
        check_positive("chirp end_frequency", end_frequency, unit="rad/ps")
        check_positive("chirp duration", duration, unit="ps")
        _check_finite("chirp phase", phase)
        _check_finite("chirp offset", offset)
        self.amplitude = jnp.asarray(amplitude, dtype=float)
        self.start_frequency = jnp.asarray(start_frequency, dtype=float)
        self.end_frequency = jnp.asarray(end_frequency, dtype=float)
        self.duration = jnp.asarray(duration, dtype=float)
        self.phase = jnp.asarray(phase, dtype=float)
        self.offset = jnp.asarray(offset, dtype=float)

    @property
    def sweep_rate(self) -> Scalar:
        """dω/dt on [0, duration], rad/ps² (negative for a down sweep)."""
        return (self.end_frequency - self.start_frequency) / self.duration

    def drive_phase(self, t) -> Scalar:
        """φ(t), rad (without ``phase``)."""
        t = jnp.asarray(t, dtype=float)
        tau = jnp.clip(t, 0.0, self.duration)
        return (
            self.start_frequency * (tau + jnp.minimum(t, 0.0))
            + 0.5 * self.sweep_rate * tau**2
            + self.end_frequency * jnp.maximum(t - self.duration, 0.0)
        )

    def angular_frequency(self, t) -> Scalar:
        """ω(t) = dφ/dt, rad/ps (held at the end values outside [0, duration])."""
        tau = jnp.clip(jnp.asarray(t, dtype=float), 0.0, self.duration)
        return self.start_frequency + self.sweep_rate * tau

    def time_at_phase(self, phi) -> jax.Array:
        """Inverse of :meth:`drive_phase` on [0, φ(duration)]: the t (ps) with φ(t) = ``phi`` (rad), by
        the cancellation-free root t = 2φ / (ω_s + √(ω_s² + 2 (dω/dt) φ))."""
        phi = jnp.asarray(phi, dtype=float)
        root = jnp.sqrt(jnp.maximum(self.start_frequency**2 + 2.0 * self.sweep_rate * phi, 0.0))
        return 2.0 * phi / (self.start_frequency + root)

    def __call__(self, t):
        return self.offset + self.amplitude * jnp.sin(self.drive_phase(t) + self.phase)
