"""Issue 13: the first library version of the sharp boundary (``boundaries = "sharp"``) against the cells.

The energetic law's boundary held by splitting the element that holds it, its internal variables z
unknowns of the implicit solver's Newton iteration (dynelastica/_beam/sharp.py,
dynelastica/_dynamics/implicit_sharp.py). Printed, each part measured in this run:

1. Cost per implicit step, cells against sharp, same mesh: the default tube (20-walled, 200 nm
   cantilever), mode 1 from rest at 25 nm, T₁/100, ``--steps`` steps, the end state only saved
   (analysis/bench_implicit.py's timing: median of its repeats, second call), with the Newton
   iterations per step.
2. The slow ramp of issue 13 (runs/slow_ramp_energetic.toml at ``--ramp-elements``, implicit): each
   representation's run status, the largest deviation of the load-point deflection from the static
   path over the path points the run reached, the deflection and rippled length at 22 / 25 nN
   against the static ones, the energy booked at the boundary's moves on and off nodes (sharp), and
   the wall time.
3. The mode-1 ring-down at 25 nm (T₁/``--per-period``, 2 periods): the energy the sharp
   boundary's moves booked, as a fraction of U₀, and how many times it entered and left an element.

Usage: python analysis/bench_sharp.py [--elements 4 8 16] [--steps 200] [--ramp-elements 12]
       [--per-period 400]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_implicit import _timed

import dynelastica as d
from dynelastica._dynamics.implicit import ImplicitMidpoint
from dynelastica._dynamics.initial import mode_state, transverse_modes

TUBE = d.Tube.from_preset("20-walled")


def _period(system) -> float:
    return 2 * np.pi / float(transverse_modes(system.beam)[0][0])


def cost(elements, steps: int) -> None:
    print(
        f"1. cost per implicit step, mode 1 from rest at 25 nm, T1/100, {steps} steps (µs/step, Newton its/step)"
    )
    print(f"{'el':>3} {'cells µs':>9} {'its':>5} {'sharp µs':>9} {'its':>5} {'ratio':>6}")
    for n in elements:
        row = []
        for boundaries in ("cells", "sharp"):
            system = d.dynamic_beam(TUBE, "energetic", 200.0, n, boundaries=boundaries)
            y0 = d.initial_state(system, mode_state(system.beam, 1, 25.0))
            try:
                row.append(_timed(system, ImplicitMidpoint(), y0, _period(system) / 100, steps))
            except AssertionError as failed:  # _timed asserts that the run succeeded
                row.append((float("nan"), float("nan")))
                print(f"{n:3d} {boundaries}: {str(failed)[:90]}")
        (c, ci), (s, si) = row
        print(f"{n:3d} {c:9.1f} {ci:5.2f} {s:9.1f} {si:5.2f} {s / c:6.2f}", flush=True)


def ramp(elements: int) -> None:
    text = open("runs/slow_ramp_energetic.toml").read().replace("elements = 48", f"elements = {elements}")
    print(f"2. slow ramp (runs/slow_ramp_energetic.toml), {elements} elements, implicit")
    print(
        f"{'boundaries':>10} {'status':>9} {'reached nN':>10} {'max dev':>8} {'dev 22':>8} {'dev 25':>8} "
        f"{'ℓ err 22 nm':>11} {'ℓ err 25 nm':>11} {'remap aJ':>9} {'wall s':>7}"
    )
    for boundaries in ("cells", "sharp"):
        scene = d.parse_scene(
            text.replace(
                "duration = 1.0e6",
                f'duration = 1.0e6\nboundaries = "{boundaries}"\nsolver = "implicit"\nprogress = false',
            )
        )
        start = time.perf_counter()
        result = d.solve_scene(scene)
        wall = time.perf_counter() - start
        static = np.asarray(result.static.deflection)
        rippled_static = np.asarray(result.static.rippled_length)
        force, deflection = np.asarray(result.path["force"]), np.asarray(result.path["deflection"])
        m = deflection.size
        dev = deflection / static[:m] - 1
        loaded = force > 1.0  # the first points carry no load: relative errors of ~0
        row = [boundaries, result.status.value, f"{force[-1]:.1f}", f"{np.max(np.abs(dev[loaded])):.2e}"]
        for f_target in (22.0, 25.0):
            i = int(np.argmin(np.abs(force - f_target)))
            row.append(f"{dev[i]:+.2e}" if abs(force[i] - f_target) < 0.5 else "—")
        for f_target in (22.0, 25.0):
            i = int(np.argmin(np.abs(force - f_target)))
            ok = abs(force[i] - f_target) < 0.5
            row.append(f"{result.path['rippled_length'][i] - rippled_static[i]:+.3f}" if ok else "—")
        outputs = result.trajectory.outputs
        remap = float(np.asarray(outputs["phase_dissipated"])[-1]) if boundaries == "sharp" else float("nan")
        print(
            f"{row[0]:>10} {row[1]:>9} {row[2]:>10} {row[3]:>8} {row[4]:>8} {row[5]:>8} {row[6]:>11} {row[7]:>11} "
            f"{remap:9.2e} {wall:7.1f}",
            flush=True,
        )
        if result.message:
            print(f"           {result.message[:160]}")


def ring_down(elements, per_period: int) -> None:
    print(
        f"3. sharp ring-down, mode 1 at 25 nm, T1/{per_period}, 2 periods: energy booked at the boundary's moves"
    )
    print(f"{'el':>3} {'status':>9} {'booked/U0':>10} {'entries':>8} {'audit':>9}")
    for n in elements:
        system = d.dynamic_beam(TUBE, "energetic", 200.0, n, boundaries="sharp")
        period = _period(system)
        y0 = d.initial_state(system, mode_state(system.beam, 1, 25.0))
        run = d.simulate(
            system,
            y0,
            2 * period,
            saves=2 * per_period + 1,
            solver=ImplicitMidpoint(),
            dt=period / per_period,
            progress=False,
        )
        out = {k: np.asarray(v) for k, v in run.outputs.items()}
        inside = out["boundary"] % system.beam.mesh.element_length > 0
        entries = int(np.sum(inside[1:] & ~inside[:-1]))
        print(
            f"{n:3d} {run.status.value:>9} {out['phase_dissipated'][-1] / out['elastic'][0]:10.2e} {entries:8d} "
            f"{run.relative_imbalance:9.1e}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--ramp-elements", type=int, default=12)
    parser.add_argument("--per-period", type=int, default=400)
    args = parser.parse_args()
    cost(args.elements, args.steps)
    ramp(args.ramp_elements)
    ring_down(args.elements[:2], args.per_period)


if __name__ == "__main__":
    main()
