"""Issue 13 design study: the per-step cost floor of a sharp boundary carried as explicit state.

The condensed prototype (analysis/proto_sharp_dynamics.py) minimises an element's internal node
(x_b, Δr, Δθ) inside every force evaluation; measured (its ``--newton K`` variant), an inner Newton
iteration costs 50–100 µs on this CPU (XLA's per-operation overhead on 4-variable Hessians),
against ~4 µs for a whole bare cell step and ~8 µs for the library's. This script measures what the
alternative costs, before building it: the internal node as a genuine generalised coordinate with
inertia, so that no inner solve is left. Per boundary slot the state is

- e ∈ R⁴, the internal node's deviation (Δr, Δr') from the element's cubic at x_b: the element is
  two Hermite sub-elements joined C¹ there (the two-jump space of the static design study), and
  e is integrated by Verlet with its consistent mass (blocks B(x_b), D(x_b) coupling it to the
  element's 8 DOFs and to itself, from the sub-elements' shape functions);
- x_b, the boundary's position in its element, moved by one Newton step of the energetic law's
  f = −∂U/∂x_b = 0 per time step (no iteration: the step is O(Δt) from the last root).

The mass matrix [[M, B], [Bᵀ, D]] is applied by its Schur complement on e (M⁻¹ dense and constant,
as in the library; one 4×4 solve per slot and step). The kinetic terms in ẋ_b (the field moves with
the boundary), a boundary crossing a node, nucleation and annihilation are not here: this is the
cost of the arithmetic that every step must do, not a correct integrator, so it prints no accuracy.

Printed per mesh: µs per step of the cell Verlet loop (the library's w** at the Gauss points, dense
M⁻¹, as analysis/proto_sharp_dynamics.py's ``run_cell``) and of the explicit-state step with K
slots, the ratio, median of ``--repeat`` compiled runs of ``--steps`` steps.

Measured (2026-12-22, ``--elements 8 --slots 1 --steps 5000 --repeat 3``): cell 4.27 µs, explicit
43.85 µs, 10.3× (docs/benchmarks.md, "Phase boundaries: what a sharp step costs").

Usage: python analysis/proto_sharp_explicit_cost.py [--elements 8 16] [--slots 1 2] [--steps 20000]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
from proto_enriched_boundary import G_W, G_XI, _hermite_derivatives
from proto_sharp_dynamics import _sub_element, cell_step
from proto_sharp_fused import _shape

import dynelastica as d


def _coef(node_a, node_b):
    return jnp.stack([node_a[0:2], node_a[2:4], node_b[0:2], node_b[2:4]])


def _values(x, h):
    """N (…, 4) at arc length x ∈ [0, h] nm of an element of length h (``_shape`` takes ξ = x/h)."""
    return _shape(x / h, h)[0]


def _internal_node(dofs, xb, e, h):
    coef = _coef(dofs[0], dofs[1])
    dn, _ = _hermite_derivatives(xb, h)
    return jnp.concatenate([_values(xb, h) @ coef, dn @ coef]) + e


def _enriched_energy(beam, dofs, xb, e):
    h = beam.mesh.element_length
    node = _internal_node(dofs, xb, e, h)
    return _sub_element(beam, dofs[0], node, xb, True) + _sub_element(beam, node, dofs[1], h - xb, False)


def _mass_blocks(beam, xb):
    """(B (8, 4), D (4, 4)) per scalar component pair, zg: ∫ N_elemᵀ N_mid and ∫ N_midᵀ N_mid over the
    element, N_mid the sub-elements' shape functions of the internal node (value, slope)."""
    h = beam.mesh.element_length
    rho = beam.mass_per_length
    blocks_b, blocks_d = 0.0, 0.0
    for start, length, cols in ((0.0, xb, (2, 3)), (xb, h - xb, (0, 1))):
        x = start + length * G_XI
        n_elem = _values(x, h)  # (g, 4)
        n_sub = _values(x - start, length)[:, cols]  # (g, 2)
        w = rho * length * G_W
        blocks_b = blocks_b + jnp.einsum("g,gi,gj->ij", w, n_elem, n_sub)
        blocks_d = blocks_d + jnp.einsum("g,gi,gj->ij", w, n_sub, n_sub)
    return blocks_b, blocks_d


def explicit_step(system, slots, h):
    beam = system.beam
    n = beam.mesh.elements
    minv = jnp.linalg.inv(beam.mass_matrix())

    def energy(q, e, xb, index):
        nodal = beam.assemble(q)
        dofs = jnp.stack([nodal[:-1], nodal[1:]], axis=1)
        cell = jax.vmap(lambda el: beam.element_energy(el))(dofs)
        enriched = jax.vmap(lambda el, x, ee: _enriched_energy(beam, el, x, ee))(dofs[index], xb, e)
        return jnp.sum(cell) - jnp.sum(cell[index]) + jnp.sum(enriched)

    force = jax.grad(lambda q, e, xb, index: -energy(q, e, xb, index), argnums=(0, 1))

    def local(q, e, xb, index):
        """∂U/∂x_b and ∂²U/∂x_b² of the slots' elements alone (x_b enters nothing else)."""
        nodal = beam.assemble(q)
        dofs = jnp.stack([nodal[:-1], nodal[1:]], axis=1)[index]
        one = lambda el, x, ee: _enriched_energy(beam, el, x, ee)  # noqa: E731
        g = jax.vmap(jax.grad(one, argnums=1))
        gg = jax.vmap(jax.grad(jax.grad(one, argnums=1), argnums=1))
        return g(dofs, xb, e), gg(dofs, xb, e)

    free = np.asarray(beam.free)
    dof_of = np.full(4 * beam.mesh.nodes, -1)
    dof_of[free] = np.arange(free.size)
    # the slot element's 8 nodal DOFs (x, y, x', y' of both nodes) in the free vector (a fixed DOF: -1)
    element_dofs = jnp.asarray(np.stack([dof_of[4 * k : 4 * k + 8] for k in range(n)]))

    def velocity(p, pe, xb, index):
        """[[M, B], [Bᵀ, D]]⁻¹ (p, pe) by the Schur complement on the slots' e."""
        y = minv @ p
        vq, ve = y, []
        for k in range(slots):
            blocks_b, blocks_d = _mass_blocks(beam, xb[k])
            rows = element_dofs[index[k]]
            # element DOFs (x_a, y_a, x'_a, y'_a, x_b, …) against e (Δx, Δy, Δx', Δy'), per component
            big_b = jnp.zeros((8, 4))
            big_d = jnp.zeros((4, 4))
            for c in range(2):
                r = jnp.array([c, 2 + c, 4 + c, 6 + c])
                s = jnp.array([c, 2 + c])
                big_b = big_b.at[r[:, None], s[None, :]].set(blocks_b)
                big_d = big_d.at[s[:, None], s[None, :]].set(blocks_d)
            valid = rows >= 0
            safe = jnp.where(valid, rows, 0)
            big_b = jnp.where(valid[:, None], big_b, 0.0)
            minv_b = minv[:, safe] @ big_b  # a gather of 8 columns, not a scatter into (dofs, 4)
            schur = big_d - big_b.T @ minv_b[safe]
            delta = jnp.linalg.solve(schur, pe[k] - big_b.T @ y[safe])
            vq = vq - minv_b @ delta
            ve.append(delta)
        return vq, jnp.stack(ve)

    def step(carry, _):
        q, p, e, pe, xb, index, fq, fe = carry
        p_half, pe_half = p + 0.5 * h * fq, pe + 0.5 * h * fe
        vq, ve = velocity(p_half, pe_half, xb, index)
        q, e = q + h * vq, e + h * ve
        length = beam.mesh.element_length
        g, gg = local(q, e, xb, index)
        xb = jnp.clip(xb - g / jnp.where(gg > 0, gg, jnp.inf), 1e-3 * length, (1 - 1e-3) * length)
        fq, fe = force(q, e, xb, index)
        return (q, p_half + 0.5 * h * fq, e, pe_half + 0.5 * h * fe, xb, index, fq, fe), None

    def start(q0):
        e = jnp.zeros((slots, 4))
        xb = jnp.full(slots, 0.5 * beam.mesh.element_length)
        index = jnp.arange(slots)
        fq, fe = force(q0, e, xb, index)
        return (q0, jnp.zeros_like(q0), e, jnp.zeros_like(e), xb, index, fq, fe)

    return step, start


def bare_cell_step(system, h):
    beam = system.beam
    step = cell_step(beam, jnp.linalg.inv(beam.mass_matrix()), h)
    return step, lambda q0: (q0, jnp.zeros_like(q0), beam.internal_force(q0))


def timed(step, carry, steps, repeat):
    run = jax.jit(lambda c: jax.lax.scan(step, c, None, length=steps)[0]).lower(carry).compile()
    walls = []
    for _ in range(repeat):
        start = time.perf_counter()
        out = jax.block_until_ready(run(carry))
        walls.append(time.perf_counter() - start)
    finite = bool(np.all(np.isfinite(np.asarray(out[0]))))
    return float(np.median(walls)) / steps, finite


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[8, 16])
    parser.add_argument("--slots", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--amplitude", type=float, default=25.0, help="nm, mode-1 start")
    args = parser.parse_args()
    tube = d.Tube.from_preset("20-walled")
    print("per-step cost, Verlet, energetic law, 20-walled, L = 200 nm (median of compiled runs)")
    print(f"{'elements':>8} {'cell µs':>8} {'slots':>5} {'explicit µs':>11} {'ratio':>6} {'finite':>6}")
    for n in args.elements:
        system = d.dynamic_beam(tube, "energetic", 200.0, n)
        dt = 0.5 * d.stable_step(system)  # the enriched sub-elements are shorter: a safe step for timing
        q0 = d.mode_state(system.beam, 1, args.amplitude)
        step, start = bare_cell_step(system, dt)
        cell, _ = timed(step, start(q0), args.steps, args.repeat)
        for k in args.slots:
            step, start = explicit_step(system, k, dt)
            cost, finite = timed(step, start(q0), args.steps, args.repeat)
            print(
                f"{n:8d} {cell * 1e6:8.2f} {k:5d} {cost * 1e6:11.2f} {cost / cell:6.2f} {finite!s:>6}",
                flush=True,
            )


if __name__ == "__main__":
    main()
