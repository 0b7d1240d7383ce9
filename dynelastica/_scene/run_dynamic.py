"""Dynamic scenes: build the problem's beam, loads and initial state, run, and collect the results
(docs/scenes.md, "Dynamic scenes"). Never raises on a failed integration: ``status`` says where."""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dynamics.build import law_kinetics
from .._dynamics.initial import mode_state, static_equilibrium, transverse_modes
from .._dynamics.problems import PathReader
from .._dynamics.simulate import MAX_STEPS, Trajectory, initial_state, simulate
from .._dynamics.solvers import (
    AUTO,
    choose_solver,
    default_step,
    implicit_step,
    reuses_newton_matrix,
    solver_from_name,
)
from .._dynamics.system import MechanicalSystem, State
from .._errors import DynelasticaError
from .._loads.loads import DistributedForce
from .._loads.time_functions import Harmonic, PiecewiseLinear
from .._material import material
from .._results.dynamic import DynamicResult
from .._status import Status, worst
from .registry import dynamic_problem
from .run_static import solve_static
from .schema import Scene


class SceneOutputs(eqx.Module):
    """What a dynamic scene saves beyond the standard outputs: the whole tube's rippled length (both
    halves of a three-point model) and the path quantities."""

    reader: PathReader | None
    factor: float = eqx.field(static=True)

    def __call__(self, system, t, y):
        out = {"rippled_length": self.factor * system.beam.rippled_length(y.q, y.phase)}
        if self.reader is not None:
            force, deflection = self.reader(system, t, y)
            out.update(path_force=force, path_deflection=deflection)
        return out


def _distributed(scene: Scene) -> list[DistributedForce]:
    spec = scene.dynamic
    dl = spec.distributed
    if dl is None:
        return []
    magnitude = (
        PiecewiseLinear.path(dl.magnitude, spec.duration)
        if dl.magnitude is not None
        else Harmonic(dl.amplitude, dl.angular_frequency, dl.phase, dl.offset)
    )
    return [DistributedForce(dl.direction, magnitude)]


def build(scene: Scene) -> tuple[MechanicalSystem, State, SceneOutputs]:
    """(system, initial state, outputs) of a dynamic scene."""
    spec = scene.dynamic
    problem = dynamic_problem(scene)
    kinetics = law_kinetics(scene.law, scene.law_parameters, scene.kinetics.get("nucleation"))
    beam = problem.beam(scene.tube, scene.law, spec.elements, phase_state=kinetics is not None)
    loads, reader = _distributed(scene), None
    if scene.path is not None:
        path_loads, reader = problem.path_loads(beam, scene.path, spec.duration, spec.contact_stiffness)
        loads += path_loads
    system = MechanicalSystem(beam, loads, spec.damping, kinetics, spec.boundaries)
    if spec.initial_shape == "mode":
        q0 = mode_state(beam, spec.initial_mode, spec.tip_amplitude)
    elif spec.initial_shape == "static":
        q0 = static_equilibrium(system, 0.0)
    else:
        q0 = beam.rest()
    return system, initial_state(system, q0), SceneOutputs(reader, problem.rippled_factor)


def run_dynamic(scene: Scene) -> DynamicResult:
    """Run a dynamic scene (never raises on a failed integration: ``status`` says where it stopped)."""
    spec = scene.dynamic
    system, y0, outputs = build(scene)
    saves = np.linspace(0.0, spec.duration, spec.saves)
    if scene.path is not None:
        saves = np.union1d(saves, np.linspace(0.0, spec.duration, len(scene.path)))
    name, reason, dt = spec.solver, "", spec.dt
    if name == AUTO:
        slow_load = spec.distributed is not None and spec.distributed.magnitude is not None
        choice = choose_solver(system, spec.duration, load_path=scene.path is not None or slow_load)
        name, reason, dt = choice.name, choice.reason, choice.dt if dt is None else dt
    solver, controller = solver_from_name(
        name, phase_state=reuses_newton_matrix(system), rtol=spec.rtol, atol=spec.atol
    )
    dt = default_step(solver, system) if dt is None else dt
    if controller is None:
        _check_step_count(system, spec, name, dt)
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
        outputs=outputs,
        allow_unstable_step=spec.allow_unstable_step,
        energy_tolerance=spec.energy_tolerance,
    )
    jax.block_until_ready(trajectory)
    wall = time.perf_counter() - start
    status, message = trajectory.status, trajectory.message
    trajectory = valid_prefix(trajectory)
    modal = None
    if spec.modes:
        q_modal = y0.q if spec.initial_shape != "mode" else system.beam.rest()
        modal = np.asarray(transverse_modes(system.beam, q_modal, spec.modes)[0])
    path = _path_points(scene, trajectory) if scene.path is not None else None
    static = _static_reference(scene) if scene.path is not None else None
    if static is not None:
        status, message = _reference_status(static, status, message)
    return DynamicResult(
        scene,
        trajectory,
        modal,
        path,
        float(dt),
        name,
        wall,
        static,
        status,
        message,
        float(system.beam.mesh.element_length),
        reason,
    )


def _check_step_count(system: MechanicalSystem, spec, name: str, dt: float) -> None:
    """Refuse, before it starts, a fixed-step run whose step count would exceed its max_steps."""
    limit = spec.max_steps or MAX_STEPS
    steps = int(np.ceil(spec.duration / dt))
    if steps <= limit:
        return
    if name == "verlet":
        other = implicit_step(system)
        hint = (
            f'solver = "implicit" would take ~{int(np.ceil(spec.duration / other))} steps of {other:.4g} ps'
        )
    else:
        hint = "a larger dynamics.dt, a shorter duration or a larger dynamics.max_steps"
    raise DynelasticaError(
        f"dynamics.duration = {spec.duration:g} ps needs ~{steps} steps of {dt:.4g} ps with solver = "
        f"{name!r}, more than dynamics.max_steps = {limit}: not started; {hint}"
    )


def _path_points(scene: Scene, trajectory: Trajectory) -> dict[str, np.ndarray]:
    """The saved quantities at the times the load passes the path points."""
    t_path = np.linspace(0.0, scene.dynamic.duration, len(scene.path))
    index = np.searchsorted(np.asarray(trajectory.time), t_path)
    index = index[index < len(trajectory.time)]
    out = trajectory.outputs
    return {
        "time": np.asarray(trajectory.time)[index],
        "force": np.asarray(out["path_force"])[index],
        "deflection": np.asarray(out["path_deflection"])[index],
        "rippled_length": np.asarray(out["rippled_length"])[index],
    }


def _static_reference(scene: Scene):
    """The static (rate → 0) solution of the same path: what a slow enough run must reproduce."""
    reference = dynamic_problem(scene).static_problem()
    return solve_static(reference, material(scene.tube, scene.law, scene.law_parameters), scene.path)


def _reference_status(static, status: Status, message: str) -> tuple[Status, str]:
    """The run's status, made "incomplete" (unless already worse) where the static reference has
    path points without an equilibrium: the deviation from it is then measured on fewer points."""
    deflection = np.asarray(static.deflection)
    missing = int(np.sum(~np.isfinite(deflection)))
    if not missing:
        return status, message
    note = (
        f"the static (rate → 0) reference has no equilibrium at {missing} of {deflection.size} path "
        "points (NaN in /static/path): the deviation from it is measured on the others only"
    )
    return worst(status, Status.INCOMPLETE), "; ".join(m for m in (message, note) if m)


def valid_prefix(trajectory: Trajectory) -> Trajectory:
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
        trajectory.status,
        trajectory.message,
    )
