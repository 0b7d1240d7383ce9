"""Rate → 0: dynamic path scenes over increasing durations against the static solution (issue [2/4]).

For each scene (default: the three in runs/rate_limit_*.toml) and each duration, run the dynamic scene
and compare, at the path points, the deflection (force control) or the force (deflection control) and
the rippled length with the static solver on the same path. Errors are relative to the peak of the
static curve (force/deflection) and to ℓ (rippled length). Prints a table with the fitted rate of
convergence (slope of log error against log loading rate) and writes a figure.

Each scene's rows are also written to analysis/results/rate_limit_<scene>.json, and the figure is drawn
from every such file (so scenes can be run separately, e.g. the slow three-point one).

The error is the largest deviation over the path points, so it is only as good as their spacing: a
short force transient between two points is missed. ``--points N`` resamples every path segment at N
points (the vertices are unchanged) to measure it densely (docs/benchmarks.md used 100).

``--elements N``, ``--boundaries sharp``, ``--dt PS`` and ``--contact-stiffness K`` override the
scenes' mesh, phase-boundary representation (issue 13: the sharp boundary of the energetic law), time
step and contact penalty (nN/nm), for the mesh, step and contact checks of a row; the results file's
name then carries them (rate_limit_<scene>_<boundaries><N>[_dt<PS>][_k<K>].json).

Usage: python analysis/rate_limit.py [SCENES] [--durations 1e4 4e4 1.6e5] [--points N]
    [--elements N] [--boundaries cells|sharp] [--dt PS] [--contact-stiffness K] [--at-measured]
    [--out docs/figures/rate_limit.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import pathlib
import time

import numpy as np

import dynelastica as d
from dynelastica import LoadPath

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _vertices(values: np.ndarray) -> np.ndarray:
    """The polyline's vertices: the ends and every point where the increment changes."""
    step = np.diff(values)
    corner = ~np.isclose(step[1:], step[:-1], rtol=1e-9, atol=1e-12 * np.max(np.abs(values)))
    return values[np.concatenate([[0], 1 + np.flatnonzero(corner), [values.size - 1]])]


def _at_measured(prescribed, measured, values):
    """The static ``values`` (on the ``prescribed`` deflections of the path) at the ``measured``
    deflections instead: linear interpolation on each monotone piece of the path (the loading and
    unloading branches apart)."""
    out = np.empty_like(values)
    direction = np.sign(np.diff(prescribed))
    vertices = [0, *(np.flatnonzero(direction[1:] != direction[:-1]) + 1), prescribed.size - 1]
    for start, end in reversed(list(itertools.pairwise(vertices))):  # a vertex: its earlier piece's
        piece = np.arange(start, end + 1)
        order = np.argsort(prescribed[piece])
        out[piece] = np.interp(measured[piece], prescribed[piece][order], values[piece][order])
    return out


def errors(result, at_measured: bool = False) -> dict[str, float]:
    """Largest deviations from the static solution along the path. With ``at_measured`` (a
    deflection-controlled path) the static force and rippled length are taken at the deflection
    the beam reached instead of the prescribed one, which its contact's penalty springs fall short
    of (docs/benchmarks.md, "the sharp boundary's rate → 0 three-point")."""
    scene, path, static = result.scene, result.path, result.static
    n = len(path["force"])
    ell = scene.geometry.get("load_at", scene.geometry.get("length"))
    rippled = np.asarray(static.rippled_length)[:n]
    if scene.path.control == "force":
        measured, reference = path["deflection"], np.asarray(static.deflection)[:n]
        name = "deflection"
    else:
        measured, reference = path["force"], np.asarray(static.force)[:n]
        name = "force"
        if at_measured:
            prescribed, reached = np.asarray(static.deflection)[:n], np.asarray(path["deflection"])
            reference = _at_measured(prescribed, reached, reference)
            rippled = _at_measured(prescribed, reached, rippled)
    peak = np.max(np.abs(reference))
    return {
        "quantity": name,
        "error": float(np.max(np.abs(measured - reference)) / peak),
        "rippled": float(np.max(np.abs(path["rippled_length"] - rippled)) / ell),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenes", nargs="*", default=sorted(str(p) for p in (ROOT / "runs").glob("rate_limit_*.toml"))
    )
    parser.add_argument("--durations", type=float, nargs="+", default=[1e4, 4e4, 1.6e5])
    parser.add_argument(
        "--points", type=int, default=None, help="path points per segment (default: the scene's)"
    )
    parser.add_argument("--elements", type=int, default=None, help="elements (default: the scene's)")
    parser.add_argument("--boundaries", choices=("cells", "sharp"), default=None)
    parser.add_argument("--dt", type=float, default=None, help="time step, ps (default: the scene's)")
    parser.add_argument(
        "--contact-stiffness",
        type=float,
        default=None,
        help="nN/nm (default: the scene's, dynamics.contact_stiffness)",
    )
    parser.add_argument(
        "--at-measured",
        action="store_true",
        help="deflection control: compare at the deflection the beam reached, not the prescribed one",
    )
    parser.add_argument("--out", default=str(ROOT / "docs" / "figures" / "rate_limit.png"))
    parser.add_argument("--plot-only", action="store_true", help="draw the figure from analysis/results only")
    args = parser.parse_args()
    if args.plot_only:
        args.scenes = []
    print(
        "| scene | duration (ps) | loading rate | steps | run time (s) | error (of peak) | rippled length error (of ℓ) |"
    )
    print("|---|---|---|---|---|---|---|")
    curves = {}
    for scene_file in args.scenes:
        base = d.load_scene(scene_file)
        if args.points is not None:
            vertices = _vertices(np.asarray(base.path.values))
            base = dataclasses.replace(
                base, path=LoadPath.piecewise_linear(base.path.control, vertices, args.points)
            )
        name = pathlib.Path(scene_file).stem.removeprefix("rate_limit_")
        overrides = {}
        if args.elements is not None:
            overrides["elements"] = args.elements
        if args.boundaries is not None:
            overrides["boundaries"] = args.boundaries
        if args.dt is not None:
            overrides["dt"] = args.dt
        if args.contact_stiffness is not None:
            overrides["contact_stiffness"] = args.contact_stiffness
        if overrides:
            base = dataclasses.replace(base, dynamic=dataclasses.replace(base.dynamic, **overrides))
            name += f"_{base.dynamic.boundaries}{base.dynamic.elements}"
            name += f"_dt{args.dt:g}" if args.dt is not None else ""
            name += f"_k{args.contact_stiffness:g}" if args.contact_stiffness is not None else ""
        at_measured = args.at_measured and base.path.control == "deflection"  # force control: no-op
        name += "_measured" if at_measured else ""
        rows = []
        for duration in args.durations:
            spec = dataclasses.replace(base.dynamic, duration=duration, progress=False)
            result = d.solve_scene(dataclasses.replace(base, dynamic=spec))
            if result.status != "complete":  # a partial path would understate the error
                print(f"| {name} | {duration:.3g} | {result.status} | | | | |", flush=True)
                continue
            e = errors(result, at_measured)
            peak = float(np.max(np.abs(base.path.values)))
            rate = 2 * peak / duration  # path units per ps (a cycle 0 → peak → 0)
            rows.append((rate, e["error"], e["rippled"]))
            print(
                f"| {name} | {duration:.3g} | {rate:.3g} {base.path.units}/ps | {int(result.trajectory.steps)} | "
                f"{result.wall_time:.1f} | {e['error']:.3e} ({e['quantity']}) | {e['rippled']:.3e} |",
                flush=True,
            )
        rates, err, rip = map(np.asarray, zip(*rows, strict=True))
        slope = np.polyfit(np.log(rates), np.log(err), 1)[0] if len(rates) > 1 else float("nan")
        print(f"| {name} | fitted: error ∝ rate^{slope:.2f} | | | | | |")
        results = ROOT / "analysis" / "results"
        results.mkdir(exist_ok=True)
        (results / f"rate_limit_{name}.json").write_text(
            json.dumps(
                {
                    "units": base.path.units,
                    "rates": rates.tolist(),
                    "error": err.tolist(),
                    "rippled": rip.tolist(),
                    "slope": float(slope),
                },
                indent=1,
            )
        )
    for file in sorted((ROOT / "analysis" / "results").glob("rate_limit_*.json")):
        data = json.loads(file.read_text())
        name = file.stem.removeprefix("rate_limit_")
        curves["rate_limit_" + name] = tuple(np.asarray(data[k]) for k in ("rates", "error", "rippled")) + (
            data["units"],
        )
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    for name, (rates, err, rip, _units) in curves.items():
        ax.loglog(rates, err, "o-", label=f"{name}: force/deflection")
        if np.max(rip) > 0:  # a harmonic scene never ripples
            ax.loglog(rates, rip, "s--", label=f"{name}: rippled length / ℓ")
    ax.axhline(5e-3, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("loading rate (path units per ps)")
    ax.set_ylabel("largest deviation from the static solution")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - start:.0f} s")
