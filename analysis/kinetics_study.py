"""Kinetic laws in the dynamic beam: rate limits and dissipation per cycle (issue [3/4]).

The 20-walled cantilever cycle 0 → 40 → 0 nN at ℓ = 112 nm (tube 150 nm, implicit solver, structural
damping γ = 4e-3 1/ps), under each law with a phase state:

1. frictional, durations D: deviation from the static frictional loop (deflection of the peak,
   rippled length of ℓ) and the boundary dissipation per cycle against the static loop area
   (f_M − f_m) × max rippled length;
2. viscous (no thresholds), at one slow duration, η → 0: deviation from the static energetic curve;
3. viscous at fixed η over durations: dissipation per cycle from the energetic 0 (slow) towards the
   frictional loop (fast).

Prints markdown tables (run time warm and first call = compile + run, steps; the fixed-step solvers
reject no step) and writes docs/figures/kinetics_rate_limit.png.

Usage: python analysis/kinetics_study.py [--elements 12] [--quick]
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np

import dynelastica as d
from dynelastica import energy_balance
from dynelastica import phase_boundaries as boundaries

ROOT = pathlib.Path(__file__).resolve().parent.parent
TUBE = d.Tube.from_preset("20-walled")
BENDING = d.PhaseTransformingBending.from_tube(TUBE)

SCENE = """
mode = "dynamic"
problem = "cantilever"
law = "{law}"
[tube]
preset = "20-walled"
[geometry]
load_at = 112.0
length = 150.0
[discretisation]
elements = {elements}
[dynamics]
duration = {duration}
solver = "implicit"
dt = {dt}
damping = 4.0e-3
progress = false
saves = 41
boundaries = "{boundaries}"
[path]
force = [0.0, 40.0, 0.0]
points = 20
"""


#: largest step, ps: a tenth of the mode-1 period (645 ps); slow motion is resolved far better
MAX_DT = 64.0


def run(law, duration, elements, steps_per_save, kinetics="", boundaries="cells"):
    # at least ``steps_per_save`` steps between saves and dt ≤ MAX_DT; saves on step times (the
    # audit is exact there)
    per_save = max(steps_per_save, int(np.ceil(duration / 40 / MAX_DT)))
    dt = duration / 40 / per_save
    text = SCENE.format(law=law, duration=duration, elements=elements, dt=dt, boundaries=boundaries)
    scene = d.parse_scene(text + kinetics)
    start = time.perf_counter()
    result = d.solve_scene(scene)
    return result, time.perf_counter() - start


def deviation(result):
    static, path = result.static, result.path
    peak = np.max(np.abs(static.deflection))
    return (
        float(np.max(np.abs(path["deflection"] - np.asarray(static.deflection))) / peak),
        float(np.max(np.abs(path["rippled_length"] - np.asarray(static.rippled_length))) / 112.0),
    )


def boundary_error(result):
    """|s_b − s_b static| at the peak load (nm): the dynamic boundary from the cell fractions
    (dynelastica._beam.phase.boundaries; the rippled region is [0, s_b] at the clamp), the static one
    its rippled length."""
    peak = int(np.argmax(np.asarray(result.path["force"])))
    t_peak = np.linspace(0.0, result.scene.dynamic.duration, len(result.path["force"]))[peak]
    i = int(np.argmin(np.abs(np.asarray(result.trajectory.time) - t_peak)))
    cells = np.asarray(result.trajectory.outputs["phase"][i])
    s_b = boundaries(cells, result.element_length)[0]
    return abs(float(s_b) - float(np.asarray(result.static.rippled_length)[peak]))


def static_loop_area(result):
    """The static frictional loop's area (f_M − f_m) × max static rippled length, aJ."""
    return float(BENDING.max_driving_force - BENDING.min_driving_force) * float(
        np.max(result.static.rippled_length)
    )


def dissipation(result):
    return float(result.trajectory.outputs["phase_dissipated"][-1])


def audit(result):
    """Largest |KE + U + D − W − E₀| over the largest KE + U."""
    out = result.trajectory.outputs
    peak = np.max(np.asarray(out["kinetic"]) + np.asarray(out["elastic"]))
    return float(np.max(np.abs(energy_balance(out))) / peak)


def mesh(duration, eta=1.0):
    """Section 4: frictional and viscous (η) cycles at ``duration`` on 6…48 elements, with fitted orders."""
    print(f"\n## 4. Mesh refinement at {duration:.3g} ps (frictional, and viscous η = {eta:g})\n")
    print(
        "| elements | law | deflection error (of peak) | rippled length error (of ℓ) | boundary error at peak load (nm) | "
        "dissipated (aJ) | of the frictional loop area | run (s) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    mesh_rows = []
    for elements in (6, 12, 24, 48):
        for law, extra in (("frictional", ""), ("viscous", f"[kinetics]\neta = {eta}\n")):
            result, wall = run(law, duration, elements, 10, extra)
            e = deviation(result)
            static_area = static_loop_area(result)
            mesh_rows.append((elements, law, *e, dissipation(result), boundary_error(result)))
            print(
                f"| {elements} | {law} | {e[0]:.3e} | {e[1]:.3e} | {mesh_rows[-1][-1]:.3f} | "
                f"{dissipation(result):.3f} | {dissipation(result) / static_area:.4f} | {wall:.1f} |",
                flush=True,
            )
    for law in ("frictional", "viscous"):
        rows = [r for r in mesh_rows if r[1] == law]
        el = np.log([r[0] for r in rows])
        orders = [-np.polyfit(el, np.log(np.maximum([r[i] for r in rows], 1e-12)), 1)[0] for i in (2, 3, 5)]
        print(
            f"\n{law}: fitted order in 1/elements: deflection {orders[0]:.2f}, rippled length {orders[1]:.2f}, "
            f"boundary at peak load {orders[2]:.2f}"
        )

    return mesh_rows


def speed(elements=24, duration=3.2e5, repeats=3):
    """The issue's speed target: a quasi-static frictional cycle within 1 % of the static loop, warm.
    Prints the first call (compilation + run), the median warm run, steps and the errors."""
    print(f"## Speed: frictional cycle, {elements} elements, {duration:.3g} ps (implicit, fixed steps)\n")
    print(
        "| first call (s) | warm, median of 3 (s) | compile ≈ first − warm (s) | steps | rejected | "
        "µs/step | deflection error | rippled length error (of ℓ) | dissipated / loop area |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    result, first = run("frictional", duration, elements, 10)
    warm = float(np.median([run("frictional", duration, elements, 10)[1] for _ in range(repeats)]))
    steps = int(result.trajectory.steps)
    e = deviation(result)
    area = static_loop_area(result)
    print(
        f"| {first:.1f} | {warm:.1f} | {first - warm:.1f} | {steps} | 0 (fixed steps) | {1e6 * warm / steps:.0f} | "
        f"{e[0]:.3e} | {e[1]:.3e} | {dissipation(result) / area:.4f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=12)
    parser.add_argument("--quick", action="store_true", help="fewer durations")
    parser.add_argument(
        "--mesh-duration",
        type=float,
        default=None,
        help="duration of the mesh refinement (section 4; default: the longest duration)",
    )
    parser.add_argument("--only-mesh", action="store_true", help="section 4 only (no figure)")
    parser.add_argument(
        "--speed",
        action="store_true",
        help="only the speed check: the frictional cycle to 1 %% of static, first call and warm",
    )
    args = parser.parse_args()
    n = args.elements
    durations = [1e4, 4e4, 1.6e5] if args.quick else [1e4, 2e4, 4e4, 8e4, 1.6e5, 3.2e5]
    if args.speed:
        speed()
        return
    if args.only_mesh:
        mesh(args.mesh_duration or durations[-1])
        return
    static_area = None

    print(
        f"## 1. Frictional cycle against the static frictional loop ({n} elements, implicit, dt = min(T₁/10, duration/400))\n"
    )
    print(
        "| duration (ps) | steps | first call (s) | warm (s) | deflection error (of peak) | "
        "rippled length error (of ℓ) | dissipated / loop area | audit |"
    )
    print("|---|---|---|---|---|---|---|---|")
    fr_rows = []
    for duration in durations:
        result, first = run("frictional", duration, n, 10)
        _, warm = run("frictional", duration, n, 10)
        if static_area is None:
            static_area = static_loop_area(result)
        e = deviation(result)
        ratio = dissipation(result) / static_area
        fr_rows.append((duration, *e, ratio))
        print(
            f"| {duration:.3g} | {int(result.trajectory.steps)} | {first:.1f} | {warm:.1f} | {e[0]:.3e} | "
            f"{e[1]:.3e} | {ratio:.4f} | {audit(result):.1e} |",
            flush=True,
        )
    durs, defl, rip, ratio = map(np.asarray, zip(*fr_rows, strict=True))
    print(
        f"\nfitted: deflection error ∝ rate^{np.polyfit(np.log(1 / durs), np.log(defl), 1)[0]:.2f}; "
        f"static loop area {static_area:.2f} aJ\n"
    )

    slow = durations[-2]
    print(f"## 2. Viscous (no thresholds) at {slow:.3g} ps, η → 0, against the static energetic curve\n")
    print(
        "| η (aJ·ps/nm²) | deflection error (of peak) | rippled length error (of ℓ) | dissipated (aJ) | audit |"
    )
    print("|---|---|---|---|---|")
    eta_rows = []
    for eta in (10.0, 1.0, 0.1, 0.01):
        result, _ = run("viscous", slow, n, 10, f"[kinetics]\neta = {eta}\n")
        e = deviation(result)
        eta_rows.append((eta, *e, dissipation(result)))
        print(
            f"| {eta:g} | {e[0]:.3e} | {e[1]:.3e} | {dissipation(result):.3f} | {audit(result):.1e} |",
            flush=True,
        )
    print()

    eta = 1.0
    print(f"## 3. Viscous η = {eta:g}: boundary dissipation per cycle against loading rate\n")
    print("| duration (ps) | loading rate (nN/ps) | dissipated (aJ) | of the frictional loop area |")
    print("|---|---|---|---|")
    rate_rows = []
    for duration in [2e3, 5e3] + durations:
        result, _ = run("viscous", duration, n, 10, f"[kinetics]\neta = {eta}\n")
        rate_rows.append((80.0 / duration, dissipation(result)))
        print(
            f"| {duration:.3g} | {80.0 / duration:.3g} | {dissipation(result):.3f} | "
            f"{dissipation(result) / static_area:.3f} |",
            flush=True,
        )

    mesh_rows = mesh(args.mesh_duration or durations[-1])

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(17, 4), layout="constrained")
    ax = axes[0]
    ax.loglog(80.0 / durs, defl, "o-", label="deflection / peak")
    ax.loglog(80.0 / durs, rip, "s--", label="rippled length / ℓ")
    ax.set(
        xlabel="loading rate (nN/ps)",
        ylabel="deviation from the static frictional loop",
        title="frictional: rate → 0",
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    etas, edefl, erip, ediss = map(np.asarray, zip(*eta_rows, strict=True))
    ax.loglog(etas, edefl, "o-", label="deflection / peak")
    ax.loglog(etas, np.maximum(erip, 1e-6), "s--", label="rippled length / ℓ")
    ax.set(
        xlabel="η (aJ·ps/nm²)",
        ylabel="deviation from the static energetic curve",
        title=f"viscous at {slow:.3g} ps: η → 0",
    )
    ax.legend(fontsize=8)
    ax = axes[2]
    rates, diss = map(np.asarray, zip(*rate_rows, strict=True))
    ax.semilogx(rates, diss, "o-", label=f"viscous η = {eta:g}")
    ax.axhline(static_area, color="0.4", ls=":", label="static frictional loop area")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set(
        xlabel="loading rate (nN/ps)",
        ylabel="boundary dissipation per cycle (aJ)",
        title="dissipation: energetic → frictional",
    )
    ax.legend(fontsize=8)
    ax = axes[3]
    for law, marker in (("frictional", "o"), ("viscous", "s")):
        rows = [r for r in mesh_rows if r[1] == law]
        el = np.asarray([r[0] for r in rows], dtype=float)
        ax.loglog(el, [r[2] for r in rows], marker + "-", label=f"{law}: deflection / peak")
        ax.loglog(el, [r[3] for r in rows], marker + "--", label=f"{law}: rippled length / ℓ")
        ax.loglog(el, [r[5] / 112.0 for r in rows], marker + ":", label=f"{law}: boundary at peak / ℓ")
    ax.set(
        xlabel="elements",
        ylabel="deviation from the static solution",
        title=f"mesh refinement at {args.mesh_duration or durations[-1]:.3g} ps",
    )
    ax.legend(fontsize=7)
    for a in axes:
        a.grid(alpha=0.3, which="both")
    out = ROOT / "docs" / "figures" / "kinetics_rate_limit.png"
    fig.savefig(out, dpi=130)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - start:.0f} s")
