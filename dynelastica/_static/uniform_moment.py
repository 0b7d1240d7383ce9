"""Elastica under a uniform moment with a nucleation site at one end (docs/model.md §5).

Every point carries the same moment M, so the state is the rippled fraction φ of the tube: the
rippled phase occupies [0, φL] next to the nucleation site at s = 0. The macroscopic response is
the mean curvature κ̄ = φ κ_H(M) + (1 − φ) κ_L(M) (end rotation / length).

- Moment control: |M| > M_advance turns the whole tube rippled (the boundary sweeps it), |M| <
  M_retreat turns it smooth, otherwise φ is kept.
- Curvature control: with φ kept, M solves κ̄ = φκ_H(M) + (1−φ)κ_L(M); if that M exceeds M_advance
  the boundary advances at M = M_advance (the plateau), if it falls below M_retreat it retreats at
  M = M_retreat. Energetic: the Maxwell plateau at M_0 (the relaxed law, eq. (12)); frictional:
  a loop between M_M and M_m.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optimistix as optx

from .._custom_types import Scalar, ScalarLike
from .._errors import DynelasticaError, check_positive
from .._jax import compiled
from .base import AbstractStaticProblem, PathSolution, Shapes

_CONTROLS = ("moment", "curvature")


def _mean_curvature(material, moment, fraction):
    return fraction * material.curvature(moment, True) + (1 - fraction) * material.curvature(moment, False)


def _moment_for_curvature(material, curvature, fraction):
    """|M| with mean curvature ``curvature`` ≥ 0 at rippled fraction ``fraction`` (Newton).

    κ̄(M) is increasing and convex (κ_L linear, κ_H ∝ M^{1/(a−1)}), so Newton started to the right
    of the root (where both branches already exceed κ̄) converges monotonically.
    """
    bending = material.bending
    start = jnp.maximum(bending.branch_moment(curvature, False), bending.branch_moment(curvature, True))

    def residual(m, args):
        return (_mean_curvature(material, m, fraction) - curvature) / jnp.maximum(curvature, 1e-300)

    sol = optx.root_find(residual, optx.Newton(rtol=1e-14, atol=1e-14), start, max_steps=100, throw=False)
    ok = (sol.result == optx.RESULTS.successful) | (curvature <= 0)
    return jnp.where(curvature > 0, sol.value, 0.0), ok


def _plateau(material, curvature, moment):
    """Rippled fraction that gives mean curvature ``curvature`` at moment ``moment``."""
    finite = jnp.isfinite(moment)
    m = jnp.where(finite, moment, 1.0)
    k_h, k_l = material.curvature(m, True), material.curvature(m, False)
    gap = jnp.where(k_h > k_l, k_h - k_l, 1.0)
    return jnp.where(finite & (k_h > k_l), (curvature - k_l) / gap, jnp.where(curvature > k_l, 1.0, 0.0))


def _curvature_step(material, curvature, fraction_old):
    m_kept, ok_kept = _moment_for_curvature(material, curvature, fraction_old)
    advance = m_kept > material.advance_moment
    retreat = m_kept < material.retreat_moment
    target = jnp.where(advance, material.advance_moment, material.retreat_moment)
    fraction_plateau = jnp.clip(_plateau(material, curvature, target), 0.0, 1.0)
    fraction = jnp.where(advance, jnp.maximum(fraction_plateau, fraction_old), fraction_old)
    fraction = jnp.where(retreat, jnp.minimum(fraction_plateau, fraction_old), fraction)
    moving = advance | retreat
    on_plateau = moving & (fraction > 0) & (fraction < 1)
    m_end, ok_end = _moment_for_curvature(material, curvature, fraction)
    moment = jnp.where(on_plateau, target, jnp.where(moving, m_end, m_kept))
    return moment, fraction, ok_kept & (ok_end | ~moving)


def _moment_step(material, moment, fraction_old):
    fraction = jnp.where(moment > material.advance_moment, 1.0, fraction_old)
    fraction = jnp.where(moment < material.retreat_moment, 0.0, fraction)
    return _mean_curvature(material, moment, fraction), fraction


def _sin_integral(theta0, rate, length):
    """∫₀^length sin(θ0 + rate·s) ds, stable as rate → 0."""
    half = 0.5 * rate * length
    return length * jnp.sin(theta0 + half) * jnp.sinc(half / jnp.pi)


def _one_minus_cos_integral(theta0, rate, length):
    """∫₀^length cos(θ0 + rate·s) ds."""
    half = 0.5 * rate * length
    return length * jnp.cos(theta0 + half) * jnp.sinc(half / jnp.pi)


class UniformMoment(AbstractStaticProblem):
    """A tube of length L under end moments, nucleation site at s = 0 (docs/model.md §5).

    Attributes:
        length: L, nm (sets the rippled length φL and the tip deflection; the M–κ̄ response does
            not depend on it).

    Paths prescribe the moment M (aJ) or the mean curvature κ̄ (1/nm), signed.
    The reported deflection is the transverse displacement of the free end when the end s = 0 is
    held fixed with its tangent along x.
    """

    scene_name = "uniform-moment"
    geometry_keys = ("length",)
    path_controls = _CONTROLS

    length: Scalar

    def __init__(self, length: ScalarLike = 100.0):
        check_positive("geometry.length", length, unit="nm")
        self.length = jnp.asarray(length, dtype=float)

    def _tip(self, material, moment, fraction):
        k_h, k_l = material.curvature(moment, True), material.curvature(moment, False)
        l_h, l_l = fraction * self.length, (1 - fraction) * self.length
        y = _sin_integral(0.0, k_h, l_h) + _sin_integral(k_h * l_h, k_l, l_l)
        return y

    def solve(self, material, path):
        if path.control not in _CONTROLS:
            raise DynelasticaError(
                f"a uniform-moment path must prescribe moment or curvature; got path.{path.control}"
            )

        def step(carry, value):
            fraction_old, previous = carry
            fraction_old = jnp.where(value * previous < 0, 0.0, fraction_old)
            magnitude = jnp.abs(value)
            if path.control == "moment":
                curvature, fraction = _moment_step(material, magnitude, fraction_old)
                moment, ok = magnitude, jnp.array(True)
            else:
                moment, fraction, ok = _curvature_step(material, magnitude, fraction_old)
                curvature = magnitude
            sign = jnp.where(value < 0, -1.0, 1.0)
            deflection = self._tip(material, moment, fraction)
            return (fraction, value), (sign * moment, sign * curvature, fraction, sign * deflection, ok)

        init = (jnp.zeros(()), jnp.zeros(()))
        _, (moment, curvature, fraction, deflection, ok) = jax.lax.scan(step, init, path.values)
        return PathSolution(
            force=jnp.zeros_like(moment),
            deflection=deflection,
            rippled_length=fraction * self.length,
            extras={"moment": moment, "curvature": curvature, "rippled_fraction": fraction, "converged": ok},
            units={"moment": "aJ", "curvature": "1/nm", "rippled_fraction": "-", "converged": "-"},
        )

    def shapes(self, material, path, solution, indices, nodes: int = 101):
        s = jnp.linspace(0.0, self.length, nodes)

        def one(moment, fraction):
            m = jnp.abs(moment)
            k_h, k_l = material.curvature(m, True), material.curvature(m, False)
            s_b = fraction * self.length
            l_h, l_l = jnp.minimum(s, s_b), jnp.maximum(s - s_b, 0.0)
            theta_b = k_h * s_b
            x = _one_minus_cos_integral(0.0, k_h, l_h) + _one_minus_cos_integral(theta_b, k_l, l_l)
            y = _sin_integral(0.0, k_h, l_h) + _sin_integral(theta_b, k_l, l_l)
            return x, jnp.sign(moment) * y, s < s_b

        x, y, rippled = compiled(jax.vmap(one))(
            solution.extras["moment"][indices], solution.extras["rippled_fraction"][indices]
        )
        return Shapes(path_index=jnp.asarray(indices), x=x, y=y, rippled=rippled)
