"""The inertial beam as a mechanical system and as a diffrax term (docs/dynamics.md §2).

Equations of motion on the free DOFs q with momenta p = M q̇ (M constant):

    q̇ = M⁻¹ p,    ṗ = F_int(q) + F_ext(t, q) − γ p,

with mass-proportional structural damping γ (1/ps; modal damping ratio ζ_n = γ / (2 ω_n)). The state
also carries the work of the external loads W (Ẇ = F_ext · q̇) and the energy dissipated by damping D
(Ḋ = γ pᵀ M⁻¹ p), so that every run has its energy audit: KE + U + D − W is constant.

A law with a phase state (frictional, viscous, …) adds the rippled fraction λ of every Gauss point
and the energy its boundaries dissipate, D_φ = ∫ f·ṡ dt; U is then U(q, λ) and the audit reads
KE + U + D + D_φ − W = const. λ is not part of the vector field: the solvers that support it
(Verlet, implicit midpoint) update it after each mechanical step (dynelastica/_beam/phase.py).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from diffrax._term import WrapTerm  # not re-exported; needed to unwrap our own term
from jaxtyping import Array, Float

from kinetics import AbstractRateIndependentLaw, Frictional, LawNucleation, Viscous

from .._beam.beam import Beam
from .._beam.phase import PhaseKinetics, update_phase
from .._beam.sharp import SharpBoundary, boundary_events, initial_boundary
from .._bending.phase_transforming import PhaseTransformingBending
from .._custom_types import Scalar
from .._errors import DynelasticaError
from .._jax import compiled
from .._loads.loads import AbstractLoad
from .banded import BlockThomas
from .layout import NodalLayout

#: meshes above this many elements solve M⁻¹p by block Thomas (see MechanicalSystem.__init__)
BANDED_MASS_ELEMENTS = 64


class State(eqx.Module):
    """Dynamic state: coordinates q, momenta p = M q̇, external work W (aJ), energy dissipated by
    structural damping D (aJ); with a phase state, the rippled fractions λ (elements, gauss) and the
    energy dissipated by the phase boundaries D_φ (aJ), else None."""

    q: Float[Array, " dofs"]
    p: Float[Array, " dofs"]
    work: Scalar
    dissipated: Scalar
    phase: Float[Array, "elements gauss"] | None = None
    phase_dissipated: Scalar | None = None


class MechanicalSystem(eqx.Module):
    """A beam with loads and structural damping.

    Attributes:
        beam: the discretised beam.
        loads: tuple of loads (each an :class:`AbstractLoad`).
        damping: γ, mass-proportional damping rate, 1/ps (≥ 0).
        inverse_mass: M⁻¹ on the free DOFs (precomputed once: M is constant), or None above
            ``BANDED_MASS_ELEMENTS`` elements, where ``mass_factors`` (a block-Thomas factorisation
            of the block-tridiagonal M) solves instead.
        kinetics: the phase kinetics (law + nucleation) of a law with a phase state, else None.
        boundaries: ``"cells"`` (default: the phases at the Gauss points) or ``"sharp"`` (the
            energetic and frictional laws, the rate-dependent laws without thresholds, and the
            viscous law with frictional thresholds, which moves a sharp boundary as the frictional
            law (:func:`sharp_kinetics`): a boundary inside an element is held by splitting that
            element, dynelastica/_beam/sharp.py; the implicit solver only; a first version, issue 13).
    """

    beam: Beam
    loads: tuple[AbstractLoad, ...]
    damping: Scalar
    inverse_mass: Float[Array, "dofs dofs"] | None
    mass_factors: object
    kinetics: PhaseKinetics | None
    boundaries: str = eqx.field(static=True)

    def __init__(
        self,
        beam: Beam,
        loads=(),
        damping=0.0,
        kinetics: PhaseKinetics | None = None,
        boundaries: str = "cells",
    ):
        if kinetics is not None and (beam.relaxed or not isinstance(beam.bending, PhaseTransformingBending)):
            raise DynelasticaError("a phase state needs the (unrelaxed) phase-transforming bending law")
        if boundaries not in ("cells", "sharp"):
            raise DynelasticaError(f'dynamics.boundaries must be "cells" or "sharp"; got {boundaries!r}')
        if boundaries == "sharp":
            _check_sharp(beam, kinetics)
            kinetics = sharp_kinetics(kinetics)
        self.boundaries = boundaries
        self.beam = beam
        self.loads = tuple(loads)
        self.damping = jnp.asarray(damping, dtype=float)
        self.kinetics = kinetics
        # M⁻¹p: the dense product up to BANDED_MASS_ELEMENTS elements, a block-Thomas solve of the
        # block-tridiagonal M above (O(N) instead of O(N²)); measured per product, under load:
        # 16 / 64 / 128 / 256 elements: dense 24 / 32 / 80 / 568 µs, block Thomas 75 / 75 / 86 / 83 µs;
        # per Verlet step (analysis/bench_dynamics.py --steps-cost) at 128 elements 156 µs dense
        # against 61 µs banded (two products per step and the cache), hence the switch above 64.
        if beam.mesh.elements > BANDED_MASS_ELEMENTS:
            layout = NodalLayout(beam)
            self.inverse_mass, self.mass_factors = None, BlockThomas(layout.constrain(layout.mass()))
        else:
            self.inverse_mass, self.mass_factors = jnp.linalg.inv(beam.mass_matrix()), None

    def velocity(self, p):
        if self.mass_factors is None:
            return self.inverse_mass @ p
        layout = NodalLayout(self.beam)
        return layout.free(self.mass_factors.solve(layout.nodal(p)))

    def internal_force(self, q, phase=None):
        return self.beam.internal_force(q, phase)

    def update_phase(self, q, phase, dt):
        """(new phase, energy released aJ) after a step of ``dt`` ps at coordinates ``q``; the phase
        unchanged and 0 without a phase state."""
        if isinstance(phase, SharpBoundary):
            return boundary_events(self.beam, q, phase, self.boundary_thresholds())
        if self.kinetics is None or phase is None:
            return phase, jnp.zeros(())
        return update_phase(self.beam, self.kinetics, self.beam.strains(q)[1], phase, dt)

    def boundary_thresholds(self):
        """(f_m, f_M), aJ/nm: the driving forces at which a sharp boundary retreats and advances
        (the law's quasi-static ones; 0, 0 for the energetic law)."""
        if self.kinetics is None:
            return jnp.zeros(()), jnp.zeros(())
        return self.kinetics.law.static_driving_forces(self.beam.bending)

    def initial_phase(self, q):
        """The phase of a start at ``q`` from smooth material: only where the smooth well is destroyed
        the cells are (partly) rippled. A sharp boundary is placed where the events put it. None
        without a phase state."""
        if self.boundaries == "sharp":
            return _initial_boundary(self.beam, q)
        if self.kinetics is None:
            return None
        return _initial_phase(self.beam, self.kinetics, q)

    def external_force(self, t, q):
        force = jnp.zeros(self.beam.dofs)
        for load in self.loads:
            force = force + load.generalised_force(self.beam, t, q)
        return force

    def kinetic_energy(self, p):
        return 0.5 * p @ self.velocity(p)

    def elastic_energy(self, q, phase=None):
        return self.beam.elastic_energy(q, phase)

    def derivative(self, t, state: State) -> State:
        """The vector field of the mechanical state; a phase state is held fixed (its update is a
        separate step of the solvers that support it)."""
        v = self.velocity(state.p)
        external = self.external_force(t, state.q)
        frozen = jax.tree_util.tree_map(jnp.zeros_like, (state.phase, state.phase_dissipated))
        return State(
            q=v,
            p=self.internal_force(state.q, state.phase) + external - self.damping * state.p,
            work=external @ v,
            dissipated=self.damping * (state.p @ v),
            phase=frozen[0],
            phase_dissipated=frozen[1],
        )


@compiled
def _initial_phase(beam, kinetics, q):
    """:meth:`MechanicalSystem.initial_phase`, compiled. Run op by op, its loops (the band and mixture
    root finds) were compiled afresh at every call: 96 calls (2 tubes, 3 laws, 3 and 6 elements, 4
    amplitudes) took 172 s, now 20.5 s. The fractions agree with the op-by-op ones to round-off
    (≤ 9e-16), not bit for bit: compiled, XLA fuses the operations."""
    curvature = beam.strains(q)[1]
    return update_phase(beam, kinetics, curvature, jnp.zeros_like(curvature), 0.0)[0]


@compiled
def _initial_boundary(beam, q):
    return initial_boundary(beam, q)


def _check_sharp(beam, kinetics) -> None:
    """A DynelasticaError unless a sharp boundary is implemented for this beam and law: the
    energetic law (the relaxed phase-transforming beam), the rate-independent frictional law, the
    rate-dependent laws without thresholds (a drag φ(ṡ) continuous through φ(0) = 0: viscous
    with ``thresholds = "none"``, power law, user laws), each with its own nucleation threshold,
    and the viscous law with frictional thresholds (:func:`sharp_kinetics`)."""
    if not isinstance(beam.bending, PhaseTransformingBending):
        raise DynelasticaError('dynamics.boundaries = "sharp" needs a phase-transforming bending law')
    if kinetics is None:
        if beam.relaxed:
            return
        raise DynelasticaError('dynamics.boundaries = "sharp" needs the relaxed beam for the energetic law')
    if not isinstance(kinetics.nucleation, LawNucleation):
        raise DynelasticaError(
            'dynamics.boundaries = "sharp" nucleates at the clamp at the law\'s own threshold; '
            f"nucleation = {type(kinetics.nucleation).__name__} needs the cells"
        )
    if isinstance(kinetics.law, AbstractRateIndependentLaw) or _moves_as_frictional(kinetics.law):
        return
    with jax.ensure_compile_time_eval():  # constant thresholds (a literal 0) stay concrete under jit
        thresholds = kinetics.law.static_driving_forces(beam.bending)
    if any(isinstance(f, jax.core.Tracer) for f in thresholds):
        # the step would take them for 0 (a rate law's sharp boundary moves by the drag alone)
        raise DynelasticaError(
            'dynamics.boundaries = "sharp" needs a rate-dependent law\'s thresholds as concrete values, '
            f"known to be 0; {type(kinetics.law).__name__}'s are traced (build the system outside "
            "jit, or use the cells)"
        )
    if getattr(kinetics.law, "thresholds", "none") != "none" or np.any(np.asarray(thresholds) != 0):
        raise DynelasticaError(
            'dynamics.boundaries = "sharp" takes a rate-dependent law without thresholds (f_m = f_M = 0) '
            'or with the wells\' own (viscous with thresholds = "frictional"); '
            f"{type(kinetics.law).__name__}'s are ({float(thresholds[0]):.4g}, {float(thresholds[1]):.4g}) "
            "aJ/nm (use the cells)"
        )


def _moves_as_frictional(law) -> bool:
    """Whether a rate-dependent law's thresholds are the wells' own, f_m and f_M (decided by the
    law's static field, not by traced values): viscous with ``thresholds = "frictional"``."""
    return type(law) is Viscous and law.thresholds == "frictional"  # a subclass may change them


def sharp_kinetics(kinetics: PhaseKinetics | None) -> PhaseKinetics | None:
    """The kinetics a sharp boundary moves by: ``kinetics`` itself, but for a viscous law with
    frictional thresholds, which moves it as the frictional law. Its overstress f − f_M > 0 needs
    |M| > M_M at the boundary, where the smooth well no longer exists, and f < f_m needs |M| < M_m,
    where the rippled one does not; well destruction wins (docs/kinetics.md §1). A sharp boundary
    sees the moment where it is, so it is at rest or moves at a threshold, and η never acts: the
    frictional law's step, compiled once for both; messages that name the system's law then name
    the frictional one (the results keep the scene's). (The cells see a cell's mean moment, which may
    pass M_M by half the moment's drop across the cell, and there the drag acts: an O(h) difference,
    docs/benchmarks.md, "Phase boundaries: the viscoplastic law's sharp boundary".)"""
    if kinetics is not None and _moves_as_frictional(kinetics.law):
        return PhaseKinetics(Frictional(), kinetics.nucleation)
    return kinetics


def require_cells(system: MechanicalSystem, what: str) -> None:
    """A DynelasticaError naming ``what`` for a system with sharp boundaries: the routes that call
    this integrate the phases at the Gauss points (Verlet, or a flow that never places a boundary),
    and would hold a sharp boundary's internal node where it was at the start."""
    if system.boundaries == "sharp":
        raise DynelasticaError(
            f'{what} integrates the phases at the Gauss points; dynamics.boundaries = "sharp" '
            'is not supported there (use boundaries = "cells", or simulate() with ImplicitMidpoint)'
        )


class MechanicalTerm(diffrax.AbstractTerm):
    """The system as a diffrax term: ``vf`` is the first-order vector field (any diffrax ODE solver can
    integrate it); :class:`VelocityVerlet` uses the mechanical structure through ``system``."""

    system: MechanicalSystem

    def vf(self, t, y, args):
        return self.system.derivative(t, y)

    def contr(self, t0, t1, **kwargs):
        return t1 - t0

    def prod(self, vf, control):
        return jax.tree_util.tree_map(lambda leaf: leaf * control, vf)


class AbstractMechanicalSolver(diffrax.AbstractSolver):
    """Base of the solvers written for :class:`MechanicalTerm` (Verlet, implicit midpoint): fixed
    steps, second order, linear dense output; they update a phase state after each step."""

    term_structure: ClassVar = MechanicalTerm
    interpolation_cls: ClassVar[Callable[..., diffrax.LocalLinearInterpolation]] = (
        diffrax.LocalLinearInterpolation
    )

    def order(self, terms):
        return 2

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)


def traced_once(step):
    """A solver's ``step`` method, traced once per structure however often diffrax traces it.

    diffrax traces ``solver.step`` four times per compiled solve: for the dense-output structure
    (an event needs it), twice in ``eval_shape`` of the loop body (the second because the result is
    traced) and once for the loop itself. Through a nested jit the step's jaxpr is built once and
    reused by the others; the compiled program computes the same numbers (XLA inlines the call;
    checked bit for bit on Verlet and implicit runs of three laws). Measured, first run of a
    3-element beam with its compilation: implicit, energetic law 11.1 s → 7.0 s (tracing 4.9 s →
    1.7 s), frictional 14.7 s → 10.8 s; Verlet, energetic 3.6 s → 3.0 s."""
    jitted = eqx.filter_jit(step)

    def traced(self, terms, t0, t1, y0, args, solver_state, made_jump):
        return jitted(self, terms, t0, t1, y0, args, solver_state, made_jump)

    traced.__name__, traced.__qualname__, traced.__doc__ = step.__name__, step.__qualname__, step.__doc__
    return traced


def system_of(terms) -> MechanicalSystem:
    """The :class:`MechanicalSystem` inside the (wrapped) term a solver receives."""
    # diffeqsolve wraps the term (to handle the direction of time); integration here is forward.
    while isinstance(terms, WrapTerm):
        terms = terms.term
    return terms.system
