"""The sharp boundary of the rate-dependent laws (issue 13, item 2): time order, η → 0, cost.

The 20-walled cantilever cycle 0 → 40 → 0 nN at ℓ = 112 nm (tube 150 nm, implicit solver, damping
4e-3 1/ps; analysis/kinetics_study.py's scene), ``boundaries = "sharp"``:

1. the viscous law (η = 30 aJ·ps/nm², 6 elements, 1e4 ps) over Δt = 62.5 … 3.9 ps: the path's
   rippled length and deflection against the next finer Δt, inside the clamp element (before the
   boundary first reaches a node) and over the whole cycle, with the energy audit;
2. η → 0 (Δt = 31.25 ps): the viscous runs against the energetic law's sharp boundary, same run;
3. the power law (n = 0.5, η = 1) on the same cycle (the drag infinitely stiff at ṡ = 0);
4. the viscous law (η = 1) at 1.28e6 ps on 12 elements, cells against sharp: the deviation from
   its rate → 0 limit (the static energetic cycle) and the run time, warm, one process.

Prints markdown tables. Run times exclude compilation (each structure is run once before it is
timed). Usage: python analysis/sharp_rate_laws.py [--quick] [--parts order drag power slow] [--dt 62.5 …]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

import dynelastica as d

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from kinetics_study import SCENE, audit, deviation  # noqa: E402


def scene(law, duration, elements, dt, boundaries="sharp", kinetics=""):
    text = SCENE.format(law=law, duration=duration, elements=elements, dt=dt, boundaries=boundaries)
    return d.parse_scene(text + kinetics)


def solve(*args, **kwargs):
    start = time.perf_counter()
    result = d.solve_scene(scene(*args, **kwargs))
    return result, time.perf_counter() - start


def viscous(eta):
    return f"[kinetics]\neta = {eta}\n"


def path(result):
    return np.asarray(result.path["rippled_length"]), np.asarray(result.path["deflection"])


def time_order(steps):
    print("\n## 1. Δt, viscous η = 30 aJ·ps/nm², 6 elements (h = 25 nm), 1e4 ps\n")
    print(
        "| Δt (ps) | run (s) | audit | rippled, in the clamp element (nm) | rippled, whole cycle (nm) | deflection, whole cycle (nm) |"
    )
    print("|---|---|---|---|---|---|")
    solve("viscous", 1e4, 6, steps[0], kinetics=viscous(30.0))  # compile
    runs = {dt: solve("viscous", 1e4, 6, dt, kinetics=viscous(30.0)) for dt in steps}
    finest = path(runs[steps[-1]][0])[0]
    inside = (finest > 0) & (finest < 25.0) & (np.arange(finest.size) < 20)
    for dt, finer in zip(steps, [*steps[1:], None], strict=True):
        (r, wall) = runs[dt]
        if finer is None:
            print(f"| {dt:g} | {wall:.1f} | {audit(r):.1e} | (reference) | | |")
            continue
        (a, da), (b, db) = path(r), path(runs[finer][0])
        print(
            f"| {dt:g} | {wall:.1f} | {audit(r):.1e} | {np.max(np.abs(a - b)[inside]):.2e} | "
            f"{np.max(np.abs(a - b)):.2e} | {np.max(np.abs(da - db)):.2e} |",
            flush=True,
        )
    print("\n(each error against the next finer Δt)")


def drag_limit(etas):
    print("\n## 2. η → 0 against the energetic law's sharp boundary (6 elements, Δt = 31.25 ps, 1e4 ps)\n")
    energetic, _ = solve("energetic", 1e4, 6, 31.25)
    ref = path(energetic)
    print("| η (aJ·ps/nm²) | audit | largest Δ rippled length (nm) | largest Δ deflection (nm) |")
    print("|---|---|---|---|")
    for eta in etas:
        r, _ = solve("viscous", 1e4, 6, 31.25, kinetics=viscous(eta))
        a = path(r)
        print(
            f"| {eta:g} | {audit(r):.1e} | {np.max(np.abs(a[0] - ref[0])):.3f} | {np.max(np.abs(a[1] - ref[1])):.4f} |",
            flush=True,
        )


def power_law():
    print("\n## 3. The power law (n = 0.5, η = 1), 6 elements, Δt = 31.25 ps, 1e4 ps\n")
    kinetics = "[kinetics]\neta = 1.0\nexponent = 0.5\n"
    print(
        "| boundaries | status | audit | deflection error (of peak) | rippled length error (of ℓ) | dissipated (aJ) |"
    )
    print("|---|---|---|---|---|---|")
    for boundaries in ("cells", "sharp"):
        r, _ = solve("power-law", 1e4, 6, 31.25, boundaries=boundaries, kinetics=kinetics)
        e = deviation(r)
        booked = float(r.trajectory.outputs["phase_dissipated"][-1])
        print(
            f"| {boundaries} | {r.status.value} | {audit(r):.1e} | {e[0]:.3e} | {e[1]:.3e} | {booked:.3f} |",
            flush=True,
        )


def slow_cycle(duration, elements):
    print(
        f"\n## 4. Viscous η = 1, {elements} elements, {duration:.3g} ps (Δt = 64 ps): against the static energetic cycle\n"
    )
    print(
        "| boundaries | run (s) | steps | audit | deflection error (of peak) | rippled length error (of ℓ) |"
    )
    print("|---|---|---|---|---|---|")
    walls = {}
    for boundaries in ("cells", "sharp"):
        solve("viscous", 64.0 * 40, elements, 64.0, boundaries=boundaries, kinetics=viscous(1.0))  # compile
        r, wall = solve("viscous", duration, elements, 64.0, boundaries=boundaries, kinetics=viscous(1.0))
        walls[boundaries] = wall
        e = deviation(r)
        print(
            f"| {boundaries} | {wall:.1f} | {int(duration / 64)} | {audit(r):.1e} | {e[0]:.3e} | {e[1]:.3e} |",
            flush=True,
        )
    print(f"\nsharp / cells run time: {walls['sharp'] / walls['cells']:.2f}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two Δt, two η, a short slow cycle")
    parts = ("order", "drag", "power", "slow")
    parser.add_argument(
        "--parts", nargs="+", choices=parts, default=list(parts), help="parts 1–4 (default: all)"
    )
    parser.add_argument(
        "--dt",
        type=float,
        nargs="+",
        help="part 1's steps, ps, taken coarse to fine (default 62.5 … 3.90625; 31.25 … 7.8125 with --quick)",
    )
    args = parser.parse_args()
    if "order" in args.parts:
        default = [31.25, 15.625, 7.8125] if args.quick else [62.5, 31.25, 15.625, 7.8125, 3.90625]
        time_order(sorted(args.dt or default, reverse=True))  # each Δt against the next finer
    if "drag" in args.parts:
        drag_limit([3.0, 0.03] if args.quick else [3.0, 0.3, 0.03, 0.003])
    if "power" in args.parts:
        power_law()
    if "slow" in args.parts:
        slow_cycle(2.56e4 if args.quick else 1.28e6, 12)


if __name__ == "__main__":
    main()
