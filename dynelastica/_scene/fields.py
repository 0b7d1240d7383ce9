"""Validation of scene values: each helper names the offending field and what is allowed."""

from __future__ import annotations

import math

from .._errors import SceneError


def _table(data: dict, name: str) -> dict:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise SceneError(f"[{name}] must be a table")
    return value


def _unknown(keys, allowed, where: str) -> None:
    extra = sorted(set(keys) - set(allowed))
    if extra:
        raise SceneError(
            f"{where}: unknown key(s) {', '.join(extra)}; allowed: {', '.join(sorted(allowed)) or 'none'}"
        )


def _number(table: dict, key: str, where: str, default=None, *, positive=True) -> float | None:
    if key not in table:
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SceneError(f"{where}.{key} must be a finite number; got {value!r}")
    if positive and value <= 0:
        raise SceneError(f"{where}.{key} must be > 0; got {value!r}")
    return float(value)


def _integer(table: dict, key: str, where: str, default, low: int = 1, high: int | None = None):
    value = table.get(key, default)
    if value is None:
        return None
    if (
        isinstance(value, bool)
        or not isinstance(value, int)
        or value < low
        or (high is not None and value > high)
    ):
        bounds = f">= {low}" + (f" and <= {high}" if high is not None else "")
        raise SceneError(f"{where}.{key} must be an integer {bounds}; got {value!r}")
    return value


def _numbers(
    table: dict, key: str, where: str, *, minimum: int = 1, positive: bool = True
) -> tuple[float, ...]:
    value = table.get(key, [])
    if not (
        isinstance(value, list)
        and len(value) >= minimum
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        and (not positive or all(v > 0 for v in value))
    ):
        kind = "numbers > 0" if positive else "finite numbers"
        raise SceneError(f"{where}.{key} must be a list of at least {minimum} {kind}; got {value!r}")
    return tuple(float(v) for v in value)


def _direction(table: dict, where: str) -> tuple[float, float]:
    """``direction`` of a [drive] or [distributed_load] table: a non-zero pair (default transverse)."""
    direction = table.get("direction", [0.0, 1.0])
    if not (
        isinstance(direction, list)
        and len(direction) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in direction)
        and any(v != 0 for v in direction)
    ):
        raise SceneError(f"{where}.direction must be a non-zero list of two numbers; got {direction!r}")
    return float(direction[0]), float(direction[1])


def _non_negative(table: dict, key: str, where: str) -> float:
    value = _number(table, key, where, 0.0, positive=False)
    if value < 0:
        raise SceneError(f"{where}.{key} must be >= 0; got {value!r}")
    return value
