"""Uniform moment with a nucleation site at one end: plateau (energetic), loop (frictional)."""

import numpy as np
import pytest
from helpers import ReferenceLaw

import dynelastica as d
from dynelastica._scene.run_static import solve_static as _solve

TUBE = d.Tube.from_preset("20-walled")
REF = ReferenceLaw("20-walled")
PROBLEM = d.UniformMoment(100.0)


def curvature_cycle(law, peak=0.008, points=80):
    path = d.LoadPath.piecewise_linear("curvature", [0.0, peak, 0.0], points)
    return np.asarray(path.values), _solve(PROBLEM, d.material(TUBE, law), path)


def test_energetic_maxwell_plateau_and_retrace():
    kappa, sol = curvature_cycle("energetic")
    moment, phi = np.asarray(sol.extras["moment"]), np.asarray(sol.extras["rippled_fraction"])
    k1, k2 = REF.M_0 / REF.B, REF.kappa_H(REF.M_0)
    plateau = (kappa > k1 * 1.001) & (kappa < k2 * 0.999)
    assert plateau.sum() > 10
    np.testing.assert_allclose(moment[plateau], REF.M_0, rtol=1e-12)
    np.testing.assert_allclose(phi[plateau], (kappa[plateau] - k1) / (k2 - k1), rtol=1e-10)
    smooth, rippled = kappa < k1, kappa > k2
    np.testing.assert_allclose(moment[smooth], REF.B * kappa[smooth], rtol=1e-12)
    np.testing.assert_allclose(moment[rippled], REF.a * REF.C * kappa[rippled] ** (REF.a - 1), rtol=1e-10)
    np.testing.assert_allclose(moment[:81], moment[80:][::-1], rtol=1e-12)  # no hysteresis
    assert bool(np.all(sol.extras["converged"]))


def test_frictional_loop_between_MM_and_Mm():
    kappa, sol = curvature_cycle("frictional")
    moment = np.asarray(sol.extras["moment"])
    up_plateau = (kappa[:81] > REF.kd * 1.001) & (kappa[:81] < REF.kappa_H(REF.M_M) * 0.999)
    np.testing.assert_allclose(moment[:81][up_plateau], REF.M_M, rtol=1e-12)
    down_k, down_m = kappa[80:], moment[80:]
    down_plateau = (down_k < REF.kd * 0.999) & (down_k > REF.M_m / REF.B * 1.001)
    assert down_plateau.sum() > 3
    np.testing.assert_allclose(down_m[down_plateau], REF.M_m, rtol=1e-12)
    # loop area = dissipated energy per unit length = (f_M − f_m) (docs/model.md §4)
    area = np.trapezoid(moment, kappa)  # ∮ M dκ̄, clockwise loop
    assert area == pytest.approx(
        REF.f(REF.M_M) - REF.f(REF.M_m), rel=3e-3
    )  # trapezoid on 80 points: measured 9e-4
    assert sol.rippled_length[-1] == 0


def test_partial_unloading_from_the_plateau_keeps_the_fraction():
    kd = REF.kd
    path = d.LoadPath("curvature", np.array([0.5 * kd, 1.3 * kd, 1.2 * kd, 1.1 * kd]))
    sol = _solve(PROBLEM, d.material(TUBE, "frictional"), path)
    phi = np.asarray(sol.extras["rippled_fraction"])
    assert phi[1] > 0 and phi[2] == phi[1] == phi[3]
    m = np.asarray(sol.extras["moment"])
    assert REF.M_m < m[3] < m[2] < m[1] == pytest.approx(REF.M_M, rel=1e-12)
    mixed = phi[2] * REF.kappa_H(m[2]) + (1 - phi[2]) * REF.kappa_L(m[2])
    assert mixed == pytest.approx(1.2 * kd, rel=1e-12)


def test_moment_control_jumps():
    path = d.LoadPath.piecewise_linear("moment", [0.0, 3000.0, 0.0], 30)
    for law, (retreat, advance) in (("frictional", (REF.M_m, REF.M_M)), ("energetic", (REF.M_0, REF.M_0))):
        sol = _solve(PROBLEM, d.material(TUBE, law), path)
        m, phi = np.asarray(path.values), np.asarray(sol.extras["rippled_fraction"])
        up = np.arange(len(m)) <= 30
        np.testing.assert_array_equal(phi[up], (m[up] > advance).astype(float))
        np.testing.assert_array_equal(phi[~up], (m[~up] >= retreat).astype(float))


def test_harmonic_tip_deflection_is_the_circular_arc():
    path = d.LoadPath("moment", np.array([1e3, 2e4, -5e4]))
    sol = _solve(PROBLEM, d.material(TUBE, "harmonic"), path)
    k = np.asarray(path.values) / REF.B
    np.testing.assert_allclose(sol.deflection, (1 - np.cos(k * 100.0)) / k, rtol=1e-12)


def test_bad_control():
    with pytest.raises(d.DynelasticaError, match="moment or curvature"):
        PROBLEM.solve(d.material(TUBE, "energetic"), d.LoadPath("force", [1.0]))
