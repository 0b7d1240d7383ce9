"""Frequencies and damping from sampled time series (docs/dynamics.md §6, docs/resonance.md §2).

``crossing_times`` / ``zero_crossing_frequency``: zero crossings located by the root of the cubic through
the four samples around each sign change (error ~ (ω Δt)⁴ relative), averaged over whole periods.

``ring_down``: per-cycle amplitude, damped angular frequency and damping ratio of a decaying (possibly
nonlinear) oscillation, three ways (``method=``):

- ``"crossings"`` (default): cycles between successive upward crossings of the offset, located as the
  root of the interpolating polynomial through ``points`` samples; ω = 2π / period; the damping ratio
  from the logarithmic decrement between successive peaks of the same sign (peaks located as the
  extremum of the same kind of local polynomial).
- ``"fit"``: least-squares fit of a damped sinusoid e^{-σ τ}(a cos ωτ + b sin ωτ) over the two periods
  centred on each cycle (Gauss–Newton, started from the crossing estimates); ζ = σ / √(σ² + ω²).
- ``"hilbert"``: analytic signal by FFT (uniform sampling only); per cycle, the least-squares slopes of
  its unwrapped phase (ω) and of the log of its modulus (−σ); cycles near the record ends are NaN.

All three share the cycles (``time``) and the peak amplitudes; they differ in ω and ζ. docs/resonance.md
§2 gives the formulas and the measured accuracy of each (analysis/bench_signal.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._errors import DynelasticaError

METHODS = ("crossings", "fit", "hilbert")


def crossing_times(time, signal) -> np.ndarray:
    """Times (ps) where ``signal`` changes sign upward, by local cubic interpolation."""
    t, y = np.asarray(time, dtype=float), np.asarray(signal, dtype=float)
    y = y - np.mean(y)
    idx = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    idx = idx[(idx >= 1) & (idx + 2 < y.size)]
    roots = []
    for i in idx:
        tt, yy = t[i - 1 : i + 3], y[i - 1 : i + 3]
        scale = tt[2] - tt[1]
        coeffs = np.polyfit((tt - tt[1]) / scale, yy, 3)
        candidates = [r.real for r in np.roots(coeffs) if abs(r.imag) < 1e-9 and -1e-9 <= r.real <= 1 + 1e-9]
        root = min(candidates, key=lambda r: abs(r - 0.5)) if candidates else -yy[1] / (yy[2] - yy[1])
        roots.append(tt[1] + root * scale)
    return np.asarray(roots)


def zero_crossing_frequency(time, signal) -> float:
    """Mean angular frequency (rad/ps) over the whole periods between the first and last upward
    crossing. Raises if fewer than two periods are present."""
    crossings = crossing_times(time, signal)
    if crossings.size < 3:
        raise DynelasticaError("the signal has fewer than two full periods: cannot measure a frequency")
    return 2 * np.pi * (crossings.size - 1) / (crossings[-1] - crossings[0])


# ----------------------------------------------------------------------------------------------------
# Ring-down


@dataclass(frozen=True, eq=False)
class RingDown:
    """Per-cycle ring-down measurements (one entry per cycle between successive upward crossings).

    - ``time`` (ps): the cycle's centre, midway between its two upward crossings of the offset.
    - ``amplitude`` (nm): the largest |signal − offset| over the cycle (for a decaying signal, the first
      of its two peaks, a quarter period before the centre), at the extremum of the local polynomial.
    - ``angular_frequency`` (rad/ps): the *damped* angular frequency ω_d (for a linear oscillator
      ω_d = ω_n √(1 − ζ²); ``natural_angular_frequency`` gives ω_n).
    - ``damping_ratio``: ζ = δ / √(4π² + δ²) from the logarithmic decrement δ per period (NaN where
      undefined: a peak missing at the record ends, or cycles trimmed by ``"hilbert"``).
    - ``method``: the extraction method that produced ``angular_frequency`` and ``damping_ratio``.

    Arrays are read-only.
    """

    time: np.ndarray
    amplitude: np.ndarray
    angular_frequency: np.ndarray
    damping_ratio: np.ndarray
    method: str

    def __post_init__(self):
        for name in ("time", "amplitude", "angular_frequency", "damping_ratio"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def natural_angular_frequency(self) -> np.ndarray:
        """ω_n = ω_d / √(1 − ζ²) (rad/ps): the undamped frequency of the equivalent linear oscillator."""
        return self.angular_frequency / np.sqrt(1.0 - self.damping_ratio**2)

    def __len__(self) -> int:
        return int(self.time.size)


def ring_down(
    time,
    signal,
    *,
    method: str = "crossings",
    offset: float = 0.0,
    threshold: float | None = None,
    points: int = 10,
    hilbert_trim: float = 3.0,
) -> RingDown:
    """Per-cycle amplitude, damped angular frequency and damping ratio of a ring-down record.

    ``time`` (ps, strictly increasing) and ``signal`` (nm, finite, same length) are 1-D samples, e.g.
    the transverse tip displacement of a freely decaying tube. ``offset`` (nm) is the position the signal
    oscillates about: 0 by default, since the tip of a straight tube rings down about the straight
    configuration. It is not estimated from the data: the mean of a decaying record is biased towards
    its first cycles and is not the centre of oscillation; pass the known equilibrium (e.g. a static
    deflection) instead. ``threshold`` (nm, ≥ 0): hysteresis against noise, a crossing counts only once
    the signal has gone from below −threshold to above +threshold (0: every sign change); by default
    (None) 5 × ``noise_level`` (from the sixth differences of the samples): on a clean record sampled at
    20 samples per period, ~1.5e-4 of its typical amplitude (8e-3 at 10 samples per period).
    ``points`` (4 to 16, even): samples in the local interpolating polynomial of crossings and peaks.
    ``hilbert_trim``: for ``method="hilbert"``, cycles within this many mean periods of either record end
    are NaN (the FFT analytic signal is wrong near the ends). See ``RingDown`` for the outputs.

    Accuracy (docs/resonance.md §2): from 20 samples per period, ω to ~1e-8 and ζ to ~2e-6 relative on
    damped sinusoids with the default method, far better with denser sampling; the first and last cycles
    (a crossing within ``points``/2 samples of a record end: one-sided stencil) are the least accurate.
    """
    t, y, threshold = _ring_down_inputs(time, signal, method, offset, threshold, points, hilbert_trim)
    up, down = _crossing_brackets(y, threshold), _crossing_brackets(-y, threshold)
    if up.size < 3:
        raise DynelasticaError(
            f"signal must contain at least two full periods (three upward crossings of offset = {float(offset)!r}"
            f" nm, with hysteresis threshold = {threshold:.3g} nm); found {up.size} upward crossing(s)"
        )
    t_up = _polynomial_roots(t, y, up, points)
    amplitude, decrement = _cycle_peaks(t, y, up, down, points)
    centre, period = 0.5 * (t_up[1:] + t_up[:-1]), np.diff(t_up)
    omega, zeta = _frequency_and_damping(method, t, y, t_up, centre, period, decrement, hilbert_trim)
    return RingDown(
        time=centre, amplitude=amplitude, angular_frequency=omega, damping_ratio=zeta, method=method
    )


def _cycle_peaks(t, y, up, down, points):
    """Per cycle between successive upward crossings: (amplitude, logarithmic decrement δ)."""
    # Half cycles: a positive peak after each upward crossing that is followed by a downward one, a
    # negative peak before each upward crossing that is preceded by a downward one. With hysteresis
    # (or exact sign changes) up and down crossings alternate.
    after = np.searchsorted(down, up, side="right")  # first downward bracket after each upward one
    has_next, has_prev = after < down.size, after > 0
    positive, negative = np.full(up.size, np.nan), np.full(up.size, np.nan)
    positive[has_next] = _peaks(t, y, up[has_next] + 1, down[after[has_next]], points)
    negative[has_prev] = -_peaks(t, -y, down[after[has_prev] - 1] + 1, up[has_prev], points)
    amplitude = np.fmax(positive[:-1], -negative[1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        decrement = 0.5 * (np.log(positive[:-1] / positive[1:]) + np.log(negative[:-1] / negative[1:]))
    return amplitude, decrement


def _frequency_and_damping(method, t, y, t_up, centre, period, decrement, hilbert_trim):
    """Per cycle (ω_d, ζ) by ``method`` (module docstring)."""
    if method == "crossings":
        return 2 * np.pi / period, decrement / np.sqrt(4 * np.pi**2 + decrement**2)
    if method == "fit":
        sigma0 = np.nan_to_num(decrement / period, nan=0.0)
        omega, sigma = _fit_damped_sinusoids(t, y, centre, period, sigma0)
    else:
        omega, sigma = _hilbert(t, y, t_up, float(hilbert_trim))
    return omega, sigma / np.hypot(sigma, omega)


def noise_level(signal) -> float:
    """Robust estimate of the standard deviation of white noise on ``signal`` (same units): the median
    absolute sixth difference, scaled for Gaussian noise (1.4826 / √924). A smooth signal sampled at
    n samples per period adds ≈ 0.035 (2 sin(π/n))⁶ of its amplitude (3e-5 at n = 20)."""
    y = np.asarray(signal, dtype=float)
    if y.size < 8:
        return 0.0
    return float(1.4826 * np.median(np.abs(np.diff(y, 6))) / np.sqrt(924.0))


# ----------------------------------------------------------------------------------------------------
# Validation


def _check_finite_scalar(name, value, *, minimum):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DynelasticaError(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(v) or (minimum is not None and v < minimum):
        allowed = "a finite number" + (f" ≥ {minimum}" if minimum is not None else "")
        raise DynelasticaError(f"{name} must be {allowed}; got {value!r}")


def _ring_down_inputs(time, signal, method, offset, threshold, points, hilbert_trim):
    """ring_down's arguments, checked: (time, signal − offset, hysteresis threshold)."""
    if method not in METHODS:
        raise DynelasticaError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
    if not (isinstance(points, int | np.integer) and 4 <= points <= 16 and points % 2 == 0):
        raise DynelasticaError(f"points must be an even integer from 4 to 16; got {points!r}")
    _check_finite_scalar("offset", offset, minimum=None)
    if threshold is not None:
        _check_finite_scalar("threshold", threshold, minimum=0.0)
    _check_finite_scalar("hilbert_trim", hilbert_trim, minimum=0.0)
    t, y = np.asarray(time, dtype=float), np.asarray(signal, dtype=float)
    for name, a in (("time", t), ("signal", y)):
        if a.ndim != 1:
            raise DynelasticaError(f"{name} must be a 1-D array of samples; got shape {a.shape}")
    if t.size != y.size:
        raise DynelasticaError(
            f"time and signal must have the same length (one time per sample); got {t.size} and {y.size}"
        )
    if t.size < points:
        raise DynelasticaError(f"time and signal must hold at least points = {points} samples; got {t.size}")
    for name, a in (("time", t), ("signal", y)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise DynelasticaError(
                f"{name} must contain only finite values; {bad.size} are not (first: {name}[{bad[0]}] = {a[bad[0]]!r})"
            )
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = bad[0]
        raise DynelasticaError(
            f"time must be strictly increasing; time[{i + 1}] = {t[i + 1]!r} follows time[{i}] = {t[i]!r}"
        )
    y = y - float(offset)
    return t, y, noise_level(y) * 5.0 if threshold is None else float(threshold)


# ----------------------------------------------------------------------------------------------------
# Local polynomials: crossings and peaks


def _crossing_brackets(y, threshold):
    """Indices i with y[i] < 0 ≤ y[i+1], one per upward crossing with hysteresis ``threshold``: the last
    sign change between a sample below −threshold and the next sample above +threshold."""
    state = np.where(y > threshold, 1, np.where(y < -threshold, -1, 0))
    marked = np.flatnonzero(state)
    s = state[marked]
    rising = np.flatnonzero((s[:-1] < 0) & (s[1:] > 0))
    high = marked[rising + 1]
    changes = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0))
    return changes[np.searchsorted(changes, high, side="left") - 1]


def _stencils(t, y, left, points):
    """Local coordinates and interpolating-polynomial coefficients (lowest degree first) on the
    ``points`` samples centred on the brackets [left, left + 1]. Coordinates: u = (t − t_c) / h, with
    t_c and h the centre and half-width of the stencil."""
    start = np.clip(left - (points // 2 - 1), 0, t.size - points)
    index = start[:, None] + np.arange(points)
    tt = t[index]
    centre = 0.5 * (tt[:, 0] + tt[:, -1])
    half = 0.5 * (tt[:, -1] - tt[:, 0])
    u = (tt - centre[:, None]) / half[:, None]
    vander = u[:, :, None] ** np.arange(points)
    coeffs = np.linalg.solve(vander, y[index][:, :, None])[:, :, 0]
    return centre, half, coeffs


def _horner(coeffs, u):
    """p(u) and p'(u) for each row of coefficients (lowest degree first); u has one or more columns."""
    p = np.zeros_like(u) + coeffs[:, -1:]
    dp = np.zeros_like(u)
    for c in coeffs[:, -2::-1].T:
        dp = dp * u + p
        p = p * u + c[:, None]
    return p, dp


def _polynomial_roots(t, y, left, points):
    """Times of the upward crossings in the brackets [left, left + 1] (safeguarded Newton)."""
    centre, half, coeffs = _stencils(t, y, left, points)
    lo = ((t[left] - centre) / half)[:, None]
    hi = ((t[left + 1] - centre) / half)[:, None]
    ylo, yhi = y[left][:, None], y[left + 1][:, None]
    u = lo - ylo * (hi - lo) / (yhi - ylo)  # linear interpolation
    for _ in range(60):
        p, dp = _horner(coeffs, u)
        lo, hi = np.where(p < 0, u, lo), np.where(p < 0, hi, u)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = u - p / dp
        inside = (step > lo) & (step < hi)
        new = np.where(inside, step, 0.5 * (lo + hi))
        if np.all(np.abs(new - u) <= 1e-15 * (1 + np.abs(u))):
            u = new
            break
        u = new
    return centre + half * u[:, 0]


def _peaks(t, y, first, last, points):
    """Largest value of the local interpolating polynomial around the largest sample of
    y[first[k] : last[k] + 1], for each half cycle k."""
    best = np.array(
        [
            a + int(np.argmax(y[a : b + 1])) if b >= a else min(a, y.size - 1)
            for a, b in zip(first, last, strict=True)
        ],
        dtype=int,
    )
    nxt = np.minimum(best + 1, y.size - 1)
    prv = np.maximum(best - 1, 0)
    # Bracket towards the larger neighbour, so that the stencil is centred on the peak.
    left = np.clip(np.where(y[nxt] >= y[prv], best, best - 1), 0, y.size - 2)
    centre, half, coeffs = _stencils(t, y, left, points)
    slope = coeffs[:, 1:] * np.arange(1, points)
    # The largest value on a grid over the two sample intervals around the best sample, polished by
    # Newton on p' = 0 within one grid step.
    lo, hi = (t[prv] - centre) / half, (t[nxt] - centre) / half
    grid = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, 65)
    p, _ = _horner(coeffs, grid)
    u = grid[np.arange(best.size), np.argmax(p, axis=1)][:, None]
    width = ((hi - lo) / 64)[:, None]
    ulo, uhi = u - width, u + width
    for _ in range(30):
        dp, ddp = _horner(slope, u)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = u - dp / ddp
        new = np.clip(np.where(np.isfinite(step), step, u), ulo, uhi)
        done = np.all(np.abs(new - u) <= 1e-15 * (1 + np.abs(u)))
        u = new
        if done:
            break
    return _horner(coeffs, u)[0][:, 0]


# ----------------------------------------------------------------------------------------------------
# Alternative estimators of ω and σ per cycle


def _fit_damped_sinusoids(t, y, centre, period, sigma0, *, iterations=30):
    """Per cycle: Gauss–Newton least-squares fit of e^{-σ τ}(a cos ωτ + b sin ωτ), τ = t − centre, to
    the samples within one period either side of the centre. Returns (ω, σ)."""
    omega = np.full(centre.size, np.nan)
    sigma = np.full(centre.size, np.nan)
    for k, (c, p) in enumerate(zip(centre, period, strict=True)):
        lo, hi = np.searchsorted(t, [c - p, c + p])
        s = (t[lo:hi] - c) / p  # time in units of the crossing period: ω' ≈ 2π
        yy = y[lo:hi]
        w, g = 2 * np.pi, sigma0[k] * p
        env = np.exp(-g * s)
        basis = np.stack([env * np.cos(w * s), env * np.sin(w * s)], axis=1)
        a, b = np.linalg.lstsq(basis, yy, rcond=None)[0]
        for _ in range(iterations):
            env = np.exp(-g * s)
            cos, sin = np.cos(w * s), np.sin(w * s)
            model = env * (a * cos + b * sin)
            jac = np.stack([env * cos, env * sin, env * s * (b * cos - a * sin), -s * model], axis=1)
            step = np.linalg.lstsq(jac, yy - model, rcond=None)[0]
            a, b, w, g = a + step[0], b + step[1], w + step[2], g + step[3]
            if abs(step[2]) <= 1e-14 * w and abs(step[3]) <= 1e-14 * w:
                break
        omega[k], sigma[k] = w / p, g / p
    return omega, sigma


def _analytic_signal(y):
    """y + i H[y] by FFT (the record is treated as one period of a periodic signal)."""
    n = y.size
    gain = np.zeros(n)
    gain[0] = 1.0
    gain[1 : (n + 1) // 2] = 2.0
    if n % 2 == 0:
        gain[n // 2] = 1.0
    return np.fft.ifft(np.fft.fft(y) * gain)


def _hilbert(t, y, t_up, trim):
    """Per cycle [t_up[k], t_up[k+1]]: least-squares slopes of the unwrapped phase (ω) and of −log of
    the modulus (σ) of the analytic signal. Cycles within ``trim`` mean periods of the ends are NaN."""
    steps = np.diff(t)
    if np.max(np.abs(steps - steps.mean())) > 1e-6 * steps.mean():
        raise DynelasticaError(
            "method='hilbert' needs uniformly spaced time samples (spacing equal to 1e-6 relative); "
            "resample, or use method='crossings' or 'fit'"
        )
    z = _analytic_signal(y)
    phase = np.unwrap(np.angle(z))
    log_modulus = np.log(np.abs(z))
    margin = trim * (t_up[-1] - t_up[0]) / (t_up.size - 1)
    omega = np.full(t_up.size - 1, np.nan)
    sigma = np.full(t_up.size - 1, np.nan)
    for k in range(t_up.size - 1):
        if t_up[k] < t[0] + margin or t_up[k + 1] > t[-1] - margin:
            continue
        lo, hi = np.searchsorted(t, [t_up[k], t_up[k + 1]])
        tt = t[lo:hi] - 0.5 * (t_up[k] + t_up[k + 1])
        omega[k] = np.polyfit(tt, phase[lo:hi], 1)[0]
        sigma[k] = -np.polyfit(tt, log_modulus[lo:hi], 1)[0]
    return omega, sigma
