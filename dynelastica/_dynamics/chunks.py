"""A dynamic run in chunks of about half a second of wall time (docs/dynamics.md §4.1): one compiled
diffrax solve per chunk, each continuing the last one's state and solver state, so that a chunked run
takes the same steps as a single solve. Between chunks the run honours a Ctrl-C and updates its
progress bar; after every step the divergence test of :mod:`.guards` may stop it."""

from __future__ import annotations

import contextlib
import signal
import threading
import time as clock

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .._jax import compiled
from .._status import Status
from .guards import (
    DIVERGENCE_FACTOR,
    divergence_floor,
    diverging,
    energy_put_in,
    kinetic_lower_bound,
    mass_bound,
    relative_imbalance,
    stability_limit,
)
from .implicit import ImplicitMidpoint
from .system import MechanicalTerm
from .trajectory import Trajectory, save_at, saved_outputs
from .verlet import VelocityVerlet

#: Steps of the first chunk (it also compiles); later chunks grow by at most 4× towards
#: ``CHUNK_SECONDS`` of wall time each.
FIRST_CHUNK_STEPS = 1000
CHUNK_SECONDS = 0.5
#: Save times evaluated per chunk: at least this many, and at least 1/WINDOWS_PER_RUN of a run's saves
#: (see ChunkedRun).
SAVE_WINDOW = 64
WINDOWS_PER_RUN = 16


class RunGrid(diffrax.AbstractStepSizeController):
    """diffrax's ``ConstantStepSize`` steps of a whole run [0, T] in a run split into chunks.

    ``ConstantStepSize`` divides its interval evenly, t_1 = dt0 and t_k = T·k/N with
    N = ⌈T / nextafter(dt0)⌉ (diffrax 0.7), so restarting it on each chunk would change the step and
    the number of steps (measured: 400 001 steps for 400 000, and tip deflections 2e-8 off). This
    controller carries the global step index, N and T in its state across chunks and gives each step
    the same end time as the single solve."""

    def wrap(self, direction):
        return self

    def init(self, terms, t0, t1, y0, dt0, args, func, error_order):
        total = jnp.ceil((t1 - t0) / jnp.nextafter(dt0, jnp.inf)).astype(int)
        return t0 + dt0, (jnp.asarray(1), total, jnp.asarray(t1))

    def adapt_step_size(self, t0, t1, y0, y1_candidate, args, y_error, error_order, controller_state):
        step, total, duration = controller_state
        step = step + 1
        t_next = jnp.where(step >= total, duration, duration * (step.astype(float) / total.astype(float)))
        return True, t1, t_next, False, (step, total, duration), diffrax.RESULTS.successful


def grid_time(k: int, total: int, duration: float, dt: float) -> float:
    """The end time of step ``k`` of :class:`RunGrid` (0 for k = 0), computed as its state does."""
    if k == 0:
        return 0.0
    if k == 1 and total > 1:
        return dt
    return duration if k >= total else duration * (float(k) / float(total))


class _Carry(eqx.Module):
    """What one chunk hands the next: the solver's state and the divergence test's E₀."""

    solver_state: object
    initial_energy: Array


@compiled
def _chunk(
    system, y0, t0, t1, dt, ts, solver, controller, controller_state, max_steps, extra, carry, fresh, guard
):
    """One chunk of a run, [t0, t1] ps, saving at ``ts`` clipped to it. On the first chunk
    (``fresh``) the solver state and E₀ are computed from ``y0``; later chunks continue the carried
    ones, so a chunked run steps exactly as one solve would."""
    term = MechanicalTerm(system)
    started = solver.init(term, t0, t1, y0, None)
    solver_state = jax.tree_util.tree_map(lambda a, b: jnp.where(fresh, a, b), started, carry.solver_state)
    energy = system.kinetic_energy(y0.p) + system.elastic_energy(y0.q, y0.phase)
    initial_energy = jnp.where(fresh, energy, carry.initial_energy)
    mass, floor = guard

    def blown_up(t, y, args, **kwargs):
        return diverging(y, initial_energy, mass, floor)

    sol = diffrax.diffeqsolve(
        term,
        solver,
        t0=t0,
        t1=t1,
        dt0=dt,
        y0=y0,
        saveat=save_at(system, jnp.clip(ts, t0, t1), extra, solver_state=True, controller_state=True),
        stepsize_controller=controller,
        max_steps=max_steps,
        throw=False,
        adjoint=diffrax.ForwardMode(),
        event=diffrax.Event(blown_up),
        solver_state=solver_state,
        controller_state=controller_state,
    )
    (saved, final), (saved_ts, final_t) = sol.ys, sol.ts
    saved = saved_outputs(system, extra, saved_ts, saved)
    final = jax.tree_util.tree_map(lambda a: a[0], final)
    carry = _Carry(sol.solver_state, initial_energy)
    return saved, final, final_t[0], sol.stats["num_steps"], sol.result, saved_ts, carry, sol.controller_state


@contextlib.contextmanager
def interruptible():
    """A flag set by the first Ctrl-C (SIGINT) while the block runs; a second Ctrl-C raises
    ``KeyboardInterrupt`` as usual. Outside the main thread (where Python cannot install a signal
    handler) the flag is never set."""
    flag = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        if flag.is_set():
            raise KeyboardInterrupt
        flag.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def progress_bar(show: bool, duration: float):
    """A tqdm bar over simulated time (ps), shown once the run has lasted two seconds."""
    if not show:
        yield None
        return
    from tqdm.auto import tqdm

    with tqdm(total=float(duration), unit="ps", delay=2.0, unit_scale=True, leave=False) as bar:
        yield bar


class ChunkedRun:
    """The driver of :func:`simulate`: runs the chunks, gathers the saves, and decides the status."""

    def __init__(self, system, y0, duration, dt, ts, solver, controller, max_steps, extra):
        self.system, self.y, self.duration, self.dt = system, y0, duration, dt
        self.solver, self.controller = solver, controller
        self.max_steps, self.extra = max_steps, extra
        self.constant = isinstance(controller, diffrax.ConstantStepSize)
        self.guard = (jnp.asarray(mass_bound(system)), jnp.asarray(divergence_floor(system)))
        shapes = eqx.filter_eval_shape(solver.init, MechanicalTerm(system), 0.0, duration, y0, None)
        zeros = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)
        self.carry = _Carry(zeros, jnp.zeros(()))
        self.t, self.steps, self.result = 0.0, 0, diffrax.RESULTS.successful
        self.times, self.saves = [], []
        self.stopped: tuple[Status, str] | None = None
        # The saves a chunk evaluates: a window of the next `window` save times (diffrax evaluates
        # every entry of SaveAt(ts=…), so the whole list per chunk cost 9 % of a frictional run with
        # 1001 saves, measured). With constant steps a chunk ends before the first save past its
        # window; the window holds at least the most saves that fall in one step, plus one, and a
        # 1/WINDOWS_PER_RUN of all saves, so that dense saves do not cut a run into tiny chunks
        # (64-save windows made a 40 000-step run with 40 001 saves 625 chunks and 1.4× slower).
        self.ts_all = np.asarray(ts, dtype=float)
        self.total = int(np.ceil(duration / np.nextafter(dt, np.inf))) if self.constant else 0
        self.window = len(self.ts_all)
        if self.constant and len(self.ts_all):
            per_step = np.unique(np.ceil(self.ts_all / (duration / self.total)), return_counts=True)[1].max()
            spread = -(-len(self.ts_all) // WINDOWS_PER_RUN)
            self.window = int(min(len(self.ts_all), max(SAVE_WINDOW, per_step + 1, spread)))
        self.next_save = 0

    def go(self, interrupted: threading.Event, bar) -> None:
        """Run chunks until the end, a stop, or an interrupt."""
        n, fresh, total = FIRST_CHUNK_STEPS, True, self.total
        if self.constant:  # the steps of one ConstantStepSize solve over [0, duration]
            grid = RunGrid()
            controller_state = (jnp.asarray(1), jnp.asarray(total), jnp.asarray(self.duration))
        else:
            grid, controller_state, step = self.controller, None, self.dt
        while self.stopped is None and self.t < self.duration:
            index = self._window()
            if self.constant:
                k0 = self.steps
                k1 = min(k0 + n, total, self.max_steps)
                if self.next_save + self.window < len(self.ts_all):  # end before the window's end
                    k1 = min(k1, max(self._last_step_before(self.ts_all[index[-1] + 1]), k0 + 1))
                t1 = grid_time(k1, total, self.duration, self.dt)
                step = grid_time(k0 + 1, total, self.duration, self.dt) - self.t
            else:
                t1 = self.t + n * step
                t1 = self.duration if t1 >= self.duration * (1 - 1e-12) else t1
            start = clock.perf_counter()
            out = _chunk(
                self.system,
                self.y,
                jnp.asarray(self.t),
                jnp.asarray(t1),
                jnp.asarray(step),
                jnp.asarray(self.ts_all[index]),
                self.solver,
                grid,
                controller_state,
                self.max_steps,
                self.extra,
                self.carry,
                jnp.asarray(fresh),
                self.guard,
            )
            saved, final, final_t, steps, result, saved_ts, carry, next_state = jax.block_until_ready(out)
            wall = clock.perf_counter() - start
            self._gather(index, saved, saved_ts, fresh, float(final_t))
            reached, taken = float(final_t), int(steps)
            if bar is not None:
                bar.update(reached - self.t)
            if self.constant:
                controller_state = next_state
            elif taken:  # an adaptive run goes on at its mean step
                step = (reached - self.t) / taken
            self.y, self.carry, self.result = final, carry, result
            self.t, self.steps, fresh = reached, self.steps + taken, False
            self._check(result, interrupted)
            rate = taken / max(wall, 1e-9)
            n = int(min(4 * n, max(FIRST_CHUNK_STEPS, rate * CHUNK_SECONDS)))

    def _window(self) -> np.ndarray:
        """Indices of the save times of the next chunk (the last repeated to the window's size)."""
        start = self.next_save if self.constant else 0
        return np.minimum(start + np.arange(self.window), len(self.ts_all) - 1)

    def _last_step_before(self, t: float) -> int:
        """The last step of the run's grid that ends before ``t`` ps."""
        k = int(np.clip(np.floor(t / (self.duration / self.total)), 0, self.total))
        while k > 0 and grid_time(k, self.total, self.duration, self.dt) >= t:
            k -= 1
        while k < self.total and grid_time(k + 1, self.total, self.duration, self.dt) < t:
            k += 1
        return k

    def _gather(self, index, saved, saved_ts, fresh: bool, reached: float) -> None:
        self.template = saved
        ts, saved_ts = self.ts_all[index], np.asarray(saved_ts)
        first = np.r_[True, index[1:] != index[:-1]]  # not a repeat of the padding
        mine = ((ts > self.t) | (fresh & (ts >= self.t))) & (ts <= reached) & np.isfinite(saved_ts) & first
        if mine.any():
            self.times.append(saved_ts[mine])
            self.saves.append(jax.tree_util.tree_map(lambda a: np.asarray(a)[mine], saved))
            self.next_save = max(self.next_save, int(index[mine][-1]) + 1)

    def _check(self, result, interrupted: threading.Event) -> None:
        where = f"t = {self.t:.6g} ps of {self.duration:.6g} ps (step {self.steps})"
        if result == diffrax.RESULTS.event_occurred:
            self.stopped = (Status.DIVERGED, f"the run diverged at {where}: {self._why()}{self._remedy()}")
        elif result == diffrax.RESULTS.max_steps_reached or (
            self.steps >= self.max_steps and self.t < self.duration
        ):
            self.stopped = (
                Status.FAILED,
                f"max_steps ({self.max_steps}) reached at {where}; raise dynamics.max_steps or dynamics.dt",
            )
        elif result != diffrax.RESULTS.successful:
            self.stopped = (
                Status.FAILED,
                f"the solver stopped at {where}: {result}; lower dynamics.dt (now {self.dt:.4g} ps)",
            )
        elif interrupted.is_set() and self.t < self.duration:
            self.stopped = (
                Status.INTERRUPTED,
                f"interrupted (Ctrl-C) at {where}; the saves before it are kept",
            )

    def _why(self) -> str:
        y = self.y
        if not (np.all(np.isfinite(np.asarray(y.q))) and np.all(np.isfinite(np.asarray(y.p)))):
            return "the state is no longer finite"
        mass, floor = (float(g) for g in self.guard)
        kinetic = float(kinetic_lower_bound(y, mass))
        put_in = float(energy_put_in(y, self.carry.initial_energy))
        return (
            f"the kinetic energy ({kinetic:.4g} aJ or more) exceeds {DIVERGENCE_FACTOR:g}× the energy "
            f"put in (E0 + |W| + |D| = {put_in:.4g} aJ, floor {floor:.2g} aJ)"
        )

    def _remedy(self) -> str:
        if isinstance(self.solver, VelocityVerlet) and self.constant:
            limit = stability_limit(self.system)
            return (
                f"; lower dynamics.dt (now {self.dt:.4g} ps; the Verlet stability limit is {limit:.4g} ps), "
                "lower the load, or use the implicit solver"
            )
        return "; lower dynamics.dt or the load, or use the implicit solver"

    def _or_implicit(self) -> str:
        if isinstance(self.solver, ImplicitMidpoint):
            return ""
        return " or use the implicit solver, which conserves energy"

    def trajectory(self, tolerance: float) -> Trajectory:
        """The saves gathered so far, with the status of the run."""
        if self.saves:
            time = jnp.asarray(np.concatenate(self.times))
            outputs = jax.tree_util.tree_map(lambda *a: jnp.asarray(np.concatenate(a)), *self.saves)
        else:
            time = jnp.zeros((0,))
            outputs = jax.tree_util.tree_map(lambda a: jnp.zeros((0, *np.shape(a)[1:])), self.template)
        status, message = self.stopped or (Status.COMPLETE, "")
        finite = all(np.all(np.isfinite(np.asarray(v))) for v in jax.tree_util.tree_leaves(outputs))
        if status == Status.COMPLETE and not finite:
            status, message = Status.DIVERGED, f"non-finite saved values before t = {self.t:.6g} ps"
        if status == Status.COMPLETE:
            imbalance = relative_imbalance(outputs)
            if imbalance > tolerance:
                status, message = (
                    Status.INACCURATE,
                    (
                        f"the energy audit is off by {imbalance:.3g} of the largest KE + U (tolerance "
                        f"{tolerance:g}): the integration is not accurate; lower dynamics.dt (now "
                        f"{self.dt:.4g} ps){self._or_implicit()}"
                    ),
                )
        return Trajectory(
            time=time,
            outputs=outputs,
            final=self.y,
            final_time=jnp.asarray(self.t),
            steps=jnp.asarray(self.steps),
            result=self.result,
            status=status,
            message=message,
        )
