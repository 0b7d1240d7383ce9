"""Initial states: at rest, a mode shape of given tip amplitude, or a static equilibrium (docs/dynamics.md §5)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Float

from .._beam.beam import Beam
from .._beam.modal import modal_analysis
from .._errors import DynelasticaError, SolverError
from .._jax import compiled
from .._numerics.continuation import ContinuationOptions, natural_parameter
from .system import MechanicalSystem


def transverse_modes(beam: Beam, q=None, count: int | None = None):
    """Modal analysis keeping only the transverse (bending) modes, in ascending order.

    A mode is transverse when most of its mass-weighted motion is in y and y'. Returns (ω, shapes).
    """
    modes = modal_analysis(beam, q)
    shapes = np.asarray(modes.shapes)
    transverse = np.isin(beam.free % 4, (1, 3))
    m = np.asarray(beam.mass_matrix())
    weight = np.einsum("im,ij,jm->m", shapes * transverse[:, None], m, shapes * transverse[:, None])
    keep = np.flatnonzero(weight > 0.5)
    if count is not None:
        keep = keep[:count]
    return modes.angular_frequency[keep], modes.shapes[:, keep]


def _axial_mask(beam: Beam) -> np.ndarray:
    return np.isin(beam.free % 4, (0, 2))


#: largest residual of a converged :func:`relax_axial`: the axial DOFs' forces over EA (x rows,
#: dimensionless) and moments over EA (x' rows, nm). Its round-off floor grows with the element
#: count (absolute positions cancel, ~L/h): measured 1.4e-15 to 6e-15 on 4–16 elements, 4.4e-14 on
#: 64, 8.9e-14 on 128, 2.1e-13 on 256 (a 1000 nm tube at 300 nm of tip); 30-walled tubes ≤ 1.5e-14
RELAXED_AXIAL_RESIDUAL = 1e-11


def relaxed_axial(beam: Beam, q: Float[Array, " dofs"]):
    """(``q`` with its axial DOFs (x, x') in equilibrium and the transverse ones kept, whether that
    Newton iteration converged): :func:`relax_axial` for traced code, which must carry the flag on
    (an unconverged relaxation is a wrong state, not an error of the caller's input)."""
    axial = jnp.asarray(np.flatnonzero(_axial_mask(beam)))

    def residual(x, args):
        return jax.grad(beam.elastic_energy)(q.at[axial].set(x))[axial] / beam.axial_stiffness

    sol = optx.root_find(residual, optx.Newton(rtol=1e-13, atol=1e-15), q[axial], max_steps=50, throw=False)
    relaxed = q.at[axial].set(sol.value)
    # converged by the residual, not by optimistix's flag: Newton's termination also asks for
    # max |residual| < atol = 1e-15, below its round-off floor (RELAXED_AXIAL_RESIDUAL), so every
    # relaxation runs its 50 steps and the flag is False, though the residual is at that floor after
    # ~4 (measured, 20-walled, 200 nm, 4–16 elements, 1–200 nm of tip). The 50 steps are kept (a
    # few ms, compiled): with atol or rtol loosened the relaxed state moves by ~3e-14 nm, and that
    # moved the main job's 34 nm ring-down by 0.013 nm in amplitude and 1.2e-4 in B_eff/B (the
    # rippled ring-down amplifies its start: docs/benchmarks.md, "the main job")
    left = jnp.max(jnp.abs(residual(sol.value, None)))
    return relaxed, jnp.all(jnp.isfinite(relaxed)) & (left <= RELAXED_AXIAL_RESIDUAL)


_relaxed_axial = compiled(relaxed_axial)


def relax_axial(beam: Beam, q: Float[Array, " dofs"]) -> Float[Array, " dofs"]:
    """Keep the transverse DOFs of ``q`` and put the axial ones (x, x') in equilibrium (Newton).

    A linear mode shape imposed at finite amplitude stretches the centreline to second order; with the
    tube's large EA that stretch would hold far more energy than the bending and ring axially.

    Raises :class:`SolverError` where 50 Newton steps leave a residual above
    ``RELAXED_AXIAL_RESIDUAL`` (a shape without a finite axial equilibrium, e.g. NaN in it); inside
    traced code use :func:`relaxed_axial`, which returns the flag instead.
    """
    relaxed, converged = _relaxed_axial(beam, q)
    if not isinstance(converged, jax.core.Tracer) and not bool(converged):
        raise SolverError(
            "relax_axial: 50 Newton steps left an axial force above "
            f"{RELAXED_AXIAL_RESIDUAL:g} EA in this shape (is it finite?)"
        )
    return relaxed


def mode_state(beam: Beam, mode: int, tip_amplitude: float) -> Float[Array, " dofs"]:
    """The ``mode``-th transverse mode (1-based) scaled to ``tip_amplitude`` nm of tip deflection, axially
    relaxed. Raises :class:`DynelasticaError` if the beam has fewer transverse modes, and
    :class:`SolverError` if the axial relaxation does not converge (:func:`relax_axial`)."""
    if isinstance(mode, bool) or not isinstance(mode, int) or mode < 1:
        raise DynelasticaError(f"initial.mode must be an integer >= 1; got {mode!r}")
    omega, shapes = transverse_modes(beam)
    if mode > shapes.shape[1]:
        raise DynelasticaError(
            f"initial.mode = {mode} but the mesh resolves only {shapes.shape[1]} transverse modes"
        )
    phi = shapes[:, mode - 1]
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    q = beam.rest() + phi * (tip_amplitude / phi[tip])
    return relax_axial(beam, q)


#: a static state is accepted when max |F_int + F_ext| / scale is below this (the round-off floor
#: of the residual is ~4e-10, measured)
EQUILIBRIUM_TOLERANCE = 1e-7


@compiled
def _equilibrium_step(system: MechanicalSystem, q, t, fraction, scale, trust_region: bool = False):
    def residual(q, args):
        return (system.internal_force(q) + fraction * system.external_force(t, q)) / scale

    # atol: the residual's round-off floor is ~4e-10 (EA ε with EA ~1e5 nN; measured on a 20-walled
    # tube at rest), so 1e-12 was unreachable and Newton reported failure at converged states
    if trust_region:
        solver = optx.Dogleg(rtol=1e-10, atol=1e-8)
        sol = optx.root_find(residual, solver, q, max_steps=500, throw=False)
    else:
        sol = optx.root_find(residual, optx.Newton(rtol=1e-10, atol=1e-8), q, max_steps=100, throw=False)
    return sol.value, jnp.max(jnp.abs(residual(sol.value, None)))


def static_equilibrium(
    system: MechanicalSystem, t: float = 0.0, q0=None, substeps: int = 10, ramp_from: float = 0.0
):
    """Equilibrium F_int(q) + F_ext(t, q) = 0 by Newton (optimistix), with the loads ramped in
    ``substeps`` equal increments from ``ramp_from`` (a fraction of the loads that ``q0`` already
    balances; default 0: from rest) to 1, for robustness at large loads.

    Where Newton fails (the energetic law's relaxed energy is only C¹ at the ends of the Maxwell plateau,
    and a rippled root can make Newton cycle: measured on a biased 20-walled cantilever past 1.1 w₀),
    optimistix's trust-region Dogleg retries from the same state; a state is accepted when its scaled
    residual is below ``EQUILIBRIUM_TOLERANCE``."""
    beam = system.beam
    q = beam.rest() if q0 is None else jnp.asarray(q0)
    scale = jnp.maximum(1.0, jnp.max(jnp.abs(system.external_force(t, q))))
    time = jnp.asarray(t, dtype=float)

    def solve(fraction, history):
        start = history[-1][1]
        q_new, residual = _equilibrium_step(system, start, time, jnp.asarray(fraction), scale)
        if not float(residual) < EQUILIBRIUM_TOLERANCE:
            q_new, residual = _equilibrium_step(system, start, time, jnp.asarray(fraction), scale, True)
        return q_new, float(residual) < EQUILIBRIUM_TOLERANCE, float(residual)

    # natural-parameter continuation in the load fraction, fixed increments (no halving: a failed
    # increment is the caller's to refine, e.g. with more ``substeps``)
    history = [(ramp_from, q)]
    for k in range(1, substeps + 1):
        (q, ok, residual), _ = natural_parameter(
            solve, history, ramp_from + (1.0 - ramp_from) * k / substeps, ContinuationOptions(max_halvings=0)
        )
        if not ok:
            raise SolverError(
                f"static initial state: Newton and Dogleg did not converge at load fraction {k}/{substeps} "
                f"(scaled residual {residual:.2e})"
            )
        history.append((ramp_from + (1.0 - ramp_from) * k / substeps, q))
    return q
