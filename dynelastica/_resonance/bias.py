"""Small oscillations about static equilibria under a DC bias (docs/resonance.md §1): the modal
frequency of the beam linearised about each biased state."""

from __future__ import annotations

import numpy as np

from .._dynamics.initial import static_equilibrium, transverse_modes
from .._dynamics.system import MechanicalSystem
from .._errors import DynelasticaError, SolverError
from .._loads.loads import DistributedForce
from .._loads.time_functions import Constant
from .._numerics.continuation import ContinuationOptions, natural_parameter


def bias_frequencies(system: MechanicalSystem, biases, direction=(0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """(ω rad/ps, tip deflection nm) about the static equilibrium under each uniform bias force
    (nN/nm along ``direction``), added to ``system``'s loads. Each bias continues from the last
    equilibrium (ramped from its bias, with finer increments where the Maxwell plateau's zero
    stiffness needs them); a bias with no equilibrium is NaN and the next restarts from rest."""
    if system.kinetics is not None:
        raise DynelasticaError(
            "small oscillations about a biased equilibrium (resonance.method = 'modal') support the "
            f"harmonic and energetic laws; {type(system.kinetics.law).__name__} carries a phase state"
        )

    def solve(value, history):
        # continue from the last equilibrium: ramp from its bias (not from zero) to this one
        previous, q = history[-1] if history else (0.0, None)
        ramp = previous / value if (q is not None and value != 0 and 0 <= previous / value <= 1) else 0.0
        start = q if ramp > 0 else None
        loaded = MechanicalSystem(
            system.beam, system.loads + (DistributedForce(direction, Constant(value)),), system.damping, None
        )
        try:
            try:
                return static_equilibrium(loaded, 0.0, start, ramp_from=ramp), True, None
            except SolverError:  # past rippling the plateau's zero stiffness needs smaller increments
                return static_equilibrium(loaded, 0.0, start, substeps=80, ramp_from=ramp), True, None
        except SolverError:
            return None, False, None

    omega, deflection = [], []
    history: list = []
    for value in np.asarray(biases, dtype=float):
        (q, ok, _), _ = natural_parameter(solve, history, float(value), ContinuationOptions(max_halvings=0))
        if not ok:  # reported as NaN (the caller's status names it); the next bias restarts from rest
            omega.append(np.nan)
            deflection.append(np.nan)
            history = []
            continue
        history.append((float(value), q))
        w, _ = transverse_modes(system.beam, q, 1)
        omega.append(float(w[0]))
        deflection.append(float(system.beam.tip(q)[1]))
    return np.asarray(omega), np.asarray(deflection)
