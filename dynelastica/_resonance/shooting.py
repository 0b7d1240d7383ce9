"""The shooting problem of a conservative beam: periodic orbits as roots of the half-period flow
map (docs/resonance.md §4; the formulation is in :mod:`dynelastica._resonance.backbone`)."""

from __future__ import annotations

import functools

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array

from .._beam.modal import modal_analysis
from .._dynamics.initial import _relaxed_axial, mode_state, transverse_modes
from .._dynamics.system import MechanicalSystem, MechanicalTerm, State, require_cells
from .._dynamics.verlet import VelocityVerlet
from .._errors import DynelasticaError
from .._jax import compiled
from .._numerics.continuation import ContinuationOptions, natural_parameter

#: Newton tolerance on the (scaled, O(1)) unknowns. The residual floor is ~4e-10 (round-off through
#: ~4e3 steps, Jacobian condition ~1e6); the step floor ~1e-8; the frequency, quadratically
#: convergent, is then exact to ~1e-14 (measured: harmonic, 20-walled, 200 nm, 8 elements).

NEWTON_TOL = 1e-7
#: Newton iterations allowed per orbit (converged orbits took 2–4 from the continuation predictor)
NEWTON_STEPS = 12
#: Verlet step of the flow map as a fraction of the stability limit 2/ω_max (the frequency error
#: (ω₁h)²/24 stays ~1e-8; ω_max, the axial waves, does not soften)
STEP_FRACTION = 0.8
#: samples of the tip along the half orbit, for the amplitude (largest |tip y| over the cycle)
ORBIT_SAMPLES = 257
#: an orbit is on the mode-1 family only while the axial strain energy at its turning point, beyond
#: that of the same shape with its axial DOFs relaxed, is below this fraction of its elastic energy.
#: Measured (30-walled, 300 nm, harmonic): 4.5e-7 at 5 nm and 1.6e-5 at 30 nm on the family (8 and
#: 16 elements; it grows as A²); on 8 elements a 5 → 10 and a 10 → 15 nm step converged instead to
#: orbits that carry an axial vibration, 0.32 and 0.53 of the elastic energy, whose frequencies
#: (+5e-6, −3.4e-5 against +2.0e-5, +4.6e-5 on the family) looked like an answer. A constant of
#: the source, not a setting: the traced entry points kept in the persistent cache are keyed on the
#: sources' digests, so a value assigned at run time is not seen by them
FAMILY_AXIAL_EXCESS = 1e-3


class _StiffnessTangent(eqx.Module):
    """The conservative system as Verlet sees it, with the derivative of the internal force taken
    from the assembled element stiffness: δF_int = −K(q) δq.

    The Newton Jacobian of the flow map is ``jacfwd`` through every Verlet step, 34 tangents. Left to
    autodiff, each step pushes each tangent through the force (34 JVPs); here the stiffness is built
    once per step (4 forward-over-reverse passes, :meth:`Beam.element_stiffness`) and multiplies all
    tangents (the tangents depend on the primal state only). The same derivative to round-off (4e-16
    relative on the tangent, 6e-14 on the Jacobian). Measured (20-walled, 200 nm, 8 elements, 2 378
    steps, warm): the Jacobian 141 → 51 ms harmonic, 257 → 152 ms energetic; the default scene's
    harmonic backbone (10 amplitudes) 5.2 → 2.5 s with the same Newton iterations. A tangent in the
    beam's own parameters (a sensitivity) is still left to autodiff."""

    system: MechanicalSystem

    @property
    def damping(self):
        return self.system.damping

    @property
    def beam(self):
        return self.system.beam

    def velocity(self, p):
        return self.system.velocity(p)

    def external_force(self, t, q):
        return self.system.external_force(t, q)

    def update_phase(self, q, phase, dt):
        return self.system.update_phase(q, phase, dt)

    def derivative(self, t, state):  # diffrax's structure of the vector field
        return self.system.derivative(t, state)

    def internal_force(self, q, phase=None):
        if phase is not None:  # shooting_problem refuses a system with a phase state
            raise TypeError("the shooting flow has no phase state")
        # the beam alone (the internal force reads nothing else), its float arrays differentiable
        dynamic, static = eqx.partition(self.system.beam, eqx.is_inexact_array)
        return _internal_force(static, dynamic, q)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _internal_force(static, dynamic, q):
    return eqx.combine(dynamic, static).internal_force(q)  # the beam's


def _tangent_part(dynamic, tangent):
    # symbolic zeros (jax.custom_jvp, symbolic_zeros=True) mark the leaves nobody differentiates
    zero = jax.custom_derivatives.SymbolicZero
    leaves = jax.tree.leaves(tangent, is_leaf=lambda x: isinstance(x, zero))
    if all(isinstance(x, zero) for x in leaves):
        return None
    return jax.tree.map(
        lambda t, x: jnp.zeros_like(x) if isinstance(t, zero) else t,
        tangent,
        dynamic,
        is_leaf=lambda x: isinstance(x, zero),
    )


@functools.partial(_internal_force.defjvp, symbolic_zeros=True)
def _internal_force_tangent(static, primals, tangents):
    (dynamic, q), (d_dynamic, dq) = primals, tangents
    force = _internal_force(static, dynamic, q)
    out = jnp.zeros_like(force)
    if not isinstance(dq, jax.custom_derivatives.SymbolicZero):
        out = out - eqx.combine(dynamic, static).stiffness_product(q, dq)
    d_dynamic = _tangent_part(dynamic, d_dynamic)
    if d_dynamic is not None:  # a derivative in the beam's own parameters: left to autodiff
        out = out + jax.jvp(lambda d: eqx.combine(d, static).internal_force(q), (dynamic,), (d_dynamic,))[1]
    return force, out


class _Shooting(eqx.Module):
    """The shooting problem of one beam: unknowns x (O(1)) ↦ scaled end velocities."""

    system: MechanicalSystem
    rest: Array
    scale: Array  # per DOF: 1 (positions, nm) or 1/L (slopes), so that x is O(1) for q − rest ∝ A
    shapes: Array | None  # tip-normalised transverse modes (dofs, m), reduced shooting only
    mass: Array
    tau0: Array
    omega1: Array
    tip: int = eqx.field(static=True)
    others: tuple[int, ...] = eqx.field(static=True)
    steps: int = eqx.field(static=True)

    def configuration(self, x, amplitude):
        if self.shapes is None:
            others = np.asarray(self.others)
            q = self.rest.at[self.tip].add(amplitude)
            return q.at[others].add(amplitude * self.scale[others] * x[:-1])
        coefficients = jnp.concatenate([jnp.ones(1), x[:-1]])
        # the compiled entry: eager callers (backbone's and branch's orbit samples) would otherwise
        # trace and compile the relaxation at every call (measured: 1.6 s each, 8 elements, 3 modes)
        return _relaxed_axial(self.system.beam, self.rest + amplitude * self.shapes @ coefficients)[0]

    def period_half(self, x):
        return self.tau0 * (1.0 + x[-1])

    def flow(self, q0, tau, saves: int = 0):
        zero = jnp.zeros(())
        y0 = State(q=q0, p=jnp.zeros_like(q0), work=zero, dissipated=zero)
        subs = [diffrax.SubSaveAt(t1=True)]
        if saves:
            beam = self.system.beam

            def sample(t, y, args):
                tip = beam.tip(y.q)[1] - beam.tip(beam.rest())[1]
                return tip, jnp.max(jnp.abs(beam.strains(y.q)[1]))

            subs.append(diffrax.SubSaveAt(ts=tau * jnp.linspace(0.0, 1.0, saves), fn=sample))
        sol = diffrax.diffeqsolve(
            MechanicalTerm(_StiffnessTangent(self.system)),
            VelocityVerlet(),
            0.0,
            tau,
            tau / self.steps,
            y0,
            saveat=diffrax.SaveAt(subs=subs),
            max_steps=self.steps + 8,
            adjoint=diffrax.ForwardMode(),
            throw=False,
        )
        final = jax.tree_util.tree_map(lambda a: a[-1], sol.ys[0])
        return final, (sol.ys[1] if saves else None)

    def residual(self, x, amplitude):
        final, _ = self.flow(self.configuration(x, amplitude), self.period_half(x))
        v = self.system.velocity(final.p)
        if self.shapes is None:
            return v / (amplitude * self.omega1 * self.scale)
        return (self.shapes.T @ (self.mass @ v)) / (amplitude * self.omega1)

    def full_residual(self, x, amplitude):
        final, (tip, curvature) = self.flow(
            self.configuration(x, amplitude), self.period_half(x), ORBIT_SAMPLES
        )
        v = self.system.velocity(final.p)
        return (
            jnp.max(jnp.abs(v * self.scale)) / (amplitude * self.omega1),
            jnp.max(jnp.abs(tip)),
            jnp.max(curvature),
        )

    def on_family(self, x, amplitude):
        """Whether the orbit from ``x`` is on the mode-1 family: no axial vibration of its own
        (``FAMILY_AXIAL_EXCESS``), measured against the same shape axially relaxed, and that
        relaxation converged (else the excess is not known and the orbit is not accepted). For the
        reduced shooting, whose axial DOFs are relaxed, only that its relaxation converged."""
        beam = self.system.beam
        if self.shapes is not None:
            coefficients = jnp.concatenate([jnp.ones(1), x[:-1]])
            # the relaxation of ``configuration`` again (50 Newton steps over the axial DOFs, once
            # per orbit: small against the flow's ~2 400 steps)
            return _relaxed_axial(beam, self.rest + amplitude * self.shapes @ coefficients)[1]
        q0 = self.configuration(x, amplitude)
        energy = beam.elastic_energy(q0)
        relaxed, converged = _relaxed_axial(beam, q0)
        return converged & (energy - beam.elastic_energy(relaxed) <= FAMILY_AXIAL_EXCESS * energy)

    def guess(self, amplitude):
        """x of the linear mode shape at ``amplitude`` (axially relaxed)."""
        if self.shapes is not None:
            return jnp.zeros(self.shapes.shape[1])
        q = mode_state(self.system.beam, 1, float(amplitude))
        others = np.asarray(self.others)
        x = (q[others] - self.rest[others]) / (amplitude * self.scale[others])
        return jnp.concatenate([x, jnp.zeros(1)])


@compiled
def _solve(problem: _Shooting, x0, amplitude):
    solver = optx.Newton(rtol=NEWTON_TOL, atol=NEWTON_TOL)
    sol = optx.root_find(problem.residual, solver, x0, amplitude, max_steps=NEWTON_STEPS, throw=False)
    residual, peak, curvature = problem.full_residual(sol.value, amplitude)
    ok = (
        (sol.result == optx.RESULTS.successful)
        & jnp.all(jnp.isfinite(sol.value))
        & problem.on_family(sol.value, amplitude)
    )
    return sol.value, ok, sol.stats["num_steps"], residual, peak, curvature


#: one compilation per beam structure and batch size (not a new vmap per call)
_solve_batch = compiled(eqx.filter_vmap(_solve, in_axes=(None, 0, 0)))


def shooting_problem(
    system: MechanicalSystem, modes: int | None = None, steps: int | None = None
) -> _Shooting:
    """The shooting problem of ``system`` (see the module docstring). ``steps``: Verlet steps per half
    period (default: the stability step 1/ω_max, i.e. half the stability limit). A system with
    sharp boundaries is refused: this flow never places one (docs/dynamics.md §1.1; a prototype
    with the sharp step is analysis/proto_sharp_shooting.py)."""
    beam = system.beam
    require_cells(system, "shooting (Verlet on the relaxed energy)")
    if system.kinetics is not None:
        raise DynelasticaError(
            f"shooting needs a conservative law (harmonic or energetic); law "
            f"{type(system.kinetics.law).__name__} dissipates: use the ring-down method"
        )
    if float(system.damping) != 0.0:
        raise DynelasticaError("shooting needs dynamics.damping = 0 (periodic orbits of the undamped beam)")
    omega, shapes = transverse_modes(beam)
    omega1 = float(omega[0])
    omega_max = float(jnp.nanmax(modal_analysis(beam).angular_frequency))
    tau0 = np.pi / omega1
    steps = int(np.ceil(tau0 * omega_max / (2 * STEP_FRACTION))) if steps is None else int(steps)
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    others = tuple(i for i in range(beam.dofs) if i != tip)
    slope = np.isin(beam.free % 4, (2, 3))
    scale = jnp.where(jnp.asarray(slope), 1.0 / beam.mesh.length, 1.0)
    reduced = None
    if modes is not None:
        if not 1 <= modes <= shapes.shape[1]:
            raise DynelasticaError(f"resonance.modes must be in 1…{shapes.shape[1]}; got {modes!r}")
        normalised = shapes[:, :modes] / shapes[tip, :modes]  # tip displacement 1 each
        # mode 1, then modes 2…m less mode 1 (tip displacement 0): the tip stays at the amplitude
        reduced = jnp.concatenate([normalised[:, :1], normalised[:, 1:] - normalised[:, :1]], axis=1)
    return _Shooting(
        system,
        beam.rest(),
        scale,
        reduced,
        beam.mass_matrix(),
        jnp.asarray(tau0),
        jnp.asarray(omega1),
        tip,
        others,
        steps,
    )


def _continued_orbit(problem: _Shooting, history, a, refinements: int):
    """(x, converged, Newton iterations, residual, tip peak, peak curvature) of the orbit at ``a``,
    from the continuation ``history`` [(amplitude, x), …] (intermediate orbits are appended to it).

    Natural-parameter continuation in the amplitude with step halving (``refinements`` halvings):
    past rippling the energetic orbits change fast (19 → 20 nm fails, 0.1–0.2 nm steps converge,
    measured)."""

    def solve(target, history):
        x, converged, n_its, res, tip_peak, kappa = _solve(
            problem, jnp.asarray(_predict(problem, history, target)), jnp.asarray(target)
        )
        return np.asarray(x), bool(converged), (int(n_its), res, tip_peak, kappa)

    (x, converged, (_, res, tip_peak, kappa)), attempts = natural_parameter(
        solve, history, a, ContinuationOptions(max_halvings=refinements)
    )
    return x, converged, sum(info[0] for _, _, info in attempts), res, tip_peak, kappa


def _predict(problem: _Shooting, history, a):
    """Initial guess at amplitude ``a``: secant through the last two orbits, else the last one, else
    the linear mode."""
    if len(history) >= 2:
        (a0, x0), (a1, x1) = history[-2], history[-1]
        return x1 + (x1 - x0) * (a - a1) / (a1 - a0)
    if history:
        return history[-1][1]
    return np.asarray(problem.guess(a))
