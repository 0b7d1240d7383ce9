"""What keeps a dynamic run honest (docs/dynamics.md §4.1): the stability limit of the explicit
stepper, checked before a run; a divergence test evaluated after every step, which stops the run where
it blows up; and the energy audit, which decides whether a finished run is accurate.

The divergence test costs one dot product per step. It bounds the kinetic energy from below without
a mass solve, KE = ½ pᵀM⁻¹p ≥ ½ |p|² / λ_max(M) ≥ ½ |p|² / max_i Σ_j |M_ij| (Gershgorin), and
compares it with what an exact integration allows: the energy balance KE + U = E₀ + W − D with U ≥ 0
gives KE ≤ E₀ + |W| + |D|. A run whose kinetic energy exceeds ``DIVERGENCE_FACTOR`` times that bound
has created energy and is stopped; so is one whose state is no longer finite. An exponential blow-up
crosses the test within a few steps of leaving the bound, and an accurate run can never trip it
(its audit would have to be off by a factor of ten).
"""

from __future__ import annotations

import diffrax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array

from .._beam.modal import modal_analysis
from .._errors import DynelasticaError
from .system import MechanicalSystem, State
from .verlet import VelocityVerlet

#: A run stops as diverged once its kinetic energy exceeds this multiple of E₀ + |W| + |D|.
DIVERGENCE_FACTOR = 10.0
#: An absolute floor of the divergence bound, as a fraction of the beam's bending energy scale B/L
#: (aJ): a run from rest has E₀ = W = 0 before its load starts.
DIVERGENCE_FLOOR = 1e-9
#: Default tolerance of the energy audit: a finished run whose largest |KE + U + D − W − E₀| exceeds
#: this fraction of its largest KE + U is "inaccurate". Velocity Verlet at its default step closes
#: the audit to 1e-6–1e-5, the implicit solver to its Newton tolerance (docs/benchmarks.md).
ENERGY_TOLERANCE = 1e-3


def stability_limit(system: MechanicalSystem) -> float:
    """2/ω_max, ps: the largest stable step of Velocity Verlet on the beam linearised at rest."""
    omega_max = float(jnp.nanmax(modal_analysis(system.beam).angular_frequency))
    return 2.0 / omega_max


def check_stable_step(system: MechanicalSystem, solver, controller, dt: float, allow_unstable: bool) -> None:
    """Refuse a constant Verlet step beyond the stability limit, unless ``allow_unstable``."""
    if allow_unstable or not isinstance(solver, VelocityVerlet):
        return
    if controller is not None and not isinstance(controller, diffrax.ConstantStepSize):
        return
    limit = stability_limit(system)
    if dt > limit:
        raise DynelasticaError(
            f"dynamics.dt = {dt:.6g} ps exceeds the stability limit of the Verlet solver, "
            f"2/ω_max = {limit:.6g} ps (ω_max = {2 / limit:.6g} rad/ps, the stiffest mode of this mesh): "
            f"the run would blow up. Use dt ≤ {limit:.4g} ps (the default is half of it), the implicit "
            "solver, or allow_unstable_step = true to run it anyway"
        )


def mass_bound(system: MechanicalSystem) -> float:
    """max_i Σ_j |M_ij| ≥ λ_max(M), zg (the Gershgorin bound of the divergence test)."""
    return float(np.max(np.sum(np.abs(np.asarray(system.beam.mass_matrix())), axis=1)))


def divergence_floor(system: MechanicalSystem) -> float:
    """``DIVERGENCE_FLOOR`` · B/L, aJ."""
    beam = system.beam
    length = float(beam.mesh.element_length) * beam.mesh.elements
    return DIVERGENCE_FLOOR * float(beam.bending.bending_stiffness) / length


def kinetic_lower_bound(y: State, mass) -> Array:
    """½ |p|² / max_i Σ_j |M_ij| ≤ KE, aJ (``mass`` from :func:`mass_bound`)."""
    return 0.5 * (y.p @ y.p) / mass


def energy_put_in(y: State, initial_energy) -> Array:
    """E₀ + |W| + |D| (D with the boundaries' share), aJ: the bound of KE in an exact run."""
    dissipated = y.dissipated if y.phase_dissipated is None else y.dissipated + y.phase_dissipated
    return initial_energy + jnp.abs(y.work) + jnp.abs(dissipated)


def diverging(y: State, initial_energy, mass, floor):
    """Whether the state ``y`` has blown up (the test of the module docstring), traceable."""
    kinetic = kinetic_lower_bound(y, mass)
    allowed = DIVERGENCE_FACTOR * energy_put_in(y, initial_energy) + floor
    return ~jnp.isfinite(kinetic) | ~jnp.all(jnp.isfinite(y.q)) | (kinetic > allowed)


def energy_balance(outputs) -> np.ndarray:
    """KE + U + D − W minus its initial value, aJ, per save (zero for an exact integration):
    the energy audit of a :class:`Trajectory`'s ``outputs``."""
    total = (
        np.asarray(outputs["kinetic"])
        + np.asarray(outputs["elastic"])
        + np.asarray(outputs["dissipated"])
        - np.asarray(outputs["external_work"])
    )
    return total - total[0] if total.size else total


def relative_imbalance(outputs) -> float:
    """The energy audit of a run's outputs: max |:func:`energy_balance`| / max(KE + U) over the
    saves (0 for an exact integration; 0 when nothing was saved)."""
    balance = energy_balance(outputs)
    if balance.size == 0:
        return 0.0
    peak = float(np.max(np.abs(np.asarray(outputs["kinetic"]) + np.asarray(outputs["elastic"])))) or 1.0
    return float(np.max(np.abs(balance))) / peak
