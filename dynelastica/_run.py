"""From a validated scene to results: build the problem and material, solve, check (docs/scenes.md)."""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._errors import SceneError
from ._material import material as make_material
from ._scene import Scene
from ._static.base import AbstractStaticProblem, PathSolution, Shapes
from ._static.cantilever import Cantilever, ThreePoint
from ._static.path import LoadPath
from ._static.size_effect import SizeEffectEntry, size_effect
from ._static.uniform_moment import UniformMoment


@dataclasses.dataclass(frozen=True)
class StaticResult:
    """Everything a static scene produced (written by :func:`dynelastica.save`).

    ``status`` is ``"complete"`` or ``"failed: …"``; after a failure the arrays hold the path
    points solved before it.
    """

    scene: Scene
    path: LoadPath
    solution: PathSolution
    harmonic: PathSolution | None
    shapes: Shapes | None
    status: str = "complete"


@dataclasses.dataclass(frozen=True)
class StudyResult:
    scene: Scene
    entries: list[SizeEffectEntry]
    status: str = "complete"


def build_problem(scene: Scene) -> AbstractStaticProblem:
    """The static problem of a scene (geometry in nm, angles in degrees)."""
    g = scene.geometry
    if scene.problem == "uniform-moment":
        return UniformMoment(g.get("length", 100.0))
    if scene.problem == "cantilever":
        return Cantilever(g["load_at"], g.get("length"))
    if scene.problem == "three-point":
        return ThreePoint(g["load_at"], g.get("length"))
    if scene.problem == "tip-load":
        from ._static.tip_load import TipLoad

        return TipLoad(length=g["length"], load_angle=g.get("load_angle", 90.0))
    if scene.problem == "forest":
        from ._static.forest import Forest

        kwargs = dict(
            length=g.get("length", 500.0),
            density=g.get("density", 200.0) * 1e-6,
            half_angle=g.get("half_angle", 30.0),
            rotation=g.get("rotation", 0.0),
        )
        if "apex_offset" in g:
            kwargs["apex_offset"] = tuple(float(v) for v in g["apex_offset"])
        if scene.path is not None:
            kwargs["max_penetration"] = max(float(np.max(np.asarray(scene.path.values))), 1e-9)
        return Forest(**kwargs)
    raise ValueError(scene.problem)


@eqx.filter_jit
def _solve(problem, material, path):
    return problem.solve(material, path)


def _first_failure(solution: PathSolution) -> int | None:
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


def solve_scene(scene: Scene):
    """Solve a scene (static or dynamic). Never raises on a failed solve: ``status`` says where.

    Returns a :class:`StaticResult`, a :class:`StudyResult` (size effect) or a
    :class:`~dynelastica.DynamicResult`.
    """
    if scene.mode == "dynamic" and (scene.dynamic.resonance is not None or scene.dynamic.drive is not None):
        from ._resonance.scene import run_resonance

        return run_resonance(scene)
    if scene.mode == "dynamic":
        from ._dynamics.scene import run_dynamic

        return run_dynamic(scene)
    if scene.problem == "size-effect":
        s = scene.study
        return StudyResult(
            scene,
            size_effect(
                s.tubes, scene.law, s.span_ratio, s.max_deflection_ratio, s.points, scene.law_parameters
            ),
        )
    problem = build_problem(scene)
    material = make_material(scene.tube, scene.law, scene.law_parameters)
    path = scene.path
    solution = _solve(problem, material, path)
    harmonic = None
    if scene.harmonic_reference and scene.law != "harmonic":
        harmonic = _solve(problem, make_material(scene.tube, "harmonic"), path)
    status, n = "complete", len(path)
    failed_at = _first_failure(solution)
    if failed_at is not None:
        value = float(path.values[failed_at])
        status = (
            f"failed: no equilibrium found at path point {failed_at} of {len(path)} "
            f"(path.{path.control} = {value:g} {path.units}); " + _failure_hint(scene.problem)
        )
        n = failed_at
        solution = _truncate(solution, n)
    if harmonic is not None:
        harmonic = _truncate(harmonic, n)
        bad = _first_failure(harmonic)
        if bad is not None:  # the reference curve ends earlier: keep what exists
            harmonic = _truncate(harmonic, bad)
    shapes = None
    if n > 0 and (scene.shapes is None or scene.shapes):
        values = np.asarray(path.values)[:n]
        indices = scene.shapes if scene.shapes is not None else _default_shape_indices(values)
        for i in indices:
            if not -len(path) <= i < len(path):
                raise SceneError(f"output.shapes index {i} is outside the path (0 … {len(path) - 1})")
        indices = [i % len(path) for i in indices if i % len(path) < n]
        indices = jnp.asarray(indices, dtype=int)
        shapes = problem.shapes(material, path, solution, indices)
    return StaticResult(scene, path, solution, harmonic, shapes, status)


def _failure_hint(problem: str) -> str:
    if problem in ("cantilever", "three-point"):
        return (
            "the slope at the load point reaches vertical (sin θ = 1), beyond which the Monge "
            "form (eq. (13)) has no solution; lower the largest force or deflection"
        )
    return "the boundary-value solve did not converge; lower the largest load or refine [path] points"
