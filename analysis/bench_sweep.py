"""Driven frequency sweeps: peak-frequency error against sweep rate, solver cost, energetic softening.

Run: ``.venv/bin/python analysis/bench_sweep.py [--quick] [--only harmonic|solvers|energetic]``.

The case: the 20-walled cantilever, L = 200 nm, 4 elements, structural damping γ = 2ζω_1 with
ζ = 1e-2 (Q = 50), a uniform transverse force F sin φ(t) swept up and down by
:func:`dynelastica._resonance.sweep.driven_sweep` (linear steady state at the start frequency).
Sweep rates are given as ε = |dω/dt| / (ζω_1)²: the frequency sweeps one half-bandwidth ζω_1 in
1/(ε ζω_1), i.e. in ε⁻¹ ring-up times.

Tables (markdown, for docs/benchmarks.md "Driven sweeps"):
1. harmonic law, F = 1e-4 nN/nm (peak ≈ 0.7 nm, geometric nonlinearity ~1e-5), range ω_1(1 ± 3 %)
   (± 6 % above ε = 2, where the lagging peak would otherwise fall at the end of the range):
   per ε the up, down and mean peak-frequency errors against the damped resonance ω_1√(1−2ζ²), the
   peak amplitudes against the exact linear steady-state peak of the same discrete beam (its frequency
   response (K − ω²M + iωγM)⁻¹f on a fine grid) and against δ_st·Q, run time (warm) and steps.
2. solvers at ε = 1: Verlet at its default step against ImplicitMidpoint at 50/100/200/400 steps per
   period, peak errors and run time (warm).
3. energetic (relaxed) law, range ω_1(0.55 … 1.04): at ε = 2, drives below and above the one whose
   linear resonant tip amplitude puts M_0 at the root (and the harmonic law for the linear sweep lag);
   at F = 6e-3 nN/nm, ε = 4, 2, 1 and a cross-check with ImplicitMidpoint: up/down peaks, their
   separation, the jump (largest per-cycle drop of the down sweep) and the largest up/down gap.
4. the energetic case of tests/test_sweep.py on 4/6/8 elements, and at ε = 2 with two Verlet and two
   implicit steps: how well the peaks and the drop of the down sweep are determined.
Times are wall-clock seconds on whatever machine runs it (this project's: 2 shared cores), after a
first, compiling run of the same structure.
"""

from __future__ import annotations

# ruff: noqa: I001  (dynelastica first: it enables float64)
import dynelastica  # noqa: F401  (float64)

import argparse
import time

import jax
import numpy as np

from dynelastica import HarmonicBending, PhaseTransformingBending, Tube
from dynelastica import Beam
from dynelastica import mode_state
from dynelastica import transverse_modes
from dynelastica import DistributedForce
from dynelastica import initial_state
from dynelastica import stable_step
from dynelastica import MechanicalSystem
from dynelastica import Constant
from dynelastica.resonance import driven_sweep
from dynelastica.resonance import peak

TUBE = Tube.from_preset("20-walled")
LENGTH, ELEMENTS, ZETA = 200.0, 4, 1e-2
HARMONIC_FORCE = 1e-4  # nN/nm


def system_for(law: str):
    bending = (
        HarmonicBending.from_tube(TUBE) if law == "harmonic" else PhaseTransformingBending.from_tube(TUBE)
    )
    beam = Beam.from_tube(TUBE, bending, LENGTH, ELEMENTS, relaxed=law != "harmonic")
    omega = float(transverse_modes(beam, count=1)[0][0])
    system = MechanicalSystem(beam, (), 2 * ZETA * omega)
    return system, initial_state(system), omega


def linear_peak(system: MechanicalSystem, force: float, omega1: float) -> tuple[float, float]:
    """(ω, tip amplitude nm) of the largest steady-state response of the linearised beam."""
    beam = system.beam
    k = np.asarray(jax.jit(jax.hessian(beam.elastic_energy))(beam.rest()))
    m = np.asarray(beam.mass_matrix())
    f = force * np.asarray(
        DistributedForce((0.0, 1.0), Constant(1.0)).generalised_force(beam, 0.0, beam.rest())
    )
    tip = int(np.flatnonzero(np.asarray(beam.free) == 4 * beam.mesh.elements + 1)[0])
    gamma = float(system.damping)

    def amplitude(w):
        return abs(np.linalg.solve(k - w**2 * m + 1j * w * gamma * m, f)[tip])

    grid = np.linspace(0.97 * omega1, 1.03 * omega1, 2001)
    values = np.array([amplitude(w) for w in grid])
    j = int(np.argmax(values))
    fine = np.linspace(grid[j - 1], grid[j + 1], 2001)
    values = np.array([amplitude(w) for w in fine])
    j = int(np.argmax(values))
    return float(fine[j]), float(values[j])


def run(system, y0, omega1, force, span, epsilon, **kw):
    return driven_sweep(
        system,
        y0,
        force_amplitude=force,
        frequency_range=(omega1 * span[0], omega1 * span[1]),
        sweep_rate=epsilon * (ZETA * omega1) ** 2,
        progress=False,
        **kw,
    )


def harmonic_table(epsilons) -> None:
    system, y0, w1 = system_for("harmonic")
    wd = w1 * np.sqrt(1 - 2 * ZETA**2)
    w_lin, a_lin = linear_peak(system, HARMONIC_FORCE, w1)
    static = HARMONIC_FORCE * LENGTH**4 / (8 * float(system.beam.bending.branch_moment(1.0)))
    q = 1 / (2 * ZETA)
    print(
        f"ω_1 = {w1:.6e} rad/ps, ζ = {ZETA}, ω_1√(1−2ζ²) = {wd:.6e}; exact linear steady-state peak: "
        f"ω = {w_lin:.6e} ({w_lin / wd - 1:+.1e} of ω_1√(1−2ζ²)), A = {a_lin:.5f} nm "
        f"= {a_lin / (static * q):.4f} δ_st·Q (δ_st = {static:.5f} nm, Q = {q:.0f})\n"
    )
    run(system, y0, w1, HARMONIC_FORCE, (0.97, 1.03), epsilons[0])  # compile
    print(
        "| ε | range (of ω_1) | sweep rate (rad/ps²) | periods per sweep | up error | down error | mean error "
        "| A_up / A_ss | A_down / A_ss | A_up / (δ_st Q) | warm (s) | steps |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for eps in epsilons:
        half = 0.03 if eps <= 2 else 0.06  # the range must hold the lagging peak (+2.7 % at ε = 4)
        start = time.perf_counter()
        sw = run(system, y0, w1, HARMONIC_FORCE, (1 - half, 1 + half), eps)
        wall = time.perf_counter() - start
        (fu, au), (fd, ad) = peak(sw)
        periods = sw.duration * w1 / (2 * np.pi)
        print(
            f"| {eps:g} | 1 ± {half:.2f} | {sw.sweep_rate:.3e} | {periods:.0f} | {fu / wd - 1:+.2e} | {fd / wd - 1:+.2e} "
            f"| {(fu + fd) / 2 / wd - 1:+.1e} | {au / a_lin:.4f} | {ad / a_lin:.4f} "
            f"| {au / (static * q):.4f} | {wall:.1f} | {sw.steps} |"
        )
    print()


def solver_table(epsilon=1.0, steps=(50, 100, 200, 400)) -> None:
    system, y0, w1 = system_for("harmonic")
    wd = w1 * np.sqrt(1 - 2 * ZETA**2)
    rows = [
        ("verlet", {"dt": stable_step(system, 0.5)}, "0.5 of the stability limit"),
        ("verlet", {}, "0.8 of the stability limit (default)"),
    ]
    for n in steps:
        rows.append(("implicit", {"dt": 2 * np.pi / (1.03 * w1) / n}, f"{n} per period"))
    print(f"Solvers at ε = {epsilon:g}, range ω_1(1 ± 3 %):\n")
    print("| solver | step | dt (ps) | up error | down error | mean error | A_up (nm) | warm (s) | steps |")
    print("|---|---|---|---|---|---|---|---|---|")
    compiled = set()
    for name, kw, label in rows:
        if name not in compiled:
            run(system, y0, w1, HARMONIC_FORCE, (0.97, 1.03), 8.0, solver=name, **kw)
            compiled.add(name)
        start = time.perf_counter()
        sw = run(system, y0, w1, HARMONIC_FORCE, (0.97, 1.03), epsilon, solver=name, **kw)
        wall = time.perf_counter() - start
        (fu, au), (fd, ad) = peak(sw)
        print(
            f"| {name} | {label} | {sw.dt:.4g} | {fu / wd - 1:+.2e} | {fd / wd - 1:+.2e} "
            f"| {(fu + fd) / 2 / wd - 1:+.1e} | {au:.5f} | {wall:.1f} | {sw.steps} |"
        )
    print()


def _energetic_row(label, sw, omega1, wall) -> str:
    (fu, au), (fd, ad) = peak(sw)
    drop = float(np.max(-np.diff(sw.cycle_amplitude_down)))
    gap = float(np.max(np.abs(sw.amplitude_down - sw.amplitude_up)))
    return (
        f"| {label} | {fu / omega1:.4f} | {au:.2f} | {fd / omega1:.4f} | {ad:.2f} | {(fu - fd) / omega1:.4f} "
        f"| {drop:.2f} | {gap:.2f} | {wall:.1f} | {sw.status} |"
    )


ENERGETIC_HEADER = (
    "| F (nN/nm) | up peak ω/ω_1 | up peak (nm) | down peak ω/ω_1 | down peak (nm) | up − down (of ω_1) "
    "| largest drop, down sweep (nm/cycle) | largest up/down gap (nm) | warm (s) | status |\n"
    "|---|---|---|---|---|---|---|---|---|---|"
)


def energetic_table(
    forces, epsilons=(4.0, 2.0, 1.0), span=(0.55, 1.04), rate_force=6e-3, implicit_steps=100
) -> None:
    system, y0, w1 = system_for("energetic")
    harmonic, y0h, _ = system_for("harmonic")
    bending = system.beam.bending
    m0, b = float(bending.maxwell_moment), float(bending.branch_moment(1.0))
    # root curvature per nm of tip deflection in mode 1 (first Gauss point of the root element)
    kappa = float(system.beam.strains(mode_state(system.beam, 1, 1.0))[1][0, 0])
    tip_m0 = m0 / (b * abs(kappa))
    static = LENGTH**4 / (8 * b)  # tip per nN/nm, harmonic
    print(
        f"Energetic (relaxed) law, ω_1 = {w1:.6e} rad/ps, M_0 = {m0:.0f} aJ: the root moment reaches M_0 at "
        f"a mode-1 tip amplitude of {tip_m0:.1f} nm, the linear steady-state peak (1.013 δ_st Q) at "
        f"F = {tip_m0 / (1.0134 * static / (2 * ZETA)):.2e} nN/nm. Range ω_1({span[0]} … {span[1]}).\n"
    )
    eps = epsilons[len(epsilons) // 2]
    run(system, y0, w1, forces[0], span, eps)  # compile
    run(harmonic, y0h, w1, HARMONIC_FORCE, span, eps)
    print(f"Against the drive, ε = {eps:g}:\n")
    print(ENERGETIC_HEADER)
    start = time.perf_counter()
    sw = run(harmonic, y0h, w1, HARMONIC_FORCE, span, eps)
    print(
        _energetic_row(
            f"harmonic law, {HARMONIC_FORCE:.0e} (linear reference)", sw, w1, time.perf_counter() - start
        )
    )
    for force in forces:
        start = time.perf_counter()
        sw = run(system, y0, w1, force, span, eps)
        print(_energetic_row(f"{force:.1e}", sw, w1, time.perf_counter() - start))
    print(
        f"\nAgainst the sweep rate, F = {rate_force:.0e} nN/nm (last row: ImplicitMidpoint, "
        f"{implicit_steps} steps per period of ω_1·{span[1]}, at ε = {eps:g}):\n"
    )
    print(ENERGETIC_HEADER.replace("| F (nN/nm) |", "| ε |"))
    for e in epsilons:
        start = time.perf_counter()
        sw = run(system, y0, w1, rate_force, span, e)
        print(_energetic_row(f"{e:g}", sw, w1, time.perf_counter() - start))
    if implicit_steps:
        dt = 2 * np.pi / (span[1] * w1) / implicit_steps
        run(system, y0, w1, rate_force, span, 64.0, solver="implicit", dt=dt)  # compile
        start = time.perf_counter()
        sw = run(system, y0, w1, rate_force, span, eps, solver="implicit", dt=dt)
        print(_energetic_row(f"{eps:g} (implicit)", sw, w1, time.perf_counter() - start))
    print()


def mesh_and_solver_table(force=6e-3, span=(0.70, 1.04)) -> None:
    """The energetic sweep of tests/test_sweep.py (ε = 4) on 4/6/8 elements, and at ε = 2 with Verlet
    at two steps and ImplicitMidpoint at two: how well the peaks and the drop are determined."""
    global ELEMENTS
    print(
        f"Energetic law, F = {force:.0e} nN/nm, range ω_1({span[0]} … {span[1]}): mesh (ε = 4, Verlet) and "
        "solver/step (ε = 2, 4 elements). Each row compiles (warm = compile + run).\n"
    )
    print(ENERGETIC_HEADER.replace("| F (nN/nm) |", "| case |"))
    default = ELEMENTS
    for elements in (4, 6, 8):
        ELEMENTS = elements
        system, y0, w1 = system_for("energetic")
        start = time.perf_counter()
        sw = run(system, y0, w1, force, span, 4.0)
        print(_energetic_row(f"ε = 4, {elements} elements", sw, w1, time.perf_counter() - start))
    ELEMENTS = default
    system, y0, w1 = system_for("energetic")
    for name, fraction, steps in (
        ("verlet", 0.8, None),
        ("verlet", 0.4, None),
        ("implicit", None, 100),
        ("implicit", None, 200),
    ):
        if name == "verlet":
            kw, label = {"dt": stable_step(system, fraction)}, f"ε = 2, Verlet {fraction} of its limit"
        else:
            kw = {"solver": "implicit", "dt": 2 * np.pi / (span[1] * w1) / steps}
            label = f"ε = 2, implicit {steps} steps/period"
        start = time.perf_counter()
        sw = run(system, y0, w1, force, span, 2.0, **kw)
        print(_energetic_row(label, sw, w1, time.perf_counter() - start))
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rates, solvers and forces")
    parser.add_argument("--only", choices=("harmonic", "solvers", "energetic", "mesh"))
    args = parser.parse_args()
    if args.only in (None, "harmonic"):
        harmonic_table((4.0, 2.0, 1.0) if args.quick else (8.0, 4.0, 2.0, 1.0, 0.5, 0.25))
    if args.only in (None, "solvers"):
        solver_table(steps=(100, 200) if args.quick else (50, 100, 200, 400))
    if args.only in (None, "energetic"):
        if args.quick:
            energetic_table((3e-3, 6e-3), epsilons=(4.0,), implicit_steps=0)
        else:
            energetic_table((1e-3, 3e-3, 4e-3, 6e-3, 1e-2))
    if args.only in (None, "mesh") and not args.quick:
        mesh_and_solver_table()


if __name__ == "__main__":
    main()
