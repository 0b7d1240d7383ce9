"""Reference values of a resonance study: the Euler–Bernoulli frequency and the amplitude at which
rippling starts on a given mesh (docs/resonance.md §1)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._beam.mesh import GAUSS_XI
from .._bending.phase_transforming import PhaseTransformingBending
from .._dynamics.initial import transverse_modes
from .._dynamics.system import MechanicalSystem
from .._errors import DynelasticaError
from .._tube import Tube

#: β₁L of the Euler–Bernoulli cantilever (docs/model.md)
BETA1_L = 1.8751040687


def euler_bernoulli_frequency(tube: Tube, length: float) -> float:
    """ω₁ = (β₁L)² √(B/(ρA L⁴)) of a cantilever of ``tube``, ``length`` nm long, rad/ps."""
    return float(
        BETA1_L**2 * np.sqrt(float(tube.bending_stiffness) / (float(tube.mass_per_length) * length**4))
    )


def rippling_amplitude(system: MechanicalSystem, at: str = "gauss") -> float:
    """Tip amplitude (nm) of the linear first mode at which its largest curvature reaches the
    nucleation curvature (κ_1 = M_0/B for the energetic law's relaxed energy, M_M/B for a law with a
    phase state). NaN for the harmonic law.

    ``at`` says where the curvature is taken:

    - ``"gauss"`` (default): the Gauss points, where the cell representation of the phases lives:
      the amplitude at which a backbone of this mesh can first depart from the harmonic one. First
      order in h (a Gauss point sits 0.07 h from the clamp): 18.97 / 18.74 / 18.62 nm on 4 / 8 / 16
      elements for the 20-walled 200 nm cantilever.
    - ``"nodes"``: the whole curvature field of the discrete mode. Its linearised curvature y'' is
      linear inside a Hermite element, so the maximum sits at an element's end (the clamp node for a
      cantilever): where the moment of the mode itself reaches the nucleation moment, the onset of
      a sharp boundary. Measured order 4, 2.4e-5 off its mesh limit at 8 elements
      (``analysis/bench_phase_boundaries.py``).
    """
    if at not in ("gauss", "nodes"):
        raise DynelasticaError(f'rippling_amplitude: at must be "gauss" or "nodes"; got {at!r}')
    beam = system.beam
    bending = beam.bending
    if not isinstance(bending, PhaseTransformingBending):
        return float("nan")
    moment = bending.maxwell_moment if beam.relaxed else bending.max_smooth_moment
    kappa = float(moment) / float(bending.bending_stiffness)
    _, shapes = transverse_modes(beam, None, 1)
    tip = int(np.flatnonzero(beam.free == 4 * beam.mesh.elements + 1)[0])
    phi = np.asarray(shapes[:, 0]) / float(shapes[tip, 0])
    # curvature per unit tip amplitude, by a small linear perturbation
    eps = 1e-6
    q = beam.rest() + eps * jnp.asarray(phi)
    # y'' is linear inside a Hermite element: the element's ends hold its largest curvature
    curvature = np.asarray(beam.strains(q, GAUSS_XI if at == "gauss" else np.array([0.0, 1.0]))[1])
    return kappa / float(np.max(np.abs(curvature / eps)))
