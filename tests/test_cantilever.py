"""Cantilever and three-point bending: closed form (eq. (14)) against an independent integration of
the Monge equation (eq. (13)), phase history, and controls."""

import numpy as np
import pytest
from helpers import ReferenceLaw
from scipy.integrate import solve_ivp

import dynelastica as d
from dynelastica._scene.run_static import solve_static as _solve

TUBE = d.Tube.from_preset("20-walled")
ELL = 112.0


def reference_deflection(law: str, force: float, boundary: float) -> float:
    """y(ℓ) from y'' = κ(M(x)) (1 + y'²)^{3/2}, y(0) = y'(0) = 0 (eq. (13)), rippled on [0, boundary].

    Integrated piecewise (split at the phase boundary, where κ jumps) with tight tolerances.
    """
    ref = ReferenceLaw("20-walled")

    def rhs(rippled):
        def f(x, u):
            moment = (ELL - x) * force
            kappa = ref.kappa_H(moment) if rippled else ref.kappa_L(moment)
            return [u[1], kappa * (1 + u[1] ** 2) ** 1.5]

        return f

    u = [0.0, 0.0]
    if boundary > 0:
        u = solve_ivp(rhs(True), (0, boundary), u, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
    return solve_ivp(rhs(False), (boundary, ELL), u, rtol=1e-12, atol=1e-14, method="DOP853").y[0, -1]


def _rippled_arc(force: float, end: float | None = None, arc: float | None = None) -> float:
    """Integrate (sin θ, arc length) of the tube rippled from the clamp under |F| = ``force``
    (y'' form (14): sin θ' = κ_H(M), s' = 1/cos θ): the arc length up to abscissa ``end``, or the
    abscissa where the arc length reaches ``arc``."""
    ref = ReferenceLaw("20-walled")

    def rhs(x, u):
        return [ref.kappa_H((ELL - x) * force), 1 / np.sqrt(1 - u[0] ** 2)]

    if end is not None:
        return solve_ivp(rhs, (0, end), [0.0, 0.0], rtol=1e-12, atol=1e-14).y[1, -1]
    reached = lambda x, u: u[1] - arc  # noqa: E731
    reached.terminal = True
    sol = solve_ivp(rhs, (0, ELL), [0.0, 0.0], rtol=1e-12, atol=1e-14, events=reached)
    return float(sol.t_events[0][0]) if sol.t_events[0].size else ELL


def reference_boundary(law: str, forces: np.ndarray) -> np.ndarray:
    """Boundary abscissa s of the rippled region [0, s] along a force history, from the per-point
    hysteron (docs/model.md §4): a boundary at rest stays on its material point, the one with the
    same rippled arc length from the clamp (as the tube unbends, at a larger abscissa)."""
    retreat, advance = ReferenceLaw("20-walled").thresholds(law)
    s, arc, out, prev = 0.0, 0.0, [], 0.0
    for force in forces:
        if force * prev < 0:
            s = arc = 0.0
        f = abs(force)
        if f > 0:
            s = _rippled_arc(f, arc=arc) if arc > 0 else 0.0
            s = max(s, ELL - advance / f)  # points with |M| > M_advance ripple
            s = min(s, ELL - retreat / f)  # points with |M| < M_retreat revert
        else:
            s = 0.0
        s = min(max(s, 0.0), ELL)
        arc = _rippled_arc(f, end=s) if s > 0 else 0.0
        out.append(s)
        prev = force
    return np.array(out)


def cycle(law, points=40, peak=40.0, control="force", problem=None):
    path = d.LoadPath.piecewise_linear(control, [0.0, peak, 0.0], points)
    problem = problem or d.Cantilever(ELL, 150.0)
    return path, _solve(problem, d.material(TUBE, law), path)


@pytest.mark.parametrize("law", ["harmonic", "energetic", "frictional"])
def test_closed_form_matches_monge_integration(law):
    path, sol = cycle(law, points=8)
    forces = np.asarray(path.values)
    boundary = reference_boundary(law, forces)
    np.testing.assert_allclose(sol.extras["boundary_abscissa"], boundary, rtol=1e-12, atol=1e-10)
    for k in (2, 6, 8, 10, 14):
        expected = reference_deflection(law, forces[k], boundary[k])
        # solve_ivp at rtol 1e-12 is the limiting accuracy of this comparison
        assert float(sol.deflection[k]) == pytest.approx(expected, rel=1e-9)


def test_rippled_length_is_arc_length_of_the_rippled_region():
    path, sol = cycle("energetic", points=4)
    k = 4  # the peak, 40 nN
    s = float(sol.extras["boundary_abscissa"][k])
    ref = ReferenceLaw("20-walled")

    def rhs(x, u):  # u = (sin θ, arc length)
        sine = u[0]
        return [ref.kappa_H((ELL - x) * 40.0), 1 / np.sqrt(1 - sine**2)]

    arc = solve_ivp(rhs, (0, s), [0.0, 0.0], rtol=1e-12, atol=1e-14).y[1, -1]
    assert float(sol.rippled_length[k]) == pytest.approx(arc, rel=1e-10)
    assert arc > s  # the tube is inclined: more tube than abscissa


def test_frictional_loop_closes_and_shows_hysteresis():
    path, sol = cycle("frictional", points=40)
    n = 40
    up, down = np.asarray(sol.rippled_length[: n + 1]), np.asarray(sol.rippled_length[n:][::-1])
    assert sol.rippled_length[-1] == 0 and sol.deflection[-1] == 0  # closes
    assert np.all(down >= up - 1e-12) and np.max(down - up) > 10.0  # hysteresis, nm
    y_up, y_down = np.asarray(sol.deflection[: n + 1]), np.asarray(sol.deflection[n:][::-1])
    assert np.max(y_down - y_up) > 1.0
    # loading boundary at M_M, unloading boundary at M_m (analytic)
    ref = ReferenceLaw("20-walled")
    assert float(sol.extras["boundary_abscissa"][n]) == pytest.approx(ELL - ref.M_M / 40.0, rel=1e-13)
    assert float(sol.extras["boundary_abscissa"][n + 20]) == pytest.approx(ELL - ref.M_m / 20.0, rel=1e-13)
    # just after the peak the boundary rests on its material point: the same rippled tube, at a
    # larger abscissa as the tube unbends (holding the abscissa lost 0.24 nm of it here)
    assert float(sol.rippled_length[n + 1]) == pytest.approx(float(sol.rippled_length[n]), abs=1e-9)
    assert float(sol.extras["boundary_abscissa"][n + 1]) > float(sol.extras["boundary_abscissa"][n]) + 0.1


@pytest.mark.parametrize("law", ["energetic", "harmonic"])
def test_energetic_and_harmonic_loops_retrace(law):
    _, sol = cycle(law, points=40)
    for name in ("deflection", "rippled_length"):
        a = np.asarray(getattr(sol, name))
        np.testing.assert_allclose(a[:41], a[40:][::-1], rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("law", ["harmonic", "frictional"])
def test_deflection_control_reproduces_force_control(law):
    path, sol = cycle(law, points=20)
    dpath = d.LoadPath("deflection", sol.deflection)
    dsol = _solve(d.Cantilever(ELL, 150.0), d.material(TUBE, law), dpath)
    assert bool(np.all(dsol.extras["converged"]))
    np.testing.assert_allclose(dsol.force, sol.force, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(dsol.rippled_length, sol.rippled_length, rtol=1e-9, atol=1e-9)


def test_negative_loads_are_mirrored():
    path = d.LoadPath("force", np.array([0.0, -30.0, -40.0]))
    neg = _solve(d.Cantilever(ELL), d.material(TUBE, "energetic"), path)
    pos = _solve(d.Cantilever(ELL), d.material(TUBE, "energetic"), d.LoadPath("force", -path.values))
    np.testing.assert_allclose(neg.deflection, -pos.deflection, rtol=1e-14)
    np.testing.assert_allclose(neg.rippled_length, pos.rippled_length, rtol=1e-14)


def test_three_point_is_the_mirrored_cantilever():
    path = d.LoadPath.piecewise_linear("force", [0.0, 80.0, 0.0], 10)
    three = _solve(d.ThreePoint(ELL, 280.0), d.material(TUBE, "frictional"), path)
    half = _solve(d.Cantilever(ELL), d.material(TUBE, "frictional"), d.LoadPath("force", path.values / 2))
    np.testing.assert_allclose(three.force, path.values, rtol=1e-14)
    np.testing.assert_allclose(three.deflection, half.deflection, rtol=1e-14)
    np.testing.assert_allclose(three.rippled_length, 2 * half.rippled_length, rtol=1e-14)


def test_force_beyond_the_monge_range_is_nan_not_garbage():
    # sin θ(ℓ) = Fℓ²/(2B) for the harmonic law: F = 2B/ℓ² makes the slope vertical
    f_vertical = 2 * 1.4e6 / ELL**2
    path = d.LoadPath("force", np.array([0.5 * f_vertical, 1.2 * f_vertical]))
    sol = _solve(d.Cantilever(ELL), d.material(TUBE, "harmonic"), path)
    assert np.isfinite(float(sol.deflection[0])) and np.isnan(float(sol.deflection[1]))


def test_invalid_geometry():
    with pytest.raises(d.DynelasticaError, match="load_at"):
        d.Cantilever(-1.0)
    with pytest.raises(d.DynelasticaError, match="length"):
        d.ThreePoint(140.0, 200.0)
    with pytest.raises(d.DynelasticaError, match="force or deflection"):
        d.Cantilever(ELL).solve(d.material(TUBE, "energetic"), d.LoadPath("moment", [1.0]))
