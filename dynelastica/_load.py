"""Results files read back: :func:`load` turns a file written by :func:`dynelastica.save` into the result
object it came from (docs/results.md, "Reading a results file back").

The file stores what its layout documents (docs/results.md), not every field of the result classes: what
it lacks is filled with a placeholder, listed in :func:`load`'s docstring. Datasets the writer derives
from others (``stiffness_ratio``, ``force_ratio``, ``/energy/balance``, ``/phase/element_fraction``,
``/phase/boundaries``) are not read: the result's properties, or a new ``save``, compute them again.
"""

from __future__ import annotations

import os
import pathlib

import h5py
import numpy as np

from ._dynamics.simulate import Trajectory
from ._errors import DynelasticaError
from ._resonance.backbone import Backbone
from ._resonance.sweep_record import Sweep
from ._results.dynamic import DynamicResult
from ._results.resonance import ResonanceResult
from ._results.static import StaticResult, StudyResult
from ._results.study import StudyRun
from ._save import lane_name
from ._scene.parse import parse_scene
from ._scene.registry import dynamic_problem, is_study
from ._scene.schema import Scene
from ._scene.study import parse_study
from ._static.base import PathSolution, Shapes
from ._static.size_effect import SizeEffectEntry
from ._status import Status

_PATH_FIELDS = ("force", "deflection", "rippled_length")
_ENERGIES = ("kinetic", "elastic", "external_work", "dissipated")
_NAN = float("nan")

Result = StaticResult | StudyResult | DynamicResult | ResonanceResult


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _array(group: h5py.Group, name: str) -> np.ndarray:
    return np.asarray(group[name][()])


def _optional(group: h5py.Group, name: str) -> np.ndarray | None:
    return _array(group, name) if name in group else None


def _path_solution(group: h5py.Group) -> PathSolution:
    """A ``path`` group: force, deflection, rippled_length, and every other dataset that is not a
    dimension scale as an extra (its ``units`` attribute as its unit)."""
    extras, units = {}, {}
    for name, ds in group.items():
        if name in _PATH_FIELDS or not isinstance(ds, h5py.Dataset) or ds.is_scale:
            continue
        extras[name] = np.asarray(ds[()])
        units[name] = _text(ds.attrs.get("units", "1"))
    force, deflection, rippled = (_array(group, name) for name in _PATH_FIELDS)
    return PathSolution(
        force=force, deflection=deflection, rippled_length=rippled, extras=extras, units=units
    )


def _shapes(f: h5py.File) -> Shapes | None:
    if "shape" not in f:
        return None
    g = f["shape"]
    rippled = _array(g, "rippled").astype(bool)
    return Shapes(path_index=_array(g, "path_index"), x=_array(g, "x"), y=_array(g, "y"), rippled=rippled)


def _static(f: h5py.File, scene: Scene, status: Status, message: str) -> StaticResult:
    control = _text(f["path"].attrs.get("control", scene.path.control))
    if control != scene.path.control:
        raise KeyError(f"/path says control {control!r}, its scene {scene.path.control!r}")
    harmonic = _path_solution(f["harmonic/path"]) if "harmonic/path" in f else None
    solution = _path_solution(f["path"])
    return StaticResult(scene, scene.path, solution, harmonic, _shapes(f), status, message)


def _entry(group: h5py.Group, tube) -> SizeEffectEntry:
    attrs = group.attrs
    return SizeEffectEntry(
        tube=tube,
        half_span=float(attrs["half_span"]),
        deflection=_array(group, "deflection"),
        force=_array(group, "force"),
        harmonic_force=_array(group, "harmonic_force"),
        rippled_length=_array(group, "rippled_length"),
        nucleation_deflection=float(attrs["nucleation_deflection"]),
        nucleation_force=float(attrs["nucleation_force"]),
    )


def _study(f: h5py.File, scene: Scene, status: Status, message: str) -> StudyResult:
    root = f["size_effect"]
    entries = [_entry(root[tube.name], tube) for tube in scene.study.tubes]
    return StudyResult(scene, entries, status, message)


def _outputs(f: h5py.File) -> dict[str, np.ndarray]:
    """The trajectory's outputs that the file holds (under their ``Trajectory.outputs`` names)."""
    energy, phase = f["energy"], f["phase"]
    outputs = {"tip_displacement": _array(f, "tip/displacement")}
    outputs.update({name: _array(energy, name) for name in _ENERGIES})
    outputs["rippled_length"] = _array(phase, "rippled_length")
    if "phase_dissipated" in energy:
        outputs["phase_dissipated"] = _array(energy, "phase_dissipated")
    if "cell_fraction" in phase:
        outputs["phase"] = _array(phase, "cell_fraction")
    return outputs


def _trajectory(f: h5py.File, status: Status) -> Trajectory:
    time = _array(f, "time")
    reached = time[-1] if status is Status.COMPLETE and time.size else _NAN
    steps = np.asarray(int(f.attrs["steps"]))
    return Trajectory(time, _outputs(f), None, np.asarray(reached, dtype=float), steps, None)


def _element_length(scene: Scene, phase_state: bool) -> float:
    """Of the scene's beam (three-point: of the half model), rebuilt from the scene (no solve)."""
    try:
        beam = dynamic_problem(scene).beam(scene.tube, scene.law, scene.dynamic.elements, phase_state)
    except DynelasticaError:
        return _NAN
    return float(beam.mesh.element_length)


def _dynamic(f: h5py.File, scene: Scene, status: Status, message: str) -> DynamicResult:
    trajectory = _trajectory(f, status)
    modal = _optional(f["modal"], "angular_frequency") if "modal" in f else None
    path = None
    if "path" in f:
        path = {name: _array(f["path"], name) for name in ("time", *_PATH_FIELDS)}
    static = _path_solution(f["static/path"]) if "static/path" in f else None
    attrs = f.attrs
    return DynamicResult(
        scene=scene,
        trajectory=trajectory,
        modal_angular_frequency=modal,
        path=path,
        dt=float(attrs["dt"]),
        solver=_text(attrs["solver"]),
        wall_time=float(attrs["wall_time"]),
        static=static,
        status=status,
        message=message,
        element_length=_element_length(scene, "phase" in trajectory.outputs),
        solver_reason=_text(attrs.get("solver_reason", "")),
    )


def _backbone(group: h5py.Group, linear_angular_frequency: float) -> Backbone:
    """The harmonic reference (``/resonance/harmonic``); what the file lacks is a placeholder."""
    amplitude, omega = _array(group, "amplitude"), _array(group, "angular_frequency")
    n = amplitude.shape[0]
    return Backbone(
        amplitude=amplitude,
        angular_frequency=omega,
        linear_angular_frequency=linear_angular_frequency,
        converged=np.isfinite(omega),  # backbone() writes NaN exactly where shooting did not converge
        peak_curvature=np.full(n, _NAN),
        residual=np.full(n, _NAN),
        iterations=np.zeros(n, dtype=int),
        initial=None,
        method="shooting",
        wall_time=_NAN,
    )


def _sweep_status(message: str) -> str:
    """The sweep's own status, which ``run_resonance`` appends to the message as ``sweep: …``."""
    at = message.find("sweep: ")
    while at > 0 and message[at - 2 : at] != "; ":
        at = message.find("sweep: ", at + 1)
    return message[at + len("sweep: ") :] if at >= 0 else "complete"


def _sweep(group: h5py.Group, scene: Scene, message: str) -> Sweep:
    """``/sweep``: the common grid and its amplitudes; the drive's settings from the scene's [drive]."""
    drive, dyn = scene.dynamic.drive, scene.dynamic
    low, high = drive.frequency_range if drive is not None else (_NAN, _NAN)
    rate = drive.sweep_rate if drive is not None else None
    duration = drive.duration if drive is not None else None
    if rate is None and duration is not None:
        rate = (high - low) / duration
    if duration is None and rate is not None:
        duration = (high - low) / rate
    empty = np.zeros(0)
    return Sweep(
        drive_frequency=_array(group, "drive_frequency"),
        amplitude_up=_array(group, "amplitude_up"),
        amplitude_down=_array(group, "amplitude_down"),
        **dict.fromkeys(("cycle_frequency_up", "cycle_amplitude_up"), empty),
        **dict.fromkeys(("cycle_frequency_down", "cycle_amplitude_down"), empty),
        **dict.fromkeys(("time_up", "tip_up", "time_down", "tip_down"), empty),
        force_amplitude=drive.force_amplitude if drive is not None else _NAN,
        frequency_range=(float(low), float(high)),
        sweep_rate=float(rate) if rate is not None else _NAN,
        duration=float(duration) if duration is not None else _NAN,
        solver="verlet",  # run_resonance sweeps with driven_sweep's default solver
        dt=float(dyn.dt) if dyn.dt is not None else _NAN,
        steps_up=0,
        steps_down=0,
        wall_time=_NAN,
        start="steady",
        status=_sweep_status(message),
    )


def _resonance(f: h5py.File, scene: Scene, status: Status, message: str) -> ResonanceResult:
    g = f["resonance"]
    attrs = g.attrs
    linear = float(attrs["linear_angular_frequency"])
    amplitude = _optional(g, "amplitude")
    methods = g["point_method"].asstr()[()] if "point_method" in g else ()
    return ResonanceResult(
        scene=scene,
        amplitude=amplitude if amplitude is not None else np.zeros(0),
        angular_frequency=_array(g, "angular_frequency") if amplitude is not None else np.zeros(0),
        damping_ratio=_optional(g, "damping_ratio"),
        method=_text(attrs["method"]),
        point_method=tuple(str(m) for m in methods),
        linear_angular_frequency=linear,
        euler_bernoulli=float(attrs["euler_bernoulli_angular_frequency"]),
        rippling_amplitude=float(attrs["rippling_amplitude"]),
        harmonic=_backbone(g["harmonic"], linear) if "harmonic" in g else None,
        bias=_optional(g, "bias"),
        bias_angular_frequency=_optional(g, "bias_angular_frequency"),
        bias_deflection=_optional(g, "bias_deflection"),
        sweep=_sweep(f["sweep"], scene, message) if "sweep" in f else None,
        wall_time=float(attrs["wall_time"]),
        status=status,
        message=message,
    )


def _reader(scene: Scene):
    """(the group or dataset a file of this scene must hold, the function that reads it), as
    :func:`dynelastica.solve_scene` chooses the result class."""
    if scene.mode == "dynamic":
        if scene.dynamic.resonance is not None or scene.dynamic.drive is not None:
            return "resonance", _resonance
        return "time", _dynamic
    if is_study(scene.problem):
        return "size_effect", _study
    return "path", _static


def _header(f: h5py.File, path: pathlib.Path) -> tuple[Scene, Status, str, str]:
    """(scene, status, message, the writer's version) from the root attributes."""
    attrs = f.attrs
    missing = [name for name in ("scene", "problem") if name not in attrs]
    if missing:
        raise DynelasticaError(
            f"{path} is not a dynelastica results file (no root attribute {', '.join(missing)})"
        )
    version = _text(attrs.get("version", "unknown"))
    try:
        scene = parse_scene(_text(attrs["scene"]), source=str(path))
    except DynelasticaError as error:
        raise DynelasticaError(
            f"{path}: its scene does not parse in this version (written by dynelastica {version}): {error}"
        ) from error
    try:
        status = Status(_text(attrs["status"]))
    except (KeyError, ValueError):
        raise DynelasticaError(
            f"{path} was written with an incompatible layout (dynelastica {version}): root attribute "
            f"status = {attrs.get('status')!r} is not one of {', '.join(s.value for s in Status)}"
        ) from None
    if _text(attrs["problem"]) != scene.problem:
        raise DynelasticaError(f"{path}: root attribute problem disagrees with its scene")
    return scene, status, _text(attrs.get("status_message", "")), version


def _read(f: h5py.File, path: pathlib.Path) -> Result:
    scene, status, message, version = _header(f, path)
    required, reader = _reader(scene)
    incompatible = f"{path} was written with an incompatible layout (dynelastica {version})"
    if required not in f:
        raise DynelasticaError(f"{incompatible}: a {scene.mode} {scene.problem} file needs /{required}")
    try:
        return reader(f, scene, status, message)
    except DynelasticaError:
        raise
    except (KeyError, TypeError, ValueError) as error:
        raise DynelasticaError(f"{incompatible}: {error}") from error


def _study_run(f: h5py.File, path: pathlib.Path) -> StudyRun:
    """A study's file: its scene parsed as a study, the per-lane statuses and messages of ``/study``,
    and each ``/lanes/<lane>`` group read as a single scene's file."""
    version = _text(f.attrs.get("version", "unknown"))
    try:
        study = parse_study(_text(f.attrs["scene"]), source=str(path))
    except DynelasticaError as error:
        raise DynelasticaError(
            f"{path}: its study does not parse in this version (written by dynelastica {version}): {error}"
        ) from error
    g = f["study"]
    statuses = [None if s == "pending" else Status(s) for s in (_text(v) for v in g["status"][()])]
    messages = [_text(v) for v in g["message"][()]]
    if len(statuses) != len(study):
        raise DynelasticaError(f"{path}: /study/status has {len(statuses)} lanes, its study {len(study)}")
    results = []
    for k, status in enumerate(statuses):
        group = f.get(f"lanes/{lane_name(k)}")
        required, _ = _reader(study.lanes[k])
        if status is None or group is None or required not in group:
            results.append(None)  # pending, or a lane that raised before it had a result
        else:
            results.append(_read(group, path))
    status, message = Status(_text(f.attrs["status"])), _text(f.attrs.get("status_message", ""))
    wall = float(f.attrs.get("wall_time", _NAN))
    return StudyRun(study, tuple(results), tuple(statuses), tuple(messages), wall, status, message)


def load(path: str | os.PathLike) -> Result:
    """Read a results file written by :func:`dynelastica.save` (or ``dynelastica run``) back into its
    result: a :class:`StaticResult`, :class:`StudyResult`, :class:`DynamicResult` or
    :class:`ResonanceResult` (as :func:`dynelastica.solve_scene` chose it from the scene); a study's
    file, into a :class:`StudyRun` whose lanes are read as such files (a lane not run, or one that
    raised, is None).

    Restored: the scene (its TOML text, the root attribute ``scene``, parsed again), ``status`` (a
    :class:`Status`) and ``message``, and every dataset of the file as a numpy array in the field the
    solver had put it in; the root and group attributes (``solver``, ``dt``, ``steps``, ``wall_time``,
    the ``/resonance`` attributes, the size-effect attributes). A static result's ``path`` is the
    scene's load path (a JAX array, as solved).

    Not restored (the file does not store them), with their placeholders:

    - ``PathSolution.extras``: the internal ``converged`` flags are absent; booleans come back as int8
      and units in the file's spelling ("1", never "-").
    - ``DynamicResult.trajectory``: ``final`` (the end state) and ``result`` (diffrax's code) are None;
      ``final_time`` is the last save time when ``status`` is complete, else NaN; the outputs
      ``path_force`` and ``path_deflection`` are absent (``path`` holds them at the path points).
      ``element_length`` is recomputed from the scene (no solve).
    - ``ResonanceResult.harmonic`` (a :class:`Backbone`): ``initial`` is None; ``peak_curvature`` and
      ``residual`` are NaN, ``iterations`` 0, ``wall_time`` NaN, ``method`` "shooting";
      ``converged`` is where ``angular_frequency`` is finite (as the solver writes it) and
      ``linear_angular_frequency`` the ``/resonance`` attribute (the same beam at rest).
    - ``ResonanceResult.sweep`` (a :class:`Sweep`): the raw per-cycle series and time series
      (``cycle_*``, ``time_*``, ``tip_*``) are empty arrays, so ``peak(sweep)`` is NaN (use
      ``drive_frequency``, ``amplitude_up``, ``amplitude_down``); ``steps_up``, ``steps_down`` are 0,
      ``wall_time`` NaN, ``dt`` NaN unless the scene sets ``dynamics.dt``; ``force_amplitude``,
      ``frequency_range``, ``sweep_rate``, ``duration`` come from the scene's ``[drive]``, ``solver``
      "verlet" and ``start`` "steady" (what a scene runs), ``status`` from the message.

    Raises :class:`DynelasticaError`, naming the path, for a missing file, a file that is not HDF5, an
    HDF5 file that is not a dynelastica results file (no ``scene`` / ``problem`` root attributes) and
    one written with an incompatible layout (a scene this version cannot parse, an unknown status, a
    dataset missing).
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise DynelasticaError(f"no results file at {path}")
    if not path.is_file() or not h5py.is_hdf5(path):
        raise DynelasticaError(f"{path} is not an HDF5 file (not a dynelastica results file)")
    try:
        with h5py.File(path, "r") as f:
            if _text(f.attrs.get("kind", "")) == "study":
                return _study_run(f, path)
            return _read(f, path)
    except OSError as error:
        raise DynelasticaError(f"cannot read the results file {path}: {error}") from error
