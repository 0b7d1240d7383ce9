"""A sharp phase boundary: one element split at the boundary (docs/dynamics.md §1.1).

The relaxed energy w** sampled at Gauss points (the cell representation) knows a boundary only to
a Gauss cell. Across a boundary the moment is continuous and the curvature jumps (κ₁ → κ₂) and so
does its slope; a curvature smooth inside an element cannot hold that (docs/benchmarks.md, "Phase
boundaries: a design study": the relaxed energy integrated exactly stalls at ~1e-3 in the tip). A
Hermite node can: the two cubics that meet at a node are joined C¹ only. So the element that holds
the boundary is split at x_b = ξ h into two Hermite sub-elements, rippled (the rippled branch
C|κ|^a) on [0, x_b] and smooth (½Bκ²) on [x_b, h], joined C¹ at an internal node (the static
study's two-jump enrichment: tip order 5, s_b order 6). Every other element has its branch's energy
at its Gauss points: rippled before the boundary, smooth after it.

The internal variables z = (ξ, u_t, u_n, v) of the split element: the internal node is the
element's cubic at x_b displaced by u_t x̄ along the cubic's tangent and u_n x̄² across it (nm),
with its tangent turned by v x̄ (rad), x̄ = x_b (h − x_b)/h, so that all vanish at the element's
nodes as a curvature jump's would (measured in analysis/proto_sharp_fused.py: unscaled, one Newton
step near a node left a finite turn on a 0.05 nm sub-element and the energy ×8). Along the
tangent x̄, not x̄²: the least energy's shift along it falls as x̄ towards a node (measured, 8
elements at 20 nm: with x̄² its coefficient grew as 1/ξ, 0.09 at ξ = 1e-5, and Newton near the clamp
wandered; with x̄ it is 2.27e-5 from ξ = 1e-5 to 1e-3). The tangent keeps the cubic's length (a
free stretch there let a short sub-element absorb a jump of stretch at no cost: 2e-4 of the
element's energy, analysis/proto_sharp_dynamics.py). The internal node is massless: z is fixed by
∂U/∂z = 0, which for ξ is the energetic law's f = 0 at the boundary. In the implicit solver z1 is a
set of unknowns of the Newton iteration next to q1 (dynelastica/_dynamics/implicit_sharp.py).

Scope of this first version (issue 13): one boundary, its rippled side towards s = 0 (a cantilever
rippling from its clamp: the mode-1 ring-down, the tip and side loads of the default scenes); no
Maxwell-plateau mixtures. The frictional law's boundary moves at its thresholds (``place``'s
``force``, the step's return mapping in dynelastica/_dynamics/implicit_sharp.py), a rate-dependent
law's by its drag (``place``'s ``potential``, the same module). The boundary
always exists: at s = 0 it waits at ξ = X_MIN.
:func:`boundary_events` moves the boundary across nodes after a step, and books the energy of
each such move.
The split element's internal node and energy, functions of its 8 DOFs and z alone, are in
dynelastica/_beam/split.py.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array

from .mesh import GAUSS_WEIGHTS
from .small import saddle_free_step
from .split import ALONG, split_energy

#: ξ is kept in [X_MIN, 1 − X_MIN] (a sub-element of zero length has no energy); at s = 0 a
#: boundary waits at X_MIN h (5e-4 nm on 50 nm elements) before it nucleates
X_MIN = 1e-5
#: iterations of the local solve that places a boundary in an element
LOCAL_ITERATIONS = 30


class SharpBoundary(eqx.Module):
    """The sharp-boundary state of an energetic beam (the ``phase`` of its :class:`State`).

    Attributes:
        active: 1 where the element is split (always, as built by the library; 0 would leave the
            boundary on the element's first node, where the mesh holds the curvature jump as it is).
        element: the element that holds it; the elements before it are rippled, those after smooth.
        z: (ξ, u_t, u_n, v) of its internal node (module docstring); the boundary is at
            s_b = (element + ξ) h.
        speed: nm/ps, the boundary's mean speed over the last step, and ``step`` (ps) that step's
            size (0: none yet): a rate-dependent law's two-step rule (BDF2,
            dynelastica/_dynamics/implicit_sharp.py); carried unchanged by the other laws.
    """

    active: Array
    element: Array
    z: Array
    speed: Array
    step: Array

    def __init__(self, active, element, z, speed=0.0, step=0.0):
        # stored as floats: diffrax interpolates the state linearly between steps for its saves;
        # read back by rounding (``on``, ``index``)
        self.active = jnp.asarray(active, dtype=float)
        self.element = jnp.asarray(element, dtype=float)
        self.z = jnp.asarray(z, dtype=float)
        self.speed = jnp.asarray(speed, dtype=float)
        self.step = jnp.asarray(step, dtype=float)

    @property
    def on(self):
        """Whether a boundary sits inside an element (bool)."""
        return self.active > 0.5

    @property
    def index(self):
        """The element that holds it (int)."""
        return jnp.round(self.element).astype(int)


def element_dofs(beam, q, element):
    """(2, 4) DOFs of ``element`` (traced index) from the free coordinates ``q``."""
    return jax.lax.dynamic_slice_in_dim(beam.assemble(q), element, 2, axis=0)


def branch_element_energies(beam, q):
    """Energy (aJ) of every element on the smooth and on the rippled branch, each (elements,)."""
    strain, kappa = beam.strains(q)
    axial = 0.5 * beam.axial_stiffness * strain**2
    weights = beam.mesh.element_length * GAUSS_WEIGHTS[None, :]
    smooth = jnp.sum(weights * (axial + beam.bending.smooth_energy(kappa)), axis=1)
    rippled = jnp.sum(weights * (axial + beam.bending.continued_rippled_energy(kappa)), axis=1)
    return smooth, rippled


def branch_element_stiffness(beam, q, boundary: SharpBoundary):
    """Element Hessians (elements, 8, 8) with the branch of each element: rippled before the
    boundary's element, smooth from it on (its own block is replaced by the caller). Measured: the
    relaxed law's Hessians here (zero bending stiffness on the Maxwell plateau, where the smooth
    branch has B) left the first 8-element step's Newton iteration stalled at |R|² = 2e2."""
    rippled = (jnp.arange(beam.mesh.elements) < boundary.index)[:, None]

    def density(kappa):
        return jnp.where(
            rippled, beam.bending.continued_rippled_energy(kappa), beam.bending.smooth_energy(kappa)
        )

    return beam.element_stiffness(q, bending_density=density)


def _outside(beam, branches, boundary: SharpBoundary):
    """:func:`outside_energy` from the elements' (smooth, rippled) energies ``branches``."""
    smooth, rippled = branches
    e = jnp.arange(beam.mesh.elements)
    k = boundary.index
    plain = jnp.sum(jnp.where(e < k, rippled, smooth))
    return plain - jnp.where(boundary.on, smooth[jnp.minimum(k, beam.mesh.elements - 1)], 0.0)


def outside_energy(beam, q, boundary: SharpBoundary):
    """U(q), aJ, of every element but the split one: the elements before the boundary's on the
    rippled branch, those after it on the smooth one (its own smooth where it is not split)."""
    return _outside(beam, branch_element_energies(beam, q), boundary)


def _own_energy(beam, q, boundary: SharpBoundary):
    """The split element's energy (aJ) at ``q``, 0 with the boundary on its first node."""
    dofs = element_dofs(beam, q, jnp.minimum(boundary.index, beam.mesh.elements - 1))
    return jnp.where(boundary.on, split_energy(beam, dofs, boundary.z), 0.0)


def sharp_energy(beam, q, boundary: SharpBoundary):
    """U(q, z), aJ: :func:`outside_energy` and the split element's (active), or its smooth energy
    (the boundary on its first node)."""
    return outside_energy(beam, q, boundary) + _own_energy(beam, q, boundary)


def energy_released(beam, q, old: SharpBoundary, new: SharpBoundary):
    """U(q, old) − U(q, new), aJ, at the same ``q``: the elements' branch energies evaluated once,
    the two split elements in one vmapped evaluation (two :func:`sharp_energy` calls evaluated both
    twice)."""
    branches = branch_element_energies(beam, q)
    both = jax.tree_util.tree_map(lambda a, b: jnp.stack([a, b]), old, new)
    energies = jax.vmap(lambda b: _outside(beam, branches, b) + _own_energy(beam, q, b))(both)
    return energies[0] - energies[1]


def between_steps(beam, q, boundary: SharpBoundary, hold: bool = False) -> SharpBoundary:
    """The boundary of a state diffrax interpolated linearly between two steps (at its save times),
    at coordinates ``q``. Across a node crossing the two steps' elements differ by one, and
    ``element`` and ξ interpolated apart put the boundary anywhere in either element (measured,
    the 12-element rate → 0 cantilever: saves 5 nm off both steps' boundaries, and audit jumps of
    0.6 % of the largest energy that the next save undid); their sum element + ξ is the
    interpolated position s_b/h itself. The element that holds that position is split there, and
    z is placed at its least energy at ``q`` (:func:`place`, from that ξ), as the step leaves z at
    its own q: the energetic law's boundary at the interpolated coordinates (the same run's audit:
    2.3e-5 of the largest energy, against 2.3e-4 with the internal node zeroed and 4.9e-4 with it
    interpolated between the two elements). With ``hold`` (a frictional boundary, which need not sit
    at f = 0) ξ is kept as interpolated and only the internal node is placed. Within one element,
    and at a step's own time, the boundary is kept as interpolated."""
    crossing = jnp.abs(boundary.element - jnp.round(boundary.element)) > 1e-9
    s = boundary.element + boundary.z[0]
    element = jnp.where(
        crossing, jnp.clip(jnp.floor(s), 0, beam.mesh.elements - 1), jnp.round(boundary.element)
    )

    def placed(z):
        xi = jnp.clip(s - element, X_MIN, 1.0 - X_MIN)
        dofs = element_dofs(beam, q, element.astype(int))
        return place(beam, dofs, jnp.zeros(4).at[0].set(xi), hold=hold)[0]

    z = jax.lax.cond(crossing, placed, lambda z: z, boundary.z)
    return SharpBoundary(boundary.active, element, z, boundary.speed, boundary.step)


def position(beam, q, boundary: SharpBoundary):
    """s_b, nm: inside the split element, or on its first node; 0 without a boundary, L for a tube
    rippled throughout."""
    return (boundary.index + jnp.where(boundary.on, boundary.z[0], 0.0)) * beam.mesh.element_length


def rippled_length(beam, q, boundary: SharpBoundary):
    """Reference length of rippled tube, nm: the rippled run [0, s_b]."""
    return position(beam, q, boundary)


def _placed_energy(beam, dofs, force, potential):
    """What :func:`place` minimises over z: U of the split element, + f x_b or + Φ(ξ)."""
    if potential is not None:
        return lambda z: split_energy(beam, dofs, z) + potential(z[0])
    if force is None:  # the energetic law (no term at all: its numbers as before the frictional law)
        return lambda z: split_energy(beam, dofs, z)
    return lambda z: split_energy(beam, dofs, z) + (beam.mesh.element_length * force) * z[0]


def place(beam, dofs, z0, hold=False, force=None, potential=None, early=False):
    """The least energy of the split element over z at fixed nodes, ξ in [X_MIN, 1 − X_MIN] (held at
    a bound the energy pushes it against; held where it is, the internal node alone placed, with
    ``hold``): (z, converged). With a driving ``force`` f (aJ/nm) the least of U + f x_b: where the
    boundary moves at f (a frictional threshold), −∂U/∂s_b = f. With a ``potential`` Φ(ξ) (aJ, a
    function of ξ alone) the least of U + Φ: a rate-dependent law's step, −∂U/∂s_b = Φ'(ξ)/h.
    ``early``: stop after a full Newton step from a decrement ≤ 1e-8 |U| (for a step's iterates,
    whose z the next update corrects)."""
    energy = _placed_energy(beam, dofs, force, potential)
    value_and_grad = jax.value_and_grad(energy)
    lo, hi = X_MIN, 1.0 - X_MIN

    def derivatives(z):
        # U, ∇U and the Hessian in one forward-over-reverse pass over the 4 unit tangents (measured,
        # 8 elements: 38 against 46 µs for value_and_grad and jax.hessian apart)
        (e, g), (_, hess) = jax.vmap(
            lambda t: jax.jvp(value_and_grad, (z,), (t,)), out_axes=((None, None), 0)
        )(jnp.eye(4))
        if potential is not None:  # a drag φ ∝ |ṡ|^n, n < 1, is infinitely stiff at ṡ = 0: ξ a tiny step
            bad = ~jnp.isfinite(hess)
            hess = jnp.where(bad, 0.0, hess)
            stiff = 1e6 * jnp.maximum(jnp.max(jnp.abs(jnp.diag(hess))), 1.0)
            hess = hess.at[0, 0].add(jnp.where(jnp.any(bad), stiff, 0.0))
        return e, g, hess

    def body(state):
        z, k, _ = state
        e0, g, hess = derivatives(z)
        held = hold | ((z[0] <= lo) & (g[0] > 0)) | ((z[0] >= hi) & (g[0] < 0))
        free = jnp.ones(4).at[0].set(jnp.where(held, 0.0, 1.0))
        step, g = saddle_free_step(g, hess, free)
        # at most half an element in ξ and 10 ALONG in u_t a step (measured: on a straight beam the
        # energy is linear in ξ, and the Newton step, 4e24 in ξ, sent u_t to −3e9)
        step = step * jnp.minimum(1.0, jnp.minimum(0.5 / jnp.abs(step[0]), 10 * ALONG / jnp.abs(step[1])))
        decrement = -jnp.sum(g * step)

        def trial(alpha):
            new = z + alpha * step
            return new.at[0].set(jnp.clip(new[0], lo, hi))

        def worse(alpha):
            return (alpha > 1e-6) & ~(energy(trial(alpha)) <= e0 + 1e-13 * jnp.abs(e0))

        alpha = jax.lax.while_loop(worse, lambda a: 0.5 * a, jnp.asarray(1.0))
        # ``early`` (the implicit step's iterates only): 0.94 and 0.99 of the step's time in the two
        # orders, same 3.63 Newton its/step (energetic ring-down, 25 nm, 8 elements, in-process A/B).
        # Everywhere it fails a held ξ's internal node (gradient 1.06e-8 against 8.7e-10 allowed).
        close = early & (alpha == 1.0) & (decrement <= 1e-8 * jnp.abs(e0))
        return trial(alpha), k + 1, close | (decrement <= 1e-14 * jnp.abs(e0))

    def cond(state):
        _, k, done = state
        return (k < LOCAL_ITERATIONS) & ~done

    z, _, done = jax.lax.while_loop(cond, body, (z0, jnp.array(0), jnp.array(False)))
    return z, done & jnp.all(jnp.isfinite(z))


def driving_force(beam, dofs, z):
    """f = −∂U/∂s_b (aJ/nm) of the boundary at z in the element with nodes ``dofs`` (fixed nodes)."""
    return -jax.grad(lambda z: split_energy(beam, dofs, z))(z)[0] / beam.mesh.element_length


def boundary_events(beam, q, boundary: SharpBoundary, thresholds=(0.0, 0.0)):
    """The boundary after a step ends at ``q``: (new boundary, energy released U(q, old) − U(q, new)).
    ``thresholds``: (f_m, f_M), aJ/nm, the driving forces at which it retreats and advances (0, 0 for
    the energetic law).

    The step leaves z at its least energy at ``q`` (dynelastica/_dynamics/implicit_sharp.py), ξ in
    [X_MIN, 1 − X_MIN]. A boundary the step left on its element's far end passes into the next
    element at ξ = X_MIN, one on its near end into the previous one at 1 − X_MIN: onto the same
    node, ξ held there and only the internal node placed at its least energy at ``q``. So the
    boundary does not move at fixed q. The next step's Newton iteration takes it on (its z1 is the
    least energy at q1), and what U gives up on the way goes into the motion through the discrete
    gradient instead of into the booking (``phase_dissipated``). Measured, 25 nm ring-down, T₁/400,
    3.2 periods: placing z at the least energy of the next element at fixed q (the earlier version)
    moved the boundary up to 0.2 h at once and booked 4.4e-3 of U₀ on 16 elements, 8.0e-3 on 32;
    this books 1.4e-5 and 9e-6 (the X_MIN h sub-elements and the internal node). With the internal
    node zeroed instead of placed, Newton diverged after a crossing (16 elements, T₁/800).

    A node that both elements push the boundary towards keeps it: the element cubics' curvatures
    differ at a node, so U(s_b) at fixed q may have its least energy on a node, at a kink. The
    boundary crosses only where the next element pulls it on (∂U/∂ξ < 0 there going up, > 0 going
    down); otherwise it stays on the node, and the next step tries again. Measured: crossing
    regardless, the 32-element ring-down's boundary went back and forth across a node at every step
    and Newton failed at step 806. At s = 0 the boundary waits at X_MIN; it nucleates from there
    within a step once the clamp's driving force is positive, and annihilates there.
    """
    n = beam.mesh.elements
    k = boundary.index
    z1 = boundary.z
    xi = z1[0]
    up = (xi >= 1.0 - X_MIN) & (k < n - 1)
    down = (xi <= X_MIN) & (k > 0)
    z = jnp.where(
        up,
        jnp.array([X_MIN, 0.0, 0.0, 0.0]),
        jnp.where(down, jnp.array([1.0 - X_MIN, 0.0, 0.0, 0.0]), z1),
    )
    k1 = k + up.astype(int) - down.astype(int)

    def cross(z):
        dofs = element_dofs(beam, q, k1)
        z = place(beam, dofs, z, hold=True)[0]
        # the driving force in the next element beyond the threshold of the move
        pull = driving_force(beam, dofs, z)
        moves = jnp.where(up, pull > thresholds[1], pull < thresholds[0])
        new = SharpBoundary(
            boundary.active, jnp.where(moves, k1, k), jnp.where(moves, z, z1), boundary.speed, boundary.step
        )
        return new.element, new.z, energy_released(beam, q, boundary, new)

    # only a crossing places and books (a cond: measured, 8 elements, ~10 % of a step's time otherwise)
    k1, z, released = jax.lax.cond(
        up | down, cross, lambda z: (k.astype(float), z1, jnp.zeros((), z.dtype)), z
    )
    return SharpBoundary(boundary.active, k1, z, boundary.speed, boundary.step), released


def initial_boundary(beam, q):
    """The boundary of a start at ``q``: the least energy U(q, ·) over every element's placement
    (:func:`place` from mid-element), the energetic law's global minimum at fixed q; at X_MIN of
    element 0 for a start below rippling. Measured: the first element whose cubic's end curvature
    falls below κ₁ put the 8-element 25 nm mode-shape start's boundary at 26.1 nm, a local minimum
    that vanished within the first step, and the boundary ran to 9 nm across a node, booking
    8.3e-4 of U₀; from the least energy (18.8 nm) the run books nothing."""

    def candidate(element):
        z, _ = place(beam, element_dofs(beam, q, element), jnp.array([0.5, 0.0, 0.0, 0.0]))
        return z, sharp_energy(beam, q, SharpBoundary(1.0, element, z))

    elements = jnp.arange(beam.mesh.elements)
    z, energy = jax.vmap(candidate)(elements)
    best = jnp.argmin(jnp.where(jnp.isfinite(energy), energy, jnp.inf))
    return SharpBoundary(1.0, elements[best], z[best])
