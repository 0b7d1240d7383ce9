"""``solve_scene``: a validated scene to its result, by what the scene asks for (docs/scenes.md)."""

from __future__ import annotations

from .._errors import DynelasticaError
from .._results.dynamic import DynamicResult
from .._results.resonance import ResonanceResult
from .._results.static import StaticResult, StudyResult
from .registry import is_study
from .run_dynamic import run_dynamic
from .run_resonance import run_resonance
from .run_static import run_static, run_study
from .schema import Scene


def solve_scene(scene: Scene) -> StaticResult | StudyResult | DynamicResult | ResonanceResult:
    """Solve a scene. Never raises on a failed solve: the result's ``status`` (and ``message``) say
    where and why, and it keeps what was computed. Raises :class:`DynelasticaError` on invalid input.

    Returns a :class:`StaticResult`, a :class:`StudyResult` (size effect), a :class:`DynamicResult`
    (a time history) or a :class:`ResonanceResult` (a ``[resonance]`` or ``[drive]`` table).
    """
    if not isinstance(scene, Scene):
        raise DynelasticaError(
            f"solve_scene needs a Scene (from parse_scene or load_scene); got {type(scene).__name__}"
        )
    if scene.mode == "dynamic":
        if scene.dynamic.resonance is not None or scene.dynamic.drive is not None:
            return run_resonance(scene)
        return run_dynamic(scene)
    if is_study(scene.problem):
        return run_study(scene)
    return run_static(scene)
