"""Prototype (issue 13, backbone row): periodic orbits of the energetic cantilever with the sharp
boundary's implicit step, by shooting. Not a library route yet; the measurements say why
(docs/benchmarks.md, "Phase boundaries: periodic orbits with the sharp step").

The library's shooting (dynelastica.resonance.backbone) runs Verlet on the Gauss-point phases and
differentiates the flow with jacfwd; a sharp-boundary system is refused there. Here:

- The flow is ``--steps`` implicit-midpoint steps of τ/steps from rest (the sharp boundary placed
  by ``initial_state``), Newton rtol ``--rtol`` (default 1e-11) and no substep retries: a retried
  step is another discretisation, and the flow map jumps there (``--probe``).
- Unknowns: the transverse DOFs at the turning point (the tip's held at the amplitude) and τ; the
  axial DOFs relaxed (``relax_axial``); equations: the transverse velocities at τ vanish. With the
  axial DOFs as unknowns too, the Jacobian's condition was 1.7e7 (axial modes at ωh ≈ 77) and
  Newton stalled at 21–22 nm on 4 elements.
- The Jacobian by forward differences (δ = 1e-7 on the O(1) unknowns, each column one flow), then
  Broyden updates, an Armijo backtracking on |r|; continuation in the amplitude with halving. jacfwd
  through the sharp step instead: its compilation took 224 s on 4 elements and its tangents were
  NaN; a vmapped finite-difference jvp inside optimistix's Newton was still compiling after 20 min.

Usage: python analysis/proto_sharp_shooting.py [--elements 4] [--steps 100] [--amplitudes 10 15 18 19 20 21 22]
       [--boundaries sharp] [--trace A] [--probe] [--modes]
"""

from __future__ import annotations

import argparse
import time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import dynelastica as d

TUBE = d.Tube.from_preset("20-walled")
LENGTH = 200.0
#: forward-difference step on the O(1) unknowns: measured on 4 elements at 10 nm (``--probe`` and
#: its debugging runs), a column agrees to ~1e-6 relative from δ = 1e-8 to 1e-6 (round-off below,
#: curvature above)
DELTA = 1e-7


class Orbit:
    """The transverse shooting problem of one mesh (module docstring)."""

    def __init__(self, elements: int, steps: int, boundaries: str, rtol: float, levels: int = 0):
        self.system = d.dynamic_beam(TUBE, "energetic", LENGTH, elements, boundaries=boundaries)
        beam = self.system.beam
        self.omega1 = float(d.transverse_modes(beam)[0][0])
        self.tau0 = np.pi / self.omega1
        free = np.asarray(beam.free)
        self.tip = int(np.flatnonzero(free == 4 * elements + 1)[0])
        self.transverse = np.flatnonzero(np.isin(free % 4, (1, 3)))
        self.others = np.array([i for i in self.transverse if i != self.tip])
        self.scale = np.where(np.isin(free % 4, (2, 3)), 1.0 / LENGTH, 1.0)
        self.rest = np.asarray(beam.rest())
        self.steps = steps
        self.solver = d.ImplicitMidpoint(rtol=rtol, atol=1e-14, substep_levels=levels)
        self.flows = 0

    def start(self, x, amplitude):
        q = self.rest.copy()
        q[self.tip] += amplitude
        q[self.others] += amplitude * self.scale[self.others] * x[:-1]
        return d.initial_state(self.system, d.relax_axial(self.system.beam, jnp.asarray(q)))

    def residual(self, x, amplitude):
        self.flows += 1
        y0 = self.start(np.asarray(x), amplitude)
        tau = self.tau0 * (1.0 + x[-1])
        v = _flow(self.system, self.solver, y0, tau, self.steps)
        return np.asarray(v)[self.transverse] / (amplitude * self.omega1 * self.scale[self.transverse])

    def guess(self, amplitude):
        q = np.asarray(d.mode_state(self.system.beam, 1, float(amplitude)))
        o = self.others
        return np.concatenate([(q[o] - self.rest[o]) / (amplitude * self.scale[o]), [0.0]])

    def stiffness_ratio(self, x):
        return (1.0 / (1.0 + x[-1])) ** 2  # (ω/ω₁)² = (τ₀/τ)²


@eqx.filter_jit
def _flow(system, solver, y0, tau, steps):
    """M⁻¹p at τ after ``steps`` steps from ``y0`` (NaN where a step failed)."""
    sol = diffrax.diffeqsolve(
        d.MechanicalTerm(system), solver, 0.0, tau, tau / steps, y0,
        saveat=diffrax.SaveAt(t1=True), max_steps=steps + 8, adjoint=diffrax.ForwardMode(), throw=False,
    )  # fmt: skip
    v = system.velocity(sol.ys.p[-1])
    return jnp.where(sol.result == diffrax.RESULTS.successful, v, jnp.nan)


def _jacobian(orbit, x, amplitude, r0):
    """Forward differences; a column whose flow failed (a step's Newton iteration did not converge,
    NaN) is taken backwards, then at 3δ."""
    columns = []
    for j in range(x.size):
        for delta in (DELTA, -DELTA, 3 * DELTA):
            e = np.zeros_like(x)
            e[j] = delta
            column = (orbit.residual(x + e, amplitude) - r0) / delta
            if np.all(np.isfinite(column)):
                break
        columns.append(column)
    return np.stack(columns, axis=1)


def newton(orbit, x, amplitude, max_iterations=30, tol=1e-7):
    """(x, converged, iterations, max|r|): forward-difference Jacobian, Broyden, backtracking."""
    r = orbit.residual(x, amplitude)
    if not np.all(np.isfinite(r)):
        return x, False, 0, np.inf
    jac = _jacobian(orbit, x, amplitude, r)
    if not np.all(np.isfinite(jac)):
        return x, False, 0, float(np.max(np.abs(r)))
    for k in range(max_iterations):
        dx, alpha = -np.linalg.solve(jac, r), 1.0
        while True:
            r_new = orbit.residual(x + alpha * dx, amplitude)
            finite = np.all(np.isfinite(r_new))
            if (finite and np.linalg.norm(r_new) < (1 - 1e-4 * alpha) * np.linalg.norm(r)) or alpha < 1e-3:
                break
            alpha *= 0.5
        if not finite:
            return x, False, k, float(np.max(np.abs(r)))
        s = alpha * dx
        jac += np.outer(r_new - r - jac @ s, s) / (s @ s)  # Broyden's good update
        x, r = x + s, r_new
        small = float(np.max(np.abs(r))) < tol
        if (np.max(np.abs(s)) < 1e-9 and small) or alpha < 1e-3:
            return x, small, k + 1, float(np.max(np.abs(r)))
    return x, float(np.max(np.abs(r))) < tol, max_iterations, float(np.max(np.abs(r)))


def continuation(orbit, amplitudes, step=0.5, halvings=6):
    """Orbits at ``amplitudes`` (increasing), in continuation steps of at most ``step`` nm."""
    print(f"{'a nm':>8} {'its':>4} {'flows':>6} {'max|r|':>9} {'B_eff/B':>13} {'wall s':>7}")
    history, found = [], {}
    for target in amplitudes:
        while not history or history[-1][0] < target - 1e-12:
            last = history[-1][0] if history else None
            a = target if last is None else min(target, last + step)
            for _ in range(halvings + 1):
                if len(history) >= 2:
                    (a0, x0), (a1, x1) = history[-2:]
                    guess = x1 + (x1 - x0) * (a - a1) / (a1 - a0)
                else:
                    guess = history[-1][1] if history else orbit.guess(a)
                start, flows = time.perf_counter(), orbit.flows
                x, ok, its, res = newton(orbit, guess, a)
                wall = time.perf_counter() - start
                if ok or last is None:
                    break
                a = last + 0.5 * (a - last)
            print(
                f"{a:8.4f} {its:4d} {orbit.flows - flows:6d} {res:9.2e} {orbit.stiffness_ratio(x):13.10f} {wall:7.1f}"
                + ("" if ok else "  not converged: stop"),
                flush=True,
            )
            if not ok:
                return found
            history.append((a, x))
        found[target] = history[-1][1]
    return found


def trace(orbit, x, amplitude):
    """The orbit's boundary and tip at every step."""
    y0 = orbit.start(x, amplitude)
    tau = orbit.tau0 * (1.0 + x[-1])
    run = d.simulate(
        orbit.system,
        y0,
        tau,
        saves=orbit.steps + 1,
        solver=orbit.solver,
        dt=tau / orbit.steps,
        progress=False,
    )
    out = {k: np.asarray(v) for k, v in run.outputs.items()}
    print(f"orbit at {amplitude} nm, every step: rippled length nm / tip nm ({run.status.value})")
    for i in range(orbit.steps + 1):
        print(f"{i:4d} {out['rippled_length'][i]:9.4f} {out['tip_displacement'][i, 1]:+9.4f}")


def probe(elements, steps, boundaries, amplitude=10.0):
    """The flow map's smoothness: forward differences of one unknown's column at δ = 1e-10…1e-4,
    with the library's default substep retries (rtol 1e-12, 2 levels) and as here (1e-11, none)."""
    print(
        f"forward-difference column 2 at {amplitude} nm from the linear mode: |Δr/δ| (jumps show as outliers)"
    )
    for rtol, levels in ((1e-12, 2), (1e-11, 0)):
        orbit = Orbit(elements, steps, boundaries, rtol, levels)
        x = orbit.guess(amplitude)
        r0 = orbit.residual(x, amplitude)
        e = np.zeros_like(x)
        e[2] = 1.0
        row = [
            np.linalg.norm(orbit.residual(x + h * e, amplitude) - r0) / h for h in 10.0 ** np.arange(-10, -3)
        ]
        print(f"rtol {rtol:g}, substep levels {levels}: " + " ".join(f"{v:.4e}" for v in row))


def modes(elements, steps):
    """The transverse modes as the implicit midpoint rule turns them at τ₀/steps: ω/ω₁, ωh, the
    turn per step 2 arctan(ωh/2) and the steps per period."""
    system = d.dynamic_beam(TUBE, "energetic", LENGTH, elements)
    omega = np.asarray(d.transverse_modes(system.beam)[0])
    ratio = omega / omega[0]
    wh = ratio * np.pi / steps
    turn = 2 * np.arctan(wh / 2)
    print(f"{elements} elements, T1/{2 * steps}: transverse modes")
    print(f"{'mode':>4} {'w/w1':>8} {'wh':>7} {'rad/step':>8} {'steps/period':>12}")
    for k in range(ratio.size):
        print(f"{k + 1:4d} {ratio[k]:8.1f} {wh[k]:7.3f} {turn[k]:8.3f} {2 * np.pi / turn[k]:12.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--elements", type=int, default=4)
    parser.add_argument("--steps", type=int, default=100, help="implicit steps per half period")
    parser.add_argument("--amplitudes", type=float, nargs="+", default=[10, 15, 18, 19, 20, 21, 22])
    parser.add_argument("--boundaries", default="sharp", choices=("sharp", "cells"))
    parser.add_argument("--rtol", type=float, default=1e-11)
    parser.add_argument("--trace", type=float, help="print the orbit nearest this amplitude step by step")
    parser.add_argument("--probe", action="store_true", help="only the smoothness probe")
    parser.add_argument("--modes", action="store_true", help="only the transverse modes' turn per step")
    args = parser.parse_args()
    jax.config.update("jax_enable_x64", True)
    if args.probe:
        probe(args.elements, args.steps, args.boundaries)
        return
    if args.modes:
        modes(args.elements, args.steps)
        return
    orbit = Orbit(args.elements, args.steps, args.boundaries, args.rtol)
    print(
        f"{args.elements} elements, {args.boundaries}, T1/{2 * args.steps}, Newton rtol {args.rtol:g}: "
        "transverse shooting, B_eff/B = (ω/ω1)²"
    )
    found = continuation(orbit, sorted(args.amplitudes))
    if args.trace is not None and found:
        a = min(found, key=lambda k: abs(k - args.trace))
        trace(orbit, found[a], a)


if __name__ == "__main__":
    main()
