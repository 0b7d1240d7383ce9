"""Issue 13 baseline: how the cell representation of the phases converges with the mesh.

Today a phase boundary of the dynamic beam is known only to a Gauss cell (docs/dynamics.md §1), so
every result past rippling carries an O(h) error. This script measures it on the default scene's
tube (20-walled, 200 nm cantilever, energetic law), against the finest mesh:

(a) the rippling onset amplitude, ``dr.rippling_amplitude(system)``: the linear mode-1 tip amplitude
    at which the most bent Gauss point reaches M₀; beside it ``at="nodes"``, where the mode's own
    curvature field (its maximum, at the clamp node) does: the onset of a sharp boundary;
(b) the energetic ring-down B_eff/B = (ω/ω₁)² at 25 and 39 nm tip amplitude
    (``dr.ring_down_curve``, Verlet at its default step, ``periods`` mode-1 periods), with the wall
    time of each run (compilation excluded: each mesh is run twice and the second run is timed).

It prints one table (elements, values, errors against the finest mesh, wall time) and the fitted mesh
order of each error. The sharp-interface representation of issue 13 is to be added as a second set
of rows of the same table, measured in the same run.

Usage: python analysis/bench_phase_boundaries.py [--elements 4 8 16 32] [--periods 4]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dynelastica as d
import dynelastica.resonance as dr

AMPLITUDES = (25.0, 39.0)  # nm: past the onset (~18.6 nm), the two rows


def measure(elements: int, periods: float) -> dict:
    tube = d.Tube.from_preset("20-walled")
    system = d.dynamic_beam(tube, "energetic", 200.0, elements)
    onset = dr.rippling_amplitude(system)
    node_onset = dr.rippling_amplitude(system, at="nodes")
    dr.ring_down_curve(system, AMPLITUDES, periods=periods)  # compiles
    start = time.perf_counter()
    curve = dr.ring_down_curve(system, AMPLITUDES, periods=periods)
    wall = time.perf_counter() - start
    return {
        "elements": elements,
        "onset": onset,
        "node onset": node_onset,
        "stiffness": np.asarray(curve.frequency_ratio) ** 2,
        "wall": wall,
    }


def order(elements: np.ndarray, errors: np.ndarray) -> float:
    """Slope of log |error| against log h over the meshes with a nonzero error."""
    keep = errors > 0
    if keep.sum() < 2:
        return float("nan")
    return float(-np.polyfit(np.log(elements[keep]), np.log(errors[keep]), 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32])
    parser.add_argument("--periods", type=float, default=4.0)
    args = parser.parse_args()
    rows = []
    for n in args.elements:
        rows.append(measure(n, args.periods))
        row = rows[-1]
        print(
            f"  measured {n} elements: onset {row['onset']:.5f} nm, B_eff/B {row['stiffness']}, {row['wall']:.2f} s",
            flush=True,
        )
    finest = rows[-1]
    print(
        f"cell representation (today), 20-walled, L = 200 nm, energetic, Verlet at the default step, "
        f"{args.periods:g} periods; errors against {finest['elements']} elements"
    )
    header = f"{'elements':>8} {'onset nm':>9} {'error':>8} {'node onset':>11} {'error':>8}"
    for a in AMPLITUDES:
        header += f" {f'B_eff/B {a:g}':>12} {'error':>8}"
    print(header + f" {'wall s':>7} {'ratio':>6}")
    errors = {"onset": [], "node onset": [], **{a: [] for a in AMPLITUDES}}
    for row in rows:
        e_onset = abs(row["onset"] / finest["onset"] - 1)
        errors["onset"].append(e_onset)
        e_node = abs(row["node onset"] / finest["node onset"] - 1)
        errors["node onset"].append(e_node)
        line = (
            f"{row['elements']:8d} {row['onset']:9.4f} {e_onset:8.1e} {row['node onset']:11.6f} {e_node:8.1e}"
        )
        for i, a in enumerate(AMPLITUDES):
            e = abs(row["stiffness"][i] - finest["stiffness"][i])
            errors[a].append(e)
            line += f" {row['stiffness'][i]:12.5f} {e:8.1e}"
        print(line + f" {row['wall']:7.2f} {row['wall'] / rows[0]['wall']:6.2f}")
    n = np.asarray(args.elements[:-1], dtype=float)
    fitted = {k: order(n, np.asarray(v[:-1])) for k, v in errors.items()}
    print(
        "fitted mesh order (excluding the finest): " + ", ".join(f"{k}: {v:.2f}" for k, v in fitted.items())
    )


if __name__ == "__main__":
    main()
