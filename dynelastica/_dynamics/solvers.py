"""The time steppers by name, and their default steps: the one place a solver name becomes a solver
object (scenes, sweeps), as in diffrax a solver is an object passed in (docs/dynamics.md §4)."""

from __future__ import annotations

import diffrax
import jax
import numpy as np

from .._beam.modal import modal_analysis
from .._errors import DynelasticaError
from .implicit import ImplicitMidpoint
from .simulate import stable_step
from .system import AbstractMechanicalSolver, MechanicalSystem
from .verlet import VelocityVerlet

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
    2e-6). The adaptive solvers get a PID controller with ``rtol``, ``atol``.
    """
    cls = SOLVERS.get(name)
    if cls is None:
        raise DynelasticaError(f"dynamics.solver = {name!r} is unknown; choose one of {', '.join(SOLVERS)}")
    if cls is ImplicitMidpoint:
        return ImplicitMidpoint(exact_newton=not phase_state), None
    if carries_phase_state(cls):
        return cls(), None
    return cls(), diffrax.PIDController(rtol=rtol, atol=atol)


def lowest_frequency(system: MechanicalSystem) -> float:
    """ω₁ (rad/ps) of the beam with its supports at rest: the load stiffness −∂F_ext/∂q is included,
    so that a three-point half model, free to translate but for its support spring, gets the
    frequency of the supported beam rather than its rigid-body mode (ω = 0)."""
    rest = system.beam.rest()
    shift = -jax.jacfwd(lambda q: system.external_force(0.0, q))(rest)
    omega = np.asarray(modal_analysis(system.beam, rest, None, shift).angular_frequency)
    omega = omega[np.isfinite(omega) & (omega > 0)]
    return float(omega.min())


def default_step(solver: diffrax.AbstractSolver, system: MechanicalSystem) -> float:
    """The default ``dt`` (ps) of ``solver`` on ``system``: the implicit solver is accuracy-limited,
    ``IMPLICIT_STEPS_FRACTION`` of the mode-1 period; the explicit ones are stability-limited, half
    the Verlet limit 2/ω_max (the first step of an adaptive solver)."""
    if isinstance(solver, ImplicitMidpoint):
        return IMPLICIT_STEPS_FRACTION * 2 * np.pi / lowest_frequency(system)
    return stable_step(system)
