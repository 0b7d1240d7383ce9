"""Issue 13: the first library version of the sharp boundary (``boundaries = "sharp"``) against the cells.

The energetic law's boundary held by splitting the element that holds it, its internal variables z
unknowns of the implicit solver's Newton iteration (dynelastica/_beam/sharp.py,
dynelastica/_dynamics/implicit_sharp.py). Printed, each part measured in this run:

1. Cost per implicit step, cells against sharp, same mesh: the default tube (20-walled, 200 nm
   cantilever), mode 1 from rest at 25 nm, T₁/100, ``--steps`` steps, the end state only saved
   (analysis/bench_implicit.py's compiled run; after a warm-up the two runs alternate, medians),
   with the Newton iterations per step.
2. The slow ramp of issue 13 (runs/slow_ramp_energetic.toml at each of ``--ramp-elements``,
   implicit): each representation's run status, the largest deviation of the load-point deflection
   from the static path over the path points the run reached (and over those above 5 nN: the ramp's
   start rings in the harmonic range with either representation), the deflection's deviation and
   the rippled length's error (nm) at 22 / 25 nN, the energy the sharp boundary booked, the wall time.
3. The mode-1 ring-down at 25 nm (implicit, T₁/``--per-period``, 3.2 periods), cells and sharp:
   B_eff/B = (ω/ω₁)² from the zero crossings of the tip and of the linear mode-1 coordinate
   φ₁ᵀM(q − q_rest)/(φ₁ᵀMφ₁) (the higher modes drop out of it), the energy the sharp boundary's moves booked
   (a fraction of U₀), its nucleations (saves where the rippled length rises past 1e-3 h), and the
   energy audit.
4. The frictional cantilever cycle of analysis/kinetics_study.py (its scene and steps, on the first
   of ``--ramp-elements``, at each of ``--friction-durations``), cells and sharp: the largest
   deviation from the static frictional loop (deflection of its peak, rippled length of ℓ), the
   boundary dissipation over the static loop area, the energy audit and the wall time.
5. The same cycle (the last of ``--friction-durations``) with the viscoplastic law (viscous over
   frictional thresholds) against the frictional law: the cells on each of
   ``--viscoplastic-elements``, the sharp boundary on the first; each run's deviation and D/area,
   and how far the two laws' runs are apart.
6. runs/kinetics_three_point_cycle_frictional.toml (three-point half model, 12 elements), cells and
   sharp: deviation from the static loop, the whole tube's dissipation over the static loop area.

Usage: python analysis/bench_sharp.py [--elements 4 8 16] [--steps 200] [--ramp-elements 12 24]
       [--per-period 400] [--ring-elements 4 8 16 32] [--rtol 1e-10] [--parts cost ramp ring friction viscoplastic three-point]
       [--friction-durations 8e4 3.2e5 1.28e6] [--viscoplastic-elements 12 24 48]
"""

from __future__ import annotations

import argparse
import functools
import itertools
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np
from bench_implicit import _alternating, _compiled_run, _per_step

import dynelastica as d
import dynelastica.resonance as dr
from dynelastica import ImplicitMidpoint, mode_state, transverse_modes

TUBE = d.Tube.from_preset("20-walled")


def _period(system) -> float:
    return 2 * np.pi / float(transverse_modes(system.beam)[0][0])


def cost(elements, steps: int, repeats: int = 9) -> None:
    print(
        f"1. cost per implicit step, mode 1 from rest at 25 nm, T1/100, {steps} steps (µs/step, Newton its/step;"
        f" the two runs alternate, {repeats} times each: medians)"
    )
    print(f"{'el':>3} {'cells µs':>9} {'its':>5} {'sharp µs':>9} {'its':>5} {'ratio':>6}")
    for n in elements:
        runs = []
        for boundaries in ("cells", "sharp"):
            system = d.dynamic_beam(TUBE, "energetic", 200.0, n, boundaries=boundaries)
            y0 = d.initial_state(system, mode_state(system.beam, 1, 25.0))
            dt = _period(system) / 100
            run = _compiled_run(system, ImplicitMidpoint(), y0, dt, steps)
            runs.append((run, y0, dt, jax.block_until_ready(run(y0, dt))))  # compile + warm-up
        # alternating: the shared machine's speed drifts (measured: 1.5x within an hour)
        times = _alternating([functools.partial(run, y0, dt) for run, y0, dt, _ in runs], repeats)
        try:
            (c, ci), (s, si) = (
                _per_step(ImplicitMidpoint(), r[3], t) for r, t in zip(runs, times, strict=True)
            )
        except AssertionError as failed:  # _per_step asserts that the run succeeded
            print(f"{n:3d}: {str(failed)[:90]}")
            continue
        print(f"{n:3d} {c:9.1f} {ci:5.2f} {s:9.1f} {si:5.2f} {s / c:6.2f}", flush=True)


def ramp(meshes, slowdowns=(1,), representations=("cells", "sharp")) -> None:
    text = open("runs/slow_ramp_energetic.toml").read()
    print(
        "2. slow ramp (runs/slow_ramp_energetic.toml, its duration × slow), implicit; dev = load-point "
        "deflection / static − 1"
    )
    print(
        f"{'el':>3} {'slow':>4} {'boundaries':>10} {'status':>9} {'reached':>7} {'max dev':>8} {'at nN':>6} "
        f"{'max F>5':>8} {'at nN':>6} {'dev 22':>9} {'dev 25':>9} {'ℓ err 22':>8} {'ℓ err 25':>8} {'booked aJ':>9} "
        f"{'wall s':>6}"
    )
    for elements, slow, boundaries in itertools.product(meshes, slowdowns, representations):
        scene = d.parse_scene(
            text.replace("elements = 48", f"elements = {elements}").replace(
                "duration = 1.0e6",
                f'duration = {1.0e6 * slow:.6g}\nboundaries = "{boundaries}"\nsolver = "implicit"\n'
                "progress = false",
            )
        )
        start = time.perf_counter()
        result = d.solve_scene(scene)
        wall = time.perf_counter() - start
        static = np.asarray(result.static.deflection)
        rippled_static = np.asarray(result.static.rippled_length)
        force, deflection = np.asarray(result.path["force"]), np.asarray(result.path["deflection"])
        rippled = np.asarray(result.path["rippled_length"])
        m = deflection.size
        loaded = force > 1.0  # the first points carry no load (0/0)
        dev = np.where(loaded, deflection / np.where(loaded, static[:m], 1.0) - 1, 0.0)
        i_all = int(np.argmax(np.abs(dev)))
        i_5 = int(np.argmax(np.abs(np.where(force > 5.0, dev, 0.0))))
        cells = []
        for values in (dev, rippled - rippled_static[:m]):
            for f_target in (22.0, 25.0):
                i = int(np.argmin(np.abs(force - f_target)))
                cells.append(values[i] if abs(force[i] - f_target) < 0.5 else np.nan)
        outputs = result.trajectory.outputs
        booked = float(np.asarray(outputs["phase_dissipated"])[-1]) if boundaries == "sharp" else np.nan
        print(
            f"{elements:3d} {slow:4g} {boundaries:>10} {result.status.value:>9} {force[-1]:7.1f} {abs(dev[i_all]):8.2e} "
            f"{force[i_all]:6.1f} {abs(dev[i_5]):8.2e} {force[i_5]:6.1f} {cells[0]:+9.2e} {cells[1]:+9.2e} "
            f"{cells[2]:+8.3f} {cells[3]:+8.3f} {booked:9.2e} {wall:6.1f}",
            flush=True,
        )
        if result.message:
            print(f"    {result.message[:160]}")


def friction(durations, elements=12, representations=("cells", "sharp")) -> None:
    """The frictional cantilever cycle of analysis/kinetics_study.py (its scene and steps) with each
    representation: deviation from the static frictional loop, dissipation against its area."""
    from kinetics_study import audit, deviation, dissipation, static_loop_area
    from kinetics_study import run as cycle

    print(
        f"4. frictional cycle 0 → 40 → 0 nN (analysis/kinetics_study.py's scene), {elements} elements, implicit:"
        " largest deviation from the static loop (deflection of its peak, rippled length of ℓ = 112 nm),"
        " dissipation / static loop area (f_M − f_m) × max static rippled length, energy audit"
    )
    print(
        f"{'duration':>9} {'boundaries':>10} {'status':>9} {'defl err':>9} {'ℓ err':>9} {'D/area':>7} {'audit':>8} {'wall s':>6}"
    )
    for duration, boundaries in itertools.product(durations, representations):
        result, wall = cycle("frictional", duration, elements, 10, boundaries=boundaries)
        if result.status.value != "complete":
            print(f"{duration:9.3g} {boundaries:>10} {result.status.value:>9} {result.message[:120]}")
            continue
        area = static_loop_area(result)
        e = deviation(result)
        print(
            f"{duration:9.3g} {boundaries:>10} {result.status.value:>9} {e[0]:9.3e} {e[1]:9.3e} "
            f"{dissipation(result) / area:7.4f} {audit(result):8.1e} {wall:6.1f}",
            flush=True,
        )


VISCOPLASTIC = '\n[kinetics]\neta = {eta}\nthresholds = "frictional"\n'


def viscoplastic(duration, meshes, eta=1.0) -> None:
    """The cycle of :func:`friction` with the viscous law over frictional thresholds (viscoplastic),
    against the frictional law, on each representation: the cells on each of ``meshes``, the sharp
    boundary on the first (where it moves as the frictional law, system.py ``sharp_kinetics``)."""
    from kinetics_study import deviation, dissipation, static_loop_area
    from kinetics_study import run as cycle

    print(
        f"5. viscoplastic (viscous η = {eta:g} aJ·ps/nm² over frictional thresholds) against frictional, the cycle of"
        f" part 4 over {duration:.3g} ps: each law's deviation from the static loop and D/area, and the"
        " largest difference of the two laws' runs (deflection of the static peak, rippled length of ℓ,"
        " boundary dissipation of the static loop area)"
    )
    print(
        f"{'boundaries':>10} {'elements':>8} {'law':>12} {'defl err':>9} {'ℓ err':>9} {'D/area':>7}"
        f" {'Δ defl':>9} {'Δ ℓ':>9} {'Δ D':>9} {'wall s':>6}"
    )
    runs = [("cells", n) for n in meshes] + [("sharp", meshes[0])]
    for boundaries, n in runs:
        pair = {}
        for law, kinetics in (("frictional", ""), ("viscous", VISCOPLASTIC.format(eta=eta))):
            result, wall = cycle(law, duration, n, 10, kinetics=kinetics, boundaries=boundaries)
            if result.status.value != "complete":
                print(f"{boundaries:>10} {n:8d} {law:>12} {result.status.value} {result.message[:120]}")
                break
            pair[law] = result, wall
        if len(pair) < 2:
            continue
        (a, _), (b, _) = pair["frictional"], pair["viscous"]
        peak, area = float(np.max(np.abs(a.static.deflection))), static_loop_area(a)
        apart = (
            float(np.max(np.abs(np.asarray(a.path["deflection"]) - np.asarray(b.path["deflection"])))) / peak,
            float(np.max(np.abs(np.asarray(a.path["rippled_length"]) - np.asarray(b.path["rippled_length"]))))
            / 112.0,
            abs(dissipation(a) - dissipation(b)) / area,
        )
        for law, (result, wall) in pair.items():
            e = deviation(result)
            diff = " ".join(f"{x:9.2e}" for x in apart) if law == "viscous" else " " * 29
            name = "viscoplastic" if law == "viscous" else law
            print(
                f"{boundaries:>10} {n:8d} {name:>12} {e[0]:9.3e} {e[1]:9.3e} "
                f"{dissipation(result) / area:7.4f} {diff} {wall:6.1f}",
                flush=True,
            )


def three_point(representations=("cells", "sharp")) -> None:
    """runs/kinetics_three_point_cycle_frictional.toml (the half model, 12 elements; its rippled
    region grows from the symmetry plane at s = 0) with each representation: deviation from the
    static loop, the whole tube's boundary dissipation against the static loop area."""
    from kinetics_study import audit

    bending = d.PhaseTransformingBending.from_tube(TUBE)
    path = pathlib.Path(__file__).resolve().parent.parent / "runs/kinetics_three_point_cycle_frictional.toml"
    text = path.read_text()
    print(
        "6. three-point frictional cycle 0 → 20 → 0 nm over 8e4 ps (runs/kinetics_three_point_cycle_frictional.toml,"
        " 12 elements on the half model, Δt = 3.125 ps): largest deviation from the static loop (central force"
        " of its peak, rippled length of the whole tube of ℓ = 112 nm), boundary dissipation of the whole tube"
        " (twice the half model's) / static loop area (f_M − f_m) × max rippled length, energy audit, wall time"
        " (the first run of each structure, compilation included)"
    )
    print(
        f"{'boundaries':>10} {'status':>9} {'force err':>9} {'ℓ err':>9} {'D/area':>7} {'audit':>8} {'wall s':>6}"
    )
    for boundaries in representations:
        scene = d.parse_scene(
            text.replace('solver = "implicit"', f'solver = "implicit"\nboundaries = "{boundaries}"')
        )
        start = time.perf_counter()
        result = d.solve_scene(scene)
        wall = time.perf_counter() - start
        if result.status.value != "complete":
            print(f"{boundaries:>10} {result.status.value:>9} {result.message[:120]}")
            continue
        static, p = result.static, result.path
        force = float(np.max(np.abs(np.asarray(p["force"]) - np.asarray(static.force)))) / float(
            np.max(np.abs(np.asarray(static.force)))
        )
        rippled = (
            float(np.max(np.abs(np.asarray(p["rippled_length"]) - np.asarray(static.rippled_length)))) / 112.0
        )
        area = float(bending.max_driving_force - bending.min_driving_force) * float(
            np.max(static.rippled_length)
        )
        booked = 2.0 * float(np.asarray(result.trajectory.outputs["phase_dissipated"])[-1])
        print(
            f"{boundaries:>10} {result.status.value:>9} {force:9.3e} {rippled:9.3e} {booked / area:7.4f}"
            f" {audit(result):8.1e} {wall:6.1f}",
            flush=True,
        )


def _mode_1(system):
    """``outputs`` for ``d.simulate``: the linear mode-1 coordinate a₁ = φ₁ᵀM(q − q_rest)/(φ₁ᵀMφ₁),
    in nm of tip deflection (the higher modes, mass-orthogonal to φ₁, drop out to first order)."""
    beam = system.beam
    phi = np.asarray(transverse_modes(beam)[1][:, 0])
    mass = np.asarray(beam.mass_matrix())
    rest = beam.rest()
    tip = float(beam.tip(rest + phi)[1] - beam.tip(rest)[1])  # φ₁'s transverse tip deflection
    weights = jnp.asarray(mass @ phi * (tip / (phi @ mass @ phi)))
    return lambda system, t, y: {"mode_1": weights @ (y.q - rest)}


def _stiffness_ratio(time, signal, period) -> float:
    """B_eff/B = (ω/ω₁)² from the zero crossings of ``signal`` (NaN where it holds < 2 periods)."""
    try:
        omega = dr.zero_crossing_frequency(np.asarray(time), signal)
    except d.DynelasticaError:  # a failed run may hold fewer than two periods
        return float("nan")
    return float((omega * period / (2 * np.pi)) ** 2)


def ring_down(elements, per_period: int, periods: float = 3.2, rtol: float = ImplicitMidpoint.rtol) -> None:
    print(
        f"3. ring-down, mode 1 at 25 nm, implicit T1/{per_period} (Newton rtol {rtol:g}), {periods:g} periods:"
        " B_eff/B = (ω/ω1)² from the zero crossings of the tip and (mode-1) of the linear mode-1"
        " coordinate, and for the sharp one the energy its moves booked and its nucleations"
    )
    print(
        f"{'el':>3} {'cells B/B':>10} {'mode-1':>9} {'sharp':>9} {'B_eff/B':>10} {'mode-1':>9} {'booked/U0':>10}"
        f" {'nucl.':>6} {'audit':>9}"
    )
    for n in elements:
        row = []
        for boundaries in ("cells", "sharp"):
            system = d.dynamic_beam(TUBE, "energetic", 200.0, n, boundaries=boundaries)
            period = _period(system)
            y0 = d.initial_state(system, mode_state(system.beam, 1, 25.0))
            run = d.simulate(
                system,
                y0,
                periods * period,
                saves=int(periods * per_period) + 1,
                solver=ImplicitMidpoint(rtol=rtol),
                dt=period / per_period,
                progress=False,
                outputs=_mode_1(system),
            )
            out = {k: np.asarray(v) for k, v in run.outputs.items()}
            tip = _stiffness_ratio(run.time, out["tip_displacement"][:, 1], period)
            row.append((run, out, tip, _stiffness_ratio(run.time, out["mode_1"], period)))
        (_, _, cells, cells_1), (run, out, sharp, sharp_1) = row
        rippled = out["rippled_length"] > 1e-3 * system.beam.mesh.element_length
        nucleations = int(np.sum(rippled[1:] & ~rippled[:-1]))
        booked = out["phase_dissipated"][-1] / out["elastic"][0]
        print(
            f"{n:3d} {cells:10.7f} {cells_1:9.6f} {run.status.value:>9} {sharp:10.7f} {sharp_1:9.6f}"
            f" {booked:10.2e} {nucleations:6d} {run.relative_imbalance:9.1e}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--ramp-elements", type=int, nargs="+", default=[12, 24])
    parser.add_argument("--ramp-slowdowns", type=float, nargs="+", default=[1.0])
    parser.add_argument("--per-period", type=int, default=400)
    parser.add_argument("--ring-elements", type=int, nargs="+", help="default: the first two of --elements")
    parser.add_argument(
        "--rtol", type=float, default=ImplicitMidpoint.rtol, help="the ring-down's Newton rtol"
    )
    parser.add_argument(
        "--parts",
        nargs="+",
        choices=("cost", "ramp", "ring", "friction", "viscoplastic", "three-point"),
        default=["cost", "ramp", "ring"],
    )
    parser.add_argument(
        "--friction-durations", type=float, nargs="+", default=[8e4, 3.2e5, 1.28e6], help="ps"
    )
    parser.add_argument(
        "--viscoplastic-elements", type=int, nargs="+", default=[12, 24, 48], help="the cells' meshes"
    )
    args = parser.parse_args()
    if "cost" in args.parts:
        cost(args.elements, args.steps)
    if "ramp" in args.parts:
        ramp(args.ramp_elements, args.ramp_slowdowns)
    if "ring" in args.parts:
        ring_down(args.ring_elements or args.elements[:2], args.per_period, rtol=args.rtol)
    if "friction" in args.parts:
        friction(args.friction_durations, args.ramp_elements[0])
    if "viscoplastic" in args.parts:
        viscoplastic(args.friction_durations[-1], args.viscoplastic_elements)
    if "three-point" in args.parts:
        three_point()


if __name__ == "__main__":
    main()
