"""Issue 13, work–precision: error against run time for the cell and the sharp boundary, one run.

Two rows of the issue's work–precision list (its item 4), each representation on several meshes, in
one process, one run after the other (the machine is shared: compare the times within this run only):

(c) the energetic rate → 0 cantilever (runs/rate_limit_cantilever.toml: 20-walled, 150 nm,
    0 → 40 → 0 nN at ℓ = 112 nm, γ = 4e-3 1/ps, implicit, its dt = 16.13 ps) at one duration, path
    segments resampled at ``--points``: the largest deviation over the path points of the load-point
    deflection (of its static peak) and of the rippled length (of ℓ), analysis/rate_limit.py's
    ``errors``;
(d) the frictional cantilever cycle of analysis/kinetics_study.py (the same tube and load, its step
    rule, 41 path points) at one duration: the same two deviations and the boundary dissipation
    over the static loop area (f_M − f_m) × max rippled length.

The static solver is the reference of both (exact to ~1e-6). At a finite rate the error of a
converged mesh is the rate's (the dynamic response), so each table also prints, per
representation, the fitted order of the error in h over its meshes: a mesh error falls with h, a
rate error does not.

Run time: the dynamic run alone (``result.wall_time``, the static reference excluded), each
configuration run first at 1/16 of the duration so that its compilation is not in the timed run.

Usage: python analysis/work_precision_boundaries.py [--parts energetic friction]
    [--duration 2.56e6] [--friction-duration 1.28e6] [--cells 12 24 48] [--sharp 6 12]
    [--friction-cells 12 24 48 96] [--friction-sharp 6 12] [--points 100]
"""

from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys
import time

import numpy as np

import dynelastica as d
from dynelastica import LoadPath

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from kinetics_study import deviation as friction_deviation  # noqa: E402
from kinetics_study import dissipation, static_loop_area  # noqa: E402
from kinetics_study import run as friction_cycle  # noqa: E402
from rate_limit import _vertices, errors  # noqa: E402

SCENE = HERE.parent / "runs" / "rate_limit_cantilever.toml"


def _order(elements, values) -> str:
    """Fitted order p of value ∝ h^p over the meshes (log–log least squares), as text."""
    if len(elements) < 2 or not np.all(np.isfinite(values)) or np.any(np.asarray(values) <= 0):
        return "  n/a"
    return f"{-np.polyfit(np.log(elements), np.log(values), 1)[0]:5.2f}"


def _energetic_scene(elements, boundaries, duration, points):
    base = d.load_scene(str(SCENE))
    vertices = _vertices(np.asarray(base.path.values))
    base = dataclasses.replace(base, path=LoadPath.piecewise_linear(base.path.control, vertices, points))
    spec = dataclasses.replace(
        base.dynamic, elements=elements, boundaries=boundaries, duration=duration, progress=False
    )
    return dataclasses.replace(base, dynamic=spec)


def energetic(duration, meshes, points) -> None:
    print(
        f"(c) energetic rate → 0 cantilever ({SCENE.name}), {duration:.3g} ps, {points} points a segment,"
        " implicit, dt = 16.13 ps: largest deviation from the static path"
    )
    print(
        f"{'boundaries':>10} {'el':>3} {'status':>9} {'steps':>7} {'wall s':>7} {'defl err':>9} {'ℓ err':>9}"
    )
    for boundaries, elements in meshes:
        rows = []
        for n in elements:
            d.solve_scene(_energetic_scene(n, boundaries, duration / 16, points))  # compiles
            result = d.solve_scene(_energetic_scene(n, boundaries, duration, points))
            status = str(result.status.value)
            e = errors(result) if status == "complete" else {"error": np.nan, "rippled": np.nan}
            rows.append((e["error"], e["rippled"]))
            print(
                f"{boundaries:>10} {n:3d} {status:>9} {int(result.trajectory.steps):7d} {result.wall_time:7.1f}"
                f" {e['error']:9.3e} {e['rippled']:9.3e}",
                flush=True,
            )
        err, rip = map(np.asarray, zip(*rows, strict=True))
        print(
            f"{boundaries:>10} fitted order in h: deflection {_order(elements, err)}, rippled {_order(elements, rip)}"
        )


def friction(duration, meshes) -> None:
    print(
        f"(d) frictional cantilever cycle (analysis/kinetics_study.py), {duration:.3g} ps, implicit:"
        " largest deviation from the static loop, dissipation / static loop area"
    )
    print(
        f"{'boundaries':>10} {'el':>3} {'status':>9} {'wall s':>7} {'defl err':>9} {'ℓ err':>9} {'D/area':>8} {'|D/area-1|':>10}"
    )
    for boundaries, elements in meshes:
        rows = []
        for n in elements:
            friction_cycle("frictional", duration / 16, n, 10, boundaries=boundaries)  # compiles
            result, _ = friction_cycle("frictional", duration, n, 10, boundaries=boundaries)
            status = str(result.status.value)
            if status == "complete":
                area = static_loop_area(result)
                e, ratio = friction_deviation(result), dissipation(result) / area
            else:
                e, ratio = (np.nan, np.nan), np.nan
            rows.append((*e, abs(ratio - 1)))
            print(
                f"{boundaries:>10} {n:3d} {status:>9} {result.wall_time:7.1f} {e[0]:9.3e} {e[1]:9.3e}"
                f" {ratio:8.5f} {abs(ratio - 1):10.2e}",
                flush=True,
            )
        err, rip, dis = map(np.asarray, zip(*rows, strict=True))
        print(
            f"{boundaries:>10} fitted order in h: deflection {_order(elements, err)}, rippled"
            f" {_order(elements, rip)}, dissipation {_order(elements, dis)}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parts", nargs="+", choices=("energetic", "friction"), default=["energetic", "friction"]
    )
    parser.add_argument("--duration", type=float, default=2.56e6)
    parser.add_argument("--friction-duration", type=float, default=1.28e6)
    parser.add_argument("--cells", type=int, nargs="+", default=[12, 24, 48])
    parser.add_argument("--sharp", type=int, nargs="+", default=[6, 12])
    parser.add_argument("--friction-cells", type=int, nargs="+", default=[12, 24, 48, 96])
    parser.add_argument("--friction-sharp", type=int, nargs="+", default=[6, 12])
    parser.add_argument("--points", type=int, default=100)
    args = parser.parse_args()
    start = time.perf_counter()
    if "energetic" in args.parts:
        energetic(args.duration, (("cells", args.cells), ("sharp", args.sharp)), args.points)
    if "friction" in args.parts:
        friction(args.friction_duration, (("cells", args.friction_cells), ("sharp", args.friction_sharp)))
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
