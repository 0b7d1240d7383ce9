"""Driven frequency sweeps: the chirp, the per-cycle amplitude, linear resonance, energetic softening.

One mesh and one solver for every sweep (20-walled cantilever, L = 200 nm, 4 elements, Verlet at its
sweep default, ζ = 1e-2) so the whole file compiles the integration once per law. Sweep rates are
ε = |dω/dt| / (ζω_1)². Tolerances are set from the values measured on this case (in the comments);
analysis/bench_sweep.py gives the full tables (docs/benchmarks.md, "Driven sweeps").
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dynelastica as d
from dynelastica._beam.beam import Beam
from dynelastica._dynamics.initial import transverse_modes
from dynelastica._dynamics.simulate import _integrate, initial_state
from dynelastica._dynamics.system import MechanicalSystem
from dynelastica._loads.loads import DistributedForce
from dynelastica._loads.time_functions import Chirp, Constant
from dynelastica._resonance.sweep import driven_sweep
from dynelastica._resonance.sweep_record import Sweep, cycle_amplitudes, peak

TUBE = d.Tube.from_preset("20-walled")
LENGTH, ELEMENTS, ZETA = 200.0, 4, 1e-2
FORCE = 1e-4  # nN/nm: harmonic peak ≈ 0.7 nm (0.35 % of L), geometric nonlinearity ~1e-5
SPAN = (0.97, 1.03)  # of ω_1: ± 3 half-bandwidths


def _system(law):
    bending = (
        d.HarmonicBending.from_tube(TUBE) if law == "harmonic" else d.PhaseTransformingBending.from_tube(TUBE)
    )
    beam = Beam.from_tube(TUBE, bending, LENGTH, ELEMENTS, relaxed=law != "harmonic")
    omega = float(transverse_modes(beam, count=1)[0][0])
    system = MechanicalSystem(beam, (), 2 * ZETA * omega)
    return system, initial_state(system), omega


def _sweep(system, y0, omega, force, span, epsilon, **kw) -> Sweep:
    return driven_sweep(
        system,
        y0,
        force_amplitude=force,
        frequency_range=(span[0] * omega, span[1] * omega),
        sweep_rate=epsilon * (ZETA * omega) ** 2,
        progress=False,
        **kw,
    )


def _compiled() -> int:
    return _integrate._cached._cache_size()  # jax's count of compiled variants of the integration


@pytest.fixture(scope="module")
def harmonic():
    system, y0, omega = _system("harmonic")
    before = _compiled()
    fast = _sweep(system, y0, omega, FORCE, SPAN, 2.0)
    after_first = _compiled()
    slow = _sweep(system, y0, omega, 1.1 * FORCE, SPAN, 1.0)
    return dict(
        system=system,
        y0=y0,
        omega=omega,
        fast=fast,
        slow=slow,
        compiles=(after_first - before, _compiled() - after_first),
    )


# --- the chirp -----------------------------------------------------------------------------------------
def test_chirp_phase_frequency_and_inverse():
    up, down = Chirp(2.0, 1.0, 3.0, 10.0, offset=0.5), Chirp(1.0, 3.0, 1.0, 10.0)
    t = jnp.array([-2.0, 0.0, 2.5, 10.0, 14.0])
    for chirp, expected in ((up, [1.0, 1.0, 1.5, 3.0, 3.0]), (down, [3.0, 3.0, 2.5, 1.0, 1.0])):
        assert np.allclose(chirp.angular_frequency(t), expected, rtol=0, atol=1e-14)
        dphi = jax.vmap(jax.grad(chirp.drive_phase))(t)  # ω = dφ/dt, held outside [0, duration]
        assert np.allclose(dphi, chirp.angular_frequency(t), rtol=0, atol=1e-12)
        phi = np.linspace(0.0, float(chirp.drive_phase(10.0)), 7)
        assert np.allclose(chirp.drive_phase(chirp.time_at_phase(phi)), phi, rtol=0, atol=1e-12)
    assert float(up.drive_phase(10.0)) == pytest.approx(10.0 + 0.5 * 0.2 * 100.0, abs=1e-12)  # ω_s D + ½ α D²
    assert float(up(0.0)) == pytest.approx(0.5, abs=1e-15)  # offset + amplitude · sin 0
    assert float(up(14.0)) == pytest.approx(0.5 + 2.0 * np.sin(20.0 + 3.0 * 4.0), abs=1e-12)


@pytest.mark.parametrize(
    "args, name",
    [
        ((np.nan, 1.0, 2.0, 1.0), "amplitude"),
        ((1.0, 0.0, 2.0, 1.0), "start_frequency"),
        ((1.0, 1.0, -2.0, 1.0), "end_frequency"),
        ((1.0, 1.0, 2.0, 0.0), "duration"),
        ((1.0, 1.0, 2.0, np.inf), "duration"),
    ],
)
def test_chirp_validation_names_the_argument(args, name):
    with pytest.raises(d.DynelasticaError, match=name):
        Chirp(*args)


# --- per-cycle amplitude and peak helpers --------------------------------------------------------------
def test_cycle_amplitudes_and_peak_on_a_known_envelope():
    # A(φ) = 1 + 0.1 cos((φ − 30)/8) peaks at φ = 30 rad; 24 samples per cycle, arbitrary phase offset
    phi = np.linspace(0.0, 2 * np.pi * 10, 241)
    envelope = 1 + 0.1 * np.cos((phi - 30.0) / 8)
    freq, amp = cycle_amplitudes(phi, envelope * np.sin(phi - 0.4), lambda p: p)
    assert freq.size == 10
    # each cycle's |y| maximum lies on the envelope, located where it occurs (here: ω ≡ φ)
    assert np.allclose(amp, 1 + 0.1 * np.cos((freq - 30.0) / 8), rtol=0, atol=2e-4)  # measured 6.2e-5
    empty = np.empty(0)
    sweep = Sweep(
        drive_frequency=empty,
        amplitude_up=empty,
        amplitude_down=empty,
        cycle_frequency_up=freq,
        cycle_amplitude_up=amp,
        cycle_frequency_down=freq,
        cycle_amplitude_down=amp,
        time_up=empty,
        tip_up=empty,
        time_down=empty,
        tip_down=empty,
        force_amplitude=1.0,
        frequency_range=(1.0, 2.0),
        sweep_rate=1.0,
        duration=1.0,
        solver="verlet",
        dt=1.0,
        steps_up=0,
        steps_down=0,
        wall_time=0.0,
        start="steady",
    )
    (f_up, a_up), (f_down, a_down) = peak(sweep)
    # the parabola through the three cycles nearest the top: half-cycle spacing ~3 rad, curvature scale 8 rad
    assert f_up == pytest.approx(30.0, abs=0.15) and a_up == pytest.approx(
        1.1, abs=1e-3
    )  # measured 0.03, 2e-4
    assert (f_down, a_down) == (f_up, a_up)


# --- validation ------------------------------------------------------------------------------------------
def test_driven_sweep_validation():
    system, y0, omega = _system("harmonic")
    kw = dict(force_amplitude=1e-4, frequency_range=(0.9 * omega, 1.1 * omega))
    with pytest.raises(d.DynelasticaError, match="exactly one of drive sweep_rate"):
        driven_sweep(system, y0, **kw)
    with pytest.raises(d.DynelasticaError, match="exactly one of drive sweep_rate"):
        driven_sweep(system, y0, **kw, sweep_rate=1e-9, duration=1e4)
    with pytest.raises(d.DynelasticaError, match="sweep_rate"):
        driven_sweep(system, y0, **kw, sweep_rate=-1e-9)
    with pytest.raises(d.DynelasticaError, match="frequency_range"):
        driven_sweep(system, y0, force_amplitude=1e-4, frequency_range=(omega, omega), duration=1e4)
    with pytest.raises(d.DynelasticaError, match="frequency_range"):
        driven_sweep(system, y0, force_amplitude=1e-4, frequency_range=(-omega, omega), duration=1e4)
    with pytest.raises(d.DynelasticaError, match="start"):
        driven_sweep(system, y0, **kw, duration=1e4, start="settle")
    moving = initial_state(system, v0=np.ones(system.beam.dofs))
    with pytest.raises(d.DynelasticaError, match="start='steady' needs y0 at rest"):
        driven_sweep(system, moving, **kw, duration=1e4)
    driven = MechanicalSystem(
        system.beam, (DistributedForce((0, 1), Chirp(1e-4, omega, 2 * omega, 1e4)),), system.damping
    )
    with pytest.raises(d.DynelasticaError, match="already carries"):
        driven_sweep(driven, y0, **kw, duration=1e4)


# --- harmonic law: linear resonance ------------------------------------------------------------------------
def test_harmonic_peaks_bracket_the_damped_resonance_and_close_as_the_rate_falls(harmonic):
    wd = harmonic["omega"] * np.sqrt(1 - 2 * ZETA**2)
    errors = {}
    for key in ("fast", "slow"):
        sweep = harmonic[key]
        assert sweep.status == "complete"
        (f_up, _), (f_down, _) = peak(sweep)
        errors[key] = (f_up / wd - 1, f_down / wd - 1)
        # the sweep lags: the up peak above ω_d, the down peak below, nearly symmetric, so their mean
        # is ω_d: measured mean −8.0e-5 (ε = 2) and −5.2e-5 (ε = 1), against ζ² = 1e-4
        assert errors[key][0] > 0 > errors[key][1]
        assert abs(0.5 * (f_up + f_down) / wd - 1) < 1.5e-4
    # measured up/down errors: ε = 2: +2.05e-2 / −2.06e-2; ε = 1: +1.27e-2 / −1.28e-2 (ratio 0.62)
    assert max(abs(e) for e in errors["fast"]) < 2.2e-2
    assert max(abs(e) for e in errors["slow"]) < 1.4e-2
    assert max(abs(e) for e in errors["slow"]) < 0.7 * min(abs(e) for e in errors["fast"])


def test_harmonic_peak_amplitude_against_static_deflection_times_q(harmonic):
    system = harmonic["system"]
    static = FORCE * LENGTH**4 / (8 * float(system.beam.bending.branch_moment(1.0)))  # δ_st, nm
    q = 1 / (2 * ZETA)
    # The exact linear steady-state peak of this beam is 1.0134 δ_st·Q (mode 1 alone overshoots the static
    # tip deflection by 1.3 %); a finite sweep rate does not let the response ring up fully: measured
    # A/(δ_st Q) = 0.8281 / 0.8324 (up / down, ε = 2) and 0.9118 / 0.9159 (ε = 1, force 1.1 F).
    ratios = {}
    for key, force in (("fast", FORCE), ("slow", 1.1 * FORCE)):
        (_, a_up), (_, a_down) = peak(harmonic[key])
        ratios[key] = (a_up / (static * q * force / FORCE), a_down / (static * q * force / FORCE))
    assert ratios["fast"] == pytest.approx((0.828, 0.832), abs=5e-3)
    assert ratios["slow"] == pytest.approx((0.912, 0.916), abs=5e-3)
    assert all(r < 1.0134 for r in ratios["slow"])


def test_sweep_starts_in_the_linear_steady_state_and_grid_interpolates(harmonic):
    system, omega, sweep = harmonic["system"], harmonic["omega"], harmonic["slow"]
    beam = system.beam
    k = np.asarray(jax.jit(jax.hessian(beam.elastic_energy))(beam.rest()))
    m = np.asarray(beam.mass_matrix())
    f = np.asarray(DistributedForce((0, 1), Constant(1.0)).generalised_force(beam, 0.0, beam.rest()))
    tip = int(np.flatnonzero(np.asarray(beam.free) == 4 * ELEMENTS + 1)[0])
    gamma = float(system.damping)

    def linear(w, force):  # steady-state tip amplitude of the linearised beam, nm
        return abs(np.linalg.solve(k - w**2 * m + 1j * w * gamma * m, force * f)[tip])

    # No start transient: the first cycle carries the steady-state amplitude at the start frequency
    # (measured 2.3e-7 up, 3.9e-5 down: the drive frequency moves within the cycle); later cycles lag the
    # quasi-steady curve (the sweep-rate effect).
    assert sweep.cycle_amplitude_up[0] / linear(SPAN[0] * omega, 1.1 * FORCE) - 1 == pytest.approx(
        0, abs=1e-4
    )
    assert sweep.cycle_amplitude_down[0] / linear(SPAN[1] * omega, 1.1 * FORCE) - 1 == pytest.approx(
        0, abs=1e-4
    )
    # From rest (start="given") the drive rings the beam up and beats with its free vibration: on a short
    # sweep the first cycle is 81 % below the steady state (measured).
    given = _sweep(system, harmonic["y0"], omega, FORCE, (0.97, 0.985), 1.0, start="given")
    assert given.cycle_amplitude_up[0] / linear(0.97 * omega, FORCE) < 0.5
    grid = sweep.drive_frequency
    assert np.all(np.diff(grid) > 0) and grid.size == 401
    assert np.allclose(
        sweep.amplitude_up, np.interp(grid, sweep.cycle_frequency_up, sweep.cycle_amplitude_up)
    )
    assert sweep.duration == pytest.approx(0.06 * omega / (ZETA * omega) ** 2)
    assert sweep.steps_up == sweep.steps_down > 0 and sweep.steps == 2 * sweep.steps_up


def test_second_sweep_with_other_numbers_does_not_recompile(harmonic):
    first, second = harmonic["compiles"]
    assert first <= 1  # 0 if another test of this session compiled the same structure already
    assert second == 0  # other force, rate and duration: the same compiled integration


# --- energetic law: softening and hysteresis ------------------------------------------------------------------
def test_energetic_sweep_softens_and_jumps():
    """Drive F = 6e-3 nN/nm: a linear resonant peak of ~43 nm, past the 19 nm mode-1 tip amplitude that
    puts M_0 = 2278 aJ at the root. ε = 4 (a fast sweep: a linear beam lags ±3.2 % at this rate)."""
    system, y0, omega = _system("energetic")
    sweep = _sweep(system, y0, omega, 6e-3, (0.70, 1.04), 4.0)
    assert sweep.status == "complete"
    (f_up, a_up), (f_down, a_down) = peak(sweep)
    # measured: up 1.0128 ω_1, 25.3 nm; down 0.7591 ω_1, 48.6 nm (the down sweep rides the softening
    # branch far below ω_1, then drops); a harmonic beam at this rate: 1.0318 / 0.9677. Where the down
    # sweep drops is sensitive: Verlet at 0.4 and 0.2 of its limit and ImplicitMidpoint at 100/200/400
    # steps per period gave 0.7568 … 0.7652 (up: 1.0128 … 1.0131), hence the band.
    assert 0.74 < f_down / omega < 0.79
    assert f_up / omega == pytest.approx(1.0128, abs=0.003)
    assert a_down > 2 * 19.0 and a_up > 19.0
    assert (f_up - f_down) / omega > 0.2  # hysteresis: measured 0.254 against 0.064 for the linear lag
    # bistability: at the down peak the up sweep is on the small branch, 2.04 nm against 48.6 (ratio 23.9
    # measured; a harmonic beam at this rate: 2.9, the lag of its two peaks)
    assert a_down / np.interp(f_down, sweep.cycle_frequency_up, sweep.cycle_amplitude_up) > 10
    # up and down differ over a band: the largest gap on the common grid (measured 46.5 nm)
    assert np.max(np.abs(sweep.amplitude_down - sweep.amplitude_up)) > 30.0
