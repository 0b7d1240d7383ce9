"""Result of a resonance scene: frequencies (and damping) against amplitude, the harmonic reference,
biased small oscillations, sweeps (docs/results.md, "Resonance scenes")."""

from __future__ import annotations

import dataclasses

import numpy as np

from .._resonance.backbone import Backbone
from .._resonance.sweep_record import Sweep
from .._scene.schema import Scene
from .._status import Status


@dataclasses.dataclass(frozen=True)
class ResonanceResult:
    """What a resonance scene produced (docs/results.md, ``/resonance``, ``/sweep``).

    Attributes:
        amplitude: nm, the largest transverse tip displacement over a cycle, per requested amplitude.
        angular_frequency: rad/ps.
        damping_ratio: ζ per amplitude for a dissipative law, else None.
        method: what produced the values ("shooting", "ring-down", "shooting+ring-down", "modal").
        point_method: the method of each point.
        linear_angular_frequency: ω₁ of the discrete beam at rest, rad/ps.
        euler_bernoulli: ω₁ of the Euler–Bernoulli cantilever, rad/ps.
        rippling_amplitude: tip amplitude of the first mode at which the largest Gauss-point moment
            reaches the nucleation moment (M_0 energetic, M_M otherwise), nm; NaN for the harmonic law.
        harmonic: the harmonic law's backbone at the same amplitudes (``harmonic_reference``), or None.
        bias, bias_angular_frequency, bias_deflection: ``method = "modal"``: static uniform forces
            (nN/nm), the small-oscillation frequency about each equilibrium (rad/ps), its tip deflection (nm).
        sweep: the driven sweep (``[drive]``), or None.
        status, message: how the run ended (:class:`Status`); ``incomplete`` names the amplitudes,
            biases or reference points without a value (NaN in the arrays and the file).
    """

    scene: Scene
    amplitude: np.ndarray
    angular_frequency: np.ndarray
    damping_ratio: np.ndarray | None
    method: str
    point_method: tuple[str, ...]
    linear_angular_frequency: float
    euler_bernoulli: float
    rippling_amplitude: float
    harmonic: Backbone | None
    bias: np.ndarray | None
    bias_angular_frequency: np.ndarray | None
    bias_deflection: np.ndarray | None
    sweep: Sweep | None
    wall_time: float
    status: Status = Status.COMPLETE
    message: str = ""

    @property
    def stiffness_ratio(self) -> np.ndarray:
        """B_eff/B = (ω/ω₁)²: the bending stiffness an Euler–Bernoulli fit of ω would report."""
        return (self.angular_frequency / self.linear_angular_frequency) ** 2
