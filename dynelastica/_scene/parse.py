"""Scene files: TOML descriptions of a problem, validated into typed objects (docs/scenes.md)."""

from __future__ import annotations

import pathlib
import tomllib
from collections.abc import Mapping
from typing import Any

from kinetics.nucleation import nucleation_from_spec

from .._dynamics.solvers import AUTO, SOLVERS, carries_phase_state
from .._errors import DynelasticaError, SceneError
from .._material import kinetic_law, law_names
from .._static.path import LoadPath
from .._tube import PRESET_NAMES, Tube
from .dynamic_tables import _parse_dynamic
from .fields import _number, _table, _unknown
from .registry import (
    STUDIES,
    check_required,
    dynamic_problem,
    dynamic_problem_names,
    geometry_keys,
    is_study,
    path_controls,
    problem_class,
    problem_names,
    static_problem,
)
from .schema import Scene, SizeEffectStudy
from .toml import to_toml

MODES: tuple[str, ...] = ("static", "dynamic")

#: the tables of a scene ([study] apart)
SCENE_TABLES = (
    "tube",
    "geometry",
    "path",
    "output",
    "discretisation",
    "dynamics",
    "initial",
    "modal",
    "distributed_load",
    "kinetics",
    "resonance",
    "drive",
)
_TOP_KEYS = {"problem", "law", "mode", "title", "study", *SCENE_TABLES}
_DYNAMIC_TABLES = ("discretisation", "dynamics", "initial", "modal", "distributed_load", "resonance", "drive")
_TUBE_KEYS = {"preset", "walls", "b", "B", "Ys", "Cbar", "a"}
_OUTPUT_KEYS = {"harmonic_reference", "shapes", "figures"}
#: the size-effect problem's own ``[study]`` parameters; any other key of ``[study]`` is a study axis
SIZE_EFFECT_KEYS = ("tubes", "span_ratio", "max_deflection_ratio", "points")


def is_lane_study(data: Mapping[str, Any]) -> bool:
    """Whether a scene's tables make it a study over lanes (docs/scenes.md, "Studies"): its
    ``[study]`` holds more than a size-effect scene's own parameters."""
    table = data.get("study")
    if not isinstance(table, Mapping):
        return False
    own = SIZE_EFFECT_KEYS if is_study(str(data.get("problem"))) else ()
    return any(key not in own for key in table)


def parse_tube(table: dict) -> Tube:
    """A :class:`Tube` from a ``[tube]`` table (a preset, or walls, b, and B or Ys, Cbar, a)."""
    _unknown(table, _TUBE_KEYS, "[tube]")
    try:
        if "preset" in table:
            others = set(table) - {"preset"}
            if others:
                raise SceneError(
                    f"[tube]: give either preset or explicit values, not both ({', '.join(sorted(others))})"
                )
            return Tube.from_preset(table["preset"])
        missing = [k for k in ("walls", "b", "Cbar", "a") if k not in table]
        if ("B" in table) == ("Ys" in table):
            missing.append("B or Ys (exactly one)")
        if missing:
            raise SceneError(
                f"[tube] needs preset = one of {', '.join(PRESET_NAMES)}, or walls, b, B (or Ys), "
                f"Cbar, a; missing: {', '.join(missing)}"
            )
        walls = table["walls"]
        values = {
            k: _number(table, k, "tube", positive=False) for k in ("b", "Cbar", "a", "B", "Ys") if k in table
        }
        if "B" in table:
            return Tube(walls, values["b"], values["B"], values["Cbar"], values["a"])
        return Tube.from_surface_modulus(walls, values["b"], values["Ys"], values["Cbar"], values["a"])
    except SceneError:
        raise
    except DynelasticaError as error:
        raise SceneError(str(error)) from None


def _not_a_study(data: Mapping, source: str) -> None:
    if is_lane_study(data):
        raise SceneError(
            f"{source} is a study (its [study] table has axes): read it with parse_study or load_study "
            "and run it with solve_study, or run the file with `dynelastica run`"
        )


def parse_scene(scene: str | Mapping[str, Any], *, source: str = "<scene>") -> Scene:
    """Validate a scene given as TOML text or as a dict of its tables (the same keys and values as the
    file). Raises :class:`SceneError` naming the offending field; a dict is stored as TOML text."""
    if isinstance(scene, Mapping):  # before it is written as TOML, which has no nested tables
        _not_a_study(scene, source)
    text, data = _scene_data(scene, source)
    _not_a_study(data, source)
    _unknown(data, _TOP_KEYS, source)
    problem = data.get("problem")
    if problem not in problem_names():
        raise SceneError(
            f"problem = {problem!r} is unknown or missing; choose one of {', '.join(problem_names())}"
        )
    mode = data.get("mode", "static")
    if mode not in MODES:
        raise SceneError(f"mode = {mode!r} is not available; this version supports {', '.join(MODES)}")
    law = data.get("law")
    if law not in law_names():
        raise SceneError(f"law = {law!r} is unknown or missing; choose one of {', '.join(law_names())}")
    kinetics_table, phase_state = _parse_kinetics(data, law)
    output = _parse_output(data)
    geometry = _parse_geometry(data, problem, mode)
    dynamic = _parse_mode_tables(data, problem, mode, law, phase_state)
    tube, path, study = _parse_material_and_path(data, problem, mode)
    if not is_study(problem):
        check_required(problem, mode, geometry, path is not None)
    scene = Scene(
        problem=problem,
        law=law,
        kinetics=kinetics_table,
        tube=tube,
        geometry=dict(geometry),
        path=path,
        harmonic_reference=output.get("harmonic_reference", True),
        shapes=tuple(output["shapes"]) if output.get("shapes") is not None else None,
        figures=output.get("figures", True),
        study=study,
        text=text,
        title=str(data.get("title", "")),
        mode=mode,
        dynamic=dynamic,
    )
    if not is_study(problem):  # the problem's own checks (e.g. length ≥ load_at)
        static_problem(scene) if mode == "static" else dynamic_problem(scene)
    return scene


def _scene_data(scene, source: str) -> tuple[str, dict]:
    """(TOML text, tables) of a scene given as text or as a dict."""
    if isinstance(scene, Mapping):
        text = to_toml(scene)  # what the file stores is what is solved: read the text back
        return text, tomllib.loads(text)
    if not isinstance(scene, str):
        raise SceneError(f"a scene must be TOML text (str) or a dict of tables; got {type(scene).__name__}")
    try:
        return scene, tomllib.loads(scene)
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{source} is not valid TOML: {error}") from None


def _parse_kinetics(data: dict, law: str) -> tuple[dict, bool]:
    """(the [kinetics] table, whether the law carries a phase state), the law's parameters validated."""
    kinetics_table = dict(_table(data, "kinetics"))
    if law == "harmonic":
        if kinetics_table:
            raise SceneError("[kinetics] is not used with law = 'harmonic'")
        return kinetics_table, False
    nucleation = kinetics_table.pop("nucleation", None)
    try:  # validates the parameters (names the field)
        phase_state = kinetic_law(law, kinetics_table).has_phase_state
        if nucleation is not None:
            nucleation_from_spec(nucleation)
    except DynelasticaError as error:
        raise SceneError(str(error)) from None
    if nucleation is not None:
        kinetics_table["nucleation"] = nucleation
    return kinetics_table, phase_state


def _parse_output(data: dict) -> dict:
    output = _table(data, "output")
    _unknown(output, _OUTPUT_KEYS, "[output]")
    shapes = output.get("shapes")
    if shapes is not None and (
        not isinstance(shapes, list)
        or not all(isinstance(i, int) and not isinstance(i, bool) for i in shapes)
    ):
        raise SceneError(f"output.shapes must be a list of path-point indices; got {shapes!r}")
    for key in ("harmonic_reference", "figures"):
        if key in output and not isinstance(output[key], bool):
            raise SceneError(f"output.{key} must be true or false; got {output[key]!r}")
    return output


def _parse_geometry(data: dict, problem: str, mode: str) -> dict:
    geometry = _table(data, "geometry")
    allowed = set(geometry_keys(problem, "static"))
    if mode == "dynamic" and problem in dynamic_problem_names():
        allowed |= set(geometry_keys(problem, "dynamic"))
    _unknown(geometry, allowed, "[geometry]")
    for key, value in geometry.items():
        if key == "apex_offset":
            if not (
                isinstance(value, list)
                and len(value) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            ):
                raise SceneError(f"geometry.apex_offset must be a list of two numbers (nm); got {value!r}")
        else:
            _number(geometry, key, "geometry", positive=key not in ("rotation",))
    return geometry


def _parse_mode_tables(data: dict, problem: str, mode: str, law: str, phase_state: bool):
    """The DynamicSpec of a dynamic scene (None for a static one, which may not have its tables)."""
    if mode != "dynamic":
        extra = [t for t in _DYNAMIC_TABLES if t in data]
        if extra:
            raise SceneError(f'[{extra[0]}] is only used with mode = "dynamic"')
        return None
    problem_class(problem, "dynamic")  # a problem with no dynamic version: the error names the choices
    dynamic = _parse_dynamic(data)
    if phase_state and dynamic.solver != AUTO and not carries_phase_state(SOLVERS[dynamic.solver]):
        choices = ", ".join(name for name, cls in SOLVERS.items() if carries_phase_state(cls))
        raise SceneError(
            f"dynamics.solver = {dynamic.solver!r} cannot evolve the phase state of law = {law!r}; "
            f"choose one of {choices}"
        )
    return dynamic


def _parse_material_and_path(data: dict, problem: str, mode: str):
    """(tube, path, study) of a scene: a study takes its tubes and path from [study]."""
    if is_study(problem):
        if "tube" in data or "path" in data:
            raise SceneError(
                "a size-effect scene takes its tubes and path from [study]; remove [tube] and [path]"
            )
        return None, None, _parse_study(_table(data, "study"))
    if "study" in data:
        raise SceneError(f"[study] is only used by problem = {', '.join(STUDIES)}")
    if "tube" not in data:
        raise SceneError("[tube] is missing: give preset = one of " + ", ".join(PRESET_NAMES))
    tube = parse_tube(_table(data, "tube"))
    if mode == "dynamic" and "path" not in data:
        return tube, None, None
    return tube, _parse_path(_table(data, "path"), problem), None


def _parse_path(table: dict, problem: str) -> LoadPath:
    controls = path_controls(problem, "static")
    if not table:
        raise SceneError(f"[path] is missing: give one of {', '.join(controls)} = [vertices…] and points")
    _unknown(table, set(controls) | {"points"}, "[path]")
    given = [c for c in controls if c in table]
    if len(given) != 1:
        raise SceneError(f"[path] must give exactly one of {', '.join(controls)}; got {given or 'none'}")
    control = given[0]
    vertices = table[control]
    if not isinstance(vertices, list) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in vertices
    ):
        raise SceneError(f"path.{control} must be a list of numbers; got {vertices!r}")
    points = table.get("points", 200)
    if control == "penetration":
        control = "deflection"
        if any(v < 0 for v in vertices):
            raise SceneError("path.penetration must be >= 0 (nm)")
    try:
        return LoadPath.piecewise_linear(control, vertices, points)
    except DynelasticaError as error:
        raise SceneError(str(error)) from None


def _parse_study(table: dict) -> SizeEffectStudy:
    _unknown(table, SIZE_EFFECT_KEYS, "[study]")
    names = table.get("tubes", ["10-walled", "20-walled", "40-walled"])
    if not isinstance(names, list) or not names:
        raise SceneError(f"study.tubes must be a non-empty list of presets; got {names!r}")
    try:
        tubes = tuple(Tube.from_preset(n) for n in names)
    except DynelasticaError as error:
        raise SceneError(str(error).replace("tube.preset", "study.tubes")) from None
    points = table.get("points", 200)
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise SceneError(f"study.points must be an integer >= 1; got {points!r}")
    ratio = _number(table, "max_deflection_ratio", "study", 0.3)
    return SizeEffectStudy(tubes, _number(table, "span_ratio", "study", 8.0), ratio, points)


def load_scene(path: str | pathlib.Path) -> Scene:
    """Read and validate a scene file."""
    return parse_scene(read_text(path), source=str(path))


def read_text(path: str | pathlib.Path) -> str:
    """A scene file's text; a :class:`SceneError` naming the file if it cannot be read as UTF-8."""
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise SceneError(f"cannot read scene file {path}: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise SceneError(
            f"scene file {path} is not UTF-8 text (byte {error.start}): save it as UTF-8"
        ) from None
    return text


__all__ = ["Scene", "parse_scene", "load_scene", "parse_tube"]
