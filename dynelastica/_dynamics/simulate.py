"""The one entry point for dynamic runs: :func:`simulate` (docs/dynamics.md §4)."""

from __future__ import annotations

from collections.abc import Callable

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._errors import DynelasticaError, check_positive
from .._jax import compiled
from .chunks import ChunkedRun, interruptible, progress_bar
from .guards import ENERGY_TOLERANCE, check_stable_step, energy_balance, relative_imbalance, stability_limit
from .implicit import ImplicitMidpoint
from .system import AbstractMechanicalSolver, MechanicalSystem, MechanicalTerm, State
from .trajectory import Trajectory, save_at, saved_outputs
from .verlet import VelocityVerlet

__all__ = [
    "MAX_STEPS",
    "Trajectory",
    "energy_balance",
    "initial_state",
    "relative_imbalance",
    "simulate",
    "stable_step",
]

#: Default bound on the number of steps. A constant (not derived from the duration) so that changing
#: the duration never recompiles; diffrax's loop does not allocate per step with SaveAt(ts=…).
MAX_STEPS = 50_000_000
#: Verlet is stable for ω_max h < 2; the default step is this fraction of that limit.
STABILITY_FRACTION = 0.5


def stable_step(system: MechanicalSystem, fraction: float = STABILITY_FRACTION) -> float:
    """fraction · 2/ω_max, ps, with ω_max the highest frequency of the beam linearised at rest."""
    return fraction * stability_limit(system)


def initial_state(system: MechanicalSystem, q0=None, v0=None, phase=None) -> State:
    """State at rest (default) or at ``q0`` with velocity ``v0``; with a phase state, ``phase`` (the
    rippled fractions, (elements, gauss)) defaults to :meth:`MechanicalSystem.initial_phase`."""
    q = system.beam.rest() if q0 is None else jnp.asarray(q0)
    p = jnp.zeros_like(q) if v0 is None else system.beam.mass_matrix() @ jnp.asarray(v0)
    zero = jnp.zeros(())
    if system.boundaries == "sharp":
        phase = system.initial_phase(q) if phase is None else phase
        return State(q=q, p=p, work=zero, dissipated=zero, phase=phase, phase_dissipated=zero)
    if system.kinetics is None:
        if phase is not None:
            raise DynelasticaError("phase given for a system without a phase state (no kinetics)")
        return State(q=q, p=p, work=zero, dissipated=zero)
    phase = system.initial_phase(q) if phase is None else jnp.asarray(phase, dtype=float)
    return State(q=q, p=p, work=zero, dissipated=zero, phase=phase, phase_dissipated=zero)


@compiled
def _integrate(system, y0, t1, dt, ts, solver, controller, max_steps, progress_meter, extra):
    """One diffrax solve over [0, t1] (the vmapped ring-down runs)."""
    sol = diffrax.diffeqsolve(
        MechanicalTerm(system),
        solver,
        t0=0.0,
        t1=t1,
        dt0=dt,
        y0=y0,
        saveat=save_at(system, ts, extra),
        stepsize_controller=controller,
        max_steps=max_steps,
        throw=False,
        progress_meter=progress_meter,
        adjoint=diffrax.ForwardMode(),
    )
    (saved, final), (saved_ts, final_t) = sol.ys, sol.ts
    saved = saved_outputs(system, extra, saved_ts, saved)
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
    if system.boundaries == "sharp" and not isinstance(solver, ImplicitMidpoint):
        raise DynelasticaError(
            f'dynamics.boundaries = "sharp" needs the implicit solver (its internal variables are '
            f"unknowns of the implicit step); got {type(solver).__name__}"
        )
    dt = stable_step(system) if dt is None else float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise DynelasticaError(f"dynamics.dt must be > 0 ps; got {dt!r}")
    return solver, dt


# long: over 60 lines only with its docstring, which documents every argument (tests/test_architecture.py)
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
    allow_unstable_step: bool = False,
    energy_tolerance: float = ENERGY_TOLERANCE,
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
        progress: show a progress bar (tqdm) once a run has taken more than two seconds.
        outputs: extra ``fn(system, t, state) -> dict`` evaluated at the save times.
        allow_unstable_step: run a constant Verlet step beyond the stability limit 2/ω_max
            (refused by default, with the limit in the message).
        energy_tolerance: the largest relative energy imbalance (:func:`relative_imbalance`) of a
            run that ends "complete"; above it the run ends "inaccurate".

    The run never raises once it has started: its ``status`` and ``message`` say how it ended
    (docs/dynamics.md §4.1). It stops early where it diverges (a non-finite state, or a kinetic energy
    beyond ``DIVERGENCE_FACTOR`` times the energy put in), where it exhausts ``max_steps``, or at a
    Ctrl-C (the run goes in chunks of about half a second, and the interrupt is honoured between
    chunks); the returned trajectory holds the saves before that point.
    """
    chosen = dt is not None  # the default step is half the stability limit: nothing to check
    solver, dt = _checked_arguments(system, y0, duration, solver, dt)
    check_positive("dynamics.energy_tolerance", energy_tolerance)
    controller = diffrax.ConstantStepSize() if stepsize_controller is None else stepsize_controller
    if chosen:
        check_stable_step(system, solver, controller, dt, allow_unstable_step)
    if save_times is None and not (isinstance(saves, int) and saves >= 1):
        raise DynelasticaError(f"dynamics.saves must be an integer >= 1; got {saves!r}")
    ts = np.linspace(0.0, duration, saves) if save_times is None else np.asarray(save_times, dtype=float)
    if not (
        ts.ndim == 1
        and ts.size > 0
        and np.all(np.isfinite(ts))
        and np.all(np.diff(ts) >= 0)
        and ts[0] >= 0
        and ts[-1] <= duration
    ):
        raise DynelasticaError(
            f"save_times must be a non-empty, non-decreasing list of times in [0, {duration:g}] ps "
            f"(the duration); got {ts!r:.120}"
        )
    run = ChunkedRun(system, y0, float(duration), dt, ts, solver, controller, max_steps, outputs)
    with interruptible() as interrupted, progress_bar(progress, duration) as bar:
        run.go(interrupted, bar)
    return run.trajectory(energy_tolerance)
