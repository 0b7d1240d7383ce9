"""Scene files: TOML descriptions of a problem, validated into typed objects (docs/scenes.md)."""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib
from typing import Any

from kinetics.nucleation import nucleation_from_spec

from ._errors import DynelasticaError, SceneError
from ._material import kinetic_law, law_names
from ._static.path import CONTROL_UNITS, LoadPath
from ._tube import PRESET_NAMES, Tube

PROBLEMS: tuple[str, ...] = (
    "uniform-moment",
    "cantilever",
    "three-point",
    "tip-load",
    "forest",
    "size-effect",
)
MODES: tuple[str, ...] = ("static", "dynamic")
DYNAMIC_PROBLEMS: tuple[str, ...] = ("cantilever", "three-point", "tip-load")
SOLVERS: tuple[str, ...] = ("verlet", "implicit", "tsit5", "dopri5", "dopri8")
#: the solvers that update a phase state after each mechanical step (laws other than energetic/harmonic)
PHASE_SOLVERS: tuple[str, ...] = ("verlet", "implicit")

_TOP_KEYS = {
    "problem",
    "law",
    "mode",
    "title",
    "tube",
    "geometry",
    "path",
    "output",
    "study",
    "discretisation",
    "dynamics",
    "initial",
    "modal",
    "distributed_load",
    "kinetics",
    "resonance",
    "drive",
}
_DYNAMIC_TABLES = ("discretisation", "dynamics", "initial", "modal", "distributed_load", "resonance", "drive")
_DISCRETISATION_KEYS = {"elements"}
_DYNAMICS_KEYS = {
    "duration",
    "damping",
    "dt",
    "solver",
    "rtol",
    "atol",
    "saves",
    "max_steps",
    "contact_stiffness",
    "progress",
}
_INITIAL_KEYS = {"shape", "mode", "tip_amplitude"}
_MODAL_KEYS = {"modes"}
_RESONANCE_KEYS = {"amplitudes", "method", "periods", "harmonic_reference", "modes", "biases", "cycles"}
#: "auto": shooting for a conservative law (ring-down past the last converged orbit), ring-down for
#: a dissipative one
RESONANCE_METHODS: tuple[str, ...] = ("auto", "shooting", "ring-down", "modal")
_DRIVE_KEYS = {"force_amplitude", "frequency_range", "sweep_rate", "duration", "direction", "points"}
_DISTRIBUTED_KEYS = {"magnitude", "amplitude", "angular_frequency", "offset", "phase", "direction"}
_TUBE_KEYS = {"preset", "walls", "b", "B", "Ys", "Cbar", "a"}
_GEOMETRY_KEYS = {
    "uniform-moment": {"length"},
    "cantilever": {"load_at", "length"},
    "three-point": {"load_at", "length"},
    "tip-load": {"length", "load_angle"},
    "forest": {"length", "density", "half_angle", "apex_offset", "rotation"},
    "size-effect": set(),
}
_PATH_CONTROLS = {
    "uniform-moment": ("moment", "curvature"),
    "cantilever": ("force", "deflection"),
    "three-point": ("force", "deflection"),
    "tip-load": ("force", "deflection"),
    "forest": ("deflection", "penetration"),
}
_OUTPUT_KEYS = {"harmonic_reference", "shapes", "figures"}
_STUDY_KEYS = {"tubes", "span_ratio", "max_deflection_ratio", "points"}


@dataclasses.dataclass(frozen=True)
class SizeEffectStudy:
    """Self-similar three-point bending over tubes (docs/model.md §5): ℓ = span_ratio·b,
    central deflection from 0 to max_deflection_ratio·ℓ in ``points`` steps."""

    tubes: tuple[Tube, ...]
    span_ratio: float = 8.0
    max_deflection_ratio: float = 0.3
    points: int = 200


@dataclasses.dataclass(frozen=True)
class DistributedLoadSpec:
    """``[distributed_load]``: a uniform force per length (nN/nm) along ``direction``: either the
    piecewise-linear ``magnitude`` vertices traversed over the duration, or a harmonic
    offset + amplitude·sin(ω t + phase)."""

    direction: tuple[float, float] = (0.0, 1.0)
    magnitude: tuple[float, ...] | None = None
    amplitude: float = 0.0
    angular_frequency: float = 0.0
    offset: float = 0.0
    phase: float = 0.0


@dataclasses.dataclass(frozen=True)
class ResonanceSpec:
    """``[resonance]``: frequency (and damping) at each tip amplitude (nm), docs/resonance.md §6."""

    amplitudes: tuple[float, ...] = ()
    method: str = "auto"
    periods: float = 6.0
    cycles: int = 2
    harmonic_reference: bool = True
    modes: int | None = None
    biases: tuple[float, ...] = ()


@dataclasses.dataclass(frozen=True)
class DriveSpec:
    """``[drive]``: a harmonic uniform force of ``force_amplitude`` nN/nm swept over
    ``frequency_range`` (rad/ps) at ``sweep_rate`` (rad/ps²) or over ``duration`` ps, up then down."""

    force_amplitude: float
    frequency_range: tuple[float, float]
    sweep_rate: float | None = None
    duration: float | None = None
    direction: tuple[float, float] = (0.0, 1.0)
    points: int = 200


@dataclasses.dataclass(frozen=True)
class DynamicSpec:
    """The dynamic tables of a scene (docs/scenes.md, "Dynamic scenes")."""

    elements: int = 16
    duration: float = 0.0
    damping: float = 0.0
    dt: float | None = None
    solver: str = "verlet"
    rtol: float = 1e-8
    atol: float = 1e-10
    saves: int = 1001
    max_steps: int | None = None
    contact_stiffness: float | None = None
    progress: bool = True
    initial_shape: str = "rest"
    initial_mode: int = 1
    tip_amplitude: float = 0.0
    modes: int = 0
    distributed: DistributedLoadSpec | None = None
    resonance: ResonanceSpec | None = None
    drive: DriveSpec | None = None


@dataclasses.dataclass(frozen=True)
class Scene:
    """A validated scene. ``text`` is the TOML source (stored in every results file)."""

    problem: str
    law: str
    tube: Tube | None
    geometry: dict[str, Any]
    path: LoadPath | None
    harmonic_reference: bool
    shapes: tuple[int, ...] | None
    figures: bool
    study: SizeEffectStudy | None
    text: str
    title: str = ""
    mode: str = "static"
    dynamic: DynamicSpec | None = None
    #: the [kinetics] table: the law's parameters (and ``nucleation``, dynamic scenes)
    kinetics: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def law_parameters(self) -> dict[str, Any]:
        """The kinetic law's constructor arguments (the [kinetics] table without ``nucleation``)."""
        return {k: v for k, v in self.kinetics.items() if k != "nucleation"}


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


def parse_scene(text: str, *, source: str = "<scene>") -> Scene:
    """Validate a scene given as TOML text. Raises :class:`SceneError` naming the offending field."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{source} is not valid TOML: {error}") from None
    _unknown(data, _TOP_KEYS, source)
    problem = data.get("problem")
    if problem not in PROBLEMS:
        raise SceneError(f"problem = {problem!r} is unknown or missing; choose one of {', '.join(PROBLEMS)}")
    mode = data.get("mode", "static")
    if mode not in MODES:
        raise SceneError(f"mode = {mode!r} is not available; this version supports {', '.join(MODES)}")
    law = data.get("law")
    if law not in law_names():
        raise SceneError(f"law = {law!r} is unknown or missing; choose one of {', '.join(law_names())}")
    kinetics_table = dict(_table(data, "kinetics"))
    if law == "harmonic" and kinetics_table:
        raise SceneError("[kinetics] is not used with law = 'harmonic'")
    phase_state = False
    if law != "harmonic":
        nucleation = kinetics_table.pop("nucleation", None)
        try:  # validates the parameters (names the field)
            phase_state = kinetic_law(law, kinetics_table).has_phase_state
            if nucleation is not None:
                nucleation_from_spec(nucleation)
        except DynelasticaError as error:
            raise SceneError(str(error)) from None
        if nucleation is not None:
            kinetics_table["nucleation"] = nucleation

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

    geometry = _table(data, "geometry")
    _unknown(geometry, _GEOMETRY_KEYS[problem], "[geometry]")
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

    dynamic = None
    if mode == "dynamic":
        if problem not in DYNAMIC_PROBLEMS:
            raise SceneError(
                f'problem = {problem!r} has no dynamic version; with mode = "dynamic" choose one of '
                f"{', '.join(DYNAMIC_PROBLEMS)}"
            )
        dynamic = _parse_dynamic(data)
        if phase_state and dynamic.solver not in PHASE_SOLVERS:
            raise SceneError(
                f"dynamics.solver = {dynamic.solver!r} cannot evolve the phase state of law = {law!r}; "
                f"choose one of {', '.join(PHASE_SOLVERS)}"
            )
        if "length" not in geometry and problem == "cantilever":
            raise SceneError("geometry.length (nm, the tube length) is required for a dynamic cantilever")
    else:
        extra = [t for t in _DYNAMIC_TABLES if t in data]
        if extra:
            raise SceneError(f'[{extra[0]}] is only used with mode = "dynamic"')

    study = None
    if problem == "size-effect":
        if "tube" in data or "path" in data:
            raise SceneError(
                "a size-effect scene takes its tubes and path from [study]; remove [tube] and [path]"
            )
        study = _parse_study(_table(data, "study"))
        tube, path = None, None
    else:
        if "study" in data:
            raise SceneError('[study] is only used by problem = "size-effect"')
        if "tube" not in data:
            raise SceneError("[tube] is missing: give preset = one of " + ", ".join(PRESET_NAMES))
        tube = parse_tube(_table(data, "tube"))
        path = (
            None if (mode == "dynamic" and "path" not in data) else _parse_path(_table(data, "path"), problem)
        )
        if problem in ("cantilever", "three-point") and "load_at" not in geometry and path is not None:
            raise SceneError(f"geometry.load_at (nm) is required for problem = {problem!r}")
        if problem == "tip-load" and "length" not in geometry:
            raise SceneError("geometry.length (nm) is required for problem = 'tip-load'")
    scene = Scene(
        problem=problem,
        law=law,
        kinetics=kinetics_table,
        tube=tube,
        geometry=dict(geometry),
        path=path,
        harmonic_reference=output.get("harmonic_reference", True),
        shapes=tuple(shapes) if shapes is not None else None,
        figures=output.get("figures", True),
        study=study,
        text=text,
        title=str(data.get("title", "")),
        mode=mode,
        dynamic=dynamic,
    )
    if problem != "size-effect" and mode == "static":
        from ._run import build_problem  # the problem's own checks (e.g. length ≥ load_at)

        try:
            build_problem(scene)
        except DynelasticaError as error:
            raise SceneError(str(error)) from None
    return scene


def _parse_path(table: dict, problem: str) -> LoadPath:
    controls = _PATH_CONTROLS[problem]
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
    _unknown(table, _STUDY_KEYS, "[study]")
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


def _parse_dynamic(data: dict) -> DynamicSpec:
    disc, dyn = _table(data, "discretisation"), _table(data, "dynamics")
    init, modal = _table(data, "initial"), _table(data, "modal")
    _unknown(disc, _DISCRETISATION_KEYS, "[discretisation]")
    _unknown(dyn, _DYNAMICS_KEYS, "[dynamics]")
    _unknown(init, _INITIAL_KEYS, "[initial]")
    _unknown(modal, _MODAL_KEYS, "[modal]")
    resonance = _parse_resonance(_table(data, "resonance")) if "resonance" in data else None
    drive = _parse_drive(_table(data, "drive")) if "drive" in data else None
    if (resonance is not None or drive is not None) and data.get("problem") != "cantilever":
        raise SceneError("[resonance] and [drive] need problem = 'cantilever' (a cantilevered tube)")
    if "duration" not in dyn and resonance is None and drive is None:
        raise SceneError('dynamics.duration (ps) is required with mode = "dynamic"')
    solver = dyn.get("solver", "verlet")
    if solver not in SOLVERS:
        raise SceneError(f"dynamics.solver = {solver!r} is unknown; choose one of {', '.join(SOLVERS)}")
    shape = init.get("shape", "rest")
    if shape not in ("rest", "mode", "static"):
        raise SceneError(f"initial.shape = {shape!r} is unknown; choose one of rest, mode, static")
    if shape == "mode" and "tip_amplitude" not in init:
        raise SceneError('initial.tip_amplitude (nm) is required with initial.shape = "mode"')
    if "progress" in dyn and not isinstance(dyn["progress"], bool):
        raise SceneError(f"dynamics.progress must be true or false; got {dyn['progress']!r}")
    distributed = None
    if "distributed_load" in data:
        distributed = _parse_distributed(_table(data, "distributed_load"))
    return DynamicSpec(
        elements=_integer(disc, "elements", "discretisation", 16, 1, 1024),
        duration=_number(dyn, "duration", "dynamics", 0.0),
        damping=_non_negative(dyn, "damping", "dynamics"),
        dt=_number(dyn, "dt", "dynamics"),
        solver=solver,
        rtol=_number(dyn, "rtol", "dynamics", 1e-8),
        atol=_number(dyn, "atol", "dynamics", 1e-10),
        saves=_integer(dyn, "saves", "dynamics", 1001, 2),
        max_steps=_integer(dyn, "max_steps", "dynamics", None, 1),
        contact_stiffness=_number(dyn, "contact_stiffness", "dynamics"),
        progress=dyn.get("progress", True),
        initial_shape=shape,
        initial_mode=_integer(init, "mode", "initial", 1, 1),
        tip_amplitude=_number(init, "tip_amplitude", "initial", 0.0, positive=False),
        modes=_integer(modal, "modes", "modal", 0, 0),
        distributed=distributed,
        resonance=resonance,
        drive=drive,
    )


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


def _parse_resonance(table: dict) -> ResonanceSpec:
    _unknown(table, _RESONANCE_KEYS, "[resonance]")
    method = table.get("method", "auto")
    if method not in RESONANCE_METHODS:
        raise SceneError(
            f"resonance.method = {method!r} is unknown; choose one of {', '.join(RESONANCE_METHODS)}"
        )
    if method == "modal":
        if "biases" not in table:
            raise SceneError(
                'resonance.biases (nN/nm, static uniform forces) is required with method = "modal"'
            )
        amplitudes = ()
    else:
        if "amplitudes" not in table:
            raise SceneError("resonance.amplitudes (nm of transverse tip displacement) is required")
        amplitudes = _numbers(table, "amplitudes", "resonance")
    biases = _numbers(table, "biases", "resonance", positive=False) if "biases" in table else ()
    if "harmonic_reference" in table and not isinstance(table["harmonic_reference"], bool):
        raise SceneError(
            f"resonance.harmonic_reference must be true or false; got {table['harmonic_reference']!r}"
        )
    periods = _number(table, "periods", "resonance", 6.0)
    if periods < 3:
        raise SceneError(
            f"resonance.periods must be >= 3 (mode-1 periods per ring-down run); got {periods!r}"
        )
    return ResonanceSpec(
        amplitudes=amplitudes,
        method=method,
        periods=periods,
        cycles=_integer(table, "cycles", "resonance", 2, 1),
        harmonic_reference=table.get("harmonic_reference", True),
        modes=_integer(table, "modes", "resonance", None, 1),
        biases=biases,
    )


def _parse_drive(table: dict) -> DriveSpec:
    _unknown(table, _DRIVE_KEYS, "[drive]")
    if "force_amplitude" not in table or "frequency_range" not in table:
        raise SceneError("[drive] needs force_amplitude (nN/nm) and frequency_range = [start, end] (rad/ps)")
    band = _numbers(table, "frequency_range", "drive", minimum=2)
    if len(band) != 2 or band[0] == band[1]:
        raise SceneError(
            f"drive.frequency_range must be two different frequencies > 0 rad/ps; got {list(band)!r}"
        )
    if ("sweep_rate" in table) == ("duration" in table):
        raise SceneError(
            "[drive] needs exactly one of sweep_rate (rad/ps per ps) and duration (ps, per sweep)"
        )
    direction = _direction(table, "drive")
    return DriveSpec(
        force_amplitude=_number(table, "force_amplitude", "drive"),
        frequency_range=(min(band), max(band)),
        sweep_rate=_number(table, "sweep_rate", "drive"),
        duration=_number(table, "duration", "drive"),
        direction=direction,
        points=_integer(table, "points", "drive", 200, 2),
    )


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


def _parse_distributed(table: dict) -> DistributedLoadSpec:
    _unknown(table, _DISTRIBUTED_KEYS, "[distributed_load]")
    direction = _direction(table, "distributed_load")
    if ("magnitude" in table) == ("amplitude" in table or "offset" in table):
        raise SceneError(
            "[distributed_load] needs either magnitude = [vertices…] (nN/nm) or "
            "amplitude/offset (+ angular_frequency, phase) for a harmonic drive"
        )
    magnitude = table.get("magnitude")
    if magnitude is not None:
        if not (
            isinstance(magnitude, list)
            and len(magnitude) >= 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in magnitude)
        ):
            raise SceneError(
                f"distributed_load.magnitude must be a list of >= 2 numbers (nN/nm); got {magnitude!r}"
            )
        magnitude = tuple(float(v) for v in magnitude)
    return DistributedLoadSpec(
        direction=direction,
        magnitude=magnitude,
        amplitude=_number(table, "amplitude", "distributed_load", 0.0, positive=False),
        angular_frequency=_number(table, "angular_frequency", "distributed_load", 0.0, positive=False),
        offset=_number(table, "offset", "distributed_load", 0.0, positive=False),
        phase=_number(table, "phase", "distributed_load", 0.0, positive=False),
    )


def load_scene(path: str | pathlib.Path) -> Scene:
    """Read and validate a scene file."""
    path = pathlib.Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise SceneError(f"cannot read scene file {path}: {error.strerror}") from None
    return parse_scene(text, source=str(path))


__all__ = ["Scene", "SizeEffectStudy", "parse_scene", "load_scene", "parse_tube", "CONTROL_UNITS"]
