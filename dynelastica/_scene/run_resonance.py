"""Resonance scenes: the ``[resonance]`` and ``[drive]`` tables of a dynamic cantilever (docs/resonance.md §6).

Only what the tables ask for is computed: no time history is integrated beyond the shooting flows,
the ring-down runs and the sweeps that give the requested frequencies.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .._dynamics.initial import transverse_modes
from .._errors import SceneError
from .._resonance.backbone import Backbone, backbone
from .._resonance.bias import bias_frequencies
from .._resonance.reference import euler_bernoulli_frequency, rippling_amplitude
from .._resonance.ringdown import dissipative, ring_down_curve
from .._resonance.sweep import driven_sweep
from .._results.resonance import ResonanceResult
from .._status import Status, worst
from .run_dynamic import build
from .schema import Scene

#: halvings of a failed continuation step allowed per amplitude (backbone's ``refinements``)
SHOOTING_REFINEMENTS = 5


def ring_down_only(scene: Scene, system) -> bool:
    """Whether every value a resonance scene asks for comes from one ring-down (a fixed-step Verlet
    batch over its amplitudes): ``method = "ring-down"``, or ``"auto"`` for a dissipative law, with
    no harmonic reference to shoot and no ``[drive]``. Such scenes can share one vmapped batch
    (:func:`dynelastica.solve_study`)."""
    dyn = scene.dynamic
    spec = dyn.resonance
    if spec is None or dyn.drive is not None or spec.method in ("modal", "shooting"):
        return False
    if spec.harmonic_reference and scene.law != "harmonic":
        return False
    return spec.method == "ring-down" or dissipative(system)


def _frequencies(system, spec, amplitudes, harmonic: Backbone | None, progress: bool, curve=None):
    """(amplitude, ω, ζ or None, method per point, method) of ``system`` at ``amplitudes``.

    ``harmonic``: the harmonic backbone at the same amplitudes, if computed. For the energetic law,
    an amplitude whose harmonic orbit keeps every Gauss-point curvature below κ_1 (= M_0/B) has the
    same orbit under the relaxed energy, which equals the harmonic energy there: it is reused exactly.
    """
    lossy = dissipative(system)
    n = amplitudes.size
    method = spec.method
    if method == "shooting" and lossy:
        raise SceneError(
            "resonance.method = 'shooting' needs a conservative law (harmonic, energetic) and "
            "dynamics.damping = 0; use 'ring-down' or 'auto'"
        )
    if method == "ring-down" or (method == "auto" and lossy):
        if curve is None:
            curve = ring_down_curve(system, amplitudes, periods=spec.periods, cycles=spec.cycles)
        zeta = curve.damping_ratio if lossy else None
        return curve.amplitude, curve.angular_frequency, zeta, ("ring-down",) * n, "ring-down"
    amplitude, omega = np.array(amplitudes, dtype=float), np.full(n, np.nan)
    points = ["not converged"] * n
    todo = np.arange(n)
    if harmonic is not None and system.beam.relaxed and spec.modes is None:  # the energetic law
        kappa1 = float(system.beam.bending.maxwell_curvatures[0])
        same = harmonic.converged & (harmonic.peak_curvature < kappa1)
        amplitude[same], omega[same] = harmonic.amplitude[same], harmonic.angular_frequency[same]
        for k in np.flatnonzero(same):
            points[k] = "shooting (harmonic orbit below rippling)"
        todo = np.flatnonzero(~same)
        if method == "auto":  # the rippled orbits: exact shooting stalls there (backbone.py), ring down
            label = "shooting+ring-down" if same.any() else "ring-down"
            if todo.size:
                _ring_down_into(system, spec, amplitudes, todo, amplitude, omega, points)
            return amplitude, omega, None, tuple(points), label
    label = "shooting" if spec.modes is None else f"shooting ({spec.modes} modes)"
    if todo.size:
        bb = backbone(
            system,
            amplitudes[todo],
            modes=spec.modes,
            progress=progress,
            stop_on_failure=method == "auto",
            refinements=SHOOTING_REFINEMENTS,
        )
        label = bb.method
        amplitude[todo], omega[todo] = bb.amplitude, bb.angular_frequency
        for k, ok in zip(todo, bb.converged, strict=False):
            points[k] = bb.method if ok else "not converged"
        if method == "auto" and not bb.converged.all():
            # past the last converged orbit (the relaxed energy's C¹ kinks stall Newton), ring down
            _ring_down_into(system, spec, amplitudes, todo[~bb.converged], amplitude, omega, points)
            label = f"{label}+ring-down"
    return amplitude, omega, None, tuple(points), label


def _ring_down_into(system, spec, amplitudes, which, amplitude, omega, points) -> None:
    """Fill ``amplitude``, ``omega`` and ``points`` at the indices ``which`` by ring-down."""
    curve = ring_down_curve(system, amplitudes[which], periods=spec.periods)
    amplitude[which], omega[which] = curve.amplitude, curve.angular_frequency
    for k in which:
        points[k] = "ring-down"


def _missing(label: str, values, found, unit: str) -> str:
    missing = [f"{v:g}" for v, w in zip(values, found, strict=False) if not np.isfinite(w)]
    return f"no {label} found at {', '.join(missing)} {unit}" if missing else ""


def _modal(system, spec) -> dict:
    bias = np.asarray(spec.biases)
    omega, deflection = bias_frequencies(system, bias)
    message = _missing("static equilibrium", bias, omega, "nN/nm (biases)")
    return dict(
        bias=bias, bias_angular_frequency=omega, bias_deflection=deflection, method="modal", message=message
    )


def _amplitudes(scene: Scene, system, spec, curve=None) -> dict:
    amplitudes = np.asarray(spec.amplitudes)
    progress = scene.dynamic.progress
    harmonic, messages = None, []
    if spec.harmonic_reference and scene.law != "harmonic":
        reference, _, _ = build(dataclasses.replace(scene, law="harmonic", kinetics={}))
        harmonic = backbone(reference, amplitudes, progress=progress, refinements=SHOOTING_REFINEMENTS)
        if not harmonic.converged.all():
            messages.append(
                "harmonic reference: "
                + _missing("periodic orbit", amplitudes, harmonic.angular_frequency, "nm")
            )
    amplitude, omega, zeta, points, method = _frequencies(system, spec, amplitudes, harmonic, progress, curve)
    missing = _missing("frequency", amplitudes, omega, "nm (see /resonance/point_method)")
    messages = ([missing] if missing else []) + messages
    return dict(
        amplitude=amplitude,
        angular_frequency=omega,
        damping_ratio=zeta,
        point_method=points,
        method=method,
        harmonic=harmonic,
        message="; ".join(messages),
    )


def _sweep(system, y0, dyn):
    drive = dyn.drive
    return driven_sweep(
        system,
        y0,
        force_amplitude=drive.force_amplitude,
        frequency_range=drive.frequency_range,
        sweep_rate=drive.sweep_rate,
        duration=drive.duration,
        direction=drive.direction,
        dt=dyn.dt,
        grid_points=drive.points,
        progress=dyn.progress,
    )


def run_resonance(scene: Scene, *, ring_down=None, built=None) -> ResonanceResult:
    """Run the ``[resonance]`` (and ``[drive]``) tables of a dynamic cantilever scene. A requested point
    without a value (NaN) makes the status ``incomplete`` and the message names it.

    ``ring_down``: the scene's ring-down curve, already computed (a study's vmapped batch, for a
    scene where :func:`ring_down_only` holds); ``built``: its ``build(scene)``, already made."""
    start = time.perf_counter()
    spec, dyn = scene.dynamic.resonance, scene.dynamic
    system, y0, _ = build(scene) if built is None else built
    parts = dict(
        amplitude=np.zeros(0),
        angular_frequency=np.zeros(0),
        damping_ratio=None,
        point_method=(),
        method="",
        harmonic=None,
        bias=None,
        bias_angular_frequency=None,
        bias_deflection=None,
    )
    messages = []
    if spec is not None:
        parts.update(
            _modal(system, spec) if spec.method == "modal" else _amplitudes(scene, system, spec, ring_down)
        )
        messages.append(parts.pop("message"))
    sweep = _sweep(system, y0, dyn) if dyn.drive is not None else None
    status = Status.INCOMPLETE if any(messages) else Status.COMPLETE
    if sweep is not None and sweep.status != "complete":
        status = worst(status, Status.FAILED)
        messages.append(f"sweep: {sweep.status}")
    return ResonanceResult(
        scene=scene,
        **{
            k: parts[k] for k in ("amplitude", "angular_frequency", "damping_ratio", "method", "point_method")
        },
        linear_angular_frequency=float(transverse_modes(system.beam, None, 1)[0][0]),
        euler_bernoulli=euler_bernoulli_frequency(scene.tube, scene.geometry["length"]),
        rippling_amplitude=rippling_amplitude(system),
        harmonic=parts["harmonic"],
        bias=parts["bias"],
        bias_angular_frequency=parts["bias_angular_frequency"],
        bias_deflection=parts["bias_deflection"],
        sweep=sweep,
        wall_time=time.perf_counter() - start + (0.0 if ring_down is None else ring_down.wall_time),
        status=status,
        message="; ".join(m for m in messages if m),
    )
