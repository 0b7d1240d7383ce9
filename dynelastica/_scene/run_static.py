"""Static scenes: build the problem and material, solve along the path, check every point
(docs/scenes.md). Never raises on a failed solve: the result's status says where and why."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._errors import SceneError
from .._jax import compiled
from .._material import material as make_material
from .._results.static import StaticResult, StudyResult
from .._static.base import PathSolution
from .._static.size_effect import size_effect
from .._status import Status
from .registry import static_problem
from .schema import Scene


@compiled
def solve_static(problem, material, path) -> PathSolution:
    """``problem.solve(material, path)``, compiled once per problem structure and path length."""
    return problem.solve(material, path)


def first_failure(solution: PathSolution) -> int | None:
    """Index of the first path point without an equilibrium (non-finite or not converged), or None."""
    bad = ~(
        np.isfinite(np.asarray(solution.force))
        & np.isfinite(np.asarray(solution.deflection))
        & np.isfinite(np.asarray(solution.rippled_length))
    )
    if "converged" in solution.extras:
        bad |= ~np.asarray(solution.extras["converged"], dtype=bool)
    hits = np.flatnonzero(bad)
    return int(hits[0]) if hits.size else None


def _truncate(solution: PathSolution, n: int) -> PathSolution:
    return jax.tree_util.tree_map(lambda a: a[:n], solution)


def _default_shape_indices(values: np.ndarray) -> tuple[int, ...]:
    peak = int(np.argmax(np.abs(values)))
    return tuple(sorted({peak, len(values) - 1}))


def run_study(scene: Scene) -> StudyResult:
    s = scene.study
    entries = size_effect(
        s.tubes, scene.law, s.span_ratio, s.max_deflection_ratio, s.points, scene.law_parameters
    )
    return StudyResult(scene, entries)


def run_static(scene: Scene) -> StaticResult:
    """Solve a static scene along its path (and the harmonic reference, and the shapes asked for)."""
    problem = static_problem(scene)
    material = make_material(scene.tube, scene.law, scene.law_parameters)
    path = scene.path
    solution = solve_static(problem, material, path)
    status, message, n = Status.COMPLETE, "", len(path)
    failed_at = first_failure(solution)
    if failed_at is not None:
        value = float(path.values[failed_at])
        status, n = Status.FAILED, failed_at
        message = (
            f"no equilibrium found at path point {failed_at} of {len(path)} "
            f"(path.{path.control} = {value:g} {path.units}); {problem.failure_hint}"
        )
        solution = _truncate(solution, n)
    harmonic = None
    if scene.harmonic_reference and scene.law != "harmonic":
        harmonic = _truncate(solve_static(problem, make_material(scene.tube, "harmonic"), path), n)
        bad = first_failure(harmonic)
        if bad is not None:  # the reference curve ends earlier: keep what exists, and say so
            harmonic = _truncate(harmonic, bad)
            if status is Status.COMPLETE:
                status = Status.INCOMPLETE
                message = (
                    f"the harmonic reference has no equilibrium from path point {bad} of {len(path)} "
                    f"(path.{path.control} = {float(path.values[bad]):g} {path.units}) on"
                )
    shapes = _shapes(scene, problem, material, solution, n)
    return StaticResult(scene, path, solution, harmonic, shapes, status, message)


def _shapes(scene: Scene, problem, material, solution: PathSolution, n: int):
    path = scene.path
    if n == 0 or (scene.shapes is not None and not scene.shapes):
        return None
    values = np.asarray(path.values)[:n]
    indices = scene.shapes if scene.shapes is not None else _default_shape_indices(values)
    for i in indices:
        if not -len(path) <= i < len(path):
            raise SceneError(f"output.shapes index {i} is outside the path (0 … {len(path) - 1})")
    indices = jnp.asarray([i % len(path) for i in indices if i % len(path) < n], dtype=int)
    return problem.shapes(material, path, solution, indices)
