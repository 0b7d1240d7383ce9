"""Tip-loaded cantilever (TipLoad): Mattiasson's table, convergence order, hysteresis, controls, speed.

Every force or deflection path below has 201 points, so each (bending law, control) pair compiles
once (the energetic and frictional laws share a compilation: their switching moments are data).
"""

import jax

jax.config.update("jax_enable_x64", True)

import functools  # noqa: E402
import math  # noqa: E402

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from dynelastica._errors import DynelasticaError  # noqa: E402
from dynelastica._material import material  # noqa: E402
from dynelastica._static import _tip_load_ode as tip_load_ode  # noqa: E402
from dynelastica._static import tip_load  # noqa: E402
from dynelastica._static.path import LoadPath  # noqa: E402
from dynelastica._static.tip_load import TipLoad  # noqa: E402
from dynelastica._tube import Tube  # noqa: E402

TUBE = Tube.from_preset("20-walled")
LENGTH = 100.0
SCALE = float(TUBE.bending_stiffness) / LENGTH**2  # nN per unit α = PL²/B
PROBLEM = TipLoad(LENGTH)
# Mattiasson 1981 (docs/model.md §5): α → (tip deflection/L, tip shortening/L), 5 decimals.
MATTIASSON = {
    1.0: (0.30172, 0.05643),
    2.0: (0.49346, 0.16064),
    5.0: (0.71379, 0.38763),
    10.0: (0.81061, 0.55500),
}


def _mattiasson_alphas():
    alpha = np.linspace(0.0, 10.0, 201)
    for a in MATTIASSON:  # exactly, not 20·0.05
        alpha[int(round(a * 20))] = a
    return alpha


PATHS = {
    "mattiasson": _mattiasson_alphas(),
    "ramp": np.linspace(0.0, 3.0, 201),  # the 200-step timing path, α up to 3
    "cycle": np.asarray(LoadPath.piecewise_linear("force", [0.0, 2.5, 0.0], 100).values),
}


@functools.cache
def _solve(law: str, path: str):
    return PROBLEM.solve(material(TUBE, law), LoadPath("force", PATHS[path] * SCALE))


def _scipy_mattiasson(alpha: float) -> tuple[float, float]:
    """Independent shooting for the harmonic law: θ' = m, m' = −α cos θ (s/L, ML/B), DOP853."""

    def end(m0):
        def rhs(s, y):
            return [y[1], -alpha * math.cos(y[0]), math.cos(y[0]), math.sin(y[0])]

        sol = solve_ivp(rhs, (0.0, 1.0), [0.0, m0, 0.0, 0.0], method="DOP853", rtol=1e-13, atol=1e-14)
        return sol.y[:, -1]

    m0 = brentq(lambda m: end(m)[1], 1e-9, alpha, xtol=1e-15, rtol=1e-15)
    y = end(m0)
    return y[3], 1.0 - y[2]


# --- resolution runs (the convergence test and the high-resolution Mattiasson check) -----------
# A phase-transforming law with switching moments +inf never ripples: it is exactly the harmonic
# law, and it shares the compilation of the energetic one (thresholds are data). The number of
# steps is data too (TipLoad passes it as an array), so every resolution below reuses the one
# compilation of the energetic force path.
def _law(case: str):
    bending = material(TUBE, "energetic").bending
    threshold = jnp.inf if case == "harmonic" else bending.maxwell_moment
    threshold = jnp.asarray(threshold, dtype=float)  # strongly typed: same compile key
    return tip_load_ode._Law(bending, threshold, threshold)


_RES_PATHS = {"harmonic": "mattiasson", "energetic": "ramp"}


@functools.cache
def _resolution(case: str, steps: int):
    out = tip_load._solve_path_jit(
        _law(case),
        jnp.asarray(LENGTH, dtype=float),
        jnp.asarray(math.pi / 2, dtype=float),
        jnp.asarray(PATHS[_RES_PATHS[case]], dtype=float),
        None,
        jnp.asarray(steps, dtype=float),
    )
    assert bool(np.all(out["converged"]))
    return {k: np.asarray(v) for k, v in out.items()}


def test_mattiasson_table_and_independent_references():
    sol = _solve("harmonic", "mattiasson")
    assert bool(np.all(sol.extras["converged"]))
    fine = _resolution("harmonic", 128)
    for a, (y_ref, u_ref) in MATTIASSON.items():
        k = int(round(a * 20))
        y, u = float(sol.deflection[k]) / LENGTH, float(sol.extras["tip_shortening"][k]) / LENGTH
        # the table is rounded to 5 decimals; measured |error| ≤ 4.4e-6
        assert abs(y - y_ref) <= 1e-5 and abs(u - u_ref) <= 1e-5
        y_sp, u_sp = _scipy_mattiasson(a)
        y_fine, u_fine = fine["tip"][k, 3], 1.0 - fine["tip"][k, 2]
        # high resolution (128 steps) vs scipy: measured ≤ 1e-12
        assert abs(y_fine - y_sp) <= 1e-8 and abs(u_fine - u_sp) <= 1e-8
        # default resolution (16 steps) vs scipy: measured ≤ 2.6e-8 (at α = 10)
        assert abs(y - y_sp) <= 1e-7 and abs(u - u_sp) <= 1e-7
    assert float(sol.rippled_length.max()) == 0.0


# Fitted orders measured with steps 4…24 against 128 (Tsit5 is 5th order; the coarse end is a
# little pre-asymptotic, which lifts the slope above 5).
MEASURED = {"harmonic": 5.66, "energetic": 5.44}


@pytest.mark.parametrize("case", ["harmonic", "energetic"])
def test_convergence_order(case):
    """Error vs h = 1/steps against a 128-step reference: the fitted order is Tsit5's (5).

    Harmonic: tip position along Mattiasson's loads (α ≤ 10). Energetic: tip position plus the
    phase-boundary position along α ≤ 3, where up to ~55 % of the tube ripples.
    """
    ref = _resolution(case, 128)
    steps = (4, 6, 8, 12, 16, 24)
    errors = []
    for n in steps:
        out = _resolution(case, n)
        error = np.max(np.abs(out["tip"][:, 2:4] - ref["tip"][:, 2:4]))
        if case == "energetic":
            error += np.max(np.abs(out["sigma"] - ref["sigma"]))
        errors.append(error)
    order = np.polyfit(np.log(1.0 / np.asarray(steps)), np.log(errors), 1)[0]
    assert order >= MEASURED[case] - 0.5, (order, errors)  # i.e. ≥ 4.9 / 5.2
    if case == "energetic":
        assert ref["sigma"][-1] > 0.4  # the rippled case really ripples


@pytest.mark.parametrize("law", ["harmonic", "energetic", "frictional"])
def test_force_and_deflection_control_agree(law):
    """Prescribing the deflections of a force-controlled run gives back its forces (and rippled
    lengths) along the whole path, including the frictional cycle's hysteresis. The harmonic law
    runs as the phase-transforming law with infinite thresholds (`_law`), identical in value and
    sharing the compiled deflection-controlled solver; Mattiasson's loads go up to α = 10."""
    if law == "harmonic":
        mat, path = _law("harmonic"), "mattiasson"
        forced = PROBLEM.solve(mat, LoadPath("force", PATHS[path] * SCALE))
        np.testing.assert_allclose(
            forced.deflection, _solve("harmonic", path).deflection, rtol=1e-13, atol=1e-13 * LENGTH
        )
    else:
        mat, path = material(TUBE, law), "cycle" if law == "frictional" else "ramp"
        forced = _solve(law, path)
    y = np.asarray(forced.deflection)
    sol = PROBLEM.solve(mat, LoadPath("deflection", y))
    assert bool(np.all(sol.extras["converged"]))
    np.testing.assert_allclose(sol.force, forced.force, rtol=1e-8, atol=1e-12 * SCALE)
    np.testing.assert_allclose(sol.deflection, y, rtol=1e-12, atol=1e-12 * LENGTH)
    np.testing.assert_allclose(sol.rippled_length, forced.rippled_length, atol=1e-8 * LENGTH)


def test_frictional_hysteresis_and_energetic_retrace():
    fr, en = _solve("frictional", "cycle"), _solve("energetic", "cycle")
    for sol in (fr, en):
        assert bool(np.all(sol.extras["converged"]))
    up = np.asarray(fr.rippled_length)[:101]
    down = np.asarray(fr.rippled_length)[100:][::-1]  # same forces as `up`
    assert np.all(down >= up - 1e-9) and np.max(down - up) > 5.0
    assert abs(up[0]) < 1e-12 and abs(down[0]) < 1e-12  # back to smooth at zero load (round-off)
    # nucleation is delayed to M(0) = M_M, and the boundary sits where M = M_M (advancing)
    e_up = np.asarray(en.rippled_length)[:101]
    assert np.all(up <= e_up + 1e-9)
    # the energetic law retraces itself
    e = np.asarray(en.rippled_length)
    np.testing.assert_allclose(e[100:][::-1], e[:101], atol=1e-9)
    np.testing.assert_allclose(
        np.asarray(en.deflection)[100:][::-1], np.asarray(en.deflection)[:101], atol=1e-9
    )
    # rippling softens: more deflection than harmonic at equal force
    h = _solve("harmonic", "ramp")
    assert float(_solve("energetic", "ramp").deflection[-1]) > float(h.deflection[-1])


def test_boundary_moment_is_the_threshold():
    """At an advancing energetic boundary M(s_b) = M_0: check with the shape and M(0)."""
    mat = material(TUBE, "energetic")
    sol = _solve("energetic", "ramp")
    k = 200
    shapes = PROBLEM.shapes(mat, None, sol, jnp.asarray([k]))
    x, y, rippled = np.asarray(shapes.x[0]), np.asarray(shapes.y[0]), np.asarray(shapes.rippled[0])
    P = float(sol.force[k])
    # M(s) = P (x_tip − x(s)) for a perpendicular dead load; M(0) is the clamp moment
    assert P * x[-1] == pytest.approx(float(sol.extras["clamp_moment"][k]), rel=1e-6)
    assert y[-1] == pytest.approx(float(sol.deflection[k]), rel=1e-6)
    assert rippled[0] and not rippled[-1]
    s_b = float(sol.extras["boundary_arclength"][k])
    s = np.linspace(0.0, LENGTH, x.size)
    x_b = np.interp(s_b, s, x)
    assert P * (x[-1] - x_b) == pytest.approx(float(mat.advance_moment), rel=1e-3)


def test_gradient_matches_finite_differences():
    """Reverse mode through the whole path (implicit-function JVP, transposed) against central
    differences, w.r.t. B and C̄, along the rippling ramp (the primal shares its compilation)."""

    def deflection(params):
        B, cbar = params
        tube = Tube(TUBE.walls, TUBE.diameter, B, cbar, TUBE.exponent)
        path = LoadPath("force", PATHS["ramp"] * SCALE)
        sol = PROBLEM.solve(material(tube, "energetic"), path)
        return sol.deflection[-1] + sol.rippled_length[-1]

    p0 = jnp.asarray([float(TUBE.bending_stiffness), float(TUBE.cbar)])
    grad = np.asarray(jax.grad(deflection)(p0))
    for i in range(2):
        h = 1e-5 * float(p0[i])
        fd = (deflection(p0.at[i].add(h)) - deflection(p0.at[i].add(-h))) / (2 * h)
        # measured agreement ~1e-8 relative (the finite difference's own error)
        assert grad[i] == pytest.approx(float(fd), rel=1e-5)


def test_unrolled_tsit5_is_diffrax_tsit5():
    """The solver's stage-unrolled Tsit5 gives diffrax.Tsit5's numbers to round-off."""
    import diffrax

    mat = material(TUBE, "energetic")
    problem = tip_load_ode._problem(mat, jnp.asarray(LENGTH), jnp.asarray(math.pi / 2), None)
    start = tip_load_ode._start(jnp.asarray([0.6, 0.5, 1.1, 0.16]))

    def run(solver):
        sol = diffrax.diffeqsolve(
            tip_load_ode._TERM,
            solver,
            0.0,
            1.0,
            1.0 / 8,
            start,
            args=(0.5, 2.0, problem.angle, mat.bending, problem.length),
            stepsize_controller=diffrax.ConstantStepSize(),
            saveat=diffrax.SaveAt(t1=True),
            adjoint=diffrax.ForwardMode(),
            max_steps=8,
        )
        return np.asarray(sol.ys[-1])

    np.testing.assert_allclose(run(tip_load_ode._SOLVER), run(diffrax.Tsit5()), rtol=1e-13, atol=1e-13)


def test_negative_loads_mirror_positive_ones():
    mat = material(TUBE, "frictional")
    a = PATHS["cycle"]
    mirrored = PROBLEM.solve(mat, LoadPath("force", -a * SCALE))
    plain = _solve("frictional", "cycle")
    np.testing.assert_allclose(mirrored.deflection, -np.asarray(plain.deflection), atol=1e-12)
    np.testing.assert_allclose(mirrored.rippled_length, plain.rippled_length, atol=1e-12)


def test_bad_input_names_the_field():
    with pytest.raises(DynelasticaError, match="length"):
        TipLoad(-1.0)
    with pytest.raises(DynelasticaError, match="load_angle"):
        TipLoad(LENGTH, load_angle=180.0)
    with pytest.raises(DynelasticaError, match="load_angle"):
        TipLoad(LENGTH, load_angle=0.0)
    with pytest.raises(DynelasticaError, match="steps"):
        TipLoad(LENGTH, steps=0)
    with pytest.raises(DynelasticaError, match="path.*force or deflection"):
        PROBLEM.solve(material(TUBE, "harmonic"), LoadPath("moment", [1.0]))
