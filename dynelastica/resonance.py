"""Resonance with rippling: one API for the four ways to a frequency (docs/resonance.md).

- modal: :func:`transverse_modes` of the beam linearised about any equilibrium (e.g. a
  :func:`static_equilibrium` under a DC bias; :func:`bias_frequencies` does it over a list of biases);
- ring-down: :func:`ring_down` (per-cycle frequency, amplitude and damping ratio of a time series) and
  :func:`ring_down_curve` (vmapped free vibrations of a beam at several amplitudes);
- driven sweeps: :func:`driven_sweep` and :func:`peak`;
- backbones by periodic orbits: :func:`backbone` (shooting with optimistix on the diffrax flow map),
  :func:`batched_orbits`, and :func:`branch` (pseudo-arclength continuation of the family of orbits,
  the amplitude an unknown too, through its folds).

Scenes with a ``[resonance]`` table run through :func:`run_resonance` (``dynelastica.solve_scene``
does it for them). Frequencies are in rad/ps, amplitudes in nm of transverse tip displacement.
"""

from ._dynamics.initial import static_equilibrium as static_equilibrium
from ._dynamics.initial import transverse_modes as transverse_modes
from ._resonance.backbone import Backbone as Backbone
from ._resonance.backbone import backbone as backbone
from ._resonance.backbone import batched_orbits as batched_orbits
from ._resonance.bias import bias_frequencies as bias_frequencies
from ._resonance.branch import Branch as Branch
from ._resonance.branch import branch as branch
from ._resonance.reference import euler_bernoulli_frequency as euler_bernoulli_frequency
from ._resonance.reference import rippling_amplitude as rippling_amplitude
from ._resonance.ringdown import ResonanceCurve as ResonanceCurve
from ._resonance.ringdown import ring_down_curve as ring_down_curve
from ._resonance.ringdown import ring_down_lanes as ring_down_lanes
from ._resonance.ringdown import ring_down_tubes as ring_down_tubes
from ._resonance.shooting import shooting_problem as shooting_problem
from ._resonance.signal import METHODS as RING_DOWN_METHODS  # noqa: F401  (public name)
from ._resonance.signal import RingDown as RingDown
from ._resonance.signal import ring_down as ring_down
from ._resonance.signal import zero_crossing_frequency as zero_crossing_frequency
from ._resonance.sweep import driven_sweep as driven_sweep
from ._resonance.sweep_record import Peaks as Peaks
from ._resonance.sweep_record import Sweep as Sweep
from ._resonance.sweep_record import cycle_amplitudes as cycle_amplitudes
from ._resonance.sweep_record import peak as peak
from ._results.resonance import ResonanceResult as ResonanceResult
from ._scene.run_resonance import run_resonance as run_resonance
