"""Scene ``problem`` names → problem classes: the one place a scene's problem name is looked up.

The static and dynamic problem classes register themselves under their ``scene_name`` when defined
(``STATIC_PROBLEMS``, ``DYNAMIC_PROBLEMS``), with the ``[geometry]`` keys and ``[path]`` controls they
accept; this module imports their modules so that the registries are full, and adds the studies
(problems over several tubes, configured by ``[study]``). A new problem is one new class in
``_static/`` or ``_dynamics/problems.py`` and one import here (docs/architecture.md).
"""

from __future__ import annotations

from .._dynamics.problems import DYNAMIC_PROBLEMS, AbstractDynamicProblem
from .._errors import DynelasticaError, SceneError
from .._static import cantilever, forest, tip_load, uniform_moment  # noqa: F401  (registers the problems)
from .._static.base import STATIC_PROBLEMS, AbstractStaticProblem
from .schema import Scene

#: problems that are studies over tubes, configured by ``[study]`` (no ``[tube]``, ``[path]``)
STUDIES: tuple[str, ...] = ("size-effect",)
#: the order problems are listed in messages and docs
_ORDER = ("uniform-moment", "cantilever", "three-point", "tip-load", "forest")


def problem_names() -> tuple[str, ...]:
    """Every value the scene key ``problem`` accepts."""
    ordered = [name for name in _ORDER if name in STATIC_PROBLEMS]
    return (*ordered, *sorted(set(STATIC_PROBLEMS) - set(ordered)), *STUDIES)


def dynamic_problem_names() -> tuple[str, ...]:
    return tuple(name for name in problem_names() if name in DYNAMIC_PROBLEMS)


def is_study(problem: str) -> bool:
    return problem in STUDIES


def problem_class(problem: str, mode: str) -> type[AbstractStaticProblem] | type[AbstractDynamicProblem]:
    """The class of ``problem`` in ``mode`` ("static" or "dynamic"); raises naming the choices."""
    table = DYNAMIC_PROBLEMS if mode == "dynamic" else STATIC_PROBLEMS
    cls = table.get(problem)
    if cls is None:
        if mode == "dynamic" and problem in problem_names():
            raise SceneError(
                f'problem = {problem!r} has no dynamic version; with mode = "dynamic" choose one of '
                f"{', '.join(dynamic_problem_names())}"
            )
        raise SceneError(f"problem = {problem!r} is unknown; choose one of {', '.join(problem_names())}")
    return cls


def geometry_keys(problem: str, mode: str) -> tuple[str, ...]:
    if is_study(problem):
        return ()
    return problem_class(problem, mode).geometry_keys


def path_controls(problem: str, mode: str) -> tuple[str, ...]:
    return problem_class(problem, mode).path_controls


def check_required(problem: str, mode: str, geometry: dict, has_path: bool) -> None:
    """Raise unless ``geometry`` has the keys ``problem`` requires (a dynamic cantilever needs
    ``load_at`` only when a path loads it)."""
    cls = problem_class(problem, mode)
    required = list(cls.required_keys)
    if mode == "dynamic" and has_path and "load_at" in cls.geometry_keys and "load_at" not in required:
        required.append("load_at")
    for key in required:
        if key not in geometry:
            what = "the tube length" if key == "length" else "the load abscissa"
            raise SceneError(f"geometry.{key} (nm, {what}) is required for problem = {problem!r} ({mode})")


def static_problem(scene: Scene) -> AbstractStaticProblem:
    """The static problem of a (static, or the rate → 0 reference of a dynamic) scene."""
    cls = problem_class(scene.problem, "static")
    try:
        return cls.from_tables(scene.geometry, scene.path)
    except DynelasticaError as error:
        raise SceneError(str(error)) from None


def dynamic_problem(scene: Scene) -> AbstractDynamicProblem:
    """The dynamic problem of a dynamic scene, its path checked against the geometry."""
    cls = problem_class(scene.problem, "dynamic")
    try:
        problem = cls.from_tables(scene.geometry)
        problem.check_path(scene.path)
    except DynelasticaError as error:
        raise SceneError(str(error)) from None
    return problem
