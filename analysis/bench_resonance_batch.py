"""Throughput of the library's vmapped resonance batches against one-at-a-time calls
(docs/benchmarks.md, "Resonance batches").

Cantilever L = 200 nm, 8 elements (the scenes of analysis/resonance_study.py).
(a) energetic, 20-walled, 8 amplitudes: one ``ring_down_curve`` call (batch of 8) against 8
    single-amplitude calls (batch size 1: one shared compilation);
(b) energetic, 10-/20-/30-/40-walled × 4 amplitudes: one ``ring_down_tubes`` call (16 lanes, each
    tube with its own stable step and run length) against 4 ``ring_down_curve`` calls (one per tube);
(c) harmonic, 20-walled, 8 amplitudes: ``batched_orbits`` (one vmapped Newton from the linear
    modes) against ``backbone`` (sequential shooting with continuation), one shared shooting problem.
Every callable is called once untimed (compilation), then timed as the median of ``REPEATS`` calls.
"max |Δf|" is the largest difference of the frequencies of the two paths, MHz.

    .venv/bin/python analysis/bench_resonance_batch.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from analysis.resonance_study import LENGTH, TUBES, system_of
from dynelastica.resonance import backbone, batched_orbits, ring_down_curve, ring_down_tubes, shooting_problem

PERIODS = 4.0
REPEATS = 3
AMPLITUDES = np.linspace(4.0, 32.0, 8)  # nm
TUBE_AMPLITUDES = np.array([0.02, 0.05, 0.1, 0.15]) * LENGTH  # nm
MHZ = 1e6 / (2 * np.pi)  # rad/ps -> MHz


def timed(fn):
    """(median wall time of REPEATS warm calls, the last result)."""
    result = fn()
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def max_diff(a, b) -> float:
    a, b = np.concatenate([np.ravel(x) for x in a]), np.concatenate([np.ravel(x) for x in b])
    return float(np.nanmax(np.abs(a - b))) * MHZ


def main() -> None:
    rows = []
    system = system_of("20-walled", "energetic")
    tb, batch = timed(lambda: ring_down_curve(system, AMPLITUDES, periods=PERIODS).angular_frequency)
    ts, seq = timed(
        lambda: np.concatenate(
            [ring_down_curve(system, [a], periods=PERIODS).angular_frequency for a in AMPLITUDES]
        )
    )
    rows.append(("(a) energetic, 20-walled, 8 amplitudes: ring_down_curve", tb, ts, max_diff([batch], [seq])))
    print(rows[-1], flush=True)

    systems = [system_of(t, "energetic") for t in TUBES]
    tb, batch = timed(
        lambda: [c.angular_frequency for c in ring_down_tubes(systems, TUBE_AMPLITUDES, periods=PERIODS)]
    )
    ts, seq = timed(
        lambda: [ring_down_curve(s, TUBE_AMPLITUDES, periods=PERIODS).angular_frequency for s in systems]
    )
    rows.append(("(b) energetic, 4 tubes x 4 amplitudes: ring_down_tubes", tb, ts, max_diff(batch, seq)))
    print(rows[-1], flush=True)

    harmonic = system_of("20-walled", "harmonic")
    problem = shooting_problem(harmonic)
    tb, batch = timed(lambda: batched_orbits(harmonic, AMPLITUDES, problem=problem)[0])
    ts, seq = timed(lambda: backbone(harmonic, AMPLITUDES, problem=problem, progress=False).angular_frequency)
    rows.append(("(c) harmonic, 20-walled, 8 amplitudes: batched_orbits", tb, ts, max_diff([batch], [seq])))
    print(rows[-1], flush=True)

    print(
        f"\ncantilever L = 200 nm, 8 elements, {PERIODS:g} periods per ring-down; "
        f"median of {REPEATS} warm calls"
    )
    print("| case | batch, s | sequential, s | throughput ratio | max abs Δf, MHz |")
    print("|---|---|---|---|---|")
    for name, b, s, diff in rows:
        print(f"| {name} | {b:.2f} | {s:.2f} | {s / b:.2f} | {diff:.2g} |")


if __name__ == "__main__":
    main()
