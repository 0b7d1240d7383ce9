"""Driven frequency sweeps: steady-state response amplitude against drive frequency, up and down
(docs/resonance.md §3).

A uniform distributed force F · sin φ(t) (nN/nm, direction ``direction``), whose instantaneous angular
frequency ω(t) = dφ/dt runs linearly over the range (a :class:`Chirp`), drives the beam twice from the
same initial state: an up sweep (ω_low → ω_high) and a down sweep (ω_high → ω_low). The response of a
sweep is, per drive cycle (φ ∈ [2πk, 2π(k+1))), the largest |transverse tip displacement| (nm), placed at
the drive frequency of the instant it occurs; both sweeps are then interpolated onto one common grid.

Transients. A drive switched on from rest excites free vibration at ω_1 with about the amplitude of the
forced response at the start frequency; it decays only as e^{−ζω_1 t} (16 periods per e-fold, ~110 to
fall 1000-fold, at ζ = 1e-2) and beats with the forced response, modulating the measured amplitude. By default (``start="steady"``)
each sweep therefore starts from the *linear steady state* at its start frequency, added to ``y0``: with
Z = K − ω²M + iωγM (K the Hessian of the elastic energy at ``y0.q`` plus the stiffness of the loads
already on the system), Z X = f (f the generalised force of a unit drive), q(0) = q0 + F Im X and
q̇(0) = F ω Re X. Off resonance the response is small, so that linear start is exact to the geometric
and law nonlinearity at that amplitude (the energetic law is harmonic below M_0), and no settling run is
needed (it would cost ~1/(ζω_1) of drive). ``start="given"`` starts from ``y0`` itself.

Compile once: the drive is array data (a :class:`Chirp` in a :class:`DistributedForce` added to a copy of
``system.loads``), up and down share one structure, and the number of saves is rounded up to a power of
two, so sweeps with other amplitudes, ranges and rates reuse the compiled integration (a new save-count
bucket, a new mesh, law or solver recompiles).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dynamics.simulate import MAX_STEPS, simulate, stable_step
from .._dynamics.solvers import solver_from_name
from .._dynamics.system import MechanicalSystem, State
from .._dynamics.verlet import VelocityVerlet
from .._errors import DynelasticaError, check_positive
from .._jax import compiled
from .._loads.loads import DistributedForce
from .._loads.time_functions import Chirp, Constant
from .sweep_record import Sweep, cycle_amplitudes

#: Verlet's default step as a fraction of its stability limit 2/ω_max (simulate's default is 0.5): the
#: peaks are those at 0.5 to < 5e-5 of ω_1 and the sweep costs 1.6× less (docs/benchmarks.md).
VERLET_FRACTION = 0.8
#: Implicit midpoint steps per period of the highest drive frequency (default ``dt`` of the implicit
#: solver). Its phase error −(ωh)²/12 is 8e-5 at 200 steps/period, below the sweep-rate error of the
#: peak at the rates measured (docs/benchmarks.md, "Driven sweeps").
IMPLICIT_STEPS_PER_PERIOD = 200
#: Fewest saves per drive cycle (saves are equally spaced in drive phase); a parabola through the three
#: saves around the largest |y| places the peak (error ~ (2π/24)⁴/… ≈ 1e-5 of the amplitude).
SAMPLES_PER_CYCLE = 24
#: Fewest saves per sweep (the save count is a power of two ≥ this, a compile bucket).
MIN_SAVES = 4096
#: Points of the common frequency grid.
GRID_POINTS = 401


def _range(frequency_range) -> tuple[float, float]:
    try:
        low, high = (float(w) for w in frequency_range)
    except (TypeError, ValueError):
        raise DynelasticaError(
            f"drive frequency_range must be two angular frequencies (rad/ps); got {frequency_range!r}"
        ) from None
    low, high = min(low, high), max(low, high)
    if not (np.isfinite(high) and low > 0 and high > low):
        raise DynelasticaError(
            f"drive frequency_range must be two distinct finite angular frequencies > 0 rad/ps; "
            f"got {frequency_range!r}"
        )
    return low, high


def _rate_and_duration(span: float, sweep_rate, duration) -> tuple[float, float]:
    if (sweep_rate is None) == (duration is None):
        raise DynelasticaError("give exactly one of drive sweep_rate (rad/ps per ps) and duration (ps)")
    if sweep_rate is not None:
        check_positive("drive sweep_rate", sweep_rate, unit="rad/ps per ps")
        return float(sweep_rate), span / float(sweep_rate)
    check_positive("drive duration", duration, unit="ps")
    return span / float(duration), float(duration)


def _force(force_amplitude) -> float:
    if isinstance(force_amplitude, bool) or not np.isfinite(float(force_amplitude)):
        raise DynelasticaError(
            f"drive force_amplitude must be a finite number (nN/nm); got {force_amplitude!r}"
        )
    return float(force_amplitude)


def _check_options(system: MechanicalSystem, start, samples_per_cycle, grid_points) -> None:
    """The other arguments of :func:`driven_sweep`; ``system`` must come without the drive."""
    if start not in ("steady", "given"):
        raise DynelasticaError(f"drive start must be 'steady' or 'given'; got {start!r}")
    if int(samples_per_cycle) < 8:
        raise DynelasticaError(f"samples_per_cycle must be >= 8; got {samples_per_cycle!r}")
    if int(grid_points) < 2:
        raise DynelasticaError(f"grid_points must be >= 2; got {grid_points!r}")
    for load in system.loads:
        if isinstance(load, DistributedForce) and isinstance(load.magnitude, Chirp):
            raise DynelasticaError(
                "the system already carries a chirped drive: pass the system without it (driven_sweep adds it)"
            )


def _solver_and_step(
    system: MechanicalSystem, solver, dt, high: float
) -> tuple[str, diffrax.AbstractSolver, float]:
    """(name, solver object, step ps): ``dt``, or the sweep's default step for that solver."""
    if isinstance(solver, str):
        if solver not in ("verlet", "implicit"):
            raise DynelasticaError(
                f"drive solver must be 'verlet', 'implicit' or a diffrax solver; got {solver!r}"
            )
        name, (solver_object, _) = solver, solver_from_name(solver)
    else:
        name, solver_object = type(solver).__name__, solver
    if dt is not None:
        step = float(dt)
    elif isinstance(solver_object, VelocityVerlet):  # the sweep's own defaults (module constants)
        step = stable_step(system, VERLET_FRACTION)
    else:
        step = 2 * np.pi / high / IMPLICIT_STEPS_PER_PERIOD
    return name, solver_object, step


@compiled
def _steady_state(system: MechanicalSystem, y0: State, unit: jax.Array, omega, amplitude):
    """(q, p) of the linear steady state under ``amplitude`` · sin(ω t) · ``unit`` about ``y0`` at t = 0."""
    beam = system.beam
    k = jax.hessian(lambda q: system.elastic_energy(q, y0.phase))(y0.q)
    if system.loads:
        k = k - jax.jacfwd(lambda q: system.external_force(0.0, q))(y0.q)
    m = beam.mass_matrix()
    z = (k - omega**2 * m).astype(complex) + 1j * omega * system.damping * m
    x = jnp.linalg.solve(z, unit.astype(complex))
    q = y0.q + amplitude * jnp.imag(x)
    p = m @ (amplitude * omega * jnp.real(x))
    return q, p


def _save_times(chirp: Chirp, samples_per_cycle: int) -> np.ndarray:
    """Saves equally spaced in drive phase over [0, duration]; the count is a power of two (a compile
    bucket) with at least ``samples_per_cycle`` per cycle."""
    total = float(chirp.drive_phase(chirp.duration))
    wanted = max(MIN_SAVES, int(np.ceil(samples_per_cycle * total / (2 * np.pi))) + 1)
    n = 1 << int(np.ceil(np.log2(wanted)))
    phi = np.linspace(0.0, total, n)
    ts = np.array(chirp.time_at_phase(jnp.asarray(phi)))
    ts[0], ts[-1] = 0.0, float(chirp.duration)
    return np.minimum(np.maximum.accumulate(ts), float(chirp.duration))


@compiled
def _equilibrium_residual(system: MechanicalSystem, y0: State):
    """(max |F_int + F_ext(0)|, max |F_ext(0)|, max |p|) at ``y0`` (jit: eager evaluation costs seconds)."""
    external = system.external_force(0.0, y0.q)
    residual = system.internal_force(y0.q, y0.phase) + external
    return jnp.max(jnp.abs(residual)), jnp.max(jnp.abs(external)), jnp.max(jnp.abs(y0.p))


def _check_equilibrium(system: MechanicalSystem, y0: State, drive) -> None:
    """The steady start linearises about ``y0``: it must be an equilibrium of ``system`` at rest."""
    residual, external, momentum = (float(v) for v in _equilibrium_residual(system, y0))
    scale = max(external, float(jnp.max(jnp.abs(drive))))
    moving = momentum > 0
    if moving or residual > 1e-6 * scale + 1e-12:
        raise DynelasticaError(
            "start='steady' needs y0 at rest in an equilibrium of the system without the drive (e.g. rest or "
            f"a static state); got |p|max {'> 0' if moving else '= 0'}, force residual {residual:.3g} nN "
            "(use start='given' to start from y0 as it is)"
        )


def _status(name: str, trajectory, duration: float, finite: int) -> str | None:
    if trajectory.result == diffrax.RESULTS.successful and finite == len(trajectory.time):
        return None
    reached = float(trajectory.time[finite - 1]) if finite else 0.0
    return (
        f"{name} sweep stopped at t = {reached:.6g} ps of {duration:.6g} ps ({trajectory.result}, "
        f"{int(trajectory.steps)} steps); lower dt"
    )


class _Drive(NamedTuple):
    """What the up and the down sweep share: F (nN/nm), its direction and generalised force per unit
    F, the duration of a sweep (ps), the start (``"steady"`` or ``"given"``) and the saves per cycle."""

    force: float
    direction: object
    unit: jax.Array
    length: float
    start: str
    samples_per_cycle: int


class _Run(NamedTuple):
    """One sweep up to its first non-finite save: the series, the per-cycle (frequency, amplitude),
    the steps taken and what stopped it (None: complete)."""

    time: np.ndarray
    tip: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray
    steps: int
    problem: str | None


def _run_sweep(
    sweep: str,
    frequencies: tuple[float, float],
    system: MechanicalSystem,
    y0: State,
    drive: _Drive,
    **integration,
) -> _Run:
    """The ``sweep`` ("up" or "down") from ``frequencies[0]`` to ``frequencies[1]`` (rad/ps): the
    chirp on a copy of ``system.loads``, integrated by :func:`simulate` with ``integration``."""
    w_start, w_end = frequencies
    chirp = Chirp(drive.force, w_start, w_end, drive.length)
    driven = eqx.tree_at(
        lambda s: s.loads, system, system.loads + (DistributedForce(drive.direction, chirp),)
    )
    y_start = y0
    if drive.start == "steady":
        q, p = _steady_state(system, y0, drive.unit, jnp.asarray(w_start), jnp.asarray(drive.force))
        y_start = eqx.tree_at(lambda y: (y.q, y.p), y0, (q, p))
    ts = _save_times(chirp, drive.samples_per_cycle)
    trajectory = simulate(driven, y_start, drive.length, save_times=jnp.asarray(ts), **integration)
    t = np.asarray(trajectory.time)
    tip = np.asarray(trajectory.outputs["tip_displacement"])[:, 1]
    finite = int(np.argmin(np.isfinite(tip))) if not np.isfinite(tip).all() else tip.size
    problem = _status(sweep, trajectory, drive.length, finite)
    t, tip = t[:finite], tip[:finite]
    phase = np.asarray(chirp.drive_phase(jnp.asarray(t)))
    rate_signed = (w_end - w_start) / drive.length

    def frequency(phi):
        return float(np.sqrt(w_start**2 + 2 * rate_signed * phi))

    return _Run(t, tip, *cycle_amplitudes(phase, tip, frequency), int(trajectory.steps), problem)


def _common_grid(up: _Run, down: _Run, grid_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(grid, up amplitudes, down amplitudes): both sweeps' cycles interpolated onto ``grid_points``
    frequencies spanning those both reached (empty if they share none)."""
    (fu, au), (fd, ad) = (up.frequency, up.amplitude), (down.frequency, down.amplitude)
    empty = np.empty(0), np.empty(0), np.empty(0)
    if not (fu.size and fd.size):
        return empty
    grid = np.linspace(max(fu.min(), fd.min()), min(fu.max(), fd.max()), grid_points)
    if grid[0] > grid[-1]:  # the two sweeps share no frequencies (failed runs)
        return empty
    # (sorted: a peak at a cycle boundary can give two cycles the same, or swapped, frequencies)
    order_up, order_down = np.argsort(fu, kind="stable"), np.argsort(fd, kind="stable")
    amplitude_up = np.interp(grid, fu[order_up], au[order_up])
    amplitude_down = np.interp(grid, fd[order_down], ad[order_down])
    return grid, amplitude_up, amplitude_down


def _measured(up: _Run, down: _Run, grid_points: int) -> dict:
    """The fields of :class:`Sweep` that the two runs give."""
    grid, amplitude_up, amplitude_down = _common_grid(up, down, grid_points)
    problems = [run.problem for run in (up, down) if run.problem]
    return dict(
        drive_frequency=grid,
        amplitude_up=amplitude_up,
        amplitude_down=amplitude_down,
        cycle_frequency_up=up.frequency,
        cycle_amplitude_up=up.amplitude,
        cycle_frequency_down=down.frequency,
        cycle_amplitude_down=down.amplitude,
        time_up=up.time,
        tip_up=up.tip,
        time_down=down.time,
        tip_down=down.tip,
        steps_up=up.steps,
        steps_down=down.steps,
        status="complete" if not problems else "; ".join(problems),
    )


# long: over 60 lines only with its docstring, which documents every argument (tests/test_architecture.py)
def driven_sweep(
    system: MechanicalSystem,
    y0: State,
    *,
    force_amplitude: float,
    frequency_range: tuple[float, float],
    sweep_rate: float | None = None,
    duration: float | None = None,
    direction=(0.0, 1.0),
    solver: str | diffrax.AbstractSolver = "verlet",
    dt: float | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    start: str = "steady",
    samples_per_cycle: int = SAMPLES_PER_CYCLE,
    grid_points: int = GRID_POINTS,
    max_steps: int = MAX_STEPS,
    progress: bool = True,
) -> Sweep:
    """Sweep a uniform harmonic distributed force up and down through a frequency range.

    Args:
        system: the beam, its loads and damping γ (1/ps), **without** the drive (it is added to a copy
            of ``system.loads``); the modal damping ratio is ζ_n = γ/(2ω_n).
        y0: the state both sweeps start from (e.g. :func:`~dynelastica._dynamics.simulate.initial_state`
            at rest, or a static equilibrium of the loads already on ``system``).
        force_amplitude: F, nN/nm (scene [drive] force_amplitude); the drive is F · sin φ(t) · direction.
        frequency_range: (ω_start, ω_end) rad/ps, either order: the up sweep runs from the lower to the
            higher, the down sweep back.
        sweep_rate: |dω/dt|, rad/ps per ps; or
        duration: of each sweep, ps (give exactly one of the two).
        direction: of the force (a 2-vector, normalised), default transverse (0, 1).
        solver: ``"verlet"`` (default; velocity Verlet, default step ``VERLET_FRACTION`` = 0.8 of its
            stability limit 2/ω_max),
            ``"implicit"`` (:class:`ImplicitMidpoint`, default step 1/``IMPLICIT_STEPS_PER_PERIOD`` of the
            shortest drive period) or any diffrax solver (then also ``stepsize_controller``).
        dt: step, ps (default as above).
        stepsize_controller: for adaptive diffrax solvers.
        start: ``"steady"`` (default: each sweep starts from the linear steady state at its start
            frequency added to ``y0``) or ``"given"`` (from ``y0``).
        samples_per_cycle: fewest saves per drive cycle.
        grid_points: points of the common grid.
        max_steps: step bound per sweep.
        progress: progress bars.

    Solver choice (measured, docs/benchmarks.md "Driven sweeps"; 20-walled cantilever, L = 200 nm,
    4 elements, ζ = 1e-2, sweep rate (ζω_1)²): Verlet at 0.8 of its stability limit (~2400 steps per
    period, 14 µs/step) took 6.3 s for the up and down sweep with peaks equal (< 5e-5 of ω_1) to
    Verlet's at 0.5 (15.5 s); ImplicitMidpoint costs ~310 µs/step here and, to be as fast (100 steps per
    period, 6.1 s), shifts both peaks by its phase error −(ωh)²/12 ≈ −3e-4 of ω_1 (200 steps: −7e-5,
    12 s). Verlet's steps per period grow with the element count and the length (∝ N·L: ~12 000 at
    L = 1000 nm, 4 elements), the implicit solver's do not: for long tubes or fine meshes pass
    ``solver="implicit"`` with ≥ 200 steps per period (the default ``dt`` then).

    Returns a :class:`Sweep`; a sweep that fails keeps the cycles before the failure and says so in
    ``status`` (never raises on a failed integration).
    """
    # (over 60 lines only by this docstring, kept whole: the Args and the measured solver choice)
    low, high = _range(frequency_range)
    rate, length = _rate_and_duration(high - low, sweep_rate, duration)
    force = _force(force_amplitude)
    _check_options(system, start, samples_per_cycle, grid_points)
    name, solver_object, step = _solver_and_step(system, solver, dt, high)
    unit = DistributedForce(direction, Constant(1.0)).generalised_force(system.beam, 0.0, y0.q)
    if start == "steady":
        _check_equilibrium(system, y0, force * unit)

    drive = _Drive(force, direction, unit, length, start, int(samples_per_cycle))
    integration = dict(
        solver=solver_object,
        dt=step,
        stepsize_controller=stepsize_controller,
        max_steps=max_steps,
        progress=progress,
    )
    begin = time.perf_counter()
    up = _run_sweep("up", (low, high), system, y0, drive, **integration)
    down = _run_sweep("down", (high, low), system, y0, drive, **integration)
    wall = time.perf_counter() - begin
    return Sweep(
        **_measured(up, down, int(grid_points)),
        force_amplitude=force,
        frequency_range=(low, high),
        sweep_rate=rate,
        duration=length,
        solver=name,
        dt=step,
        wall_time=wall,
        start=start,
    )
