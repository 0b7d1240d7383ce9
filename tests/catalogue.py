"""Small scenes and hand-built results shared by the file tests (tests/test_io.py, tests/test_load.py).

Scenes are dicts (``dynelastica.parse_scene`` takes them as it takes TOML text). The hand-built
results reach every branch of the writer and the reader without a slow shooting or study solve.
"""

from __future__ import annotations

import numpy as np

import dynelastica as d
from dynelastica._resonance.backbone import Backbone
from dynelastica._resonance.sweep_record import Sweep

TUBE = {"preset": "20-walled"}


def cantilever(law: str = "frictional", points: int = 4) -> dict:
    """runs/cantilever_cycle_frictional.toml's tube and geometry, one way (0 → 30 nN) in few points."""
    return {
        "problem": "cantilever",
        "law": law,
        "tube": TUBE,
        "geometry": {"load_at": 112.0, "length": 150.0},
        "path": {"force": [0.0, 30.0], "points": points},
    }


def dynamic_cantilever(
    law: str, elements: int, duration: float, *, path_points: int | None, **tables
) -> dict:
    """The cantilever of :func:`cantilever` in the dynamic beam: driven along the same path
    (``path_points`` per segment; None: a free vibration, no load abscissa), ``tables`` added."""
    scene = {
        "mode": "dynamic",
        "problem": "cantilever",
        "law": law,
        "tube": TUBE,
        "geometry": {"length": 150.0},
        "discretisation": {"elements": elements},
        "dynamics": {"duration": duration, "progress": False},
    }
    if path_points is not None:
        scene["geometry"]["load_at"] = 112.0
        scene["path"] = {"force": [0.0, 30.0], "points": path_points}
    for name, table in tables.items():
        scene[name] = {**scene.get(name, {}), **table}
    return scene


def resonance(**tables) -> dict:
    """A 200 nm energetic cantilever on two elements with a [resonance] table (plus ``tables``)."""
    scene = {
        "mode": "dynamic",
        "problem": "cantilever",
        "law": "energetic",
        "tube": TUBE,
        "geometry": {"length": 200.0},
        "discretisation": {"elements": 2},
        "dynamics": {"progress": False},
        "resonance": {"amplitudes": [1.0, 10.0, 30.0]},
    }
    scene.update(tables)
    return scene


def size_effect(tubes: tuple[str, ...]) -> dict:
    return {"problem": "size-effect", "law": "energetic", "study": {"tubes": list(tubes), "points": 4}}


def sweep() -> Sweep:
    """A sweep record whose up sweep stopped early (a NaN amplitude, a status)."""
    grid = np.linspace(1e-3, 3e-3, 5)
    return Sweep(
        drive_frequency=grid,
        amplitude_up=np.array([1.0, 2.0, 5.0, 2.0, np.nan]),
        amplitude_down=np.ones(5),
        cycle_frequency_up=grid,
        cycle_amplitude_up=np.ones(5),
        cycle_frequency_down=grid,
        cycle_amplitude_down=np.ones(5),
        time_up=np.arange(3.0),
        tip_up=np.zeros(3),
        time_down=np.arange(3.0),
        tip_down=np.zeros(3),
        force_amplitude=1e-4,
        frequency_range=(1e-3, 3e-3),
        sweep_rate=1e-9,
        duration=2e-3 / 1e-9,
        solver="verlet",
        dt=0.05,
        steps_up=10,
        steps_down=12,
        wall_time=1.0,
        start="steady",
        status="up sweep: stopped at t = 3 ps",
    )


def harmonic_backbone() -> Backbone:
    omega = np.array([2e-3, 2e-3, np.nan])
    return Backbone(
        amplitude=np.array([1.0, 10.0, 30.0]),
        angular_frequency=omega,
        linear_angular_frequency=2e-3,
        converged=np.isfinite(omega),
        peak_curvature=np.ones(3),
        residual=np.ones(3),
        iterations=np.ones(3, dtype=int),
        initial=np.zeros((3, 8)),
        method="shooting",
        wall_time=1.0,
    )


def resonance_result(*, bias: bool = False) -> d.ResonanceResult:
    """A backbone with a NaN amplitude, its harmonic reference and a sweep that stopped early (and,
    with ``bias``, biased frequencies as well)."""
    nan = np.nan
    tables = {"drive": {"force_amplitude": 1e-4, "frequency_range": [1e-3, 3e-3], "sweep_rate": 1e-9}}
    return d.ResonanceResult(
        scene=d.parse_scene(resonance(**tables)),
        amplitude=np.array([1.0, 10.0, nan]),  # amplitudes may be NaN: the file's coordinate is the index
        angular_frequency=np.array([2e-3, 1.9e-3, nan]),
        damping_ratio=np.array([0.0, 1e-3, nan]),
        method="shooting+ring-down",
        point_method=("shooting", "ring-down", "not converged"),
        linear_angular_frequency=2e-3,
        euler_bernoulli=2.1e-3,
        rippling_amplitude=5.0,
        harmonic=harmonic_backbone(),
        bias=np.array([0.0, 0.01]) if bias else None,
        bias_angular_frequency=np.array([2e-3, 1.8e-3]) if bias else None,
        bias_deflection=np.array([0.0, 3.0]) if bias else None,
        sweep=sweep(),
        wall_time=3.0,
        status=d.Status.FAILED,
        message="no frequency found at 30 nm; sweep: up sweep: stopped at t = 3 ps",
    )


def study_result(tubes: tuple[str, ...]) -> d.StudyResult:
    """A size-effect study over ``tubes`` (in that order), with a NaN rippled length."""
    entries = []
    for k, name in enumerate(tubes):
        deflection = np.linspace(0.0, 10.0, 5)
        entries.append(
            d.SizeEffectEntry(
                tube=d.Tube.from_preset(name),
                half_span=50.0 - 20.0 * k,
                deflection=deflection,
                force=0.9 * deflection,
                harmonic_force=deflection,
                rippled_length=np.array([0.0, 0.0, 1.0, 2.0, np.nan]),
                nucleation_deflection=2.0,
                nucleation_force=2.5,
            )
        )
    return d.StudyResult(scene=d.parse_scene(size_effect(tubes)), entries=entries)


def stopped_early(result: d.StaticResult, points: int, message: str) -> d.StaticResult:
    """``result`` as a run that failed after ``points`` path points: no harmonic reference, no shapes."""
    solution = result.solution
    short = type(solution)(
        force=solution.force[:points],
        deflection=solution.deflection[:points],
        rippled_length=solution.rippled_length[:points],
        extras={k: v[:points] for k, v in solution.extras.items()},
        units=solution.units,
    )
    return d.StaticResult(result.scene, result.path, short, None, None, d.Status.FAILED, message)


def free_vibration(*, law="harmonic", length=1000.0, elements=4, amplitude=20.0, **dynamics) -> dict:
    """A free-vibration scene (dict): 20-walled cantilever released from mode 1 at ``amplitude`` nm,
    undamped; by default tests/test_reliability.py's D (harmonic, 1000 nm, 4 elements, 20 nm).
    ``dynamics``: keys of its [dynamics] table."""
    return {
        "problem": "cantilever",
        "law": law,
        "mode": "dynamic",
        "tube": {"preset": "20-walled"},
        "geometry": {"length": length},
        "discretisation": {"elements": elements},
        "dynamics": {"duration": 2e4, "progress": False, **dynamics},
        "initial": {"shape": "mode", "mode": 1, "tip_amplitude": amplitude},
        "output": {"figures": False},
    }
