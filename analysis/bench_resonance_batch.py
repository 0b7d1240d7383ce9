"""Throughput of vmapped resonance batches against one-at-a-time runs (docs/benchmarks.md,
"Resonance batches").

Energetic law, cantilever L = 200 nm, 8 elements, ring-down over ``PERIODS`` mode-1 periods.
1. amplitudes: 8 amplitudes of the 20-walled tube as one vmapped batch against the same 8 one at a
   time, through (a) the library's ``ring_down_curve`` (whose ``_run_batch`` builds a new
   ``eqx.filter_jit`` per call, so every call retraces and recompiles) and (b) a module-level jitted
   runner of the same Verlet integration (compiled once per batch size; warm);
2. tubes: the 10-, 20-, 30-, 40-walled tubes (same mesh, same equinox tree structure) as one batch
   of systems against the four one at a time: (a) ``_run_batch(..., batched_system=True)``, which
   shares one step (the smallest stable step) and one duration (the slowest tube's); (b) the
   per-lane runner of analysis/resonance_study.py, with each tube's own step and duration.
Wall times are the median of ``REPEATS`` warm calls (one untimed call first).

    .venv/bin/python analysis/bench_resonance_batch.py
"""

from __future__ import annotations

import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

import dynelastica as d
from analysis.resonance_study import TUBES, run_lanes, scene_text, stack
from dynelastica._dynamics.initial import mode_state, transverse_modes
from dynelastica._dynamics.scene import build
from dynelastica._dynamics.simulate import initial_state, stable_step
from dynelastica._resonance.ringdown import SAMPLES_PER_PERIOD, _run_batch, ring_down_curve

PERIODS = 4.0
REPEATS = 3
AMPLITUDES = np.linspace(4.0, 32.0, 8)  # nm
SAVES = int(np.ceil(PERIODS * SAMPLES_PER_PERIOD)) + 1


def timed(fn) -> float:
    fn()
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def system_of(tube: str):
    scene = d.parse_scene(scene_text(tube, "energetic", 'amplitudes = [1.0]\nmethod = "ring-down"'))
    system, _, _ = build(scene)
    omega1 = float(transverse_modes(system.beam)[0][0])
    return system, omega1, stable_step(system), PERIODS * 2 * np.pi / omega1


def lanes(systems, states, durations, steps):
    ts = jnp.asarray([np.linspace(0.0, t1, SAVES) for t1 in durations])
    return run_lanes(stack(systems), stack(states), jnp.asarray(durations), jnp.asarray(steps), ts)


def main() -> None:
    rows = []
    system, omega1, dt, duration = system_of("20-walled")
    states = [initial_state(system, mode_state(system.beam, 1, float(a))) for a in AMPLITUDES]
    n = len(states)
    # (a) the library path
    batch = timed(lambda: ring_down_curve(system, AMPLITUDES, periods=PERIODS).angular_frequency)
    seq = timed(lambda: [ring_down_curve(system, [a], periods=PERIODS).angular_frequency for a in AMPLITUDES])
    rows.append(("8 amplitudes, 20-walled, ring_down_curve (recompiles per call)", batch, seq))
    # (b) warm jitted runner
    batch = timed(lambda: lanes([system] * n, states, [duration] * n, [dt] * n))
    seq = timed(lambda: [lanes([system], [s], [duration], [dt]) for s in states])
    rows.append(("8 amplitudes, 20-walled, warm jitted runner", batch, seq))

    systems, durations, steps, tube_states = [], [], [], []
    for tube in TUBES:
        s, _, h, t1 = system_of(tube)
        systems.append(s)
        durations.append(t1)
        steps.append(h)
        tube_states.append(initial_state(s, mode_state(s.beam, 1, 20.0)))
    defs = {jax.tree_util.tree_structure(s) for s in systems}
    assert len(defs) == 1, "tubes differ in tree structure (equinox static fields)"
    shared_dt, shared_t1 = min(steps), max(durations)
    batch = timed(
        lambda: _run_batch(stack(systems), stack(tube_states), shared_t1, shared_dt, SAVES, True)[1]
    )
    seq = timed(
        lambda: [
            _run_batch(s, stack([y]), t1, h, SAVES, False)[1]
            for s, y, t1, h in zip(systems, tube_states, durations, steps, strict=True)
        ]
    )
    rows.append(("4 tubes, _run_batch (shared dt, slowest duration; recompiles)", batch, seq))
    batch = timed(lambda: lanes(systems, tube_states, durations, steps))
    seq = timed(
        lambda: [
            lanes([s], [y], [t1], [h])
            for s, y, t1, h in zip(systems, tube_states, durations, steps, strict=True)
        ]
    )
    rows.append(("4 tubes, warm jitted runner (own dt and duration per lane)", batch, seq))
    tubes_amps = [
        (s, initial_state(s, mode_state(s.beam, 1, float(a))), t1, h)
        for s, t1, h in zip(systems, durations, steps, strict=True)
        for a in AMPLITUDES
    ]
    batch = timed(lambda: lanes(*map(list, zip(*tubes_amps, strict=True))))
    seq = timed(lambda: [lanes([s], [y], [t1], [h]) for s, y, t1, h in tubes_amps])
    rows.append(("4 tubes x 8 amplitudes, warm jitted runner", batch, seq))

    print(f"energetic, L = 200 nm, 8 elements, {PERIODS:g} periods, median of {REPEATS} warm calls")
    print("| batch | vmapped, s | one at a time, s | throughput ratio batch/sequential |")
    print("|---|---|---|---|")
    for name, b, s in rows:
        print(f"| {name} | {b:.2f} | {s:.2f} | {s / b:.2f} |")


if __name__ == "__main__":
    main()
