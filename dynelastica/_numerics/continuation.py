"""One continuation toolkit: every solve that follows a family of solutions through a parameter
(static equilibria ramped in load, periodic orbits in amplitude, the arclength branch of orbits)
uses these, with its options in one dataclass (cf. BifurcationKit's ``ContinuationPar``).

- :func:`natural_parameter`: reach a target value of the parameter from the last solution; a failed
  step is halved from the last solution found, up to ``max_halvings`` times, and every intermediate
  solution joins the history (the predictor's data).
- :class:`ArclengthStep`: the step control of pseudo-arclength continuation — halve a rejected step,
  grow after an easy corrector, one leap of the largest step when the step has collapsed.

The traced (``jax.lax``) continuation of the tip-loaded elastica, whose steps halve and double inside
a compiled while loop, follows the same rules with its own loop (dynelastica/_static/tip_load.py).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any


@dataclasses.dataclass(frozen=True)
class ContinuationOptions:
    """Options of a continuation.

    Attributes:
        max_halvings: natural parameter: how often a failed step may be halved (0: no retry).
        growth: arclength: factor on the next step after an easy corrector.
        easy_iterations: arclength: a corrector with at most this many Newton iterations is easy.
        min_step_fraction: arclength: a step halved below this fraction of the first one is
            replaced by one leap of the largest step; if that fails too, the continuation stops.
        max_correction: arclength: a corrector that lands farther than this many steps from its
            predictor is rejected (it has jumped to another family).
    """

    max_halvings: int = 5
    growth: float = 1.5
    easy_iterations: int = 3
    min_step_fraction: float = 1e-3
    max_correction: float = 1.0


def natural_parameter(
    solve: Callable[[float, list], tuple[Any, bool, Any]],
    history: list[tuple[float, Any]],
    target: float,
    options: ContinuationOptions = ContinuationOptions(),
) -> tuple[tuple[Any, bool, Any], list[tuple[Any, bool, Any]]]:
    """Solve at the parameter value ``target``, continuing from ``history``.

    ``solve(value, history) -> (solution, converged, info)`` solves at ``value`` from a prediction
    out of ``history`` (a list of (value, solution) of converged points, the latest last). A failed
    attempt is retried at half the step from the last converged value (up to
    ``options.max_halvings`` times; never without a history); a converged intermediate value is
    appended to ``history`` and the target tried again from it. Returns (the last attempt, every
    attempt in order); the target's solution is not appended (the caller decides).
    """
    value, halvings, attempts = target, 0, []
    while True:
        attempt = solve(value, history)
        attempts.append(attempt)
        if attempt[1]:
            if value == target:
                return attempt, attempts
            history.append((value, attempt[0]))  # an intermediate solution: continue from it
            value = target
            continue
        if not history or halvings >= options.max_halvings:
            return attempt, attempts
        value = history[-1][0] + 0.5 * (value - history[-1][0])
        halvings += 1


class ArclengthStep:
    """Step control of pseudo-arclength continuation (see the module docstring).

    ``step`` is the current Δs; after each corrector call :meth:`accept` (with its Newton iterations)
    or :meth:`reject`; ``reject`` returns False when the continuation must stop (the leap failed).
    """

    def __init__(self, first: float, largest: float, options: ContinuationOptions = ContinuationOptions()):
        self.first, self.largest, self.options = first, largest, options
        self.step, self.leaping = first, False

    def accept(self, iterations: int) -> bool:
        """Record an accepted corrector; returns whether it was reached by a leap."""
        leap, self.leaping = self.leaping, False
        if iterations <= self.options.easy_iterations:
            self.step = min(self.step * self.options.growth, self.largest)
        return leap

    def reject(self) -> bool:
        """Record a rejected corrector: halve the step (or leap once); False if the leap failed."""
        if self.leaping:
            return False
        self.step *= 0.5
        if self.step < self.options.min_step_fraction * self.first:
            self.step, self.leaping = self.largest, True  # stalled: one leap of the largest step
        return True
