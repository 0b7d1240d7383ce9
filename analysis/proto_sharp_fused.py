"""Issue 13 design study: a sharp boundary tracked in one fused pass, and what a step costs then.

The condensed sharp element of analysis/proto_sharp_dynamics.py (two Hermite sub-elements joined
C¹ at a massless internal node at x_b, condensed) is accurate (order ~3 in B_eff/B at 25 nm) but a
step costs 60–330× a cell step there: every element chooses among three candidates and the internal
node is solved to convergence in every force evaluation. Measured on this CPU (8 elements): one
4-variable Hessian of that element costs ~26 µs and its gradient ~6 µs, a whole cell step ~4 µs
(XLA's cost here is per operation, not per flop). This script keeps the element and drops the rest:

- **one boundary, tracked.** The state carries the element k that holds the boundary and
  z = (x_b/h, u, v) of its internal node; sub-elements before it are rippled, after it smooth (the
  mode-1 ring-down of a cantilever: rippled on the clamp side). No candidates, no argmin. Events:
  nucleation at the clamp when the clamp node's curvature reaches κ₁ (|M| = M₀), the boundary passes
  to the next (previous) element when x_b is held at the far (near) bound, annihilation at the clamp.
- **one vectorised evaluation.** The boundary node is inserted into the mesh: n elements become
  n + 1 sub-elements, evaluated by one Gauss quadrature with a length and a branch per sub-element.
  Without a boundary the split stays, its node on the cubic (a cubic restricted to a sub-interval
  is its own Hermite interpolant: the same energy to 1e-11).
- **no inner solve on ordinary steps.** z is predicted by extrapolation from the last two steps
  (O(Δt²)), corrected by one saddle-free Newton step from ∂U/∂z of the predicted pass and a Hessian
  of the boundary element alone (every ``--refresh`` steps; measured: every 20 steps diverged at 4
  elements), and the force is taken in a second pass at the corrected z (``--predicted-force``
  keeps the first pass's: measured, 3–4× the energy drift on 4–8 elements). Within NEAR of a node the internal
  node barely acts and one step is unreliable, so there (and at events) it is solved (12 Newton
  steps with backtracking); that is ~3 % of the steps.
- **hysteresis at nodes** (default; ``--no-hysteresis`` drops it). A node crossing, or a
  nucleation, whose solve leaves x_b held at the bound it entered by is undone: the boundary stays
  on the node in the element it came from (is not born yet). At 16 elements a boundary at a node
  chattered between the two elements every step with ill-determined u, v (a debugging trace);
  with this the 16-element run still diverges (docs/benchmarks.md): node crossing is open.
- **the internal node scaled to vanish at the nodes.** Its displacement is u x̄² and its turn v x̄,
  x̄ = x_b (h − x_b)/h, as a curvature jump's would be; measured: with a plain (Δr, Δθ) one Newton
  step from an extrapolated z left x_b = 0.01 for 0.001 with a finite turn and the energy ×8.

Printed per mesh: B_eff/B = (ω/ω₁)² of the mode-1 ring-down at ``--amplitude`` nm (8 periods,
Verlet at the library's stable step), its change from the previous mesh, the energy drift
max|E − E₀|/E₀ at the saves, the largest s_b, the fraction of steps solved, µs per step of this
loop, of the cell loop (the library's relaxed energy at the Gauss points, same bare loop) and of the
library's own Verlet run (``d.simulate``: diffrax, energy audit, guards; today's cost per step) in
the same process, the ratios; and, for scale, µs per step of the library's implicit solver there
(T₁/100, 200 steps, saving the end state only; analysis/bench_implicit.py's timing) with its Newton
iterations per step.

Measured (2026-12-22, defaults): B_eff/B 0.8896028 and 0.8886947 on 4 and 8 elements (within
1.6e-5 of the condensed prototype on 4; not the same model on 8), 146 and 125 µs/step, 18.6× and
14.8× the library's Verlet step; 16 elements diverge at a node crossing (docs/benchmarks.md,
"Phase boundaries: what a sharp step costs").

``--pieces 8`` instead times each piece of a step on 8 elements (docs/benchmarks.md's table of them).

Usage: python analysis/proto_sharp_fused.py [--elements 4 8 16] [--amplitude 25] [--refresh 1]
       [--predicted-force] [--node-mends] [--no-hysteresis] | --pieces N
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
from bench_implicit import _timed as implicit_step
from proto_enriched_boundary import G_W, G_XI
from proto_sharp_dynamics import (
    X_MIN,
    _node_curvatures,
    _rippled_energy,
    _sub_element,
    run_cell,
    saddle_free_step,
    stiffness_ratio,
)

import dynelastica as d

#: within this fraction of an element from a node the internal node is solved, not tracked
NEAR = 0.03


def _shape(xi, length):
    """N, dN/ds, d²N/ds² (…, 4) of a Hermite (sub-)element of ``length`` at local ξ (broadcast)."""
    xi, length = jnp.broadcast_arrays(xi, length)
    n = jnp.stack(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            length * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            length * (-(xi**2) + xi**3),
        ],
        -1,
    )
    dn = jnp.stack(
        [
            (-6 * xi + 6 * xi**2) / length,
            1 - 4 * xi + 3 * xi**2,
            (6 * xi - 6 * xi**2) / length,
            -2 * xi + 3 * xi**2,
        ],
        -1,
    )
    d2n = jnp.stack(
        [
            (-6 + 12 * xi) / length**2,
            (-4 + 6 * xi) / length,
            (6 - 12 * xi) / length**2,
            (-2 + 6 * xi) / length,
        ],
        -1,
    )
    return n, dn, d2n


class Fused:
    """U(q; k, z, active) of the beam with its boundary node inserted in element k at z."""

    def __init__(self, beam):
        self.beam = beam
        self.n = beam.mesh.elements
        self.h = beam.mesh.element_length

    def internal_node(self, nodal, k, z):
        """The internal node at x_b = z[0] h: the cubic's point displaced by z[1:3] x̄² and its
        tangent turned by z[3] x̄ (x̄ = x_b (h − x_b)/h, nm), so both vanish at the nodes as a
        curvature jump's would: the variables stay O(Δκ) and Newton well scaled as x_b → 0 or h
        (measured with an unscaled (Δr, Δθ): one Newton step from an extrapolated z left x_b = 0.01 h
        for 0.001 h with a finite turn, a sub-element of 0.05 nm turned by 1e-3, the energy ×8)."""
        a, b = nodal[k], nodal[k + 1]
        coef = jnp.stack([a[0:2], a[2:4], b[0:2], b[2:4]])
        n, dn, _ = _shape(z[0], self.h)
        t = dn @ coef
        bar = z[0] * (1 - z[0]) * self.h
        turn = z[3] * bar
        cos, sin = jnp.cos(turn), jnp.sin(turn)
        return jnp.concatenate(
            [n @ coef + z[1:3] * bar**2, jnp.stack([cos * t[0] - sin * t[1], sin * t[0] + cos * t[1]])]
        )

    def local_energy(self, nodal, k, z):
        """The boundary element's energy alone (its two sub-elements; z enters nothing else): for the
        Hessian in z, ~2× cheaper than differentiating the whole pass twice."""
        a, b = nodal[k], nodal[k + 1]
        node = self.internal_node(nodal, k, z)
        return _sub_element(self.beam, a, node, z[0] * self.h, True) + _sub_element(
            self.beam, node, b, (1 - z[0]) * self.h, False
        )

    def energy(self, q, k, z, active):
        beam, n, h = self.beam, self.n, self.h
        nodal = beam.assemble(q)
        j = jnp.arange(n + 2)
        ext = nodal[jnp.where(j <= k, j, j - 1)]
        ext = jnp.where((j == k + 1)[:, None], self.internal_node(nodal, k, z)[None, :], ext)
        s = jnp.arange(n + 1)
        length = jnp.where(s == k, z[0] * h, jnp.where(s == k + 1, (1 - z[0]) * h, h))
        rippled = active & (s <= k)
        left, right = ext[:-1], ext[1:]
        coef = jnp.stack([left[:, 0:2], left[:, 2:4], right[:, 0:2], right[:, 2:4]], axis=1)  # (sub, 4, 2)
        _, dn, d2n = _shape(G_XI[None, :], length[:, None])  # (sub, g, 4)
        d1 = jnp.einsum("sgk,skc->sgc", dn, coef)
        d2 = jnp.einsum("sgk,skc->sgc", d2n, coef)
        stretch = jnp.sqrt(jnp.sum(d1**2, -1))
        kappa = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / stretch**3
        w = jnp.where(
            rippled[:, None], _rippled_energy(beam.bending, kappa), beam.bending.smooth_energy(kappa)
        )
        density = 0.5 * beam.axial_stiffness * (stretch - 1.0) ** 2 + w
        return jnp.sum(length[:, None] * G_W[None, :] * density)


def run_fused(
    system,
    q0,
    duration,
    dt,
    saves,
    refresh,
    debug=False,
    second_pass=True,
    node_mends=False,
    hysteresis=True,
):
    """Undamped Verlet from rest at q0: (t, tip y, drift, max s_b, µs/step, fraction of steps solved).
    ``node_mends``: u, v bounded by ±10 κ₂, and set to 0 while x_b is held at a node (see main);
    ``hysteresis``: a node crossing is undone when the new element's solve holds x_b at the node."""
    beam = system.beam
    fused = Fused(beam)
    n, h_el = fused.n, fused.h
    minv = jnp.linalg.inv(beam.mass_matrix())
    per_save = int(np.ceil(duration / (saves - 1) / dt))
    h = duration / (saves - 1) / per_save
    tip = int(np.flatnonzero(beam.free == 4 * n + 1)[0])
    k1, k2 = (float(k) for k in beam.bending.maxwell_curvatures)

    def bounded(z):
        """x_b clipped to [X_MIN, 1 − X_MIN]; with ``node_mends`` u, v (1/nm, the scale of the
        curvature jump) to ±10 κ₂: with x_b at a bound they barely act and a solve there made them
        O(10) (measured at 16 elements: u = −6.3, then −36 a step later, the energy ×2.5 once x_b
        left the bound)."""
        uv = jnp.clip(z[1:], -10 * k2, 10 * k2) if node_mends else z[1:]
        return jnp.concatenate([jnp.clip(z[:1], lo, hi), uv])

    lo, hi = X_MIN, 1.0 - X_MIN
    rest = jnp.array([0.5, 0.0, 0.0, 0.0])  # the idle split: mid-element, on the cubic

    both = jax.grad(fused.energy, argnums=(0, 2))
    local_hessian = jax.hessian(fused.local_energy, argnums=2)

    def z_hessian(q, k, z, active):  # only used while a boundary is active
        return local_hessian(beam.assemble(q), k, z)

    def newton_step(z, g, hess):
        """One Newton step in z from gradient g with Hessian hess, x_b clipped; saddle-free. With
        ``node_mends`` a boundary held at a node (x_b at a bound the energy pushes it against), which
        the mesh node could hold itself, has u, v set to 0 rather than solved for (measured at 16
        elements: solved there they ran to their ±10 κ₂ bounds within 30 steps and the energy
        jumped by 7 %)."""
        held = ((z[0] <= lo) & (g[0] > 0)) | ((z[0] >= hi) & (g[0] < 0))
        free = jnp.ones(4).at[0].set(jnp.where(held, 0.0, 1.0))
        if node_mends:
            free = jnp.where(held, 0.0, 1.0) * jnp.ones(4)
        step, _ = saddle_free_step(g, hess, free)
        step = step * jnp.minimum(1.0, 0.05 / jnp.maximum(jnp.abs(step[0]), 1e-300))  # x_b: ≤ h/20 a step
        new = jnp.where(held & node_mends, z.at[1:].set(0.0), z + step)
        return bounded(new)

    def solve(q, k, z, active, steps=12):
        """Full Newton (exact Hessian, backtracking) for events and the start."""

        def body(_, z):
            e0 = fused.energy(q, k, z, active)
            g = jax.grad(fused.energy, argnums=2)(q, k, z, active)
            new = newton_step(z, g, z_hessian(q, k, z, active))
            out = z
            for alpha in (0.125, 0.25, 0.5, 1.0):
                c = z + alpha * (new - z)
                better = (fused.energy(q, k, c, active) <= e0) & jnp.all(jnp.isfinite(c))
                out = jnp.where(better, c, out)
            return out

        return jax.lax.fori_loop(0, steps, body, z)

    def events(q, k, z, active, z_at, gx):
        """Nucleation, a node crossed (x_b at a bound at z_at, where the gradient gx pushes it out),
        annihilation; (k, z, active, happened, crossed, nucleated)."""
        nodal = beam.assemble(q)
        kappa0 = jnp.abs(_node_curvatures(beam, nodal[0:2])[0])  # the clamp node's, of element 0's cubic
        nucleate = ~active & (kappa0 >= k1)
        forward = active & (z_at[0] >= hi) & (gx < 0) & (k < n - 1)
        back = active & (z_at[0] <= lo) & (gx > 0)
        gone = back & (k == 0)
        fresh = jnp.array([2 * X_MIN, 0.0, 0.0, 0.0])
        k = jnp.where(nucleate, 0, jnp.where(forward, k + 1, jnp.where(back & ~gone, k - 1, k)))
        z = jnp.where(
            nucleate | forward, fresh, jnp.where(back & ~gone, jnp.array([1 - 2 * X_MIN, 0, 0, 0.0]), z)
        )
        z = jnp.where(gone, rest, z)
        k = jnp.where(gone, 0, k)
        active = (active | nucleate) & ~gone
        return k, z, active, nucleate | forward | back, (forward | (back & ~gone)), nucleate

    def step(carry, _):
        q, p, f, k, z, z_old, active, hess, count, n_events = carry
        p_half = p + 0.5 * h * f
        q = q + h * (minv @ p_half)
        z_pred = 2 * z - z_old
        z_pred = z_pred.at[0].set(jnp.clip(z_pred[0], lo, hi))
        z_pred = jnp.where(active, z_pred, rest)
        g_q, g_z = both(q, k, z_pred, active)
        z_new = jnp.where(active, newton_step(z_pred, g_z, hess), rest)
        k2, z2, active2, happened, crossed, nucleated = events(q, k, z_new, active, z_pred, g_z[0])

        def at_event(_):  # re-solve, new Hessian, force at the new state
            z3 = jnp.where(active2, solve(q, k2, z2, active2), rest)
            if hysteresis:
                # a crossing (a nucleation) whose solve leaves x_b held at the bound it entered by is
                # undone: the boundary stays on the node in the element it came from (is not born
                # yet), instead of chattering between two elements with ill-determined u, v
                # (measured at 16 elements: without it a run diverged at a node after ~1.7 periods;
                # with it only for crossings, at a nucleation held at the clamp after ~4 periods)
                stuck = crossed & ((z3[0] <= lo) | (z3[0] >= hi))
                unborn = nucleated & (z3[0] <= lo)
                k3 = jnp.where(stuck, k, k2)
                z3 = jnp.where(stuck, solve(q, k, z_new, active), jnp.where(unborn, rest, z3))
                active3 = active2 & ~unborn
            else:
                k3, active3 = k2, active2
            g3, _ = both(q, k3, z3, active3)
            return -g3, z3, z3, z_hessian(q, k3, z3, active3), k3, active3

        def ordinary(_):
            refresh_now = ((count % refresh) == 0) & active  # no boundary: no Hessian
            hess_new = jax.lax.cond(
                refresh_now, lambda _: z_hessian(q, k, z_new, active), lambda _: hess, None
            )
            if second_pass:  # the force at the corrected z (one more fused pass), not the predicted one
                return -jax.grad(fused.energy)(q, k, z_new, active), z_new, z, hess_new, k2, active2
            return -g_q, z_new, z, hess_new, k2, active2

        # near a node the internal node's variables barely act (x̄ → 0) and one lagged Newton step
        # is unreliable (measured: x_b bounced 0.002-0.013 and the energy jumped 5 %): solve there
        near = lambda z: (z[0] < NEAR) | (z[0] > 1 - NEAR)  # noqa: E731
        careful = happened | near(z_pred) | near(z2)
        # (an annihilation is an event too: its force is taken without the boundary, its z at rest)
        f, z_next, z_prev, hess, k2, active2 = jax.lax.cond(careful, at_event, ordinary, None)
        happened = careful
        z_prev = jnp.where(happened, z_next, z_prev)
        return (
            q,
            p_half + 0.5 * h * f,
            f,
            k2,
            z_next,
            z_prev,
            active2,
            hess,
            count + 1,
            n_events + happened,
        ), None

    def segment(carry, _):
        carry, _ = jax.lax.scan(step, carry, None, length=per_save)
        q, p, _, k, z, _, active, *_ = carry
        s_b = jnp.where(active, (k + z[0]) * h_el, 0.0)
        return carry, (q[tip], 0.5 * p @ (minv @ p) + fused.energy(q, k, z, active), s_b)

    k, z, active = jnp.array(0), rest, jnp.array(False)
    k, z, active, *_ = events(q0, k, z, active, z, jnp.asarray(0.0))
    z = jnp.where(active, jax.jit(solve, static_argnums=4)(q0, k, z, active, 40), rest)
    u0 = float(fused.energy(q0, k, z, active))
    g_q, _ = both(q0, k, z, active)
    carry = (
        q0,
        jnp.zeros_like(q0),
        -g_q,
        k,
        z,
        z,
        active,
        z_hessian(q0, k, z, active),
        jnp.array(1),
        jnp.array(0),
    )
    if debug:
        return step, carry, fused
    run = jax.jit(lambda c: jax.lax.scan(segment, c, None, length=saves - 1)).lower(carry).compile()
    start = time.perf_counter()
    carry, (tips, energies, s_b) = jax.block_until_ready(run(carry))
    wall = time.perf_counter() - start
    tips = np.concatenate([[float(q0[tip])], np.asarray(tips)])
    drift = float(np.max(np.abs(np.asarray(energies) - u0)) / u0)
    t = np.linspace(0.0, duration, saves)
    return (
        t,
        tips,
        drift,
        float(np.max(np.asarray(s_b))),
        wall / ((saves - 1) * per_save),
        int(carry[-1]) / ((saves - 1) * per_save),
    )


def pieces(tube, elements: int) -> None:
    """µs per call of each piece of a step (``--pieces``), in a compiled loop of 3000 calls, median
    of 5: where the fused step's time goes, against the library's internal force."""
    system = d.dynamic_beam(tube, "energetic", 200.0, elements)
    beam = system.beam
    q0 = d.mode_state(beam, 1, 25.0)
    fused = Fused(beam)
    z0, k, active = jnp.array([0.3, 0.001, 0.001, 0.001]), jnp.array(0), jnp.array(True)
    minv = jnp.linalg.inv(beam.mass_matrix())
    local_hessian = jax.hessian(fused.local_energy, argnums=2)

    def element_energy(x):  # element 0 with its boundary: its two nodes' 8 DOFs, then z
        return fused.local_energy(x[:8].reshape(2, 4), 0, x[8:])

    def timed_call(fn, calls=3000):
        loop = lambda q: jax.lax.fori_loop(0, calls, lambda i, q: q + 1e-14 * fn(q), q)  # noqa: E731
        return _median_us(loop, q0, calls)

    def scalar(x):
        return jnp.sum(x) * jnp.ones_like(q0)

    rows = {
        "the library's internal force (relaxed w** at the Gauss points)": lambda q: beam.internal_force(q),
        "fused energy, n + 1 sub-elements": lambda q: scalar(fused.energy(q, k, z0, active)),
        "fused gradient in (q, z)": lambda q: (lambda g: g[0] + jnp.sum(g[1]))(
            jax.grad(fused.energy, argnums=(0, 2))(q, k, z0, active)
        ),
        "Hessian in z through the fused pass": lambda q: scalar(
            jax.hessian(fused.energy, argnums=2)(q, k, z0, active)
        ),
        "Hessian in z of the boundary element alone": lambda q: scalar(
            local_hessian(beam.assemble(q), k, z0)
        ),
        "Hessian in (its 8 DOFs, z) of the boundary element (12×12)": lambda q: scalar(
            jax.hessian(element_energy)(jnp.concatenate([beam.assemble(q)[0:2].reshape(-1), z0]))
        ),
        "4×4 eigh": lambda q: scalar(jnp.linalg.eigh(jnp.eye(4) * (2 + q[0]) + 0.1)[0]),
        "dense M⁻¹p": lambda q: minv @ q,
    }
    print(f"pieces of a step, {elements} elements, µs per call (compiled loop of 3000, median of 5)")
    for name, fn in rows.items():
        print(f"  {name:64s} {timed_call(fn):7.2f}", flush=True)
    step, carry, _ = run_fused(system, q0, 100.0, 0.1, 3, 1, debug=True)
    whole = _median_us(lambda c: jax.lax.scan(step, c, None, length=3000)[0], carry, 3000)
    print(f"  {'the whole fused step (from the 25 nm mode state, dt = 0.1 ps)':64s} {whole:7.2f}")


def _median_us(loop, argument, calls, repeat=5):
    """µs per call of ``loop(argument)`` (``calls`` calls in one compiled loop), median of ``repeat``
    runs after a warm one."""
    run = jax.jit(loop).lower(argument).compile()
    jax.block_until_ready(run(argument))
    walls = []
    for _ in range(repeat):
        start = time.perf_counter()
        jax.block_until_ready(run(argument))
        walls.append(time.perf_counter() - start)
    return float(np.median(walls)) / calls * 1e6


def library_cost(system, q0, duration, dt, saves):
    """µs per step of the library's own run (``d.simulate``: diffrax loop, energy audit, guards) on
    the same mesh and state, the second of two calls (the first compiles): today's cost per step."""
    y0 = d.initial_state(system, q0)
    steps = int(np.ceil(duration / dt))
    walls = []
    for _ in range(2):
        start = time.perf_counter()
        traj = d.simulate(system, y0, steps * dt, dt=dt, saves=saves, progress=False)
        jax.block_until_ready(traj.outputs)
        walls.append(time.perf_counter() - start)
    return walls[-1] / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16])
    parser.add_argument("--amplitude", type=float, default=25.0)
    parser.add_argument("--periods", type=float, default=8.0)
    parser.add_argument("--refresh", type=int, default=1, help="steps between Hessians of z")
    parser.add_argument(
        "--node-mends",
        action="store_true",
        help="u, v bounded and set to 0 while x_b is held at a node (measured: worse on 4-8 elements)",
    )
    parser.add_argument(
        "--no-hysteresis",
        action="store_true",
        help="keep a node crossing (a nucleation) that the new element's solve holds at the node",
    )
    parser.add_argument(
        "--predicted-force", action="store_true", help="the force at the predicted z (one pass, not two)"
    )
    parser.add_argument("--pieces", type=int, default=0, help="only time the pieces of a step on this mesh")
    args = parser.parse_args()
    tube = d.Tube.from_preset("20-walled")
    if args.pieces:
        pieces(tube, args.pieces)
        return
    print(
        f"fused sharp boundary, energetic, 20-walled, L = 200 nm, mode 1 at {args.amplitude:g} nm, "
        f"{args.periods:g} periods, Verlet at the stable step, Hessian of z every {args.refresh} steps, "
        f"force at the {'predicted' if args.predicted_force else 'corrected'} z"
    )
    print(
        f"{'el':>3} {'B_eff/B':>10} {'change':>9} {'drift':>8} {'max s_b':>8} {'solved':>6} {'µs/step':>8} "
        f"{'cell loop':>9} {'ratio':>6} {'library':>8} {'ratio':>6} {'implicit':>8} {'its':>4}"
    )
    last = None
    for n in args.elements:
        system = d.dynamic_beam(tube, "energetic", 200.0, n)
        beam = system.beam
        omega1 = float(d.transverse_modes(beam)[0][0])
        duration = args.periods * 2 * np.pi / omega1
        dt = d.stable_step(system)
        saves = int(np.ceil(args.periods * 64)) + 1
        q0 = d.mode_state(beam, 1, args.amplitude)
        t, tips, drift, sb, cost, n_events = run_fused(
            system,
            q0,
            duration,
            dt,
            saves,
            args.refresh,
            second_pass=not args.predicted_force,
            node_mends=args.node_mends,
            hysteresis=not args.no_hysteresis,
        )
        _, cell_cost = run_cell(system, q0, duration, dt, saves)
        lib = library_cost(system, q0, duration, dt, saves)
        period = 2 * np.pi / omega1
        # the implicit solver's own step (diffrax loop, no saves but the end) and its Newton iterations
        implicit, iterations = implicit_step(
            system, d.ImplicitMidpoint(), d.initial_state(system, q0), period / 100, 200
        )
        implicit *= 1e-6
        if not np.all(np.isfinite(tips)) or np.max(np.abs(tips)) > 10 * args.amplitude:
            first = int(np.argmax(~np.isfinite(tips) | (np.abs(tips) > 10 * args.amplitude)))
            print(
                f"{n:3d} diverged at t = {t[first]:.1f} ps (save {first} of {saves - 1}); µs/step: cell loop "
                f"{cell_cost * 1e6:.1f}, library {lib * 1e6:.1f}, implicit {implicit * 1e6:.0f} "
                f"({iterations:.2f} Newton iterations/step)",
                flush=True,
            )
            continue
        ratio = stiffness_ratio(t, tips, omega1)
        change = "" if last is None else f"{ratio - last:+.2e}"
        last = ratio
        print(
            f"{n:3d} {ratio:10.7f} {change:>9} {drift:8.1e} {sb:8.3f} {n_events:6.3f} {cost * 1e6:8.1f} "
            f"{cell_cost * 1e6:9.1f} {cost / cell_cost:6.1f} {lib * 1e6:8.1f} {cost / lib:6.1f} {implicit * 1e6:8.0f} {iterations:4.2f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
