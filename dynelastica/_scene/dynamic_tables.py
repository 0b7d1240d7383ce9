"""The dynamic tables of a scene: ``[discretisation]``, ``[dynamics]``, ``[initial]``, ``[modal]``,
``[distributed_load]``, ``[resonance]``, ``[drive]`` (docs/scenes.md, "Dynamic scenes")."""

from __future__ import annotations

from .._dynamics.guards import ENERGY_TOLERANCE
from .._dynamics.solvers import AUTO, SOLVERS
from .._errors import SceneError
from .fields import _direction, _integer, _non_negative, _number, _numbers, _table, _unknown
from .schema import DistributedLoadSpec, DriveSpec, DynamicSpec, ResonanceSpec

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
    "allow_unstable_step",
    "energy_tolerance",
    "boundaries",
}
_INITIAL_KEYS = {"shape", "mode", "tip_amplitude"}
_MODAL_KEYS = {"modes"}
_RESONANCE_KEYS = {"amplitudes", "method", "periods", "harmonic_reference", "modes", "biases", "cycles"}
#: "auto": shooting for a conservative law (ring-down past the last converged orbit), ring-down for
#: a dissipative one
RESONANCE_METHODS: tuple[str, ...] = ("auto", "shooting", "ring-down", "modal")
_DRIVE_KEYS = {"force_amplitude", "frequency_range", "sweep_rate", "duration", "direction", "points"}
_DISTRIBUTED_KEYS = {"magnitude", "amplitude", "angular_frequency", "offset", "phase", "direction"}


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
    solver = dyn.get("solver", AUTO)
    if solver != AUTO and solver not in SOLVERS:
        raise SceneError(
            f"dynamics.solver = {solver!r} is unknown; choose one of {AUTO}, {', '.join(SOLVERS)}"
        )
    shape = init.get("shape", "rest")
    if shape not in ("rest", "mode", "static"):
        raise SceneError(f"initial.shape = {shape!r} is unknown; choose one of rest, mode, static")
    if shape == "mode" and "tip_amplitude" not in init:
        raise SceneError('initial.tip_amplitude (nm) is required with initial.shape = "mode"')
    for flag in ("progress", "allow_unstable_step"):
        if flag in dyn and not isinstance(dyn[flag], bool):
            raise SceneError(f"dynamics.{flag} must be true or false; got {dyn[flag]!r}")
    boundaries = dyn.get("boundaries", "cells")
    if boundaries not in ("cells", "sharp"):
        raise SceneError(f'dynamics.boundaries = {boundaries!r} is unknown; choose "cells" or "sharp"')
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
        allow_unstable_step=dyn.get("allow_unstable_step", False),
        energy_tolerance=_number(dyn, "energy_tolerance", "dynamics", ENERGY_TOLERANCE),
        boundaries=boundaries,
        initial_shape=shape,
        initial_mode=_integer(init, "mode", "initial", 1, 1),
        tip_amplitude=_number(init, "tip_amplitude", "initial", 0.0, positive=False),
        modes=_integer(modal, "modes", "modal", 0, 0),
        distributed=distributed,
        resonance=resonance,
        drive=drive,
    )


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
