"""Issue 13 design study, dynamics: a sharp phase boundary as condensed internal variables of an element.

A prototype, not yet part of the library (public names only, and the static study's Hermite helpers
from analysis/proto_enriched_boundary.py). The static study found that a Hermite node following the
boundary (the two-jump enrichment) converges at order 4–6. Here that node is put in the inertial beam,
energetic law, ring-down of a cantilever (rippled phase on the clamp side of a boundary):

- **Candidates.** Every element takes the least energy of three candidates: all smooth, all rippled,
  or a boundary at local x_b ∈ [X_MIN, 1 − X_MIN] h (rippled on [0, x_b]). The last splits the element
  at x_b into two Hermite sub-elements, each with its own branch energy, joined C¹ at an internal
  node. That node sits on the element's plain cubic, displaced by Δr (nm), its tangent the cubic's
  turned by Δθ. z = (x_b/h, Δr, Δθ) is minimised per element (saddle-free Newton, Jacobi-scaled, x_b
  held at a bound that the energy pushes it against). The minimum over x_b makes the driving force
  vanish (the energetic law). A boundary crosses a node, nucleates at the clamp or leaves it when the
  single-phase candidate takes over: the least of continuous functions of q is continuous, so U(q)
  is, and energy is conserved through those events.
- **Two measured traps, avoided.**
  1. A free stretch at the internal node let the short sub-element absorb a jump of stretch at no
     cost as x_b nears a node: 2e-4 of the clamp element's energy, gained by that alone, so the
     candidate did not tend to the single-phase element, and the energy jumped at every annihilation.
     The tangent therefore keeps the cubic's length.
  2. The rippled branch C|κ|^a has an infinite second derivative at κ = 0. It is continued below κ_d/4
     by a stiffer quadratic (not a softer one, which made a short rippled segment a cheap hinge in
     straight elements).
- **Dynamics.** The dynamics is the ordinary separable Hamiltonian ½ pᵀM⁻¹p + U(q), with the beam's
  constant consistent mass: the internal node is massless, its field O(h²) inside one element.
  Velocity Verlet integrates it, with the force −∂U/∂q at the internal minimum (envelope theorem).
  z is carried from step to step as the warm start. ``--slots K`` solves it only in K elements per
  step: those holding a boundary, and those where one may enter, i.e. a smooth element whose cubic's
  moment at its clamp-side node is above 0.9 M₀, or a rippled one below 1.1 M₀ at its far node.
- **Lagged variant.** ``--every N`` re-minimises z every N steps and holds it in between (or
  linearises it, with ``--linearise``), booking the energy each update releases as dissipation.
- **Lean variant (measured, rejected).** ``--newton K`` takes K unrolled Newton steps (Jacobi-
  scaled, no line search) per evaluation instead of solving to convergence. 4 and 8 elements,
  25 nm, ``--slots 2 --no-cell``: K = 1 gives B_eff/B 0.9782273 and 0.8891227 at 83 and 113
  µs/step, K = 3 0.9785604 and 0.8807586 at 245 and 243 µs/step, against the converged 0.8895865 and
  0.8882872: with an unconverged z the least candidate is the wrong one (the rippled zone stuck
  at an element's end, 50 nm on 4 elements), and the step still costs ~20–70× a bare cell step.
  analysis/proto_sharp_fused.py tracks one boundary instead.

Printed: for the energetic ring-down (20-walled, L = 200 nm, mode 1 at the given tip amplitudes,
8 periods, the stable Verlet step), B_eff/B = (ω/ω₁)² per mesh, for the sharp representation and the
cell one. The cell one is computed twice: by the library (``dr.ring_down_curve``), and by this
script's own loop as a check of the loop. Also printed: the energy drift max|E − E0|/E0 at the saves
(Verlet's own fluctuation included), the largest s_b, the cost per step, the errors against the finest
sharp mesh, and the fitted mesh orders.

Measured (2026-12-22, ``--slots 8``, 16 slots for 16 elements at 39 nm; B_eff/B, the cell column from ``dr.ring_down_curve``):

    elements   sharp 25 nm   cell 25 nm   sharp 39 nm   cell 39 nm   sharp / cell cost per step
       4        0.8895865     0.902779     0.6845772     0.689878       60–170×
       8        0.8882872     0.888102     0.6847376     0.689029      150–230×
      16        0.8881414     0.889681     0.6849633     0.686646      250–330×

At 25 nm (one boundary) the successive changes 1.30e-3 and 1.46e-4 give order 3.2; at 39 nm much of
the tube is on the Maxwell plateau (a mixture), which one boundary per element does not hold well
(docs/benchmarks.md, "Phase boundaries: the sharp interface in the dynamic beam").

Usage: python analysis/proto_sharp_dynamics.py [--elements 4 8 16 32] [--amplitudes 25 39] [--slots 8]
       [--newton K] [--every N [--linearise]] [--no-cell]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
from proto_enriched_boundary import G_W, G_XI, _hermite_derivatives

import dynelastica as d
import dynelastica.resonance as dr

# this prototype's saddle-free Newton step, since moved into the library with the split element
# (a private name: the prototypes are records of the measurements that led to it)
from dynelastica._beam.sharp import saddle_free_step  # noqa: F401  (proto_sharp_fused.py imports it from here)

SMOOTH, RIPPLED, BOUNDARY = 0, 1, 2
#: the boundary is sought in [X_MIN, 1 − X_MIN] h of its element; nearer a node the element is single-phase
X_MIN = 1e-3
NEWTON = 40


def _plain_energy(beam, dofs, rippled: bool):
    """Energy (aJ) of one element on one branch; dofs (2, 4)."""
    return _sub_element(beam, dofs[0], dofs[1], beam.mesh.element_length, rippled)


def _node_curvatures(beam, dofs):
    """κ of the element's plain cubic at its two nodes."""
    h = beam.mesh.element_length
    coef = jnp.stack([dofs[0, 0:2], dofs[0, 2:4], dofs[1, 0:2], dofs[1, 2:4]])
    dn, d2n = _hermite_derivatives(jnp.array([0.0, h]), h)
    d1, d2 = dn @ coef, d2n @ coef
    return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / jnp.sum(d1**2, -1) ** 1.5


def _rippled_energy(bending, kappa):
    """C|κ|^a continued below κ_d/4 (now the library's ``continued_rippled_energy``: |κ|^a has an
    infinite second derivative at 0, and the boundary's Newton iteration needs finite Hessians in
    straight elements too; the continuation is stiffer than the smooth phase)."""
    return bending.continued_rippled_energy(kappa)


def _sub_element(beam, node_a, node_b, length, rippled: bool):
    """Energy (aJ) of a Hermite (sub-)element of ``length`` nm between two nodes (x, y, x', y')."""
    coef = jnp.stack([node_a[0:2], node_a[2:4], node_b[0:2], node_b[2:4]])
    dn, d2n = _hermite_derivatives(length * G_XI, length)
    d1, d2 = dn @ coef, d2n @ coef
    stretch = jnp.sqrt(jnp.sum(d1**2, -1))
    kappa = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / stretch**3
    bending = beam.bending
    w = _rippled_energy(bending, kappa) if rippled else bending.smooth_energy(kappa)
    return length * jnp.sum(G_W * (0.5 * beam.axial_stiffness * (stretch - 1.0) ** 2 + w))


def _boundary_energy(beam, dofs, z):
    """Energy of the element with the boundary at x_b = z[0] h (rippled on [0, x_b]): the element is
    split at x_b into two Hermite sub-elements joined C¹ at an internal node (the space of the static
    study's two-jump enrichment, less one DOF), placed at the element's plain cubic at x_b displaced by
    z[1:3] (nm), its tangent the cubic's turned by z[3] (rad). The tangent keeps the cubic's length:
    a free stretch at the internal node would let the short sub-element absorb any jump of stretch at
    no cost as x_b nears a node (measured: 2e-4 of the element's energy gained at the clamp by that
    alone), so the candidate would not tend to the single-phase element there; the axial force, and so
    the stretch, is continuous across a phase boundary anyway."""
    h = beam.mesh.element_length
    xb = z[0] * h
    coef = jnp.stack([dofs[0, 0:2], dofs[0, 2:4], dofs[1, 0:2], dofs[1, 2:4]])
    xi = xb / h
    n = jnp.stack(
        [
            1 - 3 * xi**2 + 2 * xi**3,
            h * (xi - 2 * xi**2 + xi**3),
            3 * xi**2 - 2 * xi**3,
            h * (-(xi**2) + xi**3),
        ]
    )
    dn, _ = _hermite_derivatives(xb, h)
    t = dn @ coef
    cos, sin = jnp.cos(z[3]), jnp.sin(z[3])
    node = jnp.concatenate([n @ coef + z[1:3], jnp.stack([cos * t[0] - sin * t[1], sin * t[0] + cos * t[1]])])
    return _sub_element(beam, dofs[0], node, xb, True) + _sub_element(beam, node, dofs[1], h - xb, False)


def _solve_boundary(beam, dofs, z0, active):
    """Newton with backtracking on the element energy in z = (x_b/h, Δr, Δθ), x_b kept in [X_MIN, 1 − X_MIN]:
    (z, converged, Newton iterations)."""
    energy = lambda z: _boundary_energy(beam, dofs, z)  # noqa: E731
    lo, hi = X_MIN, 1.0 - X_MIN

    def body(state):
        z, k, _, _ = state
        e0, g = jax.value_and_grad(energy)(z)
        hess = jax.hessian(energy)(z)
        # x_b held at a bound that the energy pushes it against (projected Newton)
        held = ((z[0] <= lo) & (g[0] > 0)) | ((z[0] >= hi) & (g[0] < 0))
        free = jnp.ones(z.shape[0]).at[0].set(jnp.where(held, 0.0, 1.0))
        step, g = saddle_free_step(g, hess, free)
        decrement = -(g @ step)  # aJ: twice the predicted energy decrease
        tiny = decrement <= 1e-10 * jnp.abs(e0)  # the quadratic model is exact to roundoff: full step

        def trial(alpha):
            new = z + alpha * step
            return new.at[0].set(jnp.clip(new[0], lo, hi))

        def worse(alpha):
            e = energy(trial(alpha))
            return (alpha > 1e-6) & ~tiny & ~(e <= e0 + 1e-13 * jnp.abs(e0))

        alpha = jax.lax.while_loop(worse, lambda a: 0.5 * a, jnp.asarray(1.0))
        new = trial(alpha)
        done = decrement <= 1e-14 * jnp.abs(e0)  # after this step the error is ~ its square
        return new, k + 1, done, ~jnp.all(jnp.isfinite(new))

    def cond(state):
        _, k, done, bad = state
        return (k < NEWTON) & ~done & ~bad

    z, k, done, bad = jax.lax.while_loop(cond, body, (z0, jnp.array(0), ~active, jnp.array(False)))
    return z, done & ~bad & active, k


def _newton_fixed(beam, dofs, z0, active, iterations):
    """``iterations`` unrolled Newton steps on the element energy in z from the warm start z0 (the lean
    variant, ``--newton K``): no line search, no eigendecomposition, x_b clipped to its bounds and held
    there when the energy pushes it out; the Jacobi-scaled Hessian plus 1e-8 I (a guard against a
    singular solve, not a floor), a step that is no descent direction dropped. (z, finite, iterations)."""
    energy = lambda z: _boundary_energy(beam, dofs, z)  # noqa: E731
    lo, hi = X_MIN, 1.0 - X_MIN
    z = z0
    for _ in range(iterations):
        g = jax.grad(energy)(z)
        hess = jax.hessian(energy)(z)
        held = ((z[0] <= lo) & (g[0] > 0)) | ((z[0] >= hi) & (g[0] < 0))
        free = jnp.ones(z.shape[0]).at[0].set(jnp.where(held, 0.0, 1.0))
        g = g * free
        scale = 1.0 / jnp.sqrt(jnp.maximum(jnp.abs(jnp.diag(hess)), 1e-300))
        a = scale[:, None] * hess * scale[None, :] * free[:, None] * free[None, :]
        a = a + jnp.diag(1.0 - free) + 1e-8 * jnp.eye(z.shape[0])
        step = -scale * jnp.linalg.solve(a, scale * g)
        decrement = -(g @ step)
        new = z + jnp.where(decrement > 0, 1.0, 0.0) * step  # not a descent direction: stay
        z = new.at[0].set(jnp.clip(new[0], lo, hi))
    ok = active & jnp.all(jnp.isfinite(z))
    return jnp.where(ok, z, z0), ok, jnp.asarray(iterations) * active


class SharpEnergy:
    """U(q) of the sharp representation; the internal variables z (elements, 4) of every element are
    carried from step to step as the warm start of their Newton iteration.

    ``slots``: solve the boundary candidate only in that many elements per evaluation (those holding
    a boundary, and those where one may enter: a smooth element whose cubic's moment at its clamp-side
    node is within 10 % of M₀, or a rippled one at its far node); None solves it everywhere."""

    def __init__(self, beam, slots=None, newton=0):
        self.beam = beam
        self.slots = slots
        self.newton = newton

    def initial(self):
        n = self.beam.mesh.elements
        return jnp.tile(jnp.array([0.5, 0.0, 0.0, 0.0]), (n, 1))

    def _gate(self, dofs, choice):
        bending = self.beam.bending
        kappa = jax.vmap(lambda e: _node_curvatures(self.beam, e))(dofs)
        m0 = bending.maxwell_moment
        smooth = jnp.abs(bending.branch_moment(kappa, False))
        rippled = jnp.abs(bending.branch_moment(kappa, True))
        return (
            (choice == BOUNDARY)
            | ((choice == SMOOTH) & (smooth[:, 0] > 0.9 * m0))
            | ((choice == RIPPLED) & (rippled[:, 1] < 1.1 * m0))
        )

    def energy(self, q, z, choice=None):
        """(U, (choice per element, new z, inner iterations, boundary candidates wanted)); differentiating
        U in q gives −F_int. ``choice``: the last evaluation's, for the gate (None: solve everywhere).

        Every element takes the least of its three candidates (smooth, rippled, a boundary at the
        minimising x_b ∈ [X_MIN, 1 − X_MIN] h, held at a bound when the energy pushes it there): the
        least of continuous functions of q is continuous, so U is, and energy is conserved through
        every change of candidate (nucleation at the clamp, a boundary passing a node, annihilation).
        """
        beam = self.beam
        n = beam.mesh.elements
        nodal = beam.assemble(q)
        dofs = jnp.stack([nodal[:-1], nodal[1:]], axis=1)  # (elements, 2, 4)
        fixed = jax.lax.stop_gradient(dofs)
        if choice is None or self.slots is None:
            index = jnp.arange(n)
            wanted = jnp.array(n)
        else:
            active = self._gate(fixed, choice)
            wanted = jnp.sum(active)
            index = jnp.nonzero(active, size=self.slots, fill_value=n)[0]
        used = index < n
        safe_index = jnp.minimum(index, n - 1)
        z_slots = z[safe_index]
        if self.newton:
            solve = lambda e, z, a: _newton_fixed(beam, e, z, a, self.newton)  # noqa: E731
        else:
            solve = lambda e, z, a: _solve_boundary(beam, e, z, a)  # noqa: E731
        z1, ok, iterations = jax.vmap(solve)(fixed[safe_index], z_slots, used)
        z1 = jax.lax.stop_gradient(z1)
        e_smooth = jax.vmap(lambda e: _plain_energy(beam, e, False))(dofs)
        e_rippled = jax.vmap(lambda e: _plain_energy(beam, e, True))(dofs)
        e_slots = jax.vmap(lambda e, z: _boundary_energy(beam, e, z))(dofs[safe_index], z1)
        e_boundary = jnp.full(n, jnp.inf).at[index].set(jnp.where(ok, e_slots, jnp.inf), mode="drop")
        table = jnp.stack([e_smooth, e_rippled, e_boundary], axis=1)
        choice = jnp.argmin(jax.lax.stop_gradient(table), axis=1)
        u = jnp.sum(jnp.take_along_axis(table, choice[:, None], axis=1))
        z_next = z.at[index].set(jnp.where(ok[:, None], z1, z_slots), mode="drop")
        return u, (choice, z_next, jnp.sum(iterations), wanted)

    def force(self, q, z, choice=None):
        (u, aux), g = jax.value_and_grad(self.energy, has_aux=True)(q, z, choice)
        return -g, u, aux

    def boundary(self, choice, z):
        """s_b (nm): the right end of the rippled run from the clamp."""
        h = self.beam.mesh.element_length
        e = jnp.arange(choice.size)
        ends = jnp.where(
            choice == BOUNDARY, (e + z[:, 0]) * h, jnp.where(choice == RIPPLED, (e + 1.0) * h, 0.0)
        )
        return jnp.max(ends)


def run_sharp(system, q0, duration, dt, saves, slots=None, newton=0):
    """Undamped Verlet from rest at q0: (t, tip y, energy drift, s_b max, inner iterations/step, wall
    per step, most boundary candidates wanted at once)."""
    beam = system.beam
    sharp = SharpEnergy(beam, slots, newton)
    minv = jnp.linalg.inv(beam.mass_matrix())
    per_save = int(np.ceil(duration / (saves - 1) / dt))
    h = duration / (saves - 1) / per_save
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    f0, u0, (choice, z, _, _) = SharpEnergy(beam, slots).force(q0, sharp.initial())  # converged start

    def step(carry, _):
        q, p, f, choice, z, count, most = carry
        p_half = p + 0.5 * h * f
        q = q + h * (minv @ p_half)
        f, u, (choice, z, it, wanted) = sharp.force(q, z, choice)
        p = p_half + 0.5 * h * f
        return (q, p, f, choice, z, count + it, jnp.maximum(most, wanted)), None

    @jax.jit
    def segment(carry):
        carry, _ = jax.lax.scan(step, carry, None, length=per_save)
        q, p, f, choice, z, *_ = carry
        u, _ = sharp.energy(q, z)
        return carry, (q[tip], 0.5 * p @ (minv @ p) + u, sharp.boundary(choice, z))

    @jax.jit
    def run(carry):
        return jax.lax.scan(lambda c, _: segment(c), carry, None, length=saves - 1)

    carry = (q0, jnp.zeros_like(q0), f0, choice, z, jnp.array(0), jnp.array(0))
    run = run.lower(carry).compile()  # compiled ahead, so that the wall time is the run's alone
    start = time.perf_counter()
    carry, (tips, energies, sb) = jax.block_until_ready(run(carry))
    wall = time.perf_counter() - start
    tips = np.concatenate([[float(q0[tip])], np.asarray(tips)])
    energies = np.asarray(energies)
    steps = (saves - 1) * per_save
    t = np.linspace(0.0, duration, saves)
    drift = np.max(np.abs(energies - float(u0))) / float(u0)
    return (
        t,
        tips,
        drift,
        float(np.max(np.asarray(sb))),
        float(carry[-2]) / steps,
        wall / steps,
        int(carry[-1]),
    )


def _sensitivity(beam, dofs, z):
    """dz*/d(dofs) (4, 8) of one element's internal minimum (implicit function theorem), x_b's row
    zero where it is held at a bound."""
    energy = lambda e, z: _boundary_energy(beam, e, z)  # noqa: E731
    h_zz = jax.hessian(energy, argnums=1)(dofs, z)
    h_zq = jax.jacfwd(jax.grad(energy, argnums=1), argnums=0)(dofs, z).reshape(z.size, -1)
    held = (z[0] <= X_MIN * 1.0001) | (z[0] >= (1 - X_MIN) * 0.9999)
    free = jnp.ones(z.size).at[0].set(jnp.where(held, 0.0, 1.0))
    h_zz = h_zz * free[:, None] * free[None, :] + jnp.diag(1.0 - free)
    return -jnp.linalg.solve(h_zz, h_zq * free[:, None])


def lagged_parts(system, slots, every, h, linearise=False):
    """(linearised, force, update, block) of :func:`run_lagged`; without ``linearise`` the slots' z is
    held (S = 0) between updates."""
    beam = system.beam
    n = beam.mesh.elements
    sharp = SharpEnergy(beam, slots)
    minv = jnp.linalg.inv(beam.mass_matrix())

    def element_dofs(q):
        nodal = beam.assemble(q)
        return jnp.stack([nodal[:-1], nodal[1:]], axis=1)

    def linearised(q, frozen):
        """U(q) with the candidates held and the slots' z linearised about the last update."""
        choice, index, z_u, sens, dofs_u = frozen
        dofs = element_dofs(q)
        safe_index = jnp.minimum(index, n - 1)
        moved = (dofs[safe_index] - dofs_u).reshape(index.size, -1)
        z_lin = z_u + jnp.einsum("kij,kj->ki", sens, moved)
        z_lin = z_lin.at[:, 0].set(jnp.clip(z_lin[:, 0], X_MIN, 1 - X_MIN))  # continuous, kinked there
        e_smooth = jax.vmap(lambda e: _plain_energy(beam, e, False))(dofs)
        e_rippled = jax.vmap(lambda e: _plain_energy(beam, e, True))(dofs)
        e_slots = jax.vmap(lambda e, z: _boundary_energy(beam, e, z))(dofs[safe_index], z_lin)
        e_boundary = jnp.zeros(n).at[index].set(e_slots, mode="drop")
        return jnp.sum(
            jnp.where(choice == SMOOTH, e_smooth, jnp.where(choice == RIPPLED, e_rippled, e_boundary))
        )

    force = jax.grad(lambda q, frozen: -linearised(q, frozen))

    def update(q, z, choice):
        """Re-minimise at q: (U, z, the frozen state for ``linearised``)."""
        u, (choice, z, _, _) = sharp.energy(q, z, choice)
        index = jnp.nonzero(choice == BOUNDARY, size=slots, fill_value=n)[0]
        safe_index = jnp.minimum(index, n - 1)
        dofs_u = element_dofs(q)[safe_index]
        sens = jax.vmap(lambda e, z: _sensitivity(beam, e, z))(dofs_u, z[safe_index])
        sens = jnp.where((index < n)[:, None, None] & linearise, sens, 0.0)  # unused slots: finite
        return u, z, (choice, index, z[safe_index], sens, dofs_u)

    def block(carry, _):
        q, p, f, z, frozen, released = carry

        def kick_drift_kick(c, _):
            q, p, f = c
            p_half = p + 0.5 * h * f
            q = q + h * (minv @ p_half)
            f = force(q, frozen)
            return (q, p_half + 0.5 * h * f, f), None

        (q, p, f), _ = jax.lax.scan(kick_drift_kick, (q, p, f), None, length=every)
        before = linearised(q, frozen)
        after, z, frozen = update(q, z, frozen[0])
        return (q, p, force(q, frozen), z, frozen, released + before - after), None

    return linearised, force, update, block


def run_lagged(system, q0, duration, dt, saves, slots, every, linearise=False):
    """The lagged scheme: every ``every`` steps the internal state is re-minimised at the current q
    (warm-started Newton) together with its sensitivity S = dz*/dq; in between, Verlet runs on the
    smooth potential U(q; z* + S (q − q_u)) with the candidates held. The energy an update releases,
    U(q; linearised) − U(q; re-minimised) ≥ 0 (O(|q − q_u|⁴) while the candidates stay), is booked as
    dissipation, so that KE + U + released is conserved as for any potential. Returns (t, tip y,
    energy drift, released per period / peak energy, s_b max, wall per step)."""
    beam = system.beam
    sharp = SharpEnergy(beam, slots)
    minv = jnp.linalg.inv(beam.mass_matrix())
    per_save = int(np.ceil(duration / (saves - 1) / dt / every)) * every
    h = duration / (saves - 1) / per_save
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    linearised, force, update, block = lagged_parts(system, slots, every, h, linearise)

    @jax.jit
    def segment(carry):
        carry, _ = jax.lax.scan(block, carry, None, length=per_save // every)
        q, p, f, z, frozen, released = carry
        total = 0.5 * p @ (minv @ p) + linearised(q, frozen) + released
        return carry, (q[tip], total, released, sharp.boundary(frozen[0], z))

    @jax.jit
    def run(carry):
        return jax.lax.scan(lambda c, _: segment(c), carry, None, length=saves - 1)

    _, (choice, z, _, _) = sharp.energy(q0, sharp.initial())
    u0, z, frozen = update(q0, z, choice)
    carry = (q0, jnp.zeros_like(q0), force(q0, frozen), z, frozen, jnp.array(0.0))
    run = run.lower(carry).compile()
    start = time.perf_counter()
    _, (tips, totals, released, sb) = jax.block_until_ready(run(carry))
    wall = time.perf_counter() - start
    tips = np.concatenate([[float(q0[tip])], np.asarray(tips)])
    drift = np.max(np.abs(np.asarray(totals) - float(u0))) / float(u0)
    periods = duration / (2 * np.pi / float(d.transverse_modes(beam)[0][0]))
    loss = float(np.asarray(released)[-1]) / float(u0) / periods
    t = np.linspace(0.0, duration, saves)
    return t, tips, drift, loss, float(np.max(np.asarray(sb))), wall / ((saves - 1) * per_save)


def cell_step(beam, minv, h):
    """One kick–drift–kick Verlet step (a ``lax.scan`` body on (q, p, F)) with the library's cell
    force: the bare-loop baseline of the prototypes."""

    def step(carry, _):
        q, p, f = carry
        p_half = p + 0.5 * h * f
        q = q + h * (minv @ p_half)
        f = beam.internal_force(q)
        return (q, p_half + 0.5 * h * f, f), None

    return step


def run_cell(system, q0, duration, dt, saves):
    """The same loop with the library's cell (Gauss-point w**) force: a check of the loop against
    ``dr.ring_down_curve`` and the cost-per-step baseline."""
    beam = system.beam
    minv = jnp.linalg.inv(beam.mass_matrix())
    per_save = int(np.ceil(duration / (saves - 1) / dt))
    h = duration / (saves - 1) / per_save
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])

    step = cell_step(beam, minv, h)

    @jax.jit
    def run(carry):
        def segment(c, _):
            c, _ = jax.lax.scan(step, c, None, length=per_save)
            return c, c[0][tip]

        return jax.lax.scan(segment, carry, None, length=saves - 1)

    carry = (q0, jnp.zeros_like(q0), beam.internal_force(q0))
    run = run.lower(carry).compile()
    start = time.perf_counter()
    _, tips = jax.block_until_ready(run(carry))
    wall = time.perf_counter() - start
    return np.concatenate([[float(q0[tip])], np.asarray(tips)]), wall / ((saves - 1) * per_save)


def stiffness_ratio(t, tips, omega1):
    record = dr.ring_down(t, tips)
    return float((np.mean(record.angular_frequency) / omega1) ** 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32])
    parser.add_argument("--amplitudes", type=float, nargs="+", default=[25.0, 39.0])
    parser.add_argument("--length", type=float, default=200.0)
    parser.add_argument("--periods", type=float, default=8.0)
    parser.add_argument("--no-cell", action="store_true", help="skip the cell runs")
    parser.add_argument("--slots", type=int, default=None, help="boundary candidates per evaluation")
    parser.add_argument(
        "--newton",
        type=int,
        default=0,
        help="lean variant: K unrolled Newton steps per evaluation (0: to convergence)",
    )
    parser.add_argument(
        "--every",
        type=int,
        default=0,
        help="lagged scheme: update the internal state every N steps (0: exact)",
    )
    parser.add_argument(
        "--linearise", action="store_true", help="lagged scheme: z linearised between updates"
    )
    args = parser.parse_args()
    tube = d.Tube.from_preset("20-walled")
    rows = {}
    for n in args.elements:
        system = d.dynamic_beam(tube, "energetic", args.length, n)
        beam = system.beam
        omega1 = float(d.transverse_modes(beam)[0][0])
        duration = args.periods * 2 * np.pi / omega1
        dt = d.stable_step(system)
        saves = int(np.ceil(args.periods * 64)) + 1
        if not args.no_cell:
            curve = dr.ring_down_curve(system, args.amplitudes, periods=args.periods)
        for k, a in enumerate(args.amplitudes):
            q0 = d.mode_state(beam, 1, a)
            if args.every:
                t, tips, drift, loss, sb, cost = run_lagged(
                    system, q0, duration, dt, saves, args.slots or 3, args.every, args.linearise
                )
                detail = f"released {loss:.1e} of U0 per period (updates every {args.every} steps)"
            else:
                t, tips, drift, sb, inner, cost, wanted = run_sharp(
                    system, q0, duration, dt, saves, args.slots, args.newton
                )
                detail = f"{inner:.2f} inner iterations/step, ≤ {wanted} boundary candidates"
            row = dict(sharp=stiffness_ratio(t, tips, omega1), drift=drift, sb=sb, cost=cost)
            if not args.no_cell:
                cell_tips, cell_cost = run_cell(system, q0, duration, dt, saves)
                row.update(
                    library=float((curve.angular_frequency[k] / omega1) ** 2),
                    cell=stiffness_ratio(t, cell_tips, omega1),
                    cell_cost=cell_cost,
                )
            rows[(n, a)] = row
            extra = (
                f" | cell {row['cell']:.6f} (library {row['library']:.6f}), {row['cell_cost'] * 1e6:.1f} µs/step"
                if not args.no_cell
                else ""
            )
            print(
                f"{n:3d} el, {a:g} nm: sharp B_eff/B {row['sharp']:.7f}, energy drift {drift:.1e}, "
                f"max s_b {sb:.3f} nm, {cost * 1e6:.1f} µs/step, {detail}{extra}",
                flush=True,
            )
    finest = args.elements[-1]
    print(f"\nerrors against the sharp {finest}-element value")
    for a in args.amplitudes:
        ref = rows[(finest, a)]["sharp"]
        ns = np.array(args.elements[:-1], dtype=float)
        errors = np.array([abs(rows[(n, a)]["sharp"] - ref) for n in args.elements[:-1]])
        line = "  ".join(f"{int(n)}: {e:.2e}" for n, e in zip(ns, errors, strict=True))
        print(f"  {a:g} nm sharp: {line}")
        if not args.no_cell:
            cell = np.array([abs(rows[(n, a)]["cell"] - ref) for n in args.elements])
            print(
                "  "
                + f"{a:g} nm cell:  "
                + "  ".join(f"{n}: {e:.2e}" for n, e in zip(args.elements, cell, strict=True))
            )
        keep = errors > 0
        if keep.sum() >= 2:
            print(
                f"    fitted order (sharp): {-np.polyfit(np.log(ns[keep]), np.log(errors[keep]), 1)[0]:.2f}"
            )


if __name__ == "__main__":
    main()
