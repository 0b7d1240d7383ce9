"""Resonance scenes: the ``[resonance]`` and ``[drive]`` tables of a dynamic cantilever (docs/resonance.md §6).

Only what the tables ask for is computed: no time history is integrated beyond the shooting flows,
the ring-down runs and the sweeps that give the requested frequencies.
"""

from __future__ import annotations

import dataclasses
import time

import jax.numpy as jnp
import numpy as np

from .._dynamics.initial import static_equilibrium, transverse_modes
from .._dynamics.loads import DistributedForce
from .._dynamics.scene import build
from .._dynamics.system import MechanicalSystem
from .._dynamics.time_functions import Constant
from .._errors import SceneError, SolverError
from .._scene import Scene
from .backbone import Backbone, backbone
from .ringdown import ring_down_curve

#: halvings of a failed continuation step allowed per amplitude (backbone's ``refinements``)
SHOOTING_REFINEMENTS = 5
#: β₁L of the Euler–Bernoulli cantilever (docs/model.md)
BETA1_L = 1.8751040687


@dataclasses.dataclass(frozen=True)
class ResonanceResult:
    """What a resonance scene produced (docs/results.md, ``/resonance``, ``/sweep``).

    Attributes:
        amplitude: nm, the largest transverse tip displacement over a cycle, per requested amplitude.
        angular_frequency: rad/ps.
        damping_ratio: ζ per amplitude for a dissipative law, else None.
        method: what produced the values ("shooting", "ring-down", "shooting+ring-down", "modal").
        point_method: the method of each point.
        linear_angular_frequency: ω₁ of the discrete beam at rest, rad/ps.
        euler_bernoulli: ω₁ of the Euler–Bernoulli cantilever, rad/ps.
        rippling_amplitude: tip amplitude of the first mode at which the largest Gauss-point moment
            reaches the nucleation moment (M_0 energetic, M_M otherwise), nm; NaN for the harmonic law.
        harmonic: the harmonic law's backbone at the same amplitudes (``harmonic_reference``), or None.
        bias, bias_angular_frequency, bias_deflection: ``method = "modal"``: static uniform forces
            (nN/nm), the small-oscillation frequency about each equilibrium (rad/ps), its tip deflection (nm).
        sweep: the driven sweep (``[drive]``), or None.
    """

    scene: Scene
    amplitude: np.ndarray
    angular_frequency: np.ndarray
    damping_ratio: np.ndarray | None
    method: str
    point_method: tuple[str, ...]
    linear_angular_frequency: float
    euler_bernoulli: float
    rippling_amplitude: float
    harmonic: Backbone | None
    bias: np.ndarray | None
    bias_angular_frequency: np.ndarray | None
    bias_deflection: np.ndarray | None
    sweep: object
    wall_time: float
    status: str = "complete"

    @property
    def stiffness_ratio(self) -> np.ndarray:
        """B_eff/B = (ω/ω₁)²: the bending stiffness an Euler–Bernoulli fit of ω would report."""
        return (self.angular_frequency / self.linear_angular_frequency) ** 2


def euler_bernoulli_frequency(scene: Scene) -> float:
    """ω₁ = (β₁L)² √(B/(ρA L⁴)) of the scene's cantilever, rad/ps."""
    tube, length = scene.tube, scene.geometry["length"]
    return float(
        BETA1_L**2 * np.sqrt(float(tube.bending_stiffness) / (float(tube.mass_per_length) * length**4))
    )


def rippling_amplitude(system: MechanicalSystem, scene: Scene) -> float:
    """Tip amplitude (nm) of the linear first mode at which the largest Gauss-point curvature reaches
    the nucleation curvature (κ_1 = M_0/B energetic, M_M/B otherwise): where a backbone can first
    depart from the harmonic one on this mesh."""
    if scene.law == "harmonic":
        return float("nan")
    bending = system.beam.bending
    moment = bending.maxwell_moment if scene.law == "energetic" else bending.max_smooth_moment
    kappa = float(moment) / float(bending.bending_stiffness)
    beam = system.beam
    _, shapes = transverse_modes(beam, None, 1)
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    phi = np.asarray(shapes[:, 0]) / float(shapes[tip, 0])
    # curvature per unit tip amplitude at the Gauss points, by a small linear perturbation
    eps = 1e-6
    curvature = np.asarray(beam.strains(beam.rest() + eps * jnp.asarray(phi))[1]) / eps
    return kappa / float(np.max(np.abs(curvature)))


def _with_law(scene: Scene, law: str) -> Scene:
    return dataclasses.replace(scene, law=law, kinetics={})


def _frequencies(system, scene, spec, amplitudes, harmonic: Backbone | None):
    """(amplitude, ω, ζ or None, method per point, method) of ``system`` at ``amplitudes``.

    ``harmonic``: the harmonic backbone at the same amplitudes, if computed. For the energetic law,
    an amplitude whose harmonic orbit keeps every Gauss-point curvature below κ_1 (= M_0/B) has the
    same orbit under the relaxed energy, which equals the harmonic energy there: it is reused exactly.
    """
    dissipative = system.kinetics is not None or float(system.damping) > 0
    n = amplitudes.size
    method = spec.method
    if method == "shooting" and dissipative:
        raise SceneError(
            f"resonance.method = 'shooting' needs a conservative law and dynamics.damping = 0 (law = "
            f"{scene.law!r}); use 'ring-down' or 'auto'"
        )
    if method == "ring-down" or (method == "auto" and dissipative):
        curve = ring_down_curve(system, amplitudes, periods=spec.periods, cycles=spec.cycles)
        zeta = curve.damping_ratio if dissipative else None
        return curve.amplitude, curve.angular_frequency, zeta, ("ring-down",) * n, "ring-down"
    amplitude, omega = np.array(amplitudes, dtype=float), np.full(n, np.nan)
    points = ["not converged"] * n
    todo = np.arange(n)
    if harmonic is not None and scene.law == "energetic" and spec.modes is None:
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
            progress=scene.dynamic.progress,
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


def _bias_frequencies(system: MechanicalSystem, scene: Scene, biases):
    if system.kinetics is not None:
        raise SceneError(
            f"resonance.method = 'modal' (small oscillations about a biased equilibrium) supports the "
            f"harmonic and energetic laws; law = {scene.law!r} carries a phase state"
        )
    omega, deflection = [], []
    q, previous = None, 0.0
    for value in biases:
        # continue from the last equilibrium: ramp from its bias (not from zero) to this one
        ramp = previous / value if (q is not None and value != 0 and 0 <= previous / value <= 1) else 0.0
        start = q if ramp > 0 else None
        loaded = MechanicalSystem(
            system.beam, system.loads + (DistributedForce((0.0, 1.0), Constant(value)),), system.damping, None
        )
        try:
            try:
                q_new = static_equilibrium(loaded, 0.0, start, ramp_from=ramp)
            except SolverError:  # past rippling the plateau's zero stiffness needs smaller increments
                q_new = static_equilibrium(loaded, 0.0, start, substeps=80, ramp_from=ramp)
            q, previous = q_new, value
        except SolverError:  # reported as NaN (the status names it); the next bias restarts from rest
            omega.append(np.nan)
            deflection.append(np.nan)
            q = None
            continue
        w, _ = transverse_modes(system.beam, q, 1)
        omega.append(float(w[0]))
        deflection.append(float(system.beam.tip(q)[1]))
    return np.asarray(omega), np.asarray(deflection)


def run_resonance(scene: Scene) -> ResonanceResult:
    """Run the ``[resonance]`` (and ``[drive]``) tables of a dynamic cantilever scene."""
    start = time.perf_counter()
    spec, dyn = scene.dynamic.resonance, scene.dynamic
    system, y0, _ = build(scene)
    omega1 = float(transverse_modes(system.beam, None, 1)[0][0])
    status = "complete"
    amplitude = omega = zeta = None
    points: tuple[str, ...] = ()
    method = ""
    harmonic = None
    bias = bias_omega = bias_deflection = None
    sweep = None
    if spec is not None and spec.method == "modal":
        bias = np.asarray(spec.biases)
        bias_omega, bias_deflection = _bias_frequencies(system, scene, bias)
        method = "modal"
        failed = [f"{b:g}" for b, w in zip(bias, bias_omega, strict=True) if not np.isfinite(w)]
        if failed:
            status = f"incomplete: no static equilibrium found at biases {', '.join(failed)} nN/nm"
        amplitude, omega = np.zeros(0), np.zeros(0)
    elif spec is not None:
        amplitudes = np.asarray(spec.amplitudes)
        if spec.harmonic_reference and scene.law != "harmonic":
            reference, _, _ = build(_with_law(scene, "harmonic"))
            harmonic = backbone(reference, amplitudes, progress=dyn.progress)
        amplitude, omega, zeta, points, method = _frequencies(system, scene, spec, amplitudes, harmonic)
        missing = [f"{a:g}" for a, w in zip(amplitudes, omega, strict=False) if not np.isfinite(w)]
        if missing:
            status = f"incomplete: no frequency found at amplitudes {', '.join(missing)} nm (see /resonance/method)"
    if dyn.drive is not None:
        from .sweep import driven_sweep

        drive = dyn.drive
        sweep = driven_sweep(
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
        if sweep.status != "complete" and status == "complete":
            status = f"sweep {sweep.status}"
    return ResonanceResult(
        scene=scene,
        amplitude=np.asarray(amplitude) if amplitude is not None else np.zeros(0),
        angular_frequency=np.asarray(omega) if omega is not None else np.zeros(0),
        damping_ratio=None if zeta is None else np.asarray(zeta),
        method=method,
        point_method=points,
        linear_angular_frequency=omega1,
        euler_bernoulli=euler_bernoulli_frequency(scene),
        rippling_amplitude=rippling_amplitude(system, scene),
        harmonic=harmonic,
        bias=bias,
        bias_angular_frequency=bias_omega,
        bias_deflection=bias_deflection,
        sweep=sweep,
        wall_time=time.perf_counter() - start,
        status=status,
    )
