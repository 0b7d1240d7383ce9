"""Benchmark: warm run time of one 200-point force–deflection curve for each static problem and law.

Usage: ``python analysis/bench_static.py [--repeats 15]``. Prints a Markdown table (median and
spread of warm runs, and the first call including compilation). Targets (issue [1/4]): ≤ 20 ms for
cantilever and three-point, ≤ 200 ms for tip-load. The machine is shared and noisy: medians.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import equinox as eqx
import jax

import dynelastica as d


def _tip_load():
    from dynelastica import TipLoad

    return TipLoad(length=100.0)


CASES = [
    # (problem label, problem factory, tube, path control, vertices)
    ("uniform-moment", lambda: d.UniformMoment(100.0), "20-walled", "curvature", [0.0, 0.008]),
    ("cantilever", lambda: d.Cantilever(112.0), "20-walled", "force", [0.0, 40.0]),
    ("cantilever (deflection ctrl)", lambda: d.Cantilever(112.0), "20-walled", "deflection", [0.0, 40.0]),
    ("three-point", lambda: d.ThreePoint(140.0, 280.0), "20-walled", "force", [0.0, 60.0]),
    (
        "three-point (deflection ctrl)",
        lambda: d.ThreePoint(140.0, 280.0),
        "20-walled",
        "deflection",
        [0.0, 40.0],
    ),
    ("tip-load", lambda: _tip_load(), "20-walled", "force", [0.0, 1400.0]),
    ("tip-load (deflection ctrl)", lambda: _tip_load(), "20-walled", "deflection", [0.0, 80.0]),
]


@eqx.filter_jit
def _solve(problem, material, path):
    return problem.solve(material, path)


def time_case(problem, material, path, repeats: int) -> tuple[float, list[float]]:
    start = time.perf_counter()
    jax.block_until_ready(_solve(problem, material, path))
    first = time.perf_counter() - start
    warm = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(_solve(problem, material, path))
        warm.append(time.perf_counter() - start)
    return first, warm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--only", nargs="*", help="problem labels to run (default: all)")
    args = parser.parse_args()
    print(
        f"jax {jax.__version__}, {platform.processor() or platform.machine()}, "
        f"{jax.devices()[0].platform}, float64, 200-point paths, {args.repeats} warm repeats\n"
    )
    print("| problem | law | first call (s, incl. compile) | warm median (ms) | warm min–max (ms) |")
    print("|---|---|---|---|---|")
    for label, factory, tube, control, vertices in CASES:
        if args.only and label not in args.only:
            continue
        problem = factory()
        path = d.LoadPath.piecewise_linear(control, vertices, 199)  # 200 points
        for law in d.LAW_NAMES:
            material = d.material(d.Tube.from_preset(tube), law)
            first, warm = time_case(problem, material, path, args.repeats)
            ms = [1e3 * w for w in warm]
            print(
                f"| {label} | {law} | {first:.2f} | {statistics.median(ms):.2f} | "
                f"{min(ms):.2f}–{max(ms):.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
