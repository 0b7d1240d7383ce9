"""The smoothed Fischer–Burmeister function, the one complementarity helper of the static solvers
(the hysteron conditions of docs/model.md §4 as a root-finding residual)."""

from __future__ import annotations

import jax.numpy as jnp


def fischer_burmeister(a, b, smoothing: float):
    """φ(a, b) = a + b − √(a² + b² + ε²), zero iff a ≥ 0, b ≥ 0, ab = ε²/2 (ε = ``smoothing``).

    Evaluated as (2ab − ε²)/(a + b + √…) where a + b > 0, which avoids the cancellation of the
    direct form there (Newton on it then converges to the full precision of a and b).
    """
    root = jnp.sqrt(a * a + b * b + smoothing**2)
    total = a + b
    positive = total > 0
    return jnp.where(
        positive, (2 * a * b - smoothing**2) / jnp.where(positive, total + root, 1.0), total - root
    )
