"""Benchmark: accuracy of ``ring_down``'s three methods on synthetic signals with known answers.

Usage: ``python analysis/bench_signal.py [--trials 6] [--seed 0] [--full]``. Prints three Markdown tables
(pasted into docs/resonance.md §2 and docs/benchmarks.md): noise-free largest relative errors of each
method by signal family and sampling, noisy rms errors, and the default method's errors against samples
per period; ``--full`` adds every case separately. Errors are taken over all cycles where the method
returns a value and over ``trials`` records with random phase and sampling start. Signals (ω₀ = 0.7
rad/ps, amplitude 2 nm; samples per period 20.37, 47.9, 99.13, non-integer so that successive cycles are
sampled at different phases):

- damped sinusoid A e^{-ζω_n t} sin(ω_d t + φ), 12 periods; truth: ω_d, ζ, the analytic peaks;
- linear chirp A sin(ω₀ t + β t²/2 + φ), frequency rising 50 % over 16 periods, no damping; truth:
  ω(t) = ω₀ + β t at each cycle centre (2π / period between crossings equals it exactly), ζ = 0 (the
  table gives |ζ| then), amplitude A;
- Duffing x'' + 2ζω₀x' + ω₀²x + γx³ = 0 (x(0) = 2 nm, γ = 0.035 nm⁻² ps⁻²: the frequency 10 % above ω₀
  at the start), 16 periods, integrated by RK4 at 1 200 steps per period; truth: the crossings and
  peaks of the integrated trajectory (Newton on a partial RK4 step), combined by the same definitions
  as ``ring_down``;
- each with additive Gaussian noise of standard deviation 1e-4 or 1e-3 of the initial amplitude.
"""

from __future__ import annotations

import argparse

import numpy as np

from dynelastica.resonance import RING_DOWN_METHODS as METHODS
from dynelastica.resonance import ring_down

OMEGA = 0.7  # rad/ps
AMPLITUDE = 2.0  # nm
GAMMA = 0.035  # nm^-2 ps^-2


class Truth:
    """Per-cycle known answers: centre, damped angular frequency, damping ratio, amplitude."""

    def __init__(self, centre, omega, zeta, amplitude, *, zeta_absolute=False):
        self.centre, self.omega, self.zeta, self.amplitude = (
            np.asarray(a, dtype=float) for a in (centre, omega, zeta, amplitude)
        )
        self.zeta_absolute = zeta_absolute  # the true ζ is 0: compare |ζ| instead


def _samples(period, spp, duration, start):
    return start + np.arange(0.0, duration, period / spp)


def damped_sinusoid(spp, zeta, rng, *, cycles=12):
    wd = OMEGA * np.sqrt(1 - zeta**2)
    sigma = zeta * OMEGA
    period = 2 * np.pi / wd
    phase = rng.uniform(0, 2 * np.pi)
    t = _samples(period, spp, cycles * period, rng.uniform(0, period))
    y = AMPLITUDE * np.exp(-sigma * t) * np.sin(wd * t + phase)
    k = np.arange(
        np.ceil((wd * t[0] + phase) / (2 * np.pi)), np.floor((wd * t[-1] + phase) / (2 * np.pi)) + 1
    )
    up = (2 * np.pi * k - phase) / wd
    peak_time = up[:-1] + np.arctan2(wd, sigma) / wd
    peak = AMPLITUDE * np.exp(-sigma * peak_time) * wd / OMEGA
    n = up.size - 1
    return t, y, Truth(0.5 * (up[1:] + up[:-1]), np.full(n, wd), np.full(n, zeta), peak)


def chirp(spp, rng, *, cycles=16, rise=0.5):
    period = 2 * np.pi / OMEGA
    # ω(t) = ω₀ + β t over [t0, t0 + duration], rising by ``rise`` overall: cycles·2π = (ω₀ + ω₀(1+rise))/2·duration.
    duration = cycles * period / (1 + rise / 2)
    beta = rise * OMEGA / duration
    t = _samples(period, spp, duration, 0.0)  # spp at the start; falls to spp / (1 + rise) at the end
    t = t + rng.uniform(0, t[1])
    phase = rng.uniform(0, 2 * np.pi)
    y = AMPLITUDE * np.sin(OMEGA * t + 0.5 * beta * t**2 + phase)
    theta = OMEGA * t + 0.5 * beta * t**2 + phase
    k = np.arange(np.ceil(theta[0] / (2 * np.pi)), np.floor(theta[-1] / (2 * np.pi)) + 1)
    up = (-OMEGA + np.sqrt(OMEGA**2 + 2 * beta * (2 * np.pi * k - phase))) / beta
    centre = 0.5 * (up[1:] + up[:-1])
    n = centre.size
    return t, y, Truth(centre, OMEGA + beta * centre, np.zeros(n), np.full(n, AMPLITUDE), zeta_absolute=True)


def _duffing_rhs(x, v, zeta, gamma):
    return v, -2 * zeta * OMEGA * v - OMEGA**2 * x - gamma * x**3


def _rk4(x, v, h, zeta, gamma):
    k1x, k1v = _duffing_rhs(x, v, zeta, gamma)
    k2x, k2v = _duffing_rhs(x + 0.5 * h * k1x, v + 0.5 * h * k1v, zeta, gamma)
    k3x, k3v = _duffing_rhs(x + 0.5 * h * k2x, v + 0.5 * h * k2v, zeta, gamma)
    k4x, k4v = _duffing_rhs(x + h * k3x, v + h * k3v, zeta, gamma)
    return x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x), v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)


def duffing_trajectory(zeta, gamma, duration, *, steps_per_period=1200):
    """Fine RK4 trajectory (times, x, v) from x = AMPLITUDE, v = 0."""
    h = 2 * np.pi / OMEGA / steps_per_period
    n = int(np.ceil(duration / h)) + 1
    x, v = np.empty(n), np.empty(n)
    x[0], v[0] = AMPLITUDE, 0.0
    for i in range(n - 1):
        x[i + 1], v[i + 1] = _rk4(x[i], v[i], h, zeta, gamma)
    return h * np.arange(n), x, v


def duffing_at(fine, t, zeta, gamma):
    """Position and velocity at times t: one partial RK4 step from the preceding fine node."""
    tf, xf, vf = fine
    i = np.clip(np.searchsorted(tf, t, side="right") - 1, 0, tf.size - 2)
    return _rk4(xf[i], vf[i], t - tf[i], zeta, gamma)


def _newton_roots(fine, brackets, component, zeta, gamma):
    """Roots of x (component 0) or v (component 1) inside fine intervals [i, i+1]."""
    tf, xf, vf = fine
    tt = tf[brackets]
    for _ in range(8):
        x, v = duffing_at(fine, tt, zeta, gamma)
        value, slope = (x, v) if component == 0 else (v, _duffing_rhs(x, v, zeta, gamma)[1])
        tt = np.clip(tt - value / slope, tf[brackets], tf[brackets + 1])
    return tt


def duffing_truth(fine, zeta, gamma):
    """Per-cycle truth from the trajectory: crossings, peaks, and ring_down's definitions on them."""
    tf, xf, vf = fine
    up = _newton_roots(fine, np.flatnonzero((xf[:-1] < 0) & (xf[1:] >= 0)), 0, zeta, gamma)
    top = _newton_roots(fine, np.flatnonzero((vf[:-1] > 0) & (vf[1:] <= 0)), 1, zeta, gamma)
    bottom = _newton_roots(fine, np.flatnonzero((vf[:-1] < 0) & (vf[1:] >= 0)), 1, zeta, gamma)
    xtop, xbottom = duffing_at(fine, top, zeta, gamma)[0], duffing_at(fine, bottom, zeta, gamma)[0]
    return up, (top, xtop), (bottom, xbottom)


def duffing(spp, zeta, rng, *, cycles=16, gamma=GAMMA, fine_cache={}):  # noqa: B006 (deliberate cache)
    key = (zeta, gamma, cycles)
    if key not in fine_cache:
        fine = duffing_trajectory(zeta, gamma, (cycles + 1) * 2 * np.pi / OMEGA)
        fine_cache[key] = (fine, duffing_truth(fine, zeta, gamma))
    fine, (up, (top, xtop), (bottom, xbottom)) = fine_cache[key]
    period0 = 2 * np.pi / OMEGA
    start = rng.uniform(0, period0)
    t = _samples(period0, spp, cycles * period0, start)
    y = duffing_at(fine, t, zeta, gamma)[0]
    up = up[(up > t[0]) & (up < t[-1])]
    centre = 0.5 * (up[1:] + up[:-1])
    omega = 2 * np.pi / np.diff(up)
    # Peaks of each sign bracketed by the crossings inside the record, as ring_down pairs them.
    amplitude = np.empty(centre.size)
    zeta_cycle = np.full(centre.size, np.nan)

    def peak_in(times, values, a, b):
        inside = (times > a) & (times < b)
        return abs(values[inside][0]) if inside.any() else np.nan

    for k in range(centre.size):
        p_k = peak_in(top, xtop, up[k], up[k + 1])
        n_k = peak_in(bottom, xbottom, up[k], up[k + 1])
        amplitude[k] = max(p_k, n_k)
        if 0 < k < centre.size - 1:
            p_next = peak_in(top, xtop, up[k + 1], up[k + 2])
            n_prev = peak_in(bottom, xbottom, up[k - 1], up[k])
            delta = 0.5 * (np.log(p_k / p_next) + np.log(n_prev / n_k))
            zeta_cycle[k] = delta / np.sqrt(4 * np.pi**2 + delta**2)
    return t, y, Truth(centre, omega, zeta_cycle, amplitude, zeta_absolute=zeta == 0)


def errors(result, truth):
    """Relative errors (frequency, damping ratio — absolute where the truth is 0 —, amplitude) on the
    cycles matched by centre time."""
    period = 2 * np.pi / np.median(truth.omega)
    j = np.clip(np.searchsorted(truth.centre, result.time), 1, truth.centre.size - 1)
    j = np.where(np.abs(truth.centre[j - 1] - result.time) < np.abs(truth.centre[j] - result.time), j - 1, j)
    if (
        np.any(np.abs(truth.centre[j] - result.time) > 0.25 * period)
        or result.time.size < truth.centre.size - 2
    ):
        raise AssertionError("ring_down's cycles do not match the true crossings")
    scale = 1.0 if truth.zeta_absolute else np.abs(truth.zeta[j])
    return (
        np.abs(result.angular_frequency / truth.omega[j] - 1),
        np.abs(result.damping_ratio - truth.zeta[j]) / scale,
        np.abs(result.amplitude / truth.amplitude[j] - 1),
    )


def measure(make, methods, trials, noise, rng):
    """{method: (ω errors, ζ errors, amplitude errors)} over ``trials`` records, all cycles where the
    method returns a value."""
    collected = {m: [[], [], []] for m in methods}
    for _ in range(trials):
        t, y, truth = make(rng)
        y = y + noise * AMPLITUDE * rng.standard_normal(y.size)
        for m in methods:
            for bucket, e in zip(collected[m], errors(ring_down(t, y, method=m), truth), strict=True):
                bucket.append(e[np.isfinite(e)])
    return {m: tuple(np.concatenate(b) for b in buckets) for m, buckets in collected.items()}


SPPS = (20.37, 47.9, 99.13)
NOISES = (0.0, 1e-4, 1e-3)


def cases():
    """(family, ζ, samples per period, generator); ζ None for the chirp (no damping)."""
    for zeta in (1e-4, 1e-3, 1e-2, 5e-2):
        for spp in SPPS:
            yield (
                "damped sinusoid",
                zeta,
                spp,
                lambda rng, spp=spp, zeta=zeta: damped_sinusoid(spp, zeta, rng),
            )
    for spp in SPPS:
        yield "chirp +50 %", None, spp, lambda rng, spp=spp: chirp(spp, rng)
    for zeta in (0.0, 1e-3, 1e-2):
        for spp in SPPS:
            yield "Duffing", zeta, spp, lambda rng, spp=spp, zeta=zeta: duffing(spp, zeta, rng)


def _pool(results, keys, method, index):
    return np.concatenate([results[k][method][index] for k in keys])


def _row(label, results, keys, zeta_keys, reduce):
    cells = []
    for m in METHODS:
        z = _pool(results, zeta_keys, m, 1) if zeta_keys else np.array([np.nan])
        cells.append(f"{reduce(_pool(results, keys, m, 0)):.1e} | {reduce(z):.1e}")
    amp = reduce(_pool(results, keys, "crossings", 2))
    return f"| {label} | " + " | ".join(cells) + f" | {amp:.1e} |"


def _header(first):
    print(f"| {first} | " + " | ".join(f"{m}: ω | {m}: ζ" for m in METHODS) + " | amplitude |")
    print("|---|" + "---|---|" * len(METHODS) + "---|")


def summary(results):
    """Two short tables: noise-free largest errors by family and sampling; noisy rms errors."""
    largest = np.max

    def rms(e):
        return np.sqrt(np.mean(e**2))

    print("\nNo noise: largest relative error over cycles, trials and ζ (chirp: |ζ|, the true ζ being 0;")
    print("Duffing ζ column: ζ = 1e-3 and 1e-2). Amplitude: shared by the three methods.\n")
    _header("signal, samples per period")
    for family in ("damped sinusoid", "chirp +50 %", "Duffing"):
        for spp in SPPS:
            keys = [k for k in results if k[0] == family and k[2] == spp and k[3] == 0.0]
            zeta_keys = [k for k in keys if k[1] != 0.0]
            label = f"{family} ζ 1e-4…5e-2" if family == "damped sinusoid" else family
            label = f"{label}, {spp:g}" if family != "Duffing" else f"Duffing ζ 0…1e-2, {spp:g}"
            print(_row(label, results, keys, zeta_keys, largest))
    print("\nAdditive white noise (standard deviation a fraction of the initial amplitude): rms relative")
    print("error over cycles, trials and the three samplings (chirp: rms |ζ|).\n")
    _header("signal, noise")
    for noise in NOISES[1:]:
        for family, zeta in (
            ("damped sinusoid", 1e-4),
            ("damped sinusoid", 1e-2),
            ("chirp +50 %", None),
            ("Duffing", 1e-2),
        ):
            keys = [k for k in results if k[0] == family and k[1] == zeta and k[3] == noise]
            label = f"{family}{f' ζ = {zeta:g}' if zeta else ''}, noise {noise:g}"
            print(_row(label, results, keys, keys, rms))


def full(results):
    for noise in NOISES:
        reduce = np.max if noise == 0 else (lambda e: np.sqrt(np.mean(e**2)))
        print(f"\nNoise {noise:g}: {'largest' if noise == 0 else 'rms'} relative error (ζ = 0, chirp: |ζ|)\n")
        _header("signal, ζ, samples per period")
        for key in (k for k in results if k[3] == noise):
            family, zeta, spp, _ = key
            label = f"{family}, {'–' if zeta is None else f'{zeta:g}'}, {spp:g}"
            print(_row(label, results, [key], [key], reduce))


def convergence(trials, rng):
    """Default method: largest ω and ζ errors against samples per period (damped sinusoid ζ = 1e-3; chirp:
    samples per period at the start, 1.5 times fewer at the end; interior cycles and all cycles)."""
    print("\nDefault method (crossings, points = 10): largest relative error against samples per period\n")
    print("| samples/period | damped ζ = 1e-3: ω | ζ | chirp: ω interior cycles | ω all cycles | amplitude |")
    print("|---|---|---|---|---|---|")
    for spp in (12.37, 16.37, 20.37, 24.37, 32.37, 48.37):
        f = z = ci = ca = amp = 0.0
        for _ in range(trials):
            t, y, truth = damped_sinusoid(spp, 1e-3, rng)
            e = errors(ring_down(t, y), truth)
            f, z = max(f, e[0].max()), max(z, np.nanmax(e[1]))
            t, y, truth = chirp(spp, rng)
            e = errors(ring_down(t, y), truth)
            ci, ca, amp = max(ci, e[0][1:-1].max()), max(ca, e[0].max()), max(amp, e[2].max())
        print(f"| {spp:g} | {f:.1e} | {z:.1e} | {ci:.1e} | {ca:.1e} | {amp:.1e} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=6)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--full", action="store_true", help="also print every case separately")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    results = {}
    for noise in NOISES:
        for family, zeta, spp, make in cases():
            results[(family, zeta, spp, noise)] = measure(make, METHODS, args.trials, noise, rng)
    summary(results)
    convergence(args.trials, rng)
    if args.full:
        full(results)


if __name__ == "__main__":
    main()
