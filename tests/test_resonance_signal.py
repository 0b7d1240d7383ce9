"""Ring-down extraction (dynelastica._resonance.signal) against signals with known answers.

Pure NumPy, no JAX tracing. Every tolerance is the worst error measured for that case (noted next to it,
seed 0; analysis/bench_signal.py measures the same cases over more records) times a margin of ~3-30, and
inside the targets (frequency 1e-6 relative, damping ratio 1e-3 relative on damped sinusoids); lower
bounds (a bias that must be there) have a margin of ~3.
Sampling densities are deliberately non-integer (20.37, 47.9 samples per period): at integer densities
every cycle is sampled at the same phase and the errors of successive crossings and peaks cancel.
"""

import dataclasses

import numpy as np
import pytest

from dynelastica._errors import DynelasticaError
from dynelastica._resonance.signal import (
    METHODS,
    RingDown,
    crossing_times,
    noise_level,
    ring_down,
    zero_crossing_frequency,
)

OMEGA = 0.7  # rad/ps
A0 = 2.0  # nm


def damped(spp, zeta, rng, *, cycles=12, jitter=0.0, offset=0.0):
    """A0 e^{-ζω t} sin(ω_d t + φ) + offset at ``spp`` samples per damped period (optionally jittered
    times), and the truth per cycle: centres, ω_d, and the larger peak of each cycle."""
    wd, sigma = OMEGA * np.sqrt(1 - zeta**2), zeta * OMEGA
    period = 2 * np.pi / wd
    phase = rng.uniform(0, 2 * np.pi)
    t = rng.uniform(0, period) + np.arange(0.0, cycles * period, period / spp)
    t = t + jitter * (period / spp) * rng.uniform(-1, 1, t.size)
    y = A0 * np.exp(-sigma * t) * np.sin(wd * t + phase) + offset
    k = np.arange(
        np.ceil((wd * t[0] + phase) / (2 * np.pi)), np.floor((wd * t[-1] + phase) / (2 * np.pi)) + 1
    )
    up = (2 * np.pi * k - phase) / wd
    peak_time = up[:-1] + np.arctan2(wd, sigma) / wd  # y' = 0: tan(ω_d t + φ) = ω_d / σ
    peak = A0 * np.exp(-sigma * peak_time) * wd / OMEGA
    return t, y, 0.5 * (up[1:] + up[:-1]), wd, peak


def chirp(spp, rng, *, cycles=16, rise=0.5):
    """A0 sin(ω₀ t + β t²/2 + φ), frequency rising by ``rise`` over the record, ``spp`` samples per
    period at the start. Returns t, y, cycle centres, ω at the centres (= 2π / period, exactly)."""
    duration = cycles * 2 * np.pi / OMEGA / (1 + rise / 2)
    beta = rise * OMEGA / duration
    t = rng.uniform(0, 0.1) + np.arange(0.0, duration, 2 * np.pi / OMEGA / spp)
    phase = rng.uniform(0, 2 * np.pi)
    theta = OMEGA * t + 0.5 * beta * t**2 + phase
    k = np.arange(np.ceil(theta[0] / (2 * np.pi)), np.floor(theta[-1] / (2 * np.pi)) + 1)
    up = (-OMEGA + np.sqrt(OMEGA**2 + 2 * beta * (2 * np.pi * k - phase))) / beta
    centre = 0.5 * (up[1:] + up[:-1])
    return t, A0 * np.sin(theta), centre, OMEGA + beta * centre


GAMMA = 0.035  # nm^-2 ps^-2: Duffing frequency 10 % above ω₀ at 2 nm


def _rhs(x, v, zeta):
    return v, -2 * zeta * OMEGA * v - OMEGA**2 * x - GAMMA * x**3


def _rk4(x, v, h, zeta):
    k1 = _rhs(x, v, zeta)
    k2 = _rhs(x + 0.5 * h * k1[0], v + 0.5 * h * k1[1], zeta)
    k3 = _rhs(x + 0.5 * h * k2[0], v + 0.5 * h * k2[1], zeta)
    k4 = _rhs(x + h * k3[0], v + h * k3[1], zeta)
    return x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]), v + h / 6 * (
        k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]
    )


def duffing(spp, zeta, rng, *, cycles=10, steps_per_period=600):
    """x'' + 2ζω₀x' + ω₀²x + γx³ = 0 from x = A0, v = 0 by RK4 (600 steps per period: phase error
    ~1e-10 per period), sampled at ``spp`` per linear period by a partial RK4 step from the preceding
    node. Also returns the trajectory's own upward crossings and peaks (Newton on partial steps)."""
    h = 2 * np.pi / OMEGA / steps_per_period
    n = (cycles + 1) * steps_per_period
    x, v = np.empty(n), np.empty(n)
    x[0], v[0] = A0, 0.0
    for i in range(n - 1):
        x[i + 1], v[i + 1] = _rk4(x[i], v[i], h, zeta)
    nodes = h * np.arange(n)

    def at(tt):
        i = np.clip(np.searchsorted(nodes, tt, side="right") - 1, 0, n - 2)
        return _rk4(x[i], v[i], tt - nodes[i], zeta)

    def roots(brackets, of_velocity):
        tt = nodes[brackets]
        for _ in range(8):
            xx, vv = at(tt)
            value, slope = (vv, _rhs(xx, vv, zeta)[1]) if of_velocity else (xx, vv)
            tt = np.clip(tt - value / slope, nodes[brackets], nodes[brackets + 1])
        return tt

    up = roots(np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0)), False)
    tops = roots(np.flatnonzero((v[:-1] > 0) & (v[1:] <= 0)), True)
    bottoms = roots(np.flatnonzero((v[:-1] < 0) & (v[1:] >= 0)), True)
    t = rng.uniform(0, 2 * np.pi / OMEGA) + np.arange(
        0.0, cycles * 2 * np.pi / OMEGA, 2 * np.pi / OMEGA / spp
    )
    return t, at(t)[0], up, (tops, at(tops)[0]), (bottoms, at(bottoms)[0])


def duffing_period(amplitude):
    """Exact period of x'' + ω₀²x + γx³ = 0 at amplitude A: x = A cn(Ωt, k), Ω² = ω₀² + γA²,
    k² = γA² / (2Ω²), T = 4K(k)/Ω, K(k) = π / (2 AGM(1, √(1 − k²)))."""
    big_omega = np.sqrt(OMEGA**2 + GAMMA * amplitude**2)
    a, b = np.ones_like(big_omega), np.sqrt(1 - GAMMA * amplitude**2 / (2 * big_omega**2))
    for _ in range(8):
        a, b = 0.5 * (a + b), np.sqrt(a * b)
    return 4 * (np.pi / (2 * a)) / big_omega


def _match(result, centre):
    """Index of the true cycle of each measured one; all must match within 1e-6 of a period."""
    j = np.argmin(np.abs(result.time[:, None] - centre[None, :]), axis=1)
    assert np.max(np.abs(result.time - centre[j])) < 1e-6 * 2 * np.pi / OMEGA
    return j


# ------------------------------------------------------------------------------------------------
# (a) Damped sinusoids: the default method against the targets


@pytest.mark.parametrize("spp", [20.37, 47.9])
@pytest.mark.parametrize("zeta", [1e-4, 1e-3, 1e-2, 5e-2])
def test_damped_sinusoid_frequency_damping_amplitude(spp, zeta):
    rng = np.random.default_rng(0)
    f_err = z_err = a_err = 0.0
    for _ in range(4):
        t, y, centre, wd, peak = damped(spp, zeta, rng)
        r = ring_down(t, y)
        j = _match(r, centre)
        assert r.method == "crossings" and len(r) >= centre.size - 1
        assert np.count_nonzero(np.isnan(r.damping_ratio)) <= 2  # at most the first and last cycle
        f_err = max(f_err, np.max(np.abs(r.angular_frequency / wd - 1)))
        z_err = max(z_err, np.nanmax(np.abs(r.damping_ratio / zeta - 1)))
        a_err = max(a_err, np.max(np.abs(r.amplitude / peak[j] - 1)))
    # measured (worst over ζ, seed 0): ω 1.2e-8 (a crossing within 4 samples of a record end, one-sided
    # stencil; interior cycles 4e-10) / ζ 1.9e-6 (at ζ = 1e-4: the absolute error in δ is ~1e-9) /
    # amplitude 1.8e-9 at 20.37 samples per period; 1e-14 / 1.8e-10 / 3.6e-13 at 47.9.
    # Targets: 1e-6 / 1e-3.
    tol = {20.37: (1e-7, 2e-5, 2e-8), 47.9: (1e-13, 2e-9, 4e-12)}[spp]
    assert f_err <= tol[0] and z_err <= tol[1] and a_err <= tol[2], (f_err, z_err, a_err)


def test_damped_frequency_is_returned_and_natural_frequency_recovered():
    rng = np.random.default_rng(1)
    zeta = 5e-2  # ω_d / ω_n − 1 = −1.25e-3: far larger than the errors
    t, y, _, wd, _ = damped(20.37, zeta, rng)
    r = ring_down(t, y)
    assert np.max(np.abs(r.angular_frequency / wd - 1)) < 2e-9  # measured 1.1e-10
    wn = r.natural_angular_frequency
    assert np.nanmax(np.abs(wn / OMEGA - 1)) < 2e-9  # measured 1.2e-10
    assert np.nanmin(np.abs(r.angular_frequency / OMEGA - 1)) > 1e-3


def test_non_uniform_sampling():
    """Times jittered by up to ±30 % of the step: the local polynomials do not assume a uniform grid."""
    rng = np.random.default_rng(2)
    f_err = z_err = 0.0
    for zeta in (1e-4, 1e-2):
        t, y, centre, wd, _ = damped(20.37, zeta, rng, jitter=0.3)
        r = ring_down(t, y)
        _match(r, centre)
        f_err = max(f_err, np.max(np.abs(r.angular_frequency / wd - 1)))
        z_err = max(z_err, np.nanmax(np.abs(r.damping_ratio / zeta - 1)))
    assert f_err < 1e-9 and z_err < 5e-5, (f_err, z_err)  # measured 6.9e-11 / 4.7e-6


def test_offset_is_the_centre_of_oscillation():
    rng = np.random.default_rng(3)
    t, y, centre, wd, peak = damped(47.9, 1e-3, rng, offset=0.8)
    r = ring_down(t, y, offset=0.8)
    j = _match(r, centre)
    assert np.max(np.abs(r.angular_frequency / wd - 1)) < 1e-13  # measured 2e-15
    assert np.nanmax(np.abs(r.damping_ratio / 1e-3 - 1)) < 2e-10  # measured 1.7e-11
    assert np.max(np.abs(r.amplitude / peak[j] - 1)) < 4e-12  # measured 3.6e-13


def test_offset_error_cancels_to_first_order():
    """A wrong offset e shifts the positive peaks by +e and the negative ones by −e: their decrements
    err by ∓δ e/A, and the average of the two cancels this (left: O((e/A)²))."""
    rng = np.random.default_rng(4)
    t, y, _, _, _ = damped(47.9, 1e-3, rng)
    r = ring_down(t, y + 1e-2 * A0)  # offset wrong by 1 % of the initial amplitude
    err = np.nanmax(np.abs(r.damping_ratio / 1e-3 - 1))
    # measured 9.7e-5; the positive peaks' decrement alone errs by 1.1e-2 (measured; ~e/A), 100 times more
    assert err < 1e-3, err


# ------------------------------------------------------------------------------------------------
# (b) Linear chirps: the period between crossings is exactly 2π / ω(centre)


def _chirp_errors(spp, seed):
    """Largest errors over 4 chirps: ω at interior cycles, ω at the first and last, amplitude, |ζ|."""
    rng = np.random.default_rng(seed)
    out = np.zeros(4)
    for _ in range(4):
        t, y, centre, omega = chirp(spp, rng)
        r = ring_down(t, y)
        j = _match(r, centre)
        e = np.abs(r.angular_frequency / omega[j] - 1)
        now = [np.max(e[1:-1]), max(e[0], e[-1]), np.max(np.abs(r.amplitude / A0 - 1))]
        out = np.maximum(out, now + [np.nanmax(np.abs(r.damping_ratio))])  # constant amplitude: ζ = 0
    return out


def test_chirp_frequency_at_cycle_centre_converges():
    """Frequency rising 50 % over 16 periods, 16 → 32 samples per period at the start (11 → 21 at the
    end). Interior cycles (centred stencils) converge like (ωΔt)^10, the 10-point polynomial's order;
    a cycle whose crossing lies within 4 samples of a record end uses a one-sided stencil and errs
    10-400 times more. The frequency tolerance at 16 samples per period follows: 2e-7 (interior)."""
    coarse = _chirp_errors(16, 5)
    fine = _chirp_errors(32, 5)
    # measured (seed 5), 16 → 32: interior ω 1.8e-8 → 1.6e-11 (order 10.1); first/last cycle ω 3.3e-7
    # → 6.1e-9; amplitude 6.0e-7 → 8.2e-10; |ζ| 5.8e-8 → 7.7e-11
    assert np.log2(coarse[0] / fine[0]) > 8.0, (coarse, fine)
    assert np.all(coarse < [2e-7, 3e-6, 6e-6, 6e-7]), coarse
    assert np.all(fine < [2e-10, 6e-8, 1e-8, 1e-9]), fine


# ------------------------------------------------------------------------------------------------
# (c) Duffing: amplitude-dependent frequency, harmonics


def test_duffing_backbone_undamped():
    """Per-cycle frequency against the exact Duffing frequency at the measured amplitude (AGM)."""
    t, y, _, _, _ = duffing(47.9, 0.0, np.random.default_rng(6))
    r = ring_down(t, y)
    exact = 2 * np.pi / duffing_period(r.amplitude)
    assert abs(exact[0] / OMEGA - 1) > 0.09  # the frequency is 10 % above ω₀: a real nonlinear shift
    err = np.max(np.abs(r.angular_frequency / exact - 1))
    assert err < 2e-9, err  # measured 1.8e-10 (RK4 phase error, amplitude error × dlnω/dlnA ≈ 0.2)
    assert np.max(np.abs(r.amplitude / A0 - 1)) < 1e-8  # no damping: the amplitude stays 2 nm; 8.3e-10


@pytest.mark.parametrize("spp", [20.37, 47.9])
def test_duffing_damped_against_its_trajectory(spp):
    """ζ = 1e-2: the frequency falls by 5.4 % over the record. Truth: the trajectory's own crossings and
    peaks, combined by ring_down's definitions (cycle = successive upward crossings; δ the mean of the
    decrements of successive positive and of successive negative peaks)."""
    zeta = 1e-2
    t, y, up, (tops, xtops), (bottoms, xbottoms) = duffing(spp, zeta, np.random.default_rng(7))
    r = ring_down(t, y)
    up = up[(up > t[0]) & (up < t[-1])]
    assert len(r) == up.size - 1
    assert np.max(np.abs(r.time - 0.5 * (up[1:] + up[:-1]))) < 3e-5  # ps; measured 3.4e-6 (an edge cycle)
    omega = 2 * np.pi / np.diff(up)
    assert omega[0] / omega[-1] - 1 > 0.05
    f_err = np.max(np.abs(r.angular_frequency / omega - 1))

    def first_in(times, values, a, b):
        return abs(values[(times > a) & (times < b)][0])

    z_err = a_err = 0.0
    for k in range(1, up.size - 2):
        p, p_next = first_in(tops, xtops, up[k], up[k + 1]), first_in(tops, xtops, up[k + 1], up[k + 2])
        n_prev, n = (
            first_in(bottoms, xbottoms, up[k - 1], up[k]),
            first_in(bottoms, xbottoms, up[k], up[k + 1]),
        )
        delta = 0.5 * (np.log(p / p_next) + np.log(n_prev / n))
        z_err = max(z_err, abs(r.damping_ratio[k] / (delta / np.hypot(2 * np.pi, delta)) - 1))
        a_err = max(a_err, abs(r.amplitude[k] / max(p, n) - 1))
    # measured (seed 7): 20.37 samples per period ω 8.2e-7 / ζ 1.2e-5 / amplitude 1.7e-6 (harmonics: the
    # third is at 6.8 samples per period); 47.9: 5.9e-12 / 4.0e-9 / 3.2e-10
    tol = {20.37: (5e-6, 1e-4, 2e-5), 47.9: (5e-11, 4e-8, 3e-9)}[spp]
    assert f_err <= tol[0] and z_err <= tol[1] and a_err <= tol[2], (f_err, z_err, a_err)


# ------------------------------------------------------------------------------------------------
# Alternative methods (analysis/bench_signal.py compares all three)


def test_fit_is_exact_for_damped_sinusoids_and_better_under_noise():
    rng = np.random.default_rng(8)
    t, y, centre, wd, _ = damped(20.37, 1e-3, rng)
    r = ring_down(t, y, method="fit")
    _match(r, centre)
    assert r.method == "fit" and np.all(np.isfinite(r.damping_ratio))  # defined on every cycle
    assert np.max(np.abs(r.angular_frequency / wd - 1)) < 1e-13  # measured 4e-16: the model is exact
    assert np.max(np.abs(r.damping_ratio / 1e-3 - 1)) < 1e-11  # measured 8.6e-14
    # Noise 1e-3 of A0: two periods of samples average it; crossings use one stencil per crossing.
    errors = {m: [] for m in ("crossings", "fit")}
    for _ in range(4):
        t, y, centre, wd, _ = damped(47.9, 1e-2, rng)
        y = y + 1e-3 * A0 * rng.standard_normal(y.size)
        for m in errors:
            errors[m].append(ring_down(t, y, method=m).angular_frequency / wd - 1)
    rms = {m: np.sqrt(np.mean(np.concatenate(e) ** 2)) for m, e in errors.items()}
    # measured rms: crossings 5.3e-4, fit 6.7e-5
    assert rms["crossings"] < 2e-3 and rms["fit"] < rms["crossings"] / 3, rms


def test_fit_is_biased_by_a_chirp():
    """The constant-frequency model does not fit a chirp: this is why it is not the default."""
    rng = np.random.default_rng(9)
    t, y, centre, omega = chirp(47.9, rng)
    fit, crossings = ring_down(t, y, method="fit"), ring_down(t, y)
    j = _match(fit, centre)
    e_fit = np.max(np.abs(fit.angular_frequency / omega[j] - 1))
    e_crossings = np.max(np.abs(crossings.angular_frequency / omega[j] - 1))
    assert e_fit > 1e-3 and e_crossings < 1e-11, (e_fit, e_crossings)  # measured 2.8e-3 and 3.2e-13


def test_hilbert_interior_cycles_only():
    rng = np.random.default_rng(10)
    t, y, centre, wd, _ = damped(47.9, 1e-3, rng, cycles=24)
    r = ring_down(t, y, method="hilbert")
    _match(r, centre)
    ok = np.isfinite(r.angular_frequency)
    assert ok.sum() >= len(r) - 8 and not ok[0] and not ok[-1]  # 3 mean periods trimmed at each end
    # measured 5.4e-4 / 8.4e-2: the FFT analytic signal of a truncated record is wrong near its ends
    assert np.max(np.abs(r.angular_frequency[ok] / wd - 1)) < 3e-3
    assert np.max(np.abs(r.damping_ratio[ok] / 1e-3 - 1)) < 0.3
    with pytest.raises(DynelasticaError, match="uniformly spaced"):
        ring_down(*damped(47.9, 1e-3, rng, jitter=0.3)[:2], method="hilbert")


# ------------------------------------------------------------------------------------------------
# Noise: hysteresis on the crossings


def test_noise_hysteresis_default_avoids_spurious_crossings():
    """Noise 1 % of A0 on a record decaying to 13 % of A0: with threshold = 0 noise near the last
    crossings adds sign changes (spurious short cycles); the default threshold (5 × the estimated
    noise) keeps exactly the true cycles."""
    rng = np.random.default_rng(11)
    spurious = 0
    for _ in range(4):
        t, y, centre, _, _ = damped(99.13, 2.7e-2, rng)
        noise = 1e-2 * A0
        y = y + noise * rng.standard_normal(y.size)
        assert abs(noise_level(y) / noise - 1) < 0.2  # measured within 6 %
        r = ring_down(t, y)
        assert len(r) == centre.size
        # measured: centres within 0.09 ps (1 % of a period) of the true ones
        assert np.max(np.abs(r.time - centre)) < 0.05 * 2 * np.pi / OMEGA
        spurious += len(ring_down(t, y, threshold=0.0)) - len(r)
    assert spurious > 0  # measured 7 spurious cycles over the 4 records


def test_noise_level_of_a_clean_signal_is_small():
    rng = np.random.default_rng(12)
    t, y, *_ = damped(20.37, 1e-3, rng)
    assert noise_level(y) < 1e-4 * A0  # measured 3e-5 · A0, the (2 sin(π/n))⁶ leak of the signal


# ------------------------------------------------------------------------------------------------
# Errors and the result type


def test_errors_name_the_argument():
    rng = np.random.default_rng(13)
    t, y, *_ = damped(30.0, 1e-3, rng, cycles=4)
    cases = [
        ((t, y[:-1]), {}, "time and signal must have the same length"),
        (
            (t, np.where(np.arange(y.size) == 7, np.nan, y)),
            {},
            r"signal must contain only finite values.*signal\[7\]",
        ),
        ((np.where(np.arange(t.size) == 5, np.inf, t), y), {}, r"time must contain only finite"),
        ((np.concatenate([t[:10], t[9:-1]]), y), {}, r"time must be strictly increasing; time\[10\]"),
        ((t[::-1], y), {}, "time must be strictly increasing"),
        ((t[: int(1.9 * 30)], y[: int(1.9 * 30)]), {}, "signal must contain at least two full periods"),
        ((t, y), {"method": "prony"}, "method must be one of 'crossings', 'fit', 'hilbert'; got 'prony'"),
        ((t, y), {"points": 7}, "points must be an even integer from 4 to 16"),
        ((t, y), {"offset": np.nan}, "offset must be a finite number"),
        ((t, y), {"threshold": -1.0}, "threshold must be a finite number ≥ 0"),
        ((t[:, None], y), {}, "time must be a 1-D array"),
    ]
    for args, kwargs, message in cases:
        with pytest.raises(DynelasticaError, match=message):
            ring_down(*args, **kwargs)
    # Two full periods and a bit are enough.
    n = int(2.6 * 30)
    assert len(ring_down(t[:n], y[:n])) >= 1


def test_result_is_frozen_and_read_only():
    rng = np.random.default_rng(14)
    r = ring_down(*damped(30.0, 1e-3, rng)[:2])
    assert isinstance(r, RingDown) and set(METHODS) == {"crossings", "fit", "hilbert"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.method = "fit"
    with pytest.raises(ValueError):
        r.amplitude[0] = 0.0
    assert r.time.shape == r.amplitude.shape == r.angular_frequency.shape == r.damping_ratio.shape


def test_existing_crossing_helpers_unchanged():
    """crossing_times / zero_crossing_frequency (cubic through 4 samples, global mean removed) keep their
    behaviour: used by the dynamics tests and benchmarks."""
    t = np.arange(0.0, 200.0, 0.3)
    y = np.sin(0.7 * t + 0.4)
    crossings = crossing_times(t, y)
    # The global mean removed from a truncated record shifts every crossing alike: the spacing is exact.
    assert np.max(np.abs(np.diff(crossings) - 2 * np.pi / 0.7)) < 1e-5  # measured 1.5e-6 ps
    assert abs(zero_crossing_frequency(t, y) / 0.7 - 1) < 3e-8  # measured 3.2e-9
    with pytest.raises(DynelasticaError, match="fewer than two full periods"):
        zero_crossing_frequency(t[:20], y[:20])
