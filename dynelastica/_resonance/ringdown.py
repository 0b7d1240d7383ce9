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
from collections.abc import Sequence

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dynamics.initial import mode_state, transverse_modes
from .._dynamics.simulate import MAX_STEPS, _integrate, initial_state, stable_step
from .._dynamics.system import MechanicalSystem, require_cells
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


def dissipative(system: MechanicalSystem) -> bool:
    """Whether a system loses energy: a law with a phase state, or viscous damping. Its ring-down
    reports the first cycles and their damping ratio; a conservative one the mean over all cycles."""
    return system.kinetics is not None or float(system.damping) > 0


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


def _vmapped_runs(system, states, durations, dts, saves: int, batched_system: bool):
    run = eqx.filter_vmap(_one_run, in_axes=(0 if batched_system else None, 0, 0, 0, None))
    return run(system, states, durations, dts, saves)


@compiled
def _batched_runs(system, states, durations, dts, saves: int, batched_system: bool):
    """(times, tip signals), each (batch, saves), of vmapped Verlet runs over initial ``states`` with
    their own durations and steps (and systems, when ``batched_system``). One compilation per beam
    structure and batch size: amplitudes, durations and tube parameters are data."""
    return _vmapped_runs(system, states, durations, dts, saves, batched_system)


def check_devices(devices) -> int:
    """``devices`` if it is a number of local JAX devices (1 to all), else a DynelasticaError."""
    available = len(jax.devices())
    if isinstance(devices, bool) or not isinstance(devices, int) or not 1 <= devices <= available:
        raise DynelasticaError(
            f"devices must be an integer in [1, {available}] (the local JAX devices); got {devices!r}"
        )
    return devices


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
    require_cells(system, "ring_down_curve (vmapped Verlet runs)")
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
        dissipative(system),
        cycles,
        time.perf_counter() - start,
    )


def ring_down_tubes(systems, amplitudes, *, periods: float = 8.0, cycles: int = 2) -> list[ResonanceCurve]:
    """:func:`ring_down_curve` for several beams of one structure (e.g. tubes with the same mesh and
    law), all systems × amplitudes in one vmapped run, each beam with its own stable step and run
    length (``periods`` of its own mode 1). Returns one curve per system."""
    amplitudes = np.asarray(amplitudes, dtype=float)
    return ring_down_lanes(systems, [amplitudes] * len(systems), periods=periods, cycles=cycles)


# long: over 60 lines only with its docstring, which documents every argument (tests/test_architecture.py)
def ring_down_lanes(
    systems,
    amplitudes,
    *,
    periods: float = 8.0,
    cycles: int | Sequence[int] = 2,
    devices: int = 1,
    rows: int | None = None,
) -> list[ResonanceCurve]:
    """:func:`ring_down_tubes` with amplitudes (and analysed ``cycles``) of their own per system
    (``amplitudes[k]`` for ``systems[k]``): every (system, amplitude) run is one row of a single vmapped Verlet batch, each
    with its system's stable step and ``periods`` of its own mode 1. Returns one curve per system.

    ``devices`` > 1 splits the rows over that many local JAX devices (``jax.shard_map``: each
    device runs its share as its own vmapped loop, with no communication; the batch is padded to a
    multiple of ``devices`` with copies of its last row). The rows' numbers do not depend on it
    beyond round-off (bitwise on one host with 2 host CPU devices; on another, 2026-12-24, up to
    3.9e-15 relative against a one-device process, for a reason not taken apart: the per-device
    batch size or the code of a process with 2 devices). ``rows``: pad the batch to at least this many rows,
    so that batches of different sizes share one compilation (the batch size is a shape); every
    device gets at least 2 rows, so that no row runs in a batch of one.

    A vmapped fixed-step loop runs every row for the batch's largest step count: batch systems of
    similar stable steps and periods (docs/benchmarks.md, "Resonance batches").
    """
    if len(systems) != len(amplitudes):
        raise DynelasticaError(
            f"ring_down_lanes: {len(systems)} systems but {len(amplitudes)} amplitude lists"
        )
    check_devices(devices)
    for system in systems:
        require_cells(system, "ring_down_lanes (vmapped Verlet runs)")
    start = time.perf_counter()
    omegas = [float(transverse_modes(s.beam)[0][0]) for s in systems]
    saves = int(np.ceil(periods * SAMPLES_PER_PERIOD)) + 1
    stacked, states, durations, steps, counts = [], [], [], [], []
    for system, omega1, amps in zip(systems, omegas, amplitudes, strict=True):
        amps = np.atleast_1d(np.asarray(amps, dtype=float))
        dt = stable_step(system)
        counts.append(amps.size)
        for a in amps:
            stacked.append(system)
            states.append(initial_state(system, mode_state(system.beam, 1, float(a))))
            durations.append(periods * 2 * np.pi / omega1)
            steps.append(dt)
    used = len(stacked)
    # at least 2 rows per device: XLA compiles a batch of one row differently, and its numbers then
    # differ from the same row's in any larger batch in the last bits (measured; batches of 2, 3, 4,
    # 5, 8 rows agree bitwise), so a study's numbers would depend on how its lanes were split
    pad = max(used, rows or 0, 2 * devices) - used
    pad += -(used + pad) % devices
    stacked += stacked[-1:] * pad
    states += states[-1:] * pad
    durations += durations[-1:] * pad
    steps += steps[-1:] * pad

    def stack(*leaves):
        return jnp.stack(leaves)

    params, static = eqx.partition(stacked, eqx.is_array)
    batch_system = eqx.combine(jax.tree_util.tree_map(stack, *params), static[0])
    batch_states = jax.tree_util.tree_map(stack, *states)
    args = (batch_system, batch_states, jnp.asarray(durations), jnp.asarray(steps), saves)
    if devices == 1:
        t, tips = _batched_runs(*args, True)
    else:
        t, tips = _sharded_runs(*_placed(args[:4], devices), saves, devices)
    t, tips = np.asarray(t)[:used], np.asarray(tips)[:used]
    wall = time.perf_counter() - start
    cycles = [cycles] * len(systems) if isinstance(cycles, int) else list(cycles)
    curves, first = [], 0
    for system, omega1, n, c in zip(systems, omegas, counts, cycles, strict=True):
        take = slice(first, first + n)
        curves.append(_curves_of(t[take], tips[take], omega1, dissipative(system), c, wall))
        first += n
    return curves


def _placed(rows, devices: int):
    """Every array of ``rows`` split over the first ``devices`` devices by its leading axis, as
    :func:`_sharded_runs` splits them: its program then does not depend on where the inputs were
    (committed to one device, as the outputs of an exported entry point are, or not: measured, its
    numbers differed in the last bits between the two)."""
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:devices]), ("rows",))
    split = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("rows"))
    arrays, rest = eqx.partition(rows, eqx.is_array)
    return eqx.combine(jax.device_put(arrays, split), rest)


@compiled
def _sharded_runs(system, states, durations, dts, saves: int, devices: int):
    """:func:`_batched_runs` (batched systems) with the rows split over the first ``devices`` local
    devices: each runs its rows as its own vmapped loop (``shard_map``, no collectives)."""
    mesh = jax.sharding.Mesh(np.asarray(jax.devices()[:devices]), ("rows",))
    rows = jax.sharding.PartitionSpec("rows")
    arrays, static = eqx.partition((system, states), eqx.is_array)

    def local(arrays, durations, dts):
        system, states = eqx.combine(arrays, static)
        return _vmapped_runs(system, states, durations, dts, saves, True)

    sharded = jax.shard_map(local, mesh=mesh, in_specs=(rows, rows, rows), out_specs=rows, check_vma=False)
    return sharded(arrays, durations, dts)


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
    tube in a short record) gives NaN at its amplitude, not an error for the whole curve (a start
    whose axial relaxation fails raises before the runs: ``mode_state``)."""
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
