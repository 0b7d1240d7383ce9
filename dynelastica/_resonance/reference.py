"""Reference values of a resonance study: the Euler–Bernoulli frequency and the amplitude at which
rippling starts on a given mesh (docs/resonance.md §1)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._bending.phase_transforming import PhaseTransformingBending
from .._dynamics.initial import transverse_modes
from .._dynamics.system import MechanicalSystem
from .._tube import Tube

#: β₁L of the Euler–Bernoulli cantilever (docs/model.md)
BETA1_L = 1.8751040687


def euler_bernoulli_frequency(tube: Tube, length: float) -> float:
    """ω₁ = (β₁L)² √(B/(ρA L⁴)) of a cantilever of ``tube``, ``length`` nm long, rad/ps."""
    return float(
        BETA1_L**2 * np.sqrt(float(tube.bending_stiffness) / (float(tube.mass_per_length) * length**4))
    )


def rippling_amplitude(system: MechanicalSystem) -> float:
    """Tip amplitude (nm) of the linear first mode at which the largest Gauss-point curvature reaches
    the nucleation curvature (κ_1 = M_0/B for the energetic law's relaxed energy, M_M/B for a law
    with a phase state): where a backbone can first depart from the harmonic one on this mesh. NaN
    for the harmonic law."""
    beam = system.beam
    bending = beam.bending
    if not isinstance(bending, PhaseTransformingBending):
        return float("nan")
    moment = bending.maxwell_moment if beam.relaxed else bending.max_smooth_moment
    kappa = float(moment) / float(bending.bending_stiffness)
    _, shapes = transverse_modes(beam, None, 1)
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    phi = np.asarray(shapes[:, 0]) / float(shapes[tip, 0])
    # curvature per unit tip amplitude at the Gauss points, by a small linear perturbation
    eps = 1e-6
    curvature = np.asarray(beam.strains(beam.rest() + eps * jnp.asarray(phi))[1]) / eps
    return kappa / float(np.max(np.abs(curvature)))
