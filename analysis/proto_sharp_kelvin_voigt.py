"""Issue 13 prototype: does the sharp ring-down settle with the step once the mesh's top modes are damped?

docs/benchmarks.md ("node crossings without a jump") found that the undamped 3.2-period ring-down
of the energetic beam (20-walled, 200 nm cantilever, mode 1 from rest at 25 nm, implicit) does not
settle as the step falls, in either representation: the sharp 16-element B_eff/B moved
0.88494 → 0.88602 → 0.88444 (mode-1 coordinate) at T₁/400, /800, /1600, and two runs 3e-9 nm apart
diverged ×2 a step. The massless boundary follows the clamp's moment, the top transverse modes'
too, whose periods are a few steps, and the implicit midpoint rule leaves them undamped.

This prototype adds a Kelvin–Voigt (stiffness-proportional) damping force −β K(q_mid) v to the
sharp step's momentum equation, β = 2 ζ₁/ω₁, so that mode k is damped at ζ_k = ζ₁ ω_k/ω₁ (the
top modes, ω_k/ω₁ ~ 60–300, at ζ_k ~ 1e-2 for ζ₁ = 1e-4) and mode 1 barely (its amplitude falls by
2π ζ₁ a period). It is a patch of the library's sharp attempt, for this experiment only:
``R_q += β K_qq(x_mid) Δq`` (the Hessian–vector product ``evaluate`` already forms), in the
Newton Jacobian as (h/2 + β) K (the split element's condensed block scaled alike: an
approximation of the Jacobian only), and not booked in the energy audit (the audit then shows the
energy the damping took). Patched at class level: run nothing but the sharp beam with it.

Printed per (elements, step, ζ₁): B_eff/B = (ω/ω₁)² from the zero crossings of the tip and of the
linear mode-1 coordinate (bench_sharp.py's measures), the tip amplitude of the last cycle, the
nucleations, the steps, the wall time (compilation included: each row compiles), and per cycle
of the tip (``dr.ring_down``) its amplitude and B_eff/B, to compare runs at equal amplitude.

With ``--power 3`` the damping is C = β K(q_mid) M⁻¹ K(q_mid) instead, ζ(ω) = β ω³/2, set by ζ at
ω = 60 ω₁ (Euler–Bernoulli mode 5): frequency-selective, mode 1 at (1/60)³ = 4.6e-6 of that and
mode 2 at 1.1e-3 of it, in the residual (two Hessian–vector products and a mass solve) and in the
Jacobian: c M + (h/2) K + β K M⁻¹ K = β (K − r₁M) M⁻¹ (K − r₂M) with β r² + (h/2) r + c = 0, two
banded solves from the library's element stiffnesses (``_damped_factorise``; the roots are complex,
and the run fails, once β > h²/(16c)). Measured: without the Jacobian term the first step failed
(16 elements, T₁/800, ζ = 1e-3 at 60 ω₁); with it a 4-element run completes (0.05 periods), but on
16 elements Newton still diverges at the first step (at step 3 with ζ = 1e-4 at 60 ω₁; on 8
elements it runs at 1e-4 and fails at step 5 at 1e-3). Presumably the mesh's fastest modes, the axial
ones too, are damped at ζ ∝ ω³ so far beyond 1 that the derivatives of K(q_mid) the Jacobian leaves
out matter (not taken apart).

Usage: python analysis/proto_sharp_kelvin_voigt.py [--elements 16] [--per-period 400 800 1600]
    [--zeta 0 1e-4] [--periods 3.2] [--power 1|3]
"""

from __future__ import annotations

import argparse
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from bench_sharp import TUBE, _mode_1, _period, _stiffness_ratio
from jaxtyping import Array

import dynelastica as d
import dynelastica.resonance as dr
from dynelastica import ImplicitMidpoint, mode_state
from dynelastica._dynamics import implicit_sharp
from dynelastica._dynamics import layout as _layout
from dynelastica._dynamics.banded import FACTORISATIONS, BlockThomas

_ORIGINAL = implicit_sharp._SharpAttempt.evaluate
BETA = {
    "value": 0.0
}  # ps (power 1) or ps³ (power 3); read when the step is traced (jax.clear_caches() between values)
POWER = {"value": 1}  # 1: C = β K (ζ ∝ ω); 3: C = β K M⁻¹ K (ζ ∝ ω³, the slow modes barely damped)


def _damped_evaluate(self, x1):
    res = _ORIGINAL(self, x1)
    beta = BETA["value"]
    if beta == 0.0:
        return res
    q1, z1 = x1
    layout = self.step.layout
    q_mid, dq = 0.5 * (self.q0 + q1), q1 - self.q0
    z_mid = 0.5 * (self.phase0.z + z1)
    grad_q = jax.grad(self._energy, 0)
    stiffness = lambda v: jax.jvp(lambda q: grad_q(q, z_mid), (q_mid,), (v,))[1]  # noqa: E731
    damping = stiffness(dq)
    if POWER["value"] == 3:  # K M⁻¹ K Δq: the mass solve on the free DOFs (fixed rows identity)
        solve = BlockThomas(layout.constrain(self.step.mass)).solve
        damping = stiffness(layout.free(solve(layout.nodal(damping) * layout.mask)))
    r = res.r + layout.nodal(beta * damping) * layout.mask
    merit = (
        res.merit
        - 0.5 * jnp.sum((res.r / self.step.weight) ** 2)
        + 0.5 * jnp.sum((r / self.step.weight) ** 2)
    )
    return type(res)(**{**{f: getattr(res, f) for f in res.__dataclass_fields__}, "r": r, "merit": merit})


implicit_sharp._SharpAttempt.evaluate = _damped_evaluate

_TANGENT = _layout.NodalLayout.tangent_of


def _damped_tangent_of(self, ke, c, h, exact=None):
    # J = c M + (h/2 + β) K: the damping's β K(x_mid) in the Jacobian too (on the split element β
    # times its condensed block, an approximation of the Jacobian only). Measured: with and without
    # it the 32-element run at ζ₁ = 1e-4, T₁/800 fails at step 2 and the 16-element one at 3e-4,
    # T₁/400 at step 23, alike; the 16-element T₁/800 run at 3e-4 moved by 1.6e-6
    if POWER["value"] != 1:  # β K M⁻¹ K: its own factors (_damped_factorise)
        return _TANGENT(self, ke, c, h, exact)
    return _TANGENT(self, ke * (1.0 + 2.0 * BETA["value"] / h), c, h, exact)


_layout.NodalLayout.tangent_of = _damped_tangent_of


class _Product(eqx.Module):
    """J⁻¹ for J = c M + (h/2) K + β K M⁻¹ K = β (K − r₁M) M⁻¹ (K − r₂M), r₁, r₂ the roots of
    β r² + (h/2) r + c = 0 (real while β ≤ h²/(16c)): two banded solves and a mass product."""

    first: object
    second: object
    mass: object
    mask: Array
    beta: Array

    def solve(self, rhs):
        y = self.first.solve(rhs * self.mask)
        return self.second.solve(self.mass.matvec(y) * self.mask) / self.beta


_FACTORISE = implicit_sharp._SharpAttempt.factorise


def _damped_factorise(self, x1, res):
    """The library's factorisation, and for ``--power 3`` its banded factors replaced by those of
    :class:`_Product`, built from the same element stiffnesses (the split element's condensed block
    and couplings as the library forms them: ``_SharpAttempt.factorise`` calls ``tangent_of`` with
    c + h g and h, which ``_capture`` records)."""
    if POWER["value"] != 3:
        return _FACTORISE(self, x1, res)
    captured = {}

    def _capture(layout, ke, c, h, exact=None):
        captured.update(ke=ke, c=c, h=h, exact=exact)
        return _TANGENT(layout, ke, c, h, exact)

    _layout.NodalLayout.tangent_of = _capture
    try:
        factors = _FACTORISE(self, x1, res)
    finally:
        _layout.NodalLayout.tangent_of = _damped_tangent_of
    layout, beta = self.step.layout, BETA["value"]
    c, half = captured["c"], 0.5 * captured["h"]
    root = jnp.sqrt(half**2 - 4.0 * beta * c)  # NaN where complex: the run then fails, saying so
    r1, r2 = (-half + root) / (2 * beta), (-half - root) / (2 * beta)
    # K − r M as tangent_of builds c' M + (h'/2) K: c' = −r, h' = 2
    pieces = [
        FACTORISATIONS[self.step.solver.linear_solver](
            layout.constrain(_TANGENT(layout, captured["ke"], -r, 2.0, captured["exact"]))
        )
        for r in (r1, r2)
    ]
    product = _Product(pieces[0], pieces[1], self.step.mass, layout.mask, jnp.asarray(beta))
    return eqx.tree_at(lambda f: f.factors, factors, product)


implicit_sharp._SharpAttempt.factorise = _damped_factorise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[16])
    parser.add_argument("--per-period", type=int, nargs="+", default=[400, 800, 1600])
    parser.add_argument("--zeta", type=float, nargs="+", default=[0.0, 1e-4])
    parser.add_argument("--periods", type=float, default=3.2)
    parser.add_argument("--amplitude", type=float, default=25.0)
    parser.add_argument(
        "--power",
        type=int,
        choices=(1, 3),
        default=1,
        help="1: Kelvin–Voigt, ζ = ζ₁ ω/ω₁; 3: C = β K M⁻¹ K, ζ = ζ_ref (ω/ω_ref)³, ω_ref = 60 ω₁, ζ_ref = --zeta",
    )
    args = parser.parse_args()
    print(
        f"sharp ring-down, mode 1 from rest at {args.amplitude:g} nm, implicit, {args.periods:g} periods, "
        + (
            "Kelvin–Voigt β = 2ζ₁/ω₁"
            if args.power == 1
            else "C = β K M⁻¹ K, β = 2ζ/(60ω₁)³ (zeta1 column: ζ at 60 ω₁)"
        )
        + " on the sharp step (not booked: the audit is the energy it took)"
    )
    print(
        f"{'el':>3} {'T1/':>5} {'zeta1':>7} {'status':>9} {'B/B tip':>10} {'mode-1':>10} {'last A nm':>9}"
        f" {'nucl.':>5} {'steps':>6} {'audit':>8} {'wall s':>6}"
    )
    for n in args.elements:
        system = d.dynamic_beam(TUBE, "energetic", 200.0, n, boundaries="sharp")
        period = _period(system)
        omega1 = 2 * np.pi / period
        for per_period in args.per_period:
            for zeta in args.zeta:
                POWER["value"] = args.power
                # ζ(ω) = β ω^p / 2: ζ₁ at ω₁ (p = 1), ζ_ref at 60 ω₁ (p = 3)
                BETA["value"] = 2 * zeta / omega1 if args.power == 1 else 2 * zeta / (60 * omega1) ** 3
                jax.clear_caches()
                start = time.perf_counter()
                y0 = d.initial_state(system, mode_state(system.beam, 1, args.amplitude))
                run = d.simulate(
                    system,
                    y0,
                    args.periods * period,
                    saves=int(args.periods * per_period) + 1,
                    solver=ImplicitMidpoint(),
                    dt=period / per_period,
                    progress=False,
                    outputs=_mode_1(system),
                    energy_tolerance=1.0,
                )
                wall = time.perf_counter() - start
                out = {k: np.asarray(v) for k, v in run.outputs.items()}
                tip = _stiffness_ratio(run.time, out["tip_displacement"][:, 1], period)
                mode = _stiffness_ratio(run.time, out["mode_1"], period)
                try:
                    cycles = dr.ring_down(run.time, out["tip_displacement"][:, 1])
                    last = float(cycles.amplitude[-1])
                    per_cycle = " ".join(
                        f"{a:.3f}:{(w * period / (2 * np.pi)) ** 2:.5f}"
                        for a, w in zip(
                            np.asarray(cycles.amplitude), np.asarray(cycles.angular_frequency), strict=True
                        )
                    )
                except d.DynelasticaError:
                    last, per_cycle = float("nan"), ""
                rippled = out["rippled_length"] > 1e-3 * system.beam.mesh.element_length
                nucleations = int(np.sum(rippled[1:] & ~rippled[:-1]))
                print(
                    f"{n:3d} {per_period:5d} {zeta:7.1e} {run.status.value:>9} {tip:10.7f} {mode:10.7f} {last:9.4f}"
                    f" {nucleations:5d} {int(run.steps):6d} {run.relative_imbalance:8.1e} {wall:6.1f}",
                    flush=True,
                )
                print(f"      cycles (tip amplitude nm : B_eff/B): {per_cycle}", flush=True)
                if run.status.value != "complete":
                    print(f"      {run.message[:300]}", flush=True)


if __name__ == "__main__":
    main()
