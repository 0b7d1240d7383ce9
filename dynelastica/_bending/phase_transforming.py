"""The non-convex rippling law of Arroyo & Arias 2008: w(κ) = min{½Bκ², C|κ|^a} (docs/model.md §2–3)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._custom_types import Scalar, ScalarLike
from .._errors import DynelasticaError, _concrete, check_open_interval, check_positive
from .._jax import compiled
from .._tube import Tube
from .base import AbstractBendingLaw


def _check_representable(bending_stiffness, rippling_prefactor, exponent) -> None:
    """Raise unless the characteristic values of the law are finite, distinct doubles.

    Near the ends of 1 < a < 2 the law's powers 1/(a−1) (the rippled branch κ_H ∝ M^{1/(a−1)}) and
    1/(2−a) (κ_d = (2C/B)^{1/(2−a)}) grow without bound, and κ_H or κ_d overflow or underflow in
    float64: for the 20-walled tube's B and C̄, a = 1.0001 gives f_M = inf and a = 1.999 gives
    κ_d = 0 (no smooth phase). Such a law cannot be solved; it is refused here, naming ``tube.a``.
    Skipped for tracers (checked at the boundary).

    The formulas of the properties below (eqs. (6)–(11)) are repeated here in numpy on purpose:
    evaluating the properties themselves with eager JAX made every construction 4.1 ms instead of
    0.35 ms (measured), and laws are built eagerly in Python loops."""
    values = [_concrete(v) for v in (bending_stiffness, rippling_prefactor, exponent)]
    if any(v is None for v in values):
        return
    b, c, a = (np.float64(v) for v in values)
    with np.errstate(all="ignore"):
        kd = (2 * c / b) ** (1 / (2 - a))
        m_max, m_min = b * kd, a * c * kd ** (a - 1)

        def force(m):
            return -0.5 * m**2 / b + m * (m / (a * c)) ** (1 / (a - 1)) * (a - 1) / a

        f_max, f_min = force(m_max), force(m_min)
    ok = np.isfinite([kd, m_max, m_min, f_max, f_min]).all() and kd > 0 and f_min < 0 < f_max
    if ok and m_max > m_min * (1 + 1e-9):
        return
    end = "1" if a < 1.5 else "2"
    raise DynelasticaError(
        f"tube.a = {float(a)!r} is too close to {end} for B = {b:.6g} aJ·nm and C = {c:.6g}: the rippling law "
        f"is not representable in double precision (κ_d = {kd:.3g} 1/nm, M_m = {m_min:.3g} aJ, "
        f"M_M = {m_max:.3g} aJ, f_m = {f_min:.3g}, f_M = {f_max:.3g} aJ/nm; the powers 1/(a−1) and "
        f"1/(2−a) overflow); choose a farther from {end}"
    )


class PhaseTransformingBending(AbstractBendingLaw):
    """Two-phase bending law: smooth (harmonic) below κ_d, rippled (C|κ|^a) above (eq. (1)).

    Attributes:
        bending_stiffness: B, aJ·nm.
        rippling_prefactor: C = C̄ b^a, aJ·nm^(a−1) (eq. (2)).
        exponent: a, 1 < a < 2.

    All moments are in aJ, curvatures in 1/nm, energies and driving forces in aJ/nm. Equation
    numbers refer to docs/model.md; (S·) are the same numbers.
    """

    bending_stiffness: Scalar
    rippling_prefactor: Scalar
    exponent: Scalar

    def __init__(self, bending_stiffness: ScalarLike, rippling_prefactor: ScalarLike, exponent: ScalarLike):
        check_positive("B (bending stiffness)", bending_stiffness, unit="aJ·nm")
        check_positive("C (rippling prefactor)", rippling_prefactor)
        check_open_interval("a (rippling exponent)", exponent, 1.0, 2.0)
        self.bending_stiffness = jnp.asarray(bending_stiffness, dtype=float)
        self.rippling_prefactor = jnp.asarray(rippling_prefactor, dtype=float)
        self.exponent = jnp.asarray(exponent, dtype=float)
        _check_representable(bending_stiffness, rippling_prefactor, exponent)

    @classmethod
    def from_tube(cls, tube: Tube) -> PhaseTransformingBending:
        """The law of a tube: B from the tube, C = C̄ b^a (eq. (2))."""
        return cls(tube.bending_stiffness, tube.rippling_prefactor, tube.exponent)

    # --- energies -------------------------------------------------------------------------------
    def smooth_energy(self, curvature):
        return 0.5 * self.bending_stiffness * curvature**2

    def rippled_energy(self, curvature):
        """C|κ|^a, aJ/nm."""
        k = jnp.abs(curvature)
        safe = jnp.where(k > 0, k, 1.0)  # finite gradient at κ = 0
        return jnp.where(k > 0, self.rippling_prefactor * safe**self.exponent, 0.0)

    def continued_rippled_energy(self, curvature):
        """C|κ|^a, continued below κ_s = κ_d/4 by A + ½ B' κ² matched to first order there (B' = a C
        κ_s^(a−2), 1.6 B for a = 1.42), aJ/nm. |κ|^a has an infinite second derivative at 0, and a
        sharp boundary's Newton iteration needs finite Hessians on the rippled branch everywhere
        (dynelastica/_beam/sharp.py). Stiffer than the smooth phase there, so that a short rippled
        segment is never a cheap hinge; no equilibrium uses it (the rippled phase needs |M| ≥ M_m)."""
        a, c = self.exponent, self.rippling_prefactor
        ks = 0.25 * self.transition_curvature
        stiffness = a * c * ks ** (a - 2)
        offset = c * ks**a - 0.5 * stiffness * ks**2
        k = jnp.abs(curvature)
        far = k > ks
        return jnp.where(far, c * jnp.where(far, k, ks) ** a, offset + 0.5 * stiffness * curvature**2)

    def _rippled_energy_away_from_zero(self, curvature):
        # |κ|^a has an infinite second derivative at 0; where the rippled branch cannot be the
        # minimum (|κ| < κ_d) evaluate it at a safe point so that Hessians stay finite.
        k = jnp.abs(curvature)
        kd = self.transition_curvature
        far = k > 0.5 * kd
        return jnp.where(far, self.rippled_energy(jnp.where(far, k, kd)), jnp.inf)

    def energy(self, curvature):
        """w(κ) = min{½Bκ², C|κ|^a} (eq. (1))."""
        return jnp.minimum(self.smooth_energy(curvature), self._rippled_energy_away_from_zero(curvature))

    def relaxed_energy(self, curvature):
        """w**(κ): ½Bκ² | common tangent of slope M_0 | C|κ|^a (eq. (12))."""
        k = jnp.abs(curvature)
        k1, k2, m0 = self.maxwell_curvatures[0], self.maxwell_curvatures[1], self.maxwell_moment
        tangent = 0.5 * self.bending_stiffness * k1**2 + m0 * (k - k1)
        return jnp.where(
            k <= k1,
            self.smooth_energy(k),
            jnp.where(k <= k2, tangent, self._rippled_energy_away_from_zero(k)),
        )

    def complementary_energy(self, moment, rippled=False):
        """w*(M) = ∫₀^|M| κ(M') dM' on the smooth or the rippled branch."""
        m = jnp.abs(moment)
        p = self.branch_power
        smooth = 0.5 * m**2 / self.bending_stiffness
        rip = (m / (self.exponent * self.rippling_prefactor)) ** p * m / (p + 1)
        return jnp.where(rippled, rip, smooth)

    # --- branches (eq. (5)) -----------------------------------------------------------------------
    @property
    def branch_power(self) -> Scalar:
        """p = 1/(a−1): κ_H ∝ M^p."""
        return 1.0 / (self.exponent - 1.0)

    def smooth_curvature(self, moment):
        """κ_L(M) = M/B."""
        return moment / self.bending_stiffness

    def rippled_curvature(self, moment):
        """κ_H(M) = sign(M) (|M|/(aC))^{1/(a−1)}."""
        m = jnp.abs(moment)
        return jnp.sign(moment) * (m / (self.exponent * self.rippling_prefactor)) ** self.branch_power

    def branch_moment(self, curvature, rippled=False):
        """M = Bκ (smooth) or aC|κ|^{a−1} sign κ (rippled)."""
        k = jnp.abs(curvature)
        rip = self.exponent * self.rippling_prefactor * jnp.where(k > 0, k, 1.0) ** (self.exponent - 1)
        rip = jnp.where(k > 0, rip, 0.0) * jnp.sign(curvature)
        return jnp.where(rippled, rip, self.bending_stiffness * curvature)

    # --- characteristic values (eqs. (6)–(9)) -----------------------------------------------------
    @property
    def transition_curvature(self) -> Scalar:
        """κ_d = (2C/B)^{1/(2−a)}, where the two branches of w meet, 1/nm (eq. (6))."""
        return (2 * self.rippling_prefactor / self.bending_stiffness) ** (1 / (2 - self.exponent))

    @property
    def max_smooth_moment(self) -> Scalar:
        """M_M = B κ_d: the smooth well exists iff |M| ≤ M_M, aJ (eq. (7))."""
        return self.bending_stiffness * self.transition_curvature

    @property
    def min_rippled_moment(self) -> Scalar:
        """M_m = aC κ_d^{a−1}: the rippled well exists iff |M| ≥ M_m, aJ (eq. (8))."""
        return self.exponent * self.rippling_prefactor * self.transition_curvature ** (self.exponent - 1)

    @property
    def maxwell_moment(self) -> Scalar:
        """M_0, where both wells have equal energy, aJ (eq. (9))."""
        a, B, C = self.exponent, self.bending_stiffness, self.rippling_prefactor
        return (a / (2 * B * (a - 1)) * (a * C) ** (1 / (a - 1))) ** ((a - 1) / (2 - a))

    @property
    def maxwell_curvatures(self) -> tuple[Scalar, Scalar]:
        """(κ_1, κ_2) = (M_0/B, κ_H(M_0)): ends of the plateau of the relaxed law (eq. (12))."""
        m0 = self.maxwell_moment
        return self.smooth_curvature(m0), self.rippled_curvature(m0)

    # --- driving force (eqs. (10)–(11)) -----------------------------------------------------------
    def smooth_well_energy(self, moment):
        """P_L(M) = −M²/(2B), aJ/nm."""
        return -0.5 * moment**2 / self.bending_stiffness

    def rippled_well_energy(self, moment):
        """P_H(M) = −|M| κ_H(|M|) (a−1)/a, aJ/nm."""
        m = jnp.abs(moment)
        return -m * self.rippled_curvature(m) * (self.exponent - 1) / self.exponent

    def driving_force(self, moment):
        """f(M) = P_L − P_H, aJ/nm, defined for |M| ∈ [M_m, M_M] (eq. (11)).

        Outside that range one well does not exist and the value returned is NaN.
        """
        m = jnp.abs(moment)
        f = self.smooth_well_energy(m) - self.rippled_well_energy(m)
        scale = self.max_smooth_moment
        inside = (m >= self.min_rippled_moment * (1 - 1e-12)) & (m <= scale * (1 + 1e-12))
        return jnp.where(inside, f, jnp.nan)

    @property
    def min_driving_force(self) -> Scalar:
        """f_m = f(M_m) < 0, aJ/nm."""
        return self.driving_force(self.min_rippled_moment)

    @property
    def max_driving_force(self) -> Scalar:
        """f_M = f(M_M) > 0, aJ/nm."""
        return self.driving_force(self.max_smooth_moment)

    def moment_at_driving_force(self, force):
        """The |M| ∈ [M_m, M_M] at which f(|M|) = ``force`` (clipped to [f_m, f_M]), aJ.

        f is strictly increasing there (f' = κ_H − κ_L > 0), so bisection is exact to round-off;
        optimistix differentiates the root implicitly, so thresholds stay differentiable in B, C, a.
        """
        return _moment_at_driving_force(self, jnp.asarray(force, dtype=float))


@compiled
def _moment_at_driving_force(law: PhaseTransformingBending, force):
    """:meth:`PhaseTransformingBending.moment_at_driving_force`, one compiled entry point: optimistix's
    bisection carries a host callback (its bracket check), so called op-by-op it was compiled anew in
    every process, 0.5 s of each run's material (tracing, lowering, XLA; measured in the static
    scene's second run); compiled with the checks as NaN it is cached and exported (_jax.compiled)."""
    # The bracket is widened by 1e-9 so that roots at its ends (f_m, f_M) are strictly inside;
    # the branch formulas are smooth there.
    lo, hi = law.min_rippled_moment * (1 - 1e-9), law.max_smooth_moment * (1 + 1e-9)
    target = jnp.clip(force, law.min_driving_force, law.max_driving_force)
    solver = optx.Bisection(rtol=1e-15, atol=1e-15 * hi, expand_if_necessary=False)
    sol = optx.root_find(
        _driving_force_residual,
        solver,
        jnp.asarray(0.5 * (lo + hi)),
        args=(law, target),
        options=dict(lower=lo, upper=hi),
        max_steps=256,
        throw=False,
    )
    return sol.value


def _driving_force_residual(m, args):
    """(f(m) − target)/f_M for :meth:`PhaseTransformingBending.moment_at_driving_force`. A module-level
    function with the law in ``args``, so that optimistix's compiled root find is reused: a closure
    is a new static argument each call, and every material built compiled it again (~0.3 s; 74
    compilations in two test modules)."""
    law, target = args
    return (law.smooth_well_energy(m) - law.rippled_well_energy(m) - target) / law.max_driving_force
