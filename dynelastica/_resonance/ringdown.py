"""Frequency and damping against amplitude from simulated free vibrations (docs/resonance.md §2, §5).

Every amplitude starts from the first transverse mode scaled to that tip displacement (axially
relaxed, at rest), runs ``periods`` periods of mode 1 with velocity Verlet, and the transverse tip
signal is analysed cycle by cycle (:func:`~dynelastica._resonance.signal.ring_down`). The runs of all
amplitudes are one vmapped integration (one compilation per beam structure).

What is reported per amplitude:
- a conservative law (harmonic, energetic): the mean over all complete cycles (the amplitude does
  not decay; the cycle-to-cycle spread, from the higher modes a linear mode shape excites at finite
  amplitude, is returned as ``spread``);
- a dissipative law: the first ``cycles`` complete cycles (amplitude, frequency and the damping
  ratio of the logarithmic decrement), i.e. the response at (just below) the starting amplitude.
"""

from __future__ import annotations

import dataclasses
import time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dynamics.initial import mode_state, transverse_modes
from .._dynamics.simulate import MAX_STEPS, _integrate, initial_state, stable_step
from .._dynamics.system import MechanicalSystem
from .._dynamics.verlet import VelocityVerlet
from .._errors import DynelasticaError
from .._jax import compiled
from .signal import RingDown, ring_down

#: samples per mode-1 period of the tip signal: ring_down's ω error is ~1e-12 from ~48 samples
#: per period (docs/benchmarks.md, "Ring-down extraction accuracy")
SAMPLES_PER_PERIOD = 64


@dataclasses.dataclass(frozen=True)
class ResonanceCurve:
    """Frequency (and damping) against amplitude.

    Attributes:
        amplitude: largest transverse tip displacement over the analysed cycles, nm.
        angular_frequency: rad/ps (the damped frequency for a dissipative law).
        damping_ratio: ζ from the logarithmic decrement (NaN where undefined or conservative law).
        spread: max − min of the per-cycle frequencies over their mean.
        linear_angular_frequency: ω₁ at rest, rad/ps.
        method: "ring-down".
        records: the per-cycle :class:`RingDown` of each run.
        wall_time: s.
    """

    amplitude: np.ndarray
    angular_frequency: np.ndarray
    damping_ratio: np.ndarray
    spread: np.ndarray
    linear_angular_frequency: float
    method: str
    records: tuple[RingDown, ...]
    wall_time: float

    @property
    def frequency_ratio(self) -> np.ndarray:
        return self.angular_frequency / self.linear_angular_frequency


class _TipOutput(eqx.Module):
    def __call__(self, system, t, y):
        return {}


def _one_run(system, y0, duration, dt, saves: int):
    ts = duration * jnp.linspace(0.0, 1.0, saves)
    saved, *_ = _integrate(
        system,
        y0,
        duration,
        dt,
        ts,
        VelocityVerlet(),
        diffrax.ConstantStepSize(),
        MAX_STEPS,
        diffrax.NoProgressMeter(),
        _TipOutput(),
    )
    return ts, saved["tip_displacement"][:, 1]


@compiled
def _batched_runs(system, states, durations, dts, saves: int, batched_system: bool):
    """(times, tip signals), each (batch, saves), of vmapped Verlet runs over initial ``states`` with
    their own durations and steps (and systems, when ``batched_system``). One compilation per beam
    structure and batch size: amplitudes, durations and tube parameters are data."""
    run = eqx.filter_vmap(_one_run, in_axes=(0 if batched_system else None, 0, 0, 0, None))
    return run(system, states, durations, dts, saves)


def ring_down_curve(
    system: MechanicalSystem,
    amplitudes,
    *,
    periods: float = 8.0,
    cycles: int = 2,
    dt: float | None = None,
    mode: int = 1,
) -> ResonanceCurve:
    """Free vibrations from mode ``mode`` at each tip amplitude (nm); see the module docstring."""
    amplitudes = np.asarray(amplitudes, dtype=float)
    if (
        amplitudes.ndim != 1
        or amplitudes.size == 0
        or not np.all(np.isfinite(amplitudes))
        or np.any(amplitudes <= 0)
    ):
        raise DynelasticaError(
            f"resonance.amplitudes must be a non-empty list of tip amplitudes > 0 nm; got {amplitudes!r}"
        )
    if not (np.isfinite(periods) and periods >= 3):
        raise DynelasticaError(f"resonance.periods must be >= 3 (mode-1 periods per run); got {periods!r}")
    start = time.perf_counter()
    beam = system.beam
    omega1 = float(transverse_modes(beam)[0][0])
    duration = periods * 2 * np.pi / omega1
    dt = stable_step(system) if dt is None else float(dt)
    saves = int(np.ceil(periods * SAMPLES_PER_PERIOD)) + 1
    states = [initial_state(system, mode_state(beam, mode, float(a))) for a in amplitudes]
    batch = jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *states)
    n = amplitudes.size
    t, tips = _batched_runs(system, batch, jnp.full(n, duration), jnp.full(n, dt), saves, False)
    return _curve(
        np.asarray(t)[0],
        np.asarray(tips),
        omega1,
        system.kinetics is not None,
        cycles,
        time.perf_counter() - start,
    )


def ring_down_tubes(systems, amplitudes, *, periods: float = 8.0, cycles: int = 2) -> list[ResonanceCurve]:
    """:func:`ring_down_curve` for several beams of one structure (e.g. tubes with the same mesh and
    law), all systems × amplitudes in one vmapped run, each beam with its own stable step and run
    length (``periods`` of its own mode 1). Returns one curve per system."""
    amplitudes = np.asarray(amplitudes, dtype=float)
    start = time.perf_counter()
    omegas = [float(transverse_modes(s.beam)[0][0]) for s in systems]
    dts = [stable_step(s) for s in systems]
    saves = int(np.ceil(periods * SAMPLES_PER_PERIOD)) + 1
    stacked, states, durations, steps = [], [], [], []
    for system, omega1, dt in zip(systems, omegas, dts, strict=True):
        for a in amplitudes:
            stacked.append(system)
            states.append(initial_state(system, mode_state(system.beam, 1, float(a))))
            durations.append(periods * 2 * np.pi / omega1)
            steps.append(dt)

    def stack(*leaves):
        return jnp.stack(leaves)

    params, static = eqx.partition(stacked, eqx.is_array)
    batch_system = eqx.combine(jax.tree_util.tree_map(stack, *params), static[0])
    batch_states = jax.tree_util.tree_map(stack, *states)
    t, tips = _batched_runs(
        batch_system, batch_states, jnp.asarray(durations), jnp.asarray(steps), saves, True
    )
    t, tips = np.asarray(t), np.asarray(tips)
    wall = time.perf_counter() - start
    curves, n = [], amplitudes.size
    for k, (system, omega1) in enumerate(zip(systems, omegas, strict=True)):
        rows = slice(k * n, (k + 1) * n)
        curves.append(_curves_of(t[rows], tips[rows], omega1, system.kinetics is not None, cycles, wall))
    return curves


def _curves_of(times, tips, omega1, dissipative, cycles, wall) -> ResonanceCurve:
    """:func:`_curve` for runs with their own time grids (one row each)."""
    parts = [
        _curve(times[k], tips[k : k + 1], omega1, dissipative, cycles, wall) for k in range(tips.shape[0])
    ]
    return ResonanceCurve(
        *(
            np.concatenate([getattr(p, f) for p in parts])
            for f in ("amplitude", "angular_frequency", "damping_ratio", "spread")
        ),
        omega1,
        "ring-down",
        tuple(r for p in parts for r in p.records),
        wall,
    )


def _curve(t, tips, omega1, dissipative, cycles, wall) -> ResonanceCurve:
    """Per-run cycle analysis; a run that diverged or holds fewer than two periods (a strongly softened
    tube in a short record) gives NaN at its amplitude, not an error for the whole curve."""
    n = tips.shape[0]
    amplitude, omega, zeta, spread = (np.full(n, np.nan) for _ in range(4))
    records = []
    for k in range(n):
        if not np.all(np.isfinite(tips[k])):
            records.append(None)
            continue
        try:
            record = ring_down(t, tips[k])
        except DynelasticaError:
            records.append(None)
            continue
        records.append(record)
        take = slice(0, cycles) if dissipative else slice(None)
        amplitude[k] = np.mean(record.amplitude[take])
        omega[k] = np.mean(record.angular_frequency[take])
        w = record.angular_frequency
        spread[k] = (np.max(w) - np.min(w)) / np.mean(w)
        if dissipative:
            zeta[k] = (
                np.nanmean(record.damping_ratio[take])
                if np.any(np.isfinite(record.damping_ratio[take]))
                else np.nan
            )
    return ResonanceCurve(amplitude, omega, zeta, spread, omega1, "ring-down", tuple(records), wall)
