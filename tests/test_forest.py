"""Forest indentation (docs/model.md §5) cross-checked against the shooting tip-load solver.

`Forest` solves each touching tube with the first-integral elastica (`_elastica.py`); here every
tube is solved again, independently, by the shooting solver of `tip_load.py` (two-segment Tsit5
+ Newton) under the same sliding-tip constraint, and one tube is checked through the public
`TipLoad` API. The lattice bookkeeping is checked against a brute-force count.
"""

import jax

jax.config.update("jax_enable_x64", True)

import math  # noqa: E402

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from dynelastica._errors import DynelasticaError  # noqa: E402
from dynelastica._material import material  # noqa: E402
from dynelastica._static import tip_load  # noqa: E402
from dynelastica._static.forest import Forest  # noqa: E402
from dynelastica._static.path import LoadPath  # noqa: E402
from dynelastica._static.tip_load import TipLoad  # noqa: E402
from dynelastica._tube import Tube  # noqa: E402

TUBE = Tube.from_preset("40-walled")
LENGTH = 500.0
HALF_ANGLE = math.radians(30.0)
PATH = LoadPath.piecewise_linear("deflection", [0.0, 350.0], 35)  # the paper's 70 % of L


@pytest.fixture(scope="module")
def energetic():
    problem = Forest(max_penetration=350.0)
    mat = material(TUBE, "energetic")
    return problem, mat, problem.solve(mat, PATH)


def _shooting_forces(mat, rho):
    """N_i (nN) of every tube along PATH by the shooting solver: a dead tip load at 90° + h from
    the tube axis, tip displacement along the load (−sin h, cos h)·(x − L, y) = gap (nm)."""
    gaps = jnp.asarray(PATH.values)[:, None] * math.sin(HALF_ANGLE) - jnp.asarray(rho)[None, :] * math.cos(
        HALF_ANGLE)
    loads = jnp.maximum(gaps, 0.0) / LENGTH
    direction = (jnp.asarray(-math.sin(HALF_ANGLE)), jnp.asarray(math.cos(HALF_ANGLE)))
    law = tip_load._Law.of(mat)

    @jax.jit
    def run(law, loads):
        def one(x):
            return tip_load.solve_path(law, jnp.asarray(LENGTH), jnp.asarray(math.pi / 2 + HALF_ANGLE),
                                       x, direction, jnp.asarray(16.0))

        return jax.vmap(one, in_axes=1, out_axes=1)(loads)

    out = run(law, loads)
    return np.asarray(out["alpha"]) * float(TUBE.bending_stiffness) / LENGTH**2, out, np.asarray(gaps)


def test_forest_matches_the_shooting_solver_tube_by_tube(energetic):
    problem, mat, sol = energetic
    _, rho, _ = problem.tubes()
    forces, out, gaps = _shooting_forces(mat, rho)
    assert bool(np.all(out["converged"])) and bool(np.all(sol.extras["converged"]))
    tube_force = np.asarray(sol.extras["tube_force"])
    # two independent discretisations of the same elastica; measured max |ΔN| = 2e-10 nN (N ≤ 33)
    np.testing.assert_allclose(tube_force, forces, rtol=0, atol=1e-6 * forces.max())
    np.testing.assert_allclose(np.asarray(sol.extras["tube_rippled_length"]),
                               np.asarray(out["sigma"]) * LENGTH, atol=1e-6 * LENGTH)
    # total vertical indenter force Σ N sin h, contacts = tubes with a positive gap
    np.testing.assert_allclose(np.asarray(sol.force), forces.sum(axis=1) * math.sin(HALF_ANGLE),
                               rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(sol.extras["contacts"]), np.sum(gaps > 0, axis=1))
    # the paper's case: energetic total force at 350 nm (measured 448.636358 nN; harmonic
    # 713.749695 nN, see analysis/bench_static.py) and a monotone force–penetration curve
    assert float(sol.force[-1]) == pytest.approx(448.636358, rel=1e-6)
    assert np.all(np.diff(np.asarray(sol.force)) >= -1e-9)


def test_one_tube_through_the_public_tip_load(energetic):
    """The most loaded tube at 350 nm, as a TipLoad with load_angle = 90° + h under its force
    N: its tip displacement along the face normal closes the gap."""
    problem, mat, sol = energetic
    _, rho, _ = problem.tubes()
    k = int(np.argmax(np.asarray(sol.extras["tube_force"])[-1]))
    N = float(sol.extras["tube_force"][-1, k])
    tip = TipLoad(LENGTH, load_angle=90.0 + math.degrees(HALF_ANGLE))
    one = tip.solve(mat, LoadPath("force", [0.5 * N, N]))
    along = float(one.deflection[-1]) * math.cos(HALF_ANGLE) + float(
        one.extras["tip_shortening"][-1]) * math.sin(HALF_ANGLE)
    gap = 350.0 * math.sin(HALF_ANGLE) - rho[k] * math.cos(HALF_ANGLE)
    assert along == pytest.approx(gap, rel=1e-7)
    assert float(one.rippled_length[-1]) == pytest.approx(
        float(sol.extras["tube_rippled_length"][-1, k]), abs=1e-6 * LENGTH)


@pytest.mark.parametrize("rotation, offset", [(0.0, None), (17.0, (11.0, -23.0))])
def test_touched_tubes_match_a_brute_force_count(rotation, offset):
    """Tubes touched by depth d: lattice sites whose largest face projection ρ < d tan h."""
    density = 2e-4
    a = math.sqrt(2.0 / (math.sqrt(3.0) * density))
    centre = (0.5 * a, 0.5 * a / math.sqrt(3.0)) if offset is None else offset
    i, j = np.meshgrid(np.arange(-15, 16), np.arange(-15, 16), indexing="ij")
    sites = np.stack([a * i + 0.5 * a * j, math.sqrt(3.0) / 2 * a * j], -1).reshape(-1, 2) - centre
    az = np.deg2rad(rotation + np.array([0.0, 120.0, 240.0]))
    rho = np.max(sites @ np.stack([np.cos(az), np.sin(az)]), axis=1)
    for depth in (20.0, 100.0, 250.0, 350.0):
        forest = Forest(density=density, rotation=rotation, apex_offset=offset,
                        max_penetration=depth)
        _, got, _ = forest.tubes()
        expected = np.sort(rho[rho < depth * math.tan(HALF_ANGLE)])
        np.testing.assert_allclose(np.sort(got), expected, atol=1e-9)


def test_bad_forest_input_names_the_field():
    with pytest.raises(DynelasticaError, match="density"):
        Forest(density=-1.0)
    with pytest.raises(DynelasticaError, match="length"):
        Forest(length=0.0)
    with pytest.raises(DynelasticaError, match="half_angle"):
        Forest(half_angle=0.0)
    with pytest.raises(DynelasticaError, match="penetration"):
        Forest().solve(material(TUBE, "energetic"), LoadPath("force", [1.0, 2.0]))
