"""Per-step cost of ImplicitMidpoint vs VelocityVerlet against the element count N.

Run: ``.venv/bin/python analysis/bench_implicit.py [--quick]``. For each N it integrates the 20-walled
harmonic cantilever (L = 200 nm) from a 1 nm mode-1 state: implicit midpoint with 100 steps per mode-1
period (both linear solvers), Verlet at its default stable step; each run is compiled first (a warm-up
run of the same length), then timed ``REPEATS`` times; the table gives the median µs per step and
Newton iterations per step, and the last line the fitted exponent p of cost ∝ N^p (least squares in
log–log over all N). Timings are of the whole diffrax loop (no saving but the end state).
"""

from __future__ import annotations

# ruff: noqa: I001  (dynelastica first: it enables float64)
import dynelastica  # noqa: F401  (float64)

import sys
import time

import diffrax
import jax
import numpy as np

from dynelastica import HarmonicBending, Tube
from dynelastica import Beam
from dynelastica import ImplicitMidpoint
from dynelastica import mode_state
from dynelastica import transverse_modes
from dynelastica import initial_state
from dynelastica import stable_step
from dynelastica import MechanicalSystem
from dynelastica import MechanicalTerm
from dynelastica import VelocityVerlet

ELEMENTS = (8, 16, 32, 64, 128, 256)
STEPS = {"implicit": 200, "verlet": 5000}
REPEATS = 5


def _timed(system, solver, y0, dt, steps):
    run = _compiled_run(system, solver, y0, dt, steps)
    out = jax.block_until_ready(run(y0, dt))  # compile + warm-up
    (times,) = _alternating([lambda: run(y0, dt)], REPEATS)
    return _per_step(solver, out, times)


def _alternating(calls, repeats):
    """Wall times (s) of each of ``calls`` (compiled already), ``repeats`` rounds of all of them in
    turn: on a shared machine whose speed drifts, runs compared with each other alternate."""
    times = [[] for _ in calls]
    for _ in range(repeats):
        for call, out in zip(calls, times, strict=True):
            start = time.perf_counter()
            jax.block_until_ready(call())
            out.append(time.perf_counter() - start)
    return times


def _per_step(solver, out, times):
    """(µs per step, median of ``times``, Newton iterations per step) of a run's output ``out``."""
    _, state, n, result = out
    assert result == diffrax.RESULTS.successful, result
    iterations = float(state[1]) / int(n) if isinstance(solver, ImplicitMidpoint) else float("nan")
    return 1e6 * float(np.median(times)) / int(n), iterations


def _compiled_run(system, solver, y0, dt, steps):
    """The jitted run of ``steps`` constant steps (end state and solver state saved), run(y0, dt)."""

    @jax.jit
    def run(y0, dt):
        sol = diffrax.diffeqsolve(
            MechanicalTerm(system),
            solver,
            0.0,
            steps * dt,
            dt,
            y0,
            saveat=diffrax.SaveAt(t1=True, solver_state=True),
            stepsize_controller=diffrax.ConstantStepSize(),
            max_steps=steps + 2,
            throw=False,
        )
        return sol.ys, sol.solver_state, sol.stats["num_steps"], sol.result

    return run


def main(elements=ELEMENTS) -> None:
    tube = Tube.from_preset("20-walled")
    solvers = {
        "implicit (thomas)": ImplicitMidpoint(linear_solver="thomas"),
        "implicit (cyclic)": ImplicitMidpoint(linear_solver="cyclic"),
        "verlet": VelocityVerlet(),
    }
    costs = {name: [] for name in solvers}
    print(
        f"{'N':>5} | "
        + " | ".join(f"{name + ' µs/step':>24}" for name in solvers)
        + " | newton its/step | verlet dt, ps | implicit dt, ps"
    )
    for n in elements:
        beam = Beam.from_tube(tube, HarmonicBending.from_tube(tube), 200.0, n)
        system = MechanicalSystem(beam)
        y0 = initial_state(system, mode_state(beam, 1, 1.0))
        period = 2 * np.pi / float(transverse_modes(beam)[0][0])
        row, its = [], None
        for name, solver in solvers.items():
            implicit = isinstance(solver, ImplicitMidpoint)
            dt = period / 100 if implicit else stable_step(system)
            us, it = _timed(system, solver, y0, dt, STEPS["implicit" if implicit else "verlet"])
            costs[name].append(us)
            row.append(us)
            its = it if implicit else its
        print(
            f"{n:>5} | "
            + " | ".join(f"{us:>24.1f}" for us in row)
            + f" | {its:>15.2f} | {stable_step(system):>13.4f} | {period / 100:>15.2f}",
            flush=True,
        )
    logn = np.log(np.asarray(elements, dtype=float))
    print(
        "fitted exponent p (cost ∝ N^p): "
        + ", ".join(f"{name} {np.polyfit(logn, np.log(c), 1)[0]:.2f}" for name, c in costs.items())
    )


if __name__ == "__main__":
    main(ELEMENTS[:3] if "--quick" in sys.argv else ELEMENTS)
