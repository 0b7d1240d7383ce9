"""Dynamic scenes: build the beam, loads and initial state from a scene, run, and collect results."""

from __future__ import annotations

import dataclasses
import time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from kinetics.nucleation import nucleation_from_spec

from .._beam.beam import CLAMP_DOFS, Beam
from .._beam.modal import modal_analysis
from .._beam.phase import PhaseKinetics
from .._bending.harmonic import HarmonicBending
from .._bending.phase_transforming import PhaseTransformingBending
from .._errors import SceneError
from .._material import kinetic_law
from .._scene import Scene
from .initial import mode_state, static_equilibrium, transverse_modes
from .loads import (
    DistributedForce,
    NodalForce,
    NodeSpring,
    PointForceAtAbscissa,
    PrescribedDeflectionAtAbscissa,
    deflection_at_abscissa,
)
from .simulate import MAX_STEPS, Trajectory, initial_state, simulate, stable_step
from .system import MechanicalSystem
from .time_functions import Constant, Harmonic, PiecewiseLinear

#: Symmetry conditions at the centre of a three-point half model: x_0 = 0 and y'_0 = 0.
SYMMETRY_DOFS = (0, 3)
#: Default contact (penalty) stiffness, as a multiple of the beam's own stiffness at the contact.
CONTACT_STIFFNESS_FACTOR = 1e3

#: Default implicit step as a fraction of the mode-1 period (phase error (ω₁h)²/24 ≈ 6e-4).
IMPLICIT_STEPS_FRACTION = 1.0 / 40.0

_SOLVERS = {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}


@dataclasses.dataclass(frozen=True)
class DynamicResult:
    """Everything a dynamic scene produced.

    ``path`` holds, at the times the load path passes its points, the same quantities as a static
    run (force, deflection, rippled_length), so dynamic and static files compare directly.
    """

    scene: Scene
    trajectory: Trajectory
    modal_angular_frequency: np.ndarray | None
    path: dict[str, np.ndarray] | None
    dt: float
    solver: str
    wall_time: float
    static: object = None
    status: str = "complete"
    #: element length of the beam, nm (three-point: of the half model, arc length from the centre)
    element_length: float = float("nan")


def _beam(scene: Scene, kinetics: PhaseKinetics | None) -> tuple[Beam, float]:
    """The beam and the path abscissa ℓ (nm) of a dynamic scene (``kinetics``: its phase kinetics)."""
    tube, g, spec = scene.tube, scene.geometry, scene.dynamic
    if scene.law == "harmonic":
        bending, relaxed = HarmonicBending.from_tube(tube), False
    else:  # the energetic law: relaxed energy, no phase state; the others: the mixture energy
        bending, relaxed = PhaseTransformingBending.from_tube(tube), kinetics is None
    if scene.problem == "three-point":
        half_span = g["load_at"]
        length = g.get("length", 2.5 * half_span)
        if length <= 2 * half_span:
            raise SceneError(
                f"geometry.length ({length} nm) must exceed 2·load_at ({2 * half_span} nm) in a dynamic "
                "three-point scene: the tube slides inward on the supports as it bends"
            )
        return Beam.from_tube(
            tube, bending, length / 2, spec.elements, relaxed, fixed=SYMMETRY_DOFS
        ), half_span
    length = g["length"]
    ell = g.get("load_at", length)
    if scene.problem == "cantilever" and scene.path is not None and ell >= length:
        raise SceneError(
            f"geometry.length ({length} nm) must exceed geometry.load_at ({ell} nm) in a dynamic "
            "cantilever: the tube must reach the abscissa ℓ as it bends"
        )
    return Beam.from_tube(tube, bending, length, spec.elements, relaxed, fixed=CLAMP_DOFS), ell


def _kinetics(scene: Scene) -> PhaseKinetics | None:
    """The phase kinetics of a scene whose law carries a phase state, else None."""
    if scene.law == "harmonic":
        return None
    law = kinetic_law(scene.law, scene.law_parameters)
    if not law.has_phase_state:
        return None
    return PhaseKinetics(law, nucleation_from_spec(scene.kinetics.get("nucleation")))


def _contact_stiffness(scene: Scene, beam: Beam, ell: float) -> float:
    if scene.dynamic.contact_stiffness is not None:
        return scene.dynamic.contact_stiffness
    return CONTACT_STIFFNESS_FACTOR * 3.0 * float(beam.bending.branch_moment(1.0)) / ell**3


def _loads(scene: Scene, beam: Beam, ell: float):
    """Loads and the function that reads the path quantities (force nN, deflection nm) off a state."""
    spec, path = scene.dynamic, scene.path
    loads, reader = [], None
    if spec.distributed is not None:
        dl = spec.distributed
        magnitude = (
            PiecewiseLinear.path(dl.magnitude, spec.duration)
            if dl.magnitude is not None
            else Harmonic(dl.amplitude, dl.angular_frequency, dl.phase, dl.offset)
        )
        loads.append(DistributedForce(dl.direction, magnitude))
    if path is None:
        return loads, reader
    history = PiecewiseLinear.path(np.asarray(path.values), spec.duration)
    k = _contact_stiffness(scene, beam, ell)
    if scene.problem == "cantilever":
        if path.control == "force":
            load = PointForceAtAbscissa(ell, history)
            reader = _PathReader("cantilever-force", ell, history, load)
        else:
            load = PrescribedDeflectionAtAbscissa(ell, history, k)
            reader = _PathReader("cantilever-deflection", ell, history, load)
        loads.append(load)
    elif scene.problem == "three-point":
        loads.append(PrescribedDeflectionAtAbscissa(ell, Constant(0.0), k))
        if path.control == "force":  # half the total central force on the half model, downwards
            loads.append(
                NodalForce((0.0, -1.0), PiecewiseLinear.path(0.5 * np.asarray(path.values), spec.duration), 0)
            )
            reader = _PathReader("three-point-force", ell, history, None)
        else:
            centre = NodeSpring(PiecewiseLinear.path(-np.asarray(path.values), spec.duration), k, node=0)
            loads.append(centre)
            reader = _PathReader("three-point-deflection", ell, history, centre)
    else:  # tip-load
        if path.control != "force":
            raise SceneError(
                "a dynamic tip-load scene supports path.force only (a dead tip load of fixed direction)"
            )
        angle = np.deg2rad(scene.geometry.get("load_angle", 90.0))
        direction = (float(np.cos(angle)), float(np.sin(angle)))
        loads.append(NodalForce(direction, history, -1))
        reader = _PathReader("tip-load", ell, history, None)
    return loads, reader


class _PathReader(eqx.Module):
    """Reads (force nN, deflection nm) of the load path off a state. A module, not a closure, so
    that every run of one scene structure hits the same compiled integration (durations, loads and
    parameters are its data)."""

    kind: str = eqx.field(static=True)
    ell: float
    history: PiecewiseLinear
    load: object

    def __call__(self, system, t, y):
        beam, q = system.beam, y.q
        if self.kind == "tip-load":
            return self.history(t), beam.tip(q)[1]
        deflection = deflection_at_abscissa(beam, q, self.ell)
        if self.kind.startswith("three-point"):
            deflection = deflection - beam.assemble(q)[0, 1]
        if self.kind.endswith("-force"):
            return self.history(t), deflection
        if self.kind == "cantilever-deflection":
            return self.load.contact_force(beam, t, q), deflection
        return -2.0 * self.load.spring_force(beam, t, q), deflection


class _Outputs(eqx.Module):
    """What a dynamic scene saves beyond the standard outputs: the whole tube's rippled length (both
    halves of a three-point model) and the path quantities."""

    reader: _PathReader | None
    factor: float = eqx.field(static=True)

    def __call__(self, system, t, y):
        out = {"rippled_length": self.factor * system.beam.rippled_length(y.q, y.phase)}
        if self.reader is not None:
            force, deflection = self.reader(system, t, y)
            out.update(path_force=force, path_deflection=deflection)
        return out


def build(scene: Scene):
    """(system, initial state, path reader, path times) of a dynamic scene."""
    spec = scene.dynamic
    kinetics = _kinetics(scene)
    beam, ell = _beam(scene, kinetics)
    loads, reader = _loads(scene, beam, ell)
    system = MechanicalSystem(beam, loads, spec.damping, kinetics)
    if spec.initial_shape == "mode":
        q0 = mode_state(beam, spec.initial_mode, spec.tip_amplitude)
    elif spec.initial_shape == "static":
        q0 = static_equilibrium(system, 0.0)
    else:
        q0 = beam.rest()
    return system, initial_state(system, q0), reader


def run_dynamic(scene: Scene) -> DynamicResult:
    """Run a dynamic scene (never raises on a failed integration: ``status`` says where it stopped)."""
    spec = scene.dynamic
    system, y0, reader = build(scene)
    beam = system.beam
    extra = _Outputs(reader, 2.0 if scene.problem == "three-point" else 1.0)

    saves = np.linspace(0.0, spec.duration, spec.saves)
    if scene.path is not None:
        saves = np.union1d(saves, np.linspace(0.0, spec.duration, len(scene.path)))
    if spec.solver == "verlet":
        solver, controller = None, None
    elif spec.solver == "implicit":
        from .implicit import ImplicitMidpoint

        # With a phase state the energy at fixed λ is smooth (no Maxwell plateau): reusing the
        # Jacobian while Newton contracts gave the same runs 1.3–1.7× faster (measured: frictional
        # cantilever cycle, 24 el., 3.2e5 ps, 15.8 → 9.2 s warm; three-point frictional and viscous,
        # 2e4 ps, 11.6 → 7.8 s and 13.9 → 9.9 s; forces and dissipation equal to 2e-6).
        solver, controller = ImplicitMidpoint(exact_newton=system.kinetics is None), None
    else:
        solver = _SOLVERS[spec.solver]()
        controller = diffrax.PIDController(rtol=spec.rtol, atol=spec.atol)
    if spec.dt is not None:
        dt = spec.dt
    elif spec.solver == "implicit":  # accuracy-limited, not stability-limited: a fraction of T₁
        dt = IMPLICIT_STEPS_FRACTION * 2 * np.pi / _lowest_frequency(system)
    else:
        dt = stable_step(system)
    start = time.perf_counter()
    trajectory = simulate(
        system,
        y0,
        spec.duration,
        save_times=jnp.asarray(saves),
        solver=solver,
        dt=dt,
        stepsize_controller=controller,
        max_steps=spec.max_steps or MAX_STEPS,
        progress=spec.progress,
        outputs=extra,
    )
    jax.block_until_ready(trajectory)
    wall = time.perf_counter() - start
    status = _status(trajectory, spec.duration, dt)
    trajectory = _valid_prefix(trajectory)
    modal = None
    if spec.modes:
        q_modal = y0.q if spec.initial_shape != "mode" else beam.rest()
        omega, _ = transverse_modes(beam, q_modal, spec.modes)
        modal = np.asarray(omega)
    path = None
    if scene.path is not None:
        t_path = np.linspace(0.0, spec.duration, len(scene.path))
        index = np.searchsorted(np.asarray(trajectory.time), t_path)
        index = index[index < len(trajectory.time)]
        out = trajectory.outputs
        path = {
            "time": np.asarray(trajectory.time)[index],
            "force": np.asarray(out["path_force"])[index],
            "deflection": np.asarray(out["path_deflection"])[index],
            "rippled_length": np.asarray(out["rippled_length"])[index],
        }
    static = _static_reference(scene) if scene.path is not None else None
    return DynamicResult(
        scene,
        trajectory,
        modal,
        path,
        float(dt),
        spec.solver,
        wall,
        static,
        status,
        float(beam.mesh.element_length),
    )


def _lowest_frequency(system: MechanicalSystem) -> float:
    """ω₁ (rad/ps) of the beam with its supports at rest: the load stiffness −∂F_ext/∂q is included,
    so that a three-point half model, free to translate but for its support spring, gets the
    frequency of the supported beam rather than its rigid-body mode (ω = 0)."""
    rest = system.beam.rest()
    shift = -jax.jacfwd(lambda q: system.external_force(0.0, q))(rest)
    omega = np.asarray(modal_analysis(system.beam, rest, None, shift).angular_frequency)
    omega = omega[np.isfinite(omega) & (omega > 0)]
    return float(omega.min())


def _static_reference(scene: Scene):
    """The static (rate → 0) solution of the same path: what a slow enough run must reproduce."""
    from .._material import material
    from .._run import _solve, build_problem

    static_scene = dataclasses.replace(scene, mode="static", dynamic=None)
    return _solve(
        build_problem(static_scene), material(scene.tube, scene.law, scene.law_parameters), scene.path
    )


def _valid_prefix(trajectory: Trajectory) -> Trajectory:
    """The saves before the first non-finite one (a diverged run keeps what it computed)."""
    bad = np.zeros(len(trajectory.time), dtype=bool)
    for value in trajectory.outputs.values():
        value = np.asarray(value)
        bad |= ~np.isfinite(value.reshape(value.shape[0], -1)).all(axis=1)
    if not bad.any():
        return trajectory
    n = int(np.argmax(bad))
    outputs = {k: v[:n] for k, v in trajectory.outputs.items()}
    return Trajectory(
        trajectory.time[:n],
        outputs,
        trajectory.final,
        trajectory.final_time,
        trajectory.steps,
        trajectory.result,
    )


def _status(trajectory: Trajectory, duration: float, dt: float) -> str:
    reached = float(trajectory.final_time)
    steps = int(trajectory.steps)
    finite = np.all([np.all(np.isfinite(np.asarray(v))) for v in trajectory.outputs.values()])
    if trajectory.result == diffrax.RESULTS.max_steps_reached:
        return (
            f"failed: max_steps ({steps}) reached at t = {reached:.6g} ps of {duration:.6g} ps; "
            "raise dynamics.max_steps or dynamics.dt"
        )
    if trajectory.result != diffrax.RESULTS.successful:
        return f"failed: the solver stopped at t = {reached:.6g} ps (step {steps}): {trajectory.result}"
    if not finite or not np.all(np.isfinite(np.asarray(trajectory.final.q))):
        times = np.asarray(trajectory.time)
        bad = np.flatnonzero(~np.isfinite(np.asarray(trajectory.outputs["elastic"])))
        where = times[bad[0]] if bad.size else reached
        return (
            f"failed: the integration diverged (non-finite state) by t = {where:.6g} ps, "
            f"about step {int(where / dt)}; lower dynamics.dt (now {dt:.4g} ps) or the load"
        )
    return "complete"
