"""Tip-loaded cantilever: the shooting solver (TipLoad, diffrax + optimistix) against the independent
first-integral solver (_elastica), along loading–unloading cycles for every law."""

import math

import equinox as eqx
import jax
import numpy as np
import pytest

import dynelastica as d
from dynelastica._static import _elastica
from dynelastica._static.tip_load import TipLoad

TUBE = d.Tube.from_preset("20-walled")
LENGTH = 100.0
SCALE = float(TUBE.bending_stiffness) / LENGTH**2  # nN per unit α
PATH = d.LoadPath.piecewise_linear("force", [0.0, 10 * SCALE, 0.0], 50)


@pytest.mark.parametrize("law, end", [("harmonic", 0.0), ("energetic", 0.0), ("frictional", 1.0)])
def test_shooting_and_first_integral_agree(law, end):
    # Frictional unloading stops at α = 1: below α ≈ 0.4 the first-integral Newton does not converge
    # with a long stuck rippled region (flagged, not silent); the shooting solver does.
    material = d.material(TUBE, law)
    path = d.LoadPath.piecewise_linear("force", [0.0, 10 * SCALE, end * SCALE], 50)
    shooting = eqx.filter_jit(TipLoad(length=LENGTH).solve)(material, path)
    alpha = path.values / SCALE
    first = jax.jit(lambda a: _elastica.solve_path(material, LENGTH, math.pi / 2, a, "force"))(alpha)
    assert bool(np.all(shooting.extras["converged"])) and bool(np.all(first[5]))
    # measured: |Δy| ≤ 8e-5 nm, |Δ rippled length| ≤ 2e-4 nm on 100 nm (two discretisations)
    np.testing.assert_allclose(first[4], shooting.deflection, atol=1e-5 * LENGTH)
    np.testing.assert_allclose(LENGTH - first[3], shooting.extras["tip_shortening"], atol=1e-5 * LENGTH)
    np.testing.assert_allclose(first[2], shooting.rippled_length, atol=1e-3)
