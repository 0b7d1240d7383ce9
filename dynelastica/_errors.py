"""User-facing errors and the validation helpers that raise them.

Every check names the offending field and the allowed range. Checks run only on concrete values: inside
``jax.jit``/``jax.grad`` the values are tracers and are assumed to have been validated at the boundary.
"""

from __future__ import annotations

import math
import sys


class DynelasticaError(ValueError):
    """Base class for invalid input (bad scene, bad parameter)."""


class SceneError(DynelasticaError):
    """A scene file is malformed or names an invalid value."""


class SolverError(RuntimeError):
    """A solve failed (no convergence, divergence, geometry out of range)."""


def _concrete(value) -> float | None:
    jax = sys.modules.get("jax")  # no import: this module stays light (the CLI validates before JAX)
    if jax is not None and isinstance(value, jax.core.Tracer):
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def check_positive(field: str, value, *, unit: str = "") -> None:
    """Raise unless ``value`` is finite and > 0 (skipped for tracers)."""
    v = _concrete(value)
    if v is None:
        return
    if not (math.isfinite(v) and v > 0.0):
        raise DynelasticaError(f"{field} must be a finite number > 0{' ' + unit if unit else ''}; got {v!r}")


def check_open_interval(field: str, value, low: float, high: float) -> None:
    """Raise unless low < value < high (skipped for tracers)."""
    v = _concrete(value)
    if v is None:
        return
    if not (math.isfinite(v) and low < v < high):
        raise DynelasticaError(f"{field} must lie in the open interval ({low}, {high}); got {v!r}")


def check_type(field: str, value, expected: type | tuple[type, ...], description: str) -> None:
    """Raise a :class:`DynelasticaError` naming ``field`` unless ``value`` is an ``expected`` instance
    (``description`` says what is wanted, e.g. "a Tube (Tube.from_preset('20-walled'))")."""
    if not isinstance(value, expected):
        raise DynelasticaError(f"{field} must be {description}; got {type(value).__name__} {value!r:.60}")
