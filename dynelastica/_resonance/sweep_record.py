"""The record of a driven sweep and its analysis: per-cycle amplitudes, the peaks of the up and
down sweeps (docs/resonance.md §3; the sweeps themselves: sweep.py)."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np


@dataclasses.dataclass(frozen=True)
class Sweep:
    """What :func:`driven_sweep` measured.

    Attributes:
        drive_frequency: the common grid of drive angular frequencies, rad/ps (ascending), spanning the
            cycle frequencies both sweeps reached.
        amplitude_up, amplitude_down: the per-cycle response amplitude (largest |transverse tip
            displacement| in a drive cycle, nm) of the up and the down sweep, linearly interpolated onto
            ``drive_frequency``.
        cycle_frequency_up, cycle_amplitude_up, cycle_frequency_down, cycle_amplitude_down: the raw
            per-cycle values of each complete cycle, in sweep order: the drive frequency at the instant
            of its largest |y| (rad/ps) and that amplitude (nm).
        time_up, tip_up, time_down, tip_down: the saved time series, ps, and transverse tip
            displacement, nm (saves equally spaced in drive phase).
        force_amplitude: F, nN/nm.
        frequency_range: (ω_low, ω_high), rad/ps.
        sweep_rate: |dω/dt|, rad/ps².
        duration: of each sweep, ps.
        solver: ``"verlet"``, ``"implicit"`` or the diffrax solver's class name.
        dt: step (fixed-step solvers) or first step, ps.
        steps_up, steps_down: steps taken.
        wall_time: seconds for both sweeps (compile included on a first call).
        start: ``"steady"`` or ``"given"`` (module docstring).
        status: ``"complete"``, or which sweep stopped where (its arrays then end there).
    """

    drive_frequency: np.ndarray
    amplitude_up: np.ndarray
    amplitude_down: np.ndarray
    cycle_frequency_up: np.ndarray
    cycle_amplitude_up: np.ndarray
    cycle_frequency_down: np.ndarray
    cycle_amplitude_down: np.ndarray
    time_up: np.ndarray
    tip_up: np.ndarray
    time_down: np.ndarray
    tip_down: np.ndarray
    force_amplitude: float
    frequency_range: tuple[float, float]
    sweep_rate: float
    duration: float
    solver: str
    dt: float
    steps_up: int
    steps_down: int
    wall_time: float
    start: str
    status: str = "complete"

    @property
    def steps(self) -> int:
        """Steps of both sweeps."""
        return self.steps_up + self.steps_down


class Peaks(NamedTuple):
    """(frequency rad/ps, amplitude nm) of the largest response of each sweep (:func:`peak`)."""

    up: tuple[float, float]
    down: tuple[float, float]


def cycle_amplitudes(phase, signal, frequency) -> tuple[np.ndarray, np.ndarray]:
    """Per complete drive cycle: (drive frequency when |signal| peaks, largest |signal| in the cycle).

    Args:
        phase: drive phase φ at the samples, rad, increasing from 0 (cycle k: φ ∈ [2πk, 2π(k+1))).
        signal: the sampled response (nm).
        frequency: callable φ ↦ ω (rad/ps), the drive's instantaneous frequency at that phase.

    The largest |signal| of a cycle and its phase are refined by the parabola (in phase) through the
    sample at the maximum and its two neighbours. The frequency is taken where the peak occurs, not at
    the cycle's middle: the largest |y| of a cycle is the later half-cycle extremum while the envelope
    grows and the earlier one while it decays, so mid-cycle placement would shift the envelope's points
    by up to half a cycle (half a cycle is 3e-4 of ω_1 at sweep rate (ζω_1)², ζ = 1e-2). Cycles with fewer
    than three samples are dropped.
    """
    phase, y = np.asarray(phase, dtype=float), np.abs(np.asarray(signal, dtype=float))
    cycles = int(np.floor(phase[-1] / (2 * np.pi))) if phase.size else 0
    index = np.floor(phase / (2 * np.pi)).astype(int)
    freq, amp = [], []
    starts = np.searchsorted(index, np.arange(cycles + 1))
    for k in range(cycles):
        a, b = starts[k], starts[k + 1]
        if b - a < 3:
            continue
        j = a + int(np.argmax(y[a:b]))
        value, where = y[j], phase[j]
        if 0 < j < y.size - 1:
            (x0, x1, x2), (y0, y1, y2) = phase[j - 1 : j + 2], y[j - 1 : j + 2]
            # vertex of the parabola through the three points (divided differences, any spacing)
            d0, d2 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
            curvature = (d2 - d0) / (x2 - x0)
            if curvature < 0:
                slope = d0 + curvature * (x1 - x0)  # the parabola's slope at x1
                shift = float(np.clip(-slope / (2 * curvature), x0 - x1, x2 - x1))
                value, where = y1 + slope * shift + curvature * shift**2, x1 + shift
        freq.append(frequency(where))
        amp.append(value)
    return np.asarray(freq), np.asarray(amp)


def _peak(frequency: np.ndarray, amplitude: np.ndarray) -> tuple[float, float]:
    """The largest amplitude, refined by the parabola through it and its two neighbours (vertex kept
    between the neighbours); at an end of the data, that end point."""
    if amplitude.size == 0:
        return float("nan"), float("nan")
    k = int(np.argmax(amplitude))
    if k == 0 or k == amplitude.size - 1:
        return float(frequency[k]), float(amplitude[k])
    x, y = frequency[k - 1 : k + 2], amplitude[k - 1 : k + 2]
    c2, c1, c0 = np.polyfit(x - x[1], y, 2)
    if c2 >= 0:
        return float(frequency[k]), float(amplitude[k])
    dx = float(np.clip(-c1 / (2 * c2), min(x - x[1]), max(x - x[1])))
    return float(x[1] + dx), float(c0 + c1 * dx + c2 * dx**2)


def peak(sweep: Sweep) -> Peaks:
    """(frequency rad/ps, amplitude nm) of the largest response of the up and of the down sweep, from
    the per-cycle values (finer than the grid) with parabolic sub-cycle interpolation."""
    return Peaks(
        up=_peak(sweep.cycle_frequency_up, sweep.cycle_amplitude_up),
        down=_peak(sweep.cycle_frequency_down, sweep.cycle_amplitude_down),
    )
