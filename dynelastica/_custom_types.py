"""Type aliases shared across dynelastica (cf. ``diffrax/_custom_types.py``)."""

from typing import TypeAlias

from jaxtyping import Array, ArrayLike, Bool, Float

from . import _jax  # noqa: F401  (float64 before any array is built)

Scalar: TypeAlias = Float[Array, ""]
ScalarLike: TypeAlias = float | Float[ArrayLike, ""]
PathArray: TypeAlias = Float[Array, " points"]
PhaseFlags: TypeAlias = Bool[Array, " points"]
