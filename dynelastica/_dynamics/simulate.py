"""The one entry point for dynamic runs: :func:`simulate` (docs/dynamics.md §4)."""

from __future__ import annotations

from collections.abc import Callable

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._beam.modal import modal_analysis
from .._errors import DynelasticaError
from .system import AbstractMechanicalSolver, MechanicalSystem, MechanicalTerm, State
from .verlet import VelocityVerlet

#: Default bound on the number of steps. A constant (not derived from the duration) so that changing
#: the duration never recompiles; diffrax's loop does not allocate per step with SaveAt(ts=…).
MAX_STEPS = 50_000_000
#: Verlet is stable for ω_max h < 2; the default step is this fraction of that limit.
STABILITY_FRACTION = 0.5


def stable_step(system: MechanicalSystem, fraction: float = STABILITY_FRACTION) -> float:
    """fraction · 2/ω_max, ps, with ω_max the highest frequency of the beam linearised at rest."""
    omega_max = float(jnp.nanmax(modal_analysis(system.beam).angular_frequency))
    return fraction * 2.0 / omega_max


class Trajectory(eqx.Module):
    """What a dynamic run saved, at ``time`` (ps).

    Attributes:
        time: save times, ps.
        outputs: name → array (first axis = save times): always ``tip_displacement`` (nm, (n, 2),
            relative to the reference), ``kinetic``, ``elastic``, ``external_work``, ``dissipated``
            (aJ), ``rippled_length`` (nm); plus whatever the caller's ``outputs`` function returned.
        final: the state at the end (or where the run stopped).
        final_time: time reached, ps.
        steps: steps taken.
        result: diffrax's result code (``diffrax.RESULTS.successful`` when complete).
    """

    time: Float[Array, " n"]
    outputs: dict[str, Array]
    final: State
    final_time: Array
    steps: Array
    result: diffrax.RESULTS


def initial_state(system: MechanicalSystem, q0=None, v0=None, phase=None) -> State:
    """State at rest (default) or at ``q0`` with velocity ``v0``; with a phase state, ``phase`` (the
    rippled fractions, (elements, gauss)) defaults to :meth:`MechanicalSystem.initial_phase`."""
    q = system.beam.rest() if q0 is None else jnp.asarray(q0)
    p = jnp.zeros_like(q) if v0 is None else system.beam.mass_matrix() @ jnp.asarray(v0)
    zero = jnp.zeros(())
    if system.kinetics is None:
        if phase is not None:
            raise DynelasticaError("phase given for a system without a phase state (no kinetics)")
        return State(q=q, p=p, work=zero, dissipated=zero)
    phase = system.initial_phase(q) if phase is None else jnp.asarray(phase, dtype=float)
    return State(q=q, p=p, work=zero, dissipated=zero, phase=phase, phase_dissipated=zero)


def _standard_outputs(system: MechanicalSystem, t, y: State) -> dict[str, Array]:
    beam = system.beam
    out = dict(
        tip_displacement=beam.tip(y.q) - beam.tip(beam.rest()),
        kinetic=system.kinetic_energy(y.p),
        elastic=system.elastic_energy(y.q, y.phase),
        external_work=y.work,
        dissipated=y.dissipated,
        rippled_length=beam.rippled_length(y.q, y.phase),
    )
    if y.phase is not None:  # boundary dissipation is part of the total, and also kept apart
        out.update(
            dissipated=y.dissipated + y.phase_dissipated, phase_dissipated=y.phase_dissipated, phase=y.phase
        )
    return out


@eqx.filter_jit
def _integrate(system, y0, t1, dt, ts, solver, controller, max_steps, progress_meter, extra):
    def save(t, y, args):
        out = _standard_outputs(system, t, y)
        if extra is not None:
            out.update(extra(system, t, y))
        return out

    sol = diffrax.diffeqsolve(
        MechanicalTerm(system),
        solver,
        t0=0.0,
        t1=t1,
        dt0=dt,
        y0=y0,
        saveat=diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=ts, fn=save), diffrax.SubSaveAt(t1=True)]),
        stepsize_controller=controller,
        max_steps=max_steps,
        throw=False,
        progress_meter=progress_meter,
        adjoint=diffrax.ForwardMode(),
    )
    (saved, final), (saved_ts, final_t) = sol.ys, sol.ts
    final = jax.tree_util.tree_map(lambda a: a[0], final)
    return saved, final, final_t[0], sol.stats["num_steps"], sol.result, saved_ts


def _checked_arguments(system: MechanicalSystem, y0: State, duration, solver, dt):
    """:func:`simulate`'s ``solver`` and ``dt`` with their defaults, after checking the arguments."""
    if not (np.isfinite(duration) and duration > 0):
        raise DynelasticaError(f"dynamics.duration must be > 0 ps; got {duration!r}")
    solver = VelocityVerlet() if solver is None else solver
    if y0.phase is not None and not isinstance(solver, AbstractMechanicalSolver):
        raise DynelasticaError(
            f"{type(solver).__name__} cannot evolve a phase state (law {type(system.kinetics.law).__name__}); "
            "use the Verlet (default) or implicit solver"
        )
    dt = stable_step(system) if dt is None else float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise DynelasticaError(f"dynamics.dt must be > 0 ps; got {dt!r}")
    return solver, dt


def simulate(
    system: MechanicalSystem,
    y0: State,
    duration: float,
    *,
    save_times: Float[Array, " n"] | None = None,
    saves: int = 1001,
    solver: diffrax.AbstractSolver | None = None,
    dt: float | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    max_steps: int = MAX_STEPS,
    progress: bool = True,
    outputs: Callable[[MechanicalSystem, Array, State], dict[str, Array]] | None = None,
) -> Trajectory:
    """Integrate the beam from ``y0`` over [0, ``duration``] ps with diffrax.

    Args:
        system: beam, loads and damping.
        y0: initial state (see :func:`initial_state`).
        duration: ps.
        save_times: times to save at (default: ``saves`` equally spaced points on [0, duration]).
        solver: any diffrax solver for :class:`MechanicalTerm`; default :class:`VelocityVerlet`
            (measured fastest at equal accuracy, docs/benchmarks.md). Adaptive solvers (e.g.
            ``diffrax.Tsit5()``) need a ``stepsize_controller``.
        dt: step (fixed-step solvers) or first step, ps; default :func:`stable_step`.
        stepsize_controller: default ``ConstantStepSize()``.
        max_steps: bound on steps (a constant by default so that durations never recompile).
        progress: show a progress bar (tqdm).
        outputs: extra ``fn(system, t, state) -> dict`` evaluated at the save times.

    A run that diverges (non-finite or runaway coordinates) or exhausts ``max_steps`` stops there;
    the returned trajectory holds the saves before that point and ``result``/``final_time`` say where.
    """
    solver, dt = _checked_arguments(system, y0, duration, solver, dt)
    controller = diffrax.ConstantStepSize() if stepsize_controller is None else stepsize_controller
    ts = jnp.linspace(0.0, duration, saves) if save_times is None else jnp.asarray(save_times, dtype=float)
    meter = diffrax.TqdmProgressMeter(refresh_steps=20_000) if progress else diffrax.NoProgressMeter()
    ys, final, final_time, steps, result, saved_ts = _integrate(
        system,
        y0,
        jnp.asarray(duration, dtype=float),
        jnp.asarray(dt),
        ts,
        solver,
        controller,
        max_steps,
        meter,
        outputs,
    )
    finite = np.isfinite(np.asarray(saved_ts))
    n = int(finite.sum())
    ys = jax.tree_util.tree_map(lambda a: a[:n], ys)
    return Trajectory(
        time=saved_ts[:n], outputs=ys, final=final, final_time=final_time, steps=steps, result=result
    )


def energy_balance(outputs) -> np.ndarray:
    """KE + U + D − W minus its initial value, aJ, per save (zero for an exact integration):
    the energy audit of a :class:`Trajectory`'s ``outputs``."""
    total = (
        np.asarray(outputs["kinetic"])
        + np.asarray(outputs["elastic"])
        + np.asarray(outputs["dissipated"])
        - np.asarray(outputs["external_work"])
    )
    return total - total[0] if total.size else total
