"""The time steppers by name, and their default steps: the one place a solver name becomes a solver
object (scenes, sweeps), as in diffrax a solver is an object passed in (docs/dynamics.md §4)."""

from __future__ import annotations

import dataclasses

import diffrax
import jax
import numpy as np

from kinetics import AbstractRateDependentLaw

from .._beam.modal import modal_analysis
from .._errors import DynelasticaError
from .implicit import ImplicitMidpoint
from .simulate import stable_step
from .system import AbstractMechanicalSolver, MechanicalSystem
from .verlet import VelocityVerlet

#: ``dynamics.solver`` that picks the solver from the run (:func:`choose_solver`); the default
AUTO = "auto"
#: scene name → diffrax solver class (``dynamics.solver``)
SOLVERS: dict[str, type[diffrax.AbstractSolver]] = {
    "verlet": VelocityVerlet,
    "implicit": ImplicitMidpoint,
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
}
#: Default implicit step as a fraction of the mode-1 period (phase error (ω₁h)²/24 ≈ 6e-4).
IMPLICIT_STEPS_FRACTION = 1.0 / 40.0


def carries_phase_state(solver: type[diffrax.AbstractSolver] | diffrax.AbstractSolver) -> bool:
    """Whether a solver updates a phase state after each step (ours do; diffrax's do not)."""
    cls = solver if isinstance(solver, type) else type(solver)
    return issubclass(cls, AbstractMechanicalSolver)


def solver_from_name(name: str, *, phase_state: bool = False, rtol: float = 1e-8, atol: float = 1e-10):
    """(solver, step-size controller or None) for ``dynamics.solver = name``.

    The implicit solver reuses its Newton matrix while Newton contracts when a phase state is carried:
    there the energy at fixed λ has no Maxwell plateau, and reuse gave the same runs 1.3–1.7× faster
    (measured: frictional cantilever cycle, 24 el., 3.2e5 ps, 15.8 → 9.2 s warm; three-point
    frictional and viscous, 2e4 ps, 11.6 → 7.8 s and 13.9 → 9.9 s; forces and dissipation equal to
    2e-6). A scene passes :func:`reuses_newton_matrix` of its system as ``phase_state``. The
    adaptive solvers get a PID controller with ``rtol``, ``atol``.
    """
    cls = SOLVERS.get(name)
    if cls is None:
        raise DynelasticaError(f"dynamics.solver = {name!r} is unknown; choose one of {', '.join(SOLVERS)}")
    if cls is ImplicitMidpoint:
        return ImplicitMidpoint(exact_newton=not phase_state), None
    if carries_phase_state(cls):
        return cls(), None
    return cls(), diffrax.PIDController(rtol=rtol, atol=atol)


def reuses_newton_matrix(system: MechanicalSystem) -> bool:
    """Whether :func:`solver_from_name`'s implicit solver should reuse its Newton matrix on
    ``system`` (its ``phase_state``): where a phase state is carried, except by a sharp boundary of a
    rate-dependent law. That boundary books D = φ(ṡ) Δs, which is not stationary in ξ, and a
    Newton iteration that contracts only linearly left the energy audit drifting (scratch runs,
    6-element viscous cycle, η = 30 aJ·ps/nm², Δt = 15.6 ps: jumps of up to 3.6e-7 aJ a step,
    6.6e-9 of the largest energy over the run, with reuse; ~1e-12 aJ a step rebuilt)."""
    if system.kinetics is None:
        return False
    return not (system.boundaries == "sharp" and isinstance(system.kinetics.law, AbstractRateDependentLaw))


def lowest_frequency(system: MechanicalSystem) -> float:
    """ω₁ (rad/ps) of the beam with its supports at rest: the load stiffness −∂F_ext/∂q is included,
    so that a three-point half model, free to translate but for its support spring, gets the
    frequency of the supported beam rather than its rigid-body mode (ω = 0)."""
    rest = system.beam.rest()
    shift = -jax.jacfwd(lambda q: system.external_force(0.0, q))(rest)
    omega = np.asarray(modal_analysis(system.beam, rest, None, shift).angular_frequency)
    omega = omega[np.isfinite(omega) & (omega > 0)]
    return float(omega.min())


def implicit_step(system: MechanicalSystem) -> float:
    """The implicit solver's default step, ``IMPLICIT_STEPS_FRACTION`` of the mode-1 period, ps."""
    return IMPLICIT_STEPS_FRACTION * 2 * np.pi / lowest_frequency(system)


def default_step(solver: diffrax.AbstractSolver, system: MechanicalSystem) -> float:
    """The default ``dt`` (ps) of ``solver`` on ``system``: the implicit solver is accuracy-limited,
    ``IMPLICIT_STEPS_FRACTION`` of the mode-1 period; the explicit ones are stability-limited, half
    the Verlet limit 2/ω_max (the first step of an adaptive solver)."""
    return implicit_step(system) if isinstance(solver, ImplicitMidpoint) else stable_step(system)


#: ``solver = "auto"``: a load path that spans at least this many mode-1 periods is followed
#: quasi-statically, where the mode-1 phase error of the implicit step (T₁/40) does not matter
QUASI_STATIC_PERIODS = 20.0
#: cost of one implicit step over one Verlet step on the same mesh: measured 26× (8 elements) to 108×
#: (256 elements), 40× at 64 (docs/benchmarks.md, "Dynamic solvers: per-step cost")
IMPLICIT_STEP_COST = 40.0


@dataclasses.dataclass(frozen=True)
class SolverChoice:
    """What ``solver = "auto"`` picked: the solver's scene name, its default step (ps) and why."""

    name: str
    dt: float
    reason: str


def choose_solver(system: MechanicalSystem, duration: float, *, load_path: bool) -> SolverChoice:
    """The time stepper for a run of ``duration`` ps (``dynamics.solver = "auto"``, docs/dynamics.md §4).

    Velocity Verlet (symplectic, second order, its step half the stability limit 2/ω_max, so every
    mode of the mesh is resolved) unless the run follows a ``load_path`` over at least
    ``QUASI_STATIC_PERIODS`` mode-1 periods *and* the implicit solver at T₁/40 would cost less
    (its steps × ``IMPLICIT_STEP_COST`` fewer than Verlet's steps): then the implicit midpoint /
    discrete-gradient solver, whose step is set by accuracy, not by the fastest axial wave. A free
    vibration, a ring-down or a short or fast run stays on Verlet; both carry a phase state.
    """
    verlet_dt, implicit_dt = stable_step(system), implicit_step(system)
    periods = duration / (implicit_dt / IMPLICIT_STEPS_FRACTION)  # in mode-1 periods
    verlet_steps, implicit_steps = int(np.ceil(duration / verlet_dt)), int(np.ceil(duration / implicit_dt))
    steps = f"Verlet {verlet_steps} steps of {verlet_dt:.4g} ps, implicit {implicit_steps} of {implicit_dt:.4g} ps"
    if not load_path:
        why = f"no load path (a free, ring-down or driven run) over {periods:.3g} mode-1 periods"
    elif periods < QUASI_STATIC_PERIODS:
        why = (
            f"the load path spans {periods:.3g} mode-1 periods (< {QUASI_STATIC_PERIODS:g}: not quasi-static)"
        )
    elif implicit_steps * IMPLICIT_STEP_COST >= verlet_steps:
        why = (
            f"the load path spans {periods:.3g} mode-1 periods, but Verlet's steps cost less than the implicit "
            f"solver's at ~{IMPLICIT_STEP_COST:g}× per step"
        )
    else:
        why = (
            f"the load path spans {periods:.3g} mode-1 periods (≥ {QUASI_STATIC_PERIODS:g}: quasi-static) and "
            f"the implicit steps, at ~{IMPLICIT_STEP_COST:g}× the cost of a Verlet step, cost less"
        )
        return SolverChoice("implicit", implicit_dt, f"auto → implicit: {why} ({steps})")
    return SolverChoice("verlet", verlet_dt, f"auto → verlet: {why} ({steps})")
