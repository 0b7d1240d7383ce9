"""Command line: ``dynelastica run [SCENE.toml] [-o OUT.h5]`` and ``dynelastica plot OUT.h5``.

Everything here is a few lines over the Python API (``load_scene``, ``solve_scene``, ``save``,
``analysis.figures.plot_results``).
"""

from __future__ import annotations

import argparse
import importlib.resources
import pathlib
import sys
import time

DEFAULT_SCENE = "default.toml"


def _default_scene_text() -> str:
    return importlib.resources.files("dynelastica").joinpath("_data", DEFAULT_SCENE).read_text()


def _summary(result) -> list[str]:
    import numpy as np

    from ._dynamics.scene import DynamicResult
    from ._io import energy_balance
    from ._resonance.scene import ResonanceResult
    from ._run import StudyResult

    scene = result.scene
    lines = [
        f"problem {scene.problem}, law {scene.law}, mode {scene.mode}"
        + (f", tube {scene.tube.name}" if scene.tube else "")
    ]
    if isinstance(result, ResonanceResult):
        lines.append(
            f"linear frequency {result.linear_angular_frequency * 1e6 / (2 * np.pi):.4f} MHz "
            f"(Euler–Bernoulli {result.euler_bernoulli * 1e6 / (2 * np.pi):.4f} MHz)"
            + (f"; method {result.method}" if result.method else "")
            + f"; {result.wall_time:.1f} s"
        )
        if np.isfinite(result.rippling_amplitude):
            lines.append(
                f"rippling starts at a tip amplitude of {result.rippling_amplitude:.2f} nm (first mode)"
            )
        if result.amplitude.size:
            harmonic = result.harmonic
            head = f"{'amplitude nm':>12} {'frequency MHz':>14} {'B_eff/B':>9}"
            head += f" {'harmonic MHz':>13}" if harmonic is not None else ""
            head += f" {'damping ζ':>10}" if result.damping_ratio is not None else ""
            lines.append(head + "  method")
            for k, (a, w) in enumerate(zip(result.amplitude, result.angular_frequency, strict=False)):
                row = f"{a:12.3f} {w * 1e6 / (2 * np.pi):14.4f} {result.stiffness_ratio[k]:9.5f}"
                if harmonic is not None:
                    row += f" {harmonic.angular_frequency[k] * 1e6 / (2 * np.pi):13.4f}"
                if result.damping_ratio is not None:
                    row += f" {result.damping_ratio[k]:10.3e}"
                lines.append(row + f"  {result.point_method[k]}")
        if result.bias is not None:
            lines.append(f"{'bias nN/nm':>11} {'tip nm':>9} {'frequency MHz':>14}")
            for b, y, w in zip(
                result.bias, result.bias_deflection, result.bias_angular_frequency, strict=False
            ):
                lines.append(f"{b:11.4g} {y:9.3f} {w * 1e6 / (2 * np.pi):14.4f}")
        if result.sweep is not None:
            from ._resonance.sweep import peak

            (wu, au), (wd, ad) = peak(result.sweep)
            lines.append(
                f"sweep peaks: up {wu * 1e6 / (2 * np.pi):.4f} MHz at {au:.3f} nm, "
                f"down {wd * 1e6 / (2 * np.pi):.4f} MHz at {ad:.3f} nm"
            )
        return lines
    if isinstance(result, DynamicResult):
        traj = result.trajectory
        out = traj.outputs
        lines.append(
            f"{int(traj.steps)} steps of {result.dt:.4g} ps ({result.solver}) to t = "
            f"{float(traj.final_time):.6g} ps in {result.wall_time:.2f} s"
        )
        energy = np.asarray(out["kinetic"]) + np.asarray(out["elastic"])
        if energy.size:
            imbalance = np.max(np.abs(energy_balance(out))) / max(np.max(np.abs(energy)), 1e-300)
            lines.append(f"energy audit: max |KE + U + D - W - E0| / max(KE + U) = {imbalance:.3e}")
        if result.modal_angular_frequency is not None:
            freqs = ", ".join(f"{w:.6g}" for w in result.modal_angular_frequency)
            mhz = ", ".join(f"{w / (2 * np.pi) * 1e6:.4g}" for w in result.modal_angular_frequency)
            lines.append(f"modal angular frequencies (rad/ps): {freqs}  [= {mhz} MHz]")
        if result.path is not None and result.static is not None and len(result.path["force"]):
            p, st = result.path, result.static
            n = len(p["force"])
            peak = max(float(np.max(np.abs(np.asarray(st.deflection[:n])))), 1e-300)
            dev = np.max(np.abs(p["deflection"] - np.asarray(st.deflection[:n]))) / peak
            lines.append(
                f"path: largest deviation of the deflection from the static solution: {dev:.3e} of its peak"
            )
        return lines
    if isinstance(result, StudyResult):
        lines.append(f"{'tube':>10} {'half-span nm':>12} {'nucleation δ/ℓ':>15} {'F/F_harm at end':>16}")
        for e in result.entries:
            lines.append(
                f"{e.tube.name:>10} {e.half_span:12.1f} {e.nucleation_deflection / e.half_span:15.4f} "
                f"{e.force_ratio[-1]:16.4f}"
            )
        return lines
    sol = result.solution
    if len(sol.force):
        if scene.problem == "uniform-moment":
            k = int(np.argmax(np.abs(np.asarray(sol.extras["moment"]))))
            lines.append(
                f"largest moment {float(sol.extras['moment'][k]):.6g} aJ at mean curvature "
                f"{float(sol.extras['curvature'][k]):.6g} 1/nm"
            )
        else:
            k = int(np.argmax(np.abs(np.asarray(sol.force))))
            lines.append(
                f"largest force {float(sol.force[k]):.6g} nN at deflection {float(sol.deflection[k]):.6g} nm"
            )
        lines.append(f"largest rippled length {float(np.max(sol.rippled_length)):.6g} nm")
    return lines


def _run(args) -> int:
    from . import load_scene, parse_scene, save, solve_scene

    if args.scene is None:
        scene = parse_scene(_default_scene_text(), source=f"default scene ({DEFAULT_SCENE})")
        stem = "default"
    else:
        scene = load_scene(args.scene)
        stem = pathlib.Path(args.scene).stem
    out = pathlib.Path(args.output) if args.output else pathlib.Path("out") / f"{stem}.h5"
    start = time.perf_counter()
    result = solve_scene(scene)
    elapsed = time.perf_counter() - start
    save(result, out)
    for line in _summary(result):
        print(line)
    print(f"solved in {elapsed:.2f} s (including compilation)")
    print(f"wrote {out}")
    if scene.figures and not args.no_plot:
        from analysis.figures import plot_results

        for png in plot_results(out):
            print(f"wrote {png}")
    if result.status != "complete":
        print(f"error: {result.status} (the points before it are saved)", file=sys.stderr)
        return 1
    return 0


def _plot(args) -> int:
    from analysis.figures import plot_results

    for png in plot_results(args.results, args.output_dir):
        print(f"wrote {png}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dynelastica", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="solve a scene file and write HDF5 (and figures)")
    run.add_argument("scene", nargs="?", help="scene TOML file (default: the built-in default scene)")
    run.add_argument("-o", "--output", help="results file (default: out/<scene>.h5)")
    run.add_argument("--no-plot", action="store_true", help="do not write figures")
    plot = sub.add_parser("plot", help="write the figures of a results file as PNG")
    plot.add_argument("results", help="results HDF5 file")
    plot.add_argument("-d", "--output-dir", help="folder for the PNGs (default: beside the file)")
    args = parser.parse_args(argv)
    from ._errors import DynelasticaError

    try:
        return _run(args) if args.command == "run" else _plot(args)
    except DynelasticaError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
