"""Forest indentation and the first-integral elastica it is built on (docs/model.md §5)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import dynelastica as d
from dynelastica._scene.run_static import solve_static as _solve
from dynelastica._static import _elastica
from dynelastica._static.forest import Forest, lattice_sites

TUBE = d.Tube.from_preset("40-walled")
PATH = d.LoadPath.piecewise_linear("deflection", [0.0, 350.0], 35)
MATTIASSON = {
    1.0: (0.30172, 0.05643),
    2.0: (0.49346, 0.16064),
    5.0: (0.71379, 0.38763),
    10.0: (0.81061, 0.55500),
}


def test_first_integral_elastica_reproduces_mattiasson():
    tube = d.Tube.from_preset("20-walled")
    length = 100.0
    targets = jnp.asarray([MATTIASSON[a][0] * length for a in MATTIASSON])
    out = jax.jit(
        lambda t: _elastica.solve_path(d.material(tube, "harmonic"), length, math.pi / 2, t, "transverse")
    )(targets)
    alpha, x_tip = np.asarray(out[0]), np.asarray(out[3])
    for k, (a, (_, shortening)) in enumerate(MATTIASSON.items()):
        # the table's deflections carry 5 decimals: α follows to the same relative level
        assert alpha[k] == pytest.approx(a, rel=2e-5)
        assert (length - x_tip[k]) / length == pytest.approx(shortening, abs=1e-5)
    assert bool(np.all(out[5]))


@pytest.fixture(scope="module")
def forests():
    problem = Forest(max_penetration=350.0)
    return problem, {law: _solve(problem, d.material(TUBE, law), PATH) for law in ("harmonic", "energetic")}


def test_contacts_match_an_independent_count(forests):
    problem, sols = forests
    h = math.radians(30.0)
    a = math.sqrt(2 / (math.sqrt(3) * 2e-4))
    # independent: brute-force lattice, distance to each face plane measured along its normal
    i, j = np.meshgrid(np.arange(-12, 13), np.arange(-12, 13), indexing="ij")
    sites = np.stack([a * (i + 0.5 * j), a * math.sqrt(3) / 2 * j], -1).reshape(-1, 2) - (
        0.5 * a,
        0.5 * a / math.sqrt(3),
    )
    normals = np.array([[math.cos(t), math.sin(t)] for t in np.deg2rad([0, 120, 240])])
    rho = (sites @ normals.T).max(axis=1)
    for k, depth in enumerate(np.asarray(PATH.values)):
        expected = int(np.sum(depth * math.sin(h) - rho * math.cos(h) > 0))
        assert int(sols["energetic"].extras["contacts"][k]) == expected
    assert int(sols["energetic"].extras["contacts"][-1]) > 30


def test_rippling_softens_and_force_grows_with_depth(forests):
    _, sols = forests
    harmonic, energetic = np.asarray(sols["harmonic"].force), np.asarray(sols["energetic"].force)
    assert np.all(np.diff(energetic) >= -1e-9) and np.all(np.diff(harmonic) >= -1e-9)
    assert np.all(energetic <= harmonic * (1 + 1e-12))
    assert energetic[-1] < 0.8 * harmonic[-1]  # rippled tubes carry much less at 70 % of L
    assert float(sols["energetic"].rippled_length[-1]) > 0 and float(sols["harmonic"].rippled_length[-1]) == 0
    assert bool(np.all(sols["energetic"].extras["converged"]))


def test_each_tube_tip_stays_on_its_face(forests):
    problem, sols = forests
    _, rho, _ = problem.tubes()
    h = math.radians(30.0)
    psi = math.pi / 2 + h
    k = int(np.argmax(np.asarray(sols["energetic"].extras["tube_force"][-1])))
    gaps = jnp.asarray(PATH.values) * math.sin(h) - rho[k] * math.cos(h)
    out = _elastica.solve_path(d.material(TUBE, "energetic"), 500.0, psi, gaps)
    x, y = float(out[3][-1]), float(out[4][-1])
    along = (x - 500.0) * math.cos(psi) + y * math.sin(psi)
    assert along == pytest.approx(float(gaps[-1]), rel=1e-9)
    # the vertical resultant is Σ N sin h
    total = float(np.sum(np.asarray(sols["energetic"].extras["tube_force"][-1]))) * math.sin(h)
    assert total == pytest.approx(float(sols["energetic"].force[-1]), rel=1e-12)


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
        forest = Forest(density=density, rotation=rotation, apex_offset=offset, max_penetration=depth)
        _, got, _ = forest.tubes()
        expected = np.sort(rho[rho < depth * math.tan(math.radians(30.0))])
        np.testing.assert_allclose(np.sort(got), expected, atol=1e-9)


def test_lattice_density():
    sites, _, _ = lattice_sites(2e-4, 2000.0)
    assert len(sites) / (math.pi * 2000.0**2) == pytest.approx(2e-4, rel=0.02)


def test_forest_bad_input():
    with pytest.raises(d.DynelasticaError, match="half_angle"):
        Forest(half_angle=95.0)
    with pytest.raises(d.DynelasticaError, match="half_angle"):
        Forest(half_angle=0.0)
    with pytest.raises(d.DynelasticaError, match="density"):
        Forest(density=-1.0)
    with pytest.raises(d.DynelasticaError, match="length"):
        Forest(length=0.0)
    with pytest.raises(d.DynelasticaError, match="penetration"):
        Forest().solve(d.material(TUBE, "energetic"), d.LoadPath("force", [1.0, 2.0]))
    with pytest.raises(d.SceneError, match="penetration must be >= 0"):
        d.parse_scene(
            'problem = "forest"\nlaw = "energetic"\n[tube]\npreset = "40-walled"\n'
            "[path]\npenetration = [0.0, -5.0]\n"
        )
