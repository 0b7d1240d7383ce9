"""Work–precision of the dynamic solvers, against PyElastica in the same run (issue [2/4]).

Problem (docs/benchmarks.md): the linear (harmonic) 20-walled cantilever, B = 1.4e6 aJ·nm,
ρA = 360.57 zg/nm, EA = 1.088e5 nN, L = 1000 nm, released from its first mode with a 0.1 nm tip
amplitude, five periods. The error is the mode-1 angular frequency measured from the tip time series
(zero crossings) against Euler–Bernoulli, |ω/ω_EB − 1|, so it contains the spatial, temporal and
measurement errors together. Run time: warm (after a compiling call), median of ``--repeats``; steps
and µs/step. Solvers: velocity Verlet at half (default) and 0.9 of its stability limit, the implicit
midpoint / discrete gradient (``ImplicitMidpoint``, default settings, as in the quasi-static scenes) at
fixed steps per period, diffrax's adaptive Dopri8 and Tsit5; the same problem for PyElastica
(PositionVerlet at 0.9 of its stability-limited step, one timed run each, numba warmed up) in the same run.

Comparison at equal error: PyElastica's errors (≥ 1e-2, first order in h) are larger than all of ours,
so for each PyElastica run the ratio is taken against the fastest dynelastica run whose error is at most
PyElastica's (no interpolation: that run is more accurate, so the ratio is a lower bound).

``--figure PATH`` writes the work–precision plot (default docs/figures/work_precision.png; ``--figure ''``
skips it). ``--steps-cost``: µs/step of Verlet and the implicit solver against N, with fitted exponents.

Usage: python analysis/bench_dynamics.py [--repeats 2] [--no-pyelastica] [--steps-cost] [--figure PATH]
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import time

import diffrax
import jax
import numpy as np

import dynelastica as d
from dynelastica import (
    Beam,
    ImplicitMidpoint,
    MechanicalSystem,
    initial_state,
    mode_state,
    simulate,
    stable_step,
)
from dynelastica.resonance import zero_crossing_frequency

TUBE = d.Tube.from_preset("20-walled")
B, RHO_A, EA = (float(TUBE.bending_stiffness), float(TUBE.mass_per_length), float(TUBE.axial_stiffness))
LENGTH, AMPLITUDE, PERIODS = 1000.0, 0.1, 5.0
OMEGA_EB = 1.8751041**2 * np.sqrt(B / (RHO_A * LENGTH**4))
FIGURE = pathlib.Path(__file__).resolve().parents[1] / "docs" / "figures" / "work_precision.png"
ADAPTIVE = {"dopri8": diffrax.Dopri8, "tsit5": diffrax.Tsit5}


def ours(
    elements: int,
    solver: str,
    repeats: int,
    steps_per_period: float | None = None,
    rtol: float = 1e-8,
    fraction: float = 0.5,
):
    """One work–precision point. ``solver``: "verlet" (``fraction`` of the stability limit, or
    ``steps_per_period``), "implicit" (``steps_per_period``) or a key of ``ADAPTIVE`` (``rtol``)."""
    beam = Beam.from_tube(TUBE, d.HarmonicBending.from_tube(TUBE), LENGTH, elements)
    system = MechanicalSystem(beam)
    y0 = initial_state(system, mode_state(beam, 1, AMPLITUDE))
    period = 2 * np.pi / OMEGA_EB
    duration = PERIODS * period
    kwargs = dict(saves=int(PERIODS * 64) + 1, progress=False)
    if solver == "verlet":
        kwargs["dt"] = (
            stable_step(system, fraction) if steps_per_period is None else period / steps_per_period
        )
    elif solver == "implicit":
        # saves on step times (between steps diffrax saves a linear interpolation)
        steps = int(round(PERIODS * steps_per_period))
        kwargs.update(
            solver=ImplicitMidpoint(),
            dt=duration / steps,
            save_times=np.linspace(0.0, duration, steps + 1)[:: max(1, steps // 320)],
        )
        kwargs.pop("saves")
    else:
        kwargs.update(
            solver=ADAPTIVE[solver](),
            stepsize_controller=diffrax.PIDController(rtol=rtol, atol=rtol * AMPLITUDE * 1e-2),
            dt=1.0,
        )
    times = []
    for k in range(repeats + 1):
        start = time.perf_counter()
        traj = simulate(system, y0, duration, **kwargs)
        jax.block_until_ready(traj.outputs)
        if k:
            times.append(time.perf_counter() - start)
    omega = zero_crossing_frequency(np.asarray(traj.time), np.asarray(traj.outputs["tip_displacement"][:, 1]))
    assert traj.result == diffrax.RESULTS.successful, (solver, elements, traj.result)
    steps = int(traj.steps)
    wall = statistics.median(times)
    return dict(wall=wall, steps=steps, error=abs(omega / OMEGA_EB - 1), us_per_step=1e6 * wall / steps)


def pyelastica(elements: int):
    from analysis._pyelastica_peer import run_pyelastica_cantilever

    r = run_pyelastica_cantilever(elements, PERIODS, B, RHO_A, EA, LENGTH, AMPLITUDE)
    return dict(
        wall=r["wall_time_s"],
        steps=r["steps"],
        error=r["frequency_error"],
        us_per_step=1e6 * r["wall_time_s"] / r["steps"],
    )


def row(name, r):
    return f"| {name} | {r['steps']} | {r['wall']:.3f} | {r['us_per_step']:.2f} | {r['error']:.2e} |"


def work_precision_figure(results: dict, peers: dict, path: pathlib.Path) -> None:
    """Log–log run time against frequency error, one line per solver (points sorted by error)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families: dict[str, list] = {}
    for name, r in results.items():
        families.setdefault(name.split(" N=")[0], []).append(r)
    if peers:
        families["PyElastica PositionVerlet"] = list(peers.values())
    fig, ax = plt.subplots(figsize=(6.4, 4.8), layout="constrained")
    for (family, runs), marker in zip(families.items(), "osv^Dx*", strict=False):
        runs = sorted(runs, key=lambda r: r["error"])
        ax.loglog([r["error"] for r in runs], [r["wall"] for r in runs], marker=marker, label=family)
    ax.set_xlabel("mode-1 frequency error |ω/ω_EB − 1|")
    ax.set_ylabel("warm run time, five periods (s)")
    ax.set_title("linear 20-walled cantilever, L = 1000 nm, free vibration", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"\nwrote {path}")


def steps_cost(repeats: int) -> None:
    """µs/step against N: Verlet at its default step (10000 steps, 4000 beyond N = 64) and the implicit
    solver at 100 steps per period (200 steps), each timed warm; exponents fitted in log–log."""
    print("\n| elements | Verlet µs/step (median) | implicit µs/step (median) |")
    print("|---|---|---|")
    ns, costs = [], {"verlet": [], "implicit": []}
    period = 2 * np.pi / OMEGA_EB
    for n in (8, 16, 32, 64, 128, 256):
        beam = Beam.from_tube(TUBE, d.HarmonicBending.from_tube(TUBE), LENGTH, n)
        system = MechanicalSystem(beam)
        y0 = initial_state(system, mode_state(beam, 1, AMPLITUDE))
        runs = {
            "verlet": (None, stable_step(system), 10000 if n <= 64 else 4000),
            "implicit": (ImplicitMidpoint(), period / 100, 200),
        }
        for name, (solver, dt, steps) in runs.items():
            samples = []
            for k in range(repeats + 1):
                start = time.perf_counter()
                traj = simulate(system, y0, steps * dt, solver=solver, dt=dt, saves=11, progress=False)
                jax.block_until_ready(traj.outputs)
                if k:
                    samples.append((time.perf_counter() - start) / steps * 1e6)
            assert traj.result == diffrax.RESULTS.successful, (name, n, traj.result)
            costs[name].append(statistics.median(samples))
        ns.append(n)
        print(f"| {n} | {costs['verlet'][-1]:.2f} | {costs['implicit'][-1]:.1f} |", flush=True)
    logn = np.log(ns)
    for name, c in costs.items():
        whole = np.polyfit(logn, np.log(c), 1)[0]
        tail = np.polyfit(logn[-3:], np.log(c[-3:]), 1)[0]
        head = np.polyfit(logn[:4], np.log(c[:4]), 1)[0]
        print(
            f"{name}: fitted cost ∝ N^{whole:.2f} over N = {ns[0]}…{ns[-1]} "
            f"(N^{head:.2f} over {ns[0]}…{ns[3]}, N^{tail:.2f} over {ns[-3]}…{ns[-1]})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--no-pyelastica", action="store_true")
    parser.add_argument("--steps-cost", action="store_true", help="also time µs/step against N")
    parser.add_argument("--figure", default=str(FIGURE), help="work–precision PNG ('' to skip)")
    args = parser.parse_args()
    print(f"jax {jax.__version__}, CPU, float64; five periods of mode 1, tip amplitude {AMPLITUDE} nm\n")
    print("| run | steps | warm time (s) | µs/step | frequency error |")
    print("|---|---|---|---|---|")
    results = {}
    for n in (1, 2, 4, 8, 16):
        results[f"Verlet, default dt N={n}"] = r = ours(n, "verlet", args.repeats)
        print(row(f"dynelastica Verlet, {n} el., default dt (½ limit)", r), flush=True)
    for n in (1, 2, 4):
        results[f"Verlet, 0.9 limit N={n}"] = r = ours(n, "verlet", args.repeats, fraction=0.9)
        print(row(f"dynelastica Verlet, {n} el., 0.9 × limit", r), flush=True)
    for n, spp in ((1, 25), (2, 50), (4, 100), (4, 400), (8, 400), (8, 1600)):
        results[f"implicit midpoint N={n} {spp}"] = r = ours(
            n, "implicit", args.repeats, steps_per_period=spp
        )
        print(row(f"dynelastica ImplicitMidpoint, {n} el., {spp} steps/period", r), flush=True)
    # tolerances: atol = rtol × 1e-3 nm applies to the axial DOFs too, whose small fast oscillation an
    # adaptive explicit solver then resolves: Dopri8 at rtol 1e-8 took ~0.008 ps steps (Verlet: 3 ps)
    for solver, n, rtol in (("dopri8", 2, 1e-5), ("dopri8", 4, 1e-5), ("tsit5", 2, 1e-4)):
        results[f"{solver} N={n} {rtol:g}"] = r = ours(n, solver, args.repeats, rtol=rtol)
        print(row(f"dynelastica {solver.capitalize()} rtol {rtol:g}, {n} el.", r), flush=True)
    peers = {}
    if not args.no_pyelastica:
        for n in (19, 39, 79):
            peers[n] = r = pyelastica(n)
            print(row(f"PyElastica, {n} el., PositionVerlet", r), flush=True)
        print(
            "\n| PyElastica run | its error | its time (s) | fastest dynelastica run at least as accurate "
            "| time ratio |"
        )
        print("|---|---|---|---|---|")
        for n, peer in peers.items():
            ok = [(name, r) for name, r in results.items() if r["error"] <= peer["error"]]
            name, best = min(ok, key=lambda item: item[1]["wall"])
            print(
                f"| {n} el. | {peer['error']:.2e} | {peer['wall']:.2f} | {name} ({best['error']:.1e}, "
                f"{best['wall']:.3f} s) | {peer['wall'] / best['wall']:.0f}× |"
            )
        errors = np.array([p["error"] for p in peers.values()])
        walls = np.array([p["wall"] for p in peers.values()])
        slope, intercept = np.polyfit(np.log(errors), np.log(walls), 1)
        print(f"\nPyElastica: time ∝ error^{slope:.2f} (fit over its three runs)")
    if args.figure:
        work_precision_figure(results, peers, pathlib.Path(args.figure))
    if args.steps_cost:
        steps_cost(args.repeats)


if __name__ == "__main__":
    main()
