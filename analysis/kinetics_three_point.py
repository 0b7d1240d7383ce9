"""Kinetic laws in the dynamic beam: the three-point cycle under each law (issue [3/4]).

Three-point bending of the 20-walled tube, supports at ±112 nm, tube 320 nm, central deflection
0 → 20 → 0 nm, 12 elements on the half model, implicit solver, structural damping γ = 4e-3 1/ps
(the scenes runs/kinetics_three_point_cycle_*.toml). For each law (energetic, frictional, viscous
η = 1 with no thresholds, viscoplastic = viscous η = 1 with frictional thresholds):

1. at the loop duration (8e4 ps): force–deflection loop against the static solution of the same
   path (``result.static``, the rate → 0 limit of the law), the rippled length against time, the
   boundary dissipation of the cycle and the energy audit;
2. over durations: the boundary dissipation per cycle (whole tube: twice the half model's) of the viscous law (between the energetic 0
   and the frictional loop) and of the frictional law, against the static frictional loop area
   (f_M − f_m) × max rippled length.

Prints markdown tables, writes docs/figures/kinetics_three_point.png and
analysis/results/kinetics_three_point.json.

Usage: python analysis/kinetics_three_point.py [--elements 12] [--quick]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

import dynelastica as d
from analysis.kinetics_study import audit

ROOT = pathlib.Path(__file__).resolve().parent.parent
TUBE = d.Tube.from_preset("20-walled")
BENDING = d.PhaseTransformingBending.from_tube(TUBE)
HALF_SPAN = 112.0  # nm, ℓ
PEAK = 20.0  # nm, central deflection

SCENE = """
mode = "dynamic"
problem = "three-point"
law = "{law}"
[tube]
preset = "20-walled"
[geometry]
load_at = 112.0
length = 320.0
[discretisation]
elements = {elements}
[dynamics]
duration = {duration}
solver = "implicit"
dt = {dt}
damping = 4.0e-3
progress = false
saves = 161
[path]
deflection = [0.0, 20.0, 0.0]
points = 20
"""

#: largest step, ps: about T₁/43 (the supported half model has T₁ ≈ 136 ps). Not T₁/10 as for the
#: cantilever study: at 12.5 ps the energetic force error is 3.4 % (1.0 % here) and the slow viscous
#: dissipation 1.8 × its value here, from the snaps of cells across the plateau (step check, table 3)
MAX_DT = 3.125

VISCOUS = '[kinetics]\neta = 1.0\nthresholds = "none"\n'
VISCOPLASTIC = '[kinetics]\neta = 1.0\nthresholds = "frictional"\n'
#: (label, law, [kinetics] table)
LAWS = (
    ("energetic", "energetic", ""),
    ("frictional", "frictional", ""),
    ("viscous", "viscous", VISCOUS),
    ("viscoplastic", "viscous", VISCOPLASTIC),
)


def run(law, duration, elements, kinetics="", max_dt=MAX_DT):
    # saves on step times (every 1/160 of the duration), dt ≤ max_dt
    per_save = max(1, int(np.ceil(duration / 160 / max_dt)))
    dt = duration / 160 / per_save
    text = SCENE.format(law=law, duration=duration, elements=elements, dt=dt) + kinetics
    scene = d.parse_scene(text)
    start = time.perf_counter()
    result = d.solve_scene(scene)
    if result.status != "complete":
        raise RuntimeError(f"{law} at {duration} ps: {result.status}")
    return result, time.perf_counter() - start


def errors(result):
    """Largest deviation from the static solution along the path: force of the static peak force,
    rippled length of ℓ."""
    static, path = result.static, result.path
    force = np.asarray(static.force)
    return (
        float(np.max(np.abs(path["force"] - force)) / np.max(np.abs(force))),
        float(np.max(np.abs(path["rippled_length"] - np.asarray(static.rippled_length))) / HALF_SPAN),
    )


def dissipation(result):
    """Boundary dissipation of the cycle in the WHOLE tube, aJ. The energies of a dynamic three-point
    scene (/energy/*, ``outputs["phase_dissipated"]``) are those of the half model (its external work
    is half the central force times the deflection), while /phase/rippled_length is the whole tube's:
    the half model's boundary dissipation is doubled here (checked: 2 × phase_dissipated of the slow
    frictional cycle is the static loop area ∮F dδ to 1.3 %)."""
    out = result.trajectory.outputs
    return 2.0 * float(out["phase_dissipated"][-1]) if "phase_dissipated" in out else 0.0


def loop_area(deflection, force):
    """∮F dδ along the path, aJ: every dissipation of the cycle (boundaries and structural damping)."""
    return float(np.trapezoid(np.asarray(force), np.asarray(deflection)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=12)
    parser.add_argument("--quick", action="store_true", help="fewer durations")
    args = parser.parse_args()
    n = args.elements
    loop_duration = 8.0e4
    durations = [5e3, 2e4, 8e4] if args.quick else [2e3, 5e3, 1e4, 2e4, 4e4, 8e4]
    rate = 2 * PEAK / np.asarray(durations)  # nm/ps, mean central deflection rate
    record = {
        "elements": n,
        "half_span_nm": HALF_SPAN,
        "peak_deflection_nm": PEAK,
        "loop_duration_ps": loop_duration,
        "damping_per_ps": 4.0e-3,
        "loops": {},
    }

    print(
        f"## 1. Cycle 0 → {PEAK:g} → 0 nm at {loop_duration:.3g} ps under each law ({n} elements, implicit)\n"
    )
    print(
        "| law | static reference | dt (ps) | steps | first call (s) | warm (s) | force error (of peak) | "
        "rippled length error (of ℓ) | boundary dissipation (aJ) | ∮F dδ dynamic (aJ) | ∮F dδ static (aJ) | audit |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    loops = {}
    static_area = None
    for label, law, extra in LAWS:
        result, first = run(law, loop_duration, n, extra)
        _, warm = run(law, loop_duration, n, extra)
        e = errors(result)
        if label == "frictional":
            static_area = float(BENDING.max_driving_force - BENDING.min_driving_force) * float(
                np.max(result.static.rippled_length)
            )
        reference = {
            "energetic": "energetic",
            "frictional": "frictional",
            "viscous": "energetic (rate → 0)",
            "viscoplastic": "frictional (rate → 0)",
        }[label]
        out = result.trajectory.outputs
        loops[label] = {
            "reference": reference,
            "dt_ps": result.dt,
            "steps": int(result.trajectory.steps),
            "first_call_s": first,
            "warm_s": warm,
            "force_error": e[0],
            "rippled_length_error": e[1],
            "dissipated_aJ": dissipation(result),
            "loop_area_aJ": loop_area(result.path["deflection"], result.path["force"]),
            "static_loop_area_aJ": loop_area(result.static.deflection, result.static.force),
            "audit": audit(result),
            "path": {k: np.asarray(v).tolist() for k, v in result.path.items()},
            "static": {
                "deflection": np.asarray(result.static.deflection).tolist(),
                "force": np.asarray(result.static.force).tolist(),
                "rippled_length": np.asarray(result.static.rippled_length).tolist(),
            },
            "time": np.asarray(result.trajectory.time).tolist(),
            "rippled_length": np.asarray(out["rippled_length"]).tolist(),
        }
        print(
            f"| {label} | {reference} | {result.dt:.3g} | {int(result.trajectory.steps)} | {first:.1f} | "
            f"{warm:.1f} | {e[0]:.3e} | {e[1]:.3e} | {dissipation(result):.3f} | "
            f"{loops[label]['loop_area_aJ']:.2f} | {loops[label]['static_loop_area_aJ']:.2f} | {audit(result):.1e} |",
            flush=True,
        )
    record["loops"] = loops
    record["static_loop_area_aJ"] = static_area
    print(f"\nstatic frictional loop area (f_M − f_m) × max rippled length = {static_area:.2f} aJ\n")

    print("## 2. Boundary dissipation per cycle against loading rate\n")
    print(
        "| duration (ps) | deflection rate (nm/ps) | viscous η = 1 (aJ) | of the loop area | "
        "frictional (aJ) | of the loop area | viscous warm (s) |"
    )
    print("|---|---|---|---|---|---|---|")
    rows = []
    for duration, r in zip(durations, rate, strict=True):
        viscous, wall = run("viscous", duration, n, VISCOUS)
        frictional, _ = run("frictional", duration, n)
        dv, df = dissipation(viscous), dissipation(frictional)
        rows.append(
            {
                "duration_ps": duration,
                "rate_nm_per_ps": float(r),
                "viscous_aJ": dv,
                "frictional_aJ": df,
                "viscous_warm_s": wall,
                "viscous_errors": errors(viscous),
                "frictional_errors": errors(frictional),
            }
        )
        print(
            f"| {duration:.3g} | {r:.3g} | {dv:.3f} | {dv / static_area:.3f} | {df:.3f} | "
            f"{df / static_area:.3f} | {wall:.1f} |",
            flush=True,
        )
    record["rate_sweep"] = rows

    print(f"\n## 3. Step check at {loop_duration:.3g} ps\n")
    print(
        "| law | dt (ps) | force error (of peak) | rippled length error (of ℓ) | boundary dissipation (aJ) | "
        "∮F dδ (aJ) |"
    )
    print("|---|---|---|---|---|---|")
    steps = []
    for label, law, extra in (LAWS[0], LAWS[2]):  # frictional: 1.72 % at T₁/40, 1.76 % at 13.5 ps (1.6e5 ps)
        for max_dt in (12.5, MAX_DT / 2):  # MAX_DT itself: table 1
            result, _ = run(law, loop_duration, n, extra, max_dt)
            e = errors(result)
            area = loop_area(result.path["deflection"], result.path["force"])
            steps.append(
                {
                    "law": label,
                    "dt_ps": result.dt,
                    "force_error": e[0],
                    "rippled_length_error": e[1],
                    "dissipated_aJ": dissipation(result),
                    "loop_area_aJ": area,
                }
            )
            print(
                f"| {label} | {result.dt:.4g} | {e[0]:.3e} | {e[1]:.3e} | {dissipation(result):.3f} | "
                f"{area:.2f} |",
                flush=True,
            )
    record["step_check"] = steps
    out = ROOT / "analysis" / "results" / "kinetics_three_point.json"
    out.write_text(json.dumps(record, indent=1) + "\n")
    print(f"\nwrote {out}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), layout="constrained")
    colours = {"energetic": "C0", "frictional": "C3", "viscous": "C2", "viscoplastic": "C1"}
    ax = axes[0]
    for label, loop in loops.items():
        ax.plot(
            loop["path"]["deflection"],
            loop["path"]["force"],
            "-",
            color=colours[label],
            lw=2.2 if label == "viscoplastic" else 1.4,
            alpha=0.6 if label == "viscoplastic" else 1.0,
            label=f"{label} (dynamic)",
        )
    for label in ("energetic", "frictional"):
        s = loops[label]["static"]
        ax.plot(
            s["deflection"],
            s["force"],
            ":",
            color="k" if label == "frictional" else "0.5",
            label=f"{label} (static)",
        )
    ax.set(
        xlabel="central deflection (nm)",
        ylabel="central force (nN)",
        title=f"force–deflection, {loop_duration:.3g} ps cycle",
    )
    ax.legend(fontsize=7)
    ax = axes[1]
    for label, loop in loops.items():
        ax.plot(
            np.asarray(loop["time"]) / 1e3,
            loop["rippled_length"],
            "-",
            color=colours[label],
            lw=2.2 if label == "viscoplastic" else 1.4,
            alpha=0.6 if label == "viscoplastic" else 1.0,
            label=label,
        )
    for label in ("energetic", "frictional"):
        s, t = loops[label]["static"], np.asarray(loops[label]["path"]["time"]) / 1e3
        ax.plot(
            t,
            s["rippled_length"],
            ":",
            color="k" if label == "frictional" else "0.5",
            label=f"{label} (static)",
        )
    ax.set(xlabel="time (ns)", ylabel="rippled length, whole tube (nm)", title="rippled length against time")
    ax.legend(fontsize=7)
    ax = axes[2]
    ax.semilogx(rate, [r["viscous_aJ"] for r in rows], "o-", color=colours["viscous"], label="viscous η = 1")
    ax.semilogx(
        rate,
        [r["frictional_aJ"] for r in rows],
        "s--",
        color=colours["frictional"],
        label="frictional (dynamic)",
    )
    ax.axhline(static_area, color="k", ls=":", label="static frictional loop area")
    ax.axhline(0.0, color=colours["energetic"], lw=1.0, label="energetic (0)")
    ax.set(
        xlabel="mean central deflection rate (nm/ps)",
        ylabel="boundary dissipation per cycle, whole tube (aJ)",
        title="dissipation: energetic → frictional",
    )
    ax.legend(fontsize=7)
    for a in axes:
        a.grid(alpha=0.3, which="both")
    fig_path = ROOT / "docs" / "figures" / "kinetics_three_point.png"
    fig.savefig(fig_path, dpi=130)
    print(f"wrote {fig_path}")


if __name__ == "__main__":
    start = time.perf_counter()
    main()
    print(f"total {time.perf_counter() - start:.0f} s")
