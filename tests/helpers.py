"""Test catalogue (tubes, laws) and an independent NumPy re-implementation of the law.

The reference functions below are written from docs/model.md eqs. (1)–(12) in plain NumPy/SciPy,
without using dynelastica, so that tests compare two implementations.
"""

import numpy as np

TUBES = ("10-walled", "20-walled", "30-walled", "40-walled")
LAWS = ("harmonic", "energetic", "frictional")

# MODEL.md §2 fitted parameters and §3 derived values (κ_d, M_m, M_0, M_M, f_m, f_M).
PARAMETERS = {
    "10-walled": (7.0, 9.3e4, 2.0e2),
    "20-walled": (14.0, 1.4e6, 4.5e2),
    "30-walled": (21.0, 6.7e6, 8.5e2),
    "40-walled": (28.0, 2.1e7, 1.2e3),
}
EXPONENT = 1.42
TABLE = {
    "10-walled": (9.750e-3, 643.8, 734.7, 906.7, -0.3717, 1.4897),
    "20-walled": (2.008e-3, 1996.1, 2278.1, 2811.3, -0.2374, 0.9513),
    "30-walled": (1.091e-3, 5189.6, 5922.9, 7309.3, -0.3353, 1.3437),
    "40-walled": (5.578e-4, 8316.8, 9491.9, 11714, -0.2748, 1.1010),
}


class ReferenceLaw:
    """Plain-NumPy version of the rippling law for one tube."""

    def __init__(self, tube: str):
        b, self.B, cbar = PARAMETERS[tube]
        self.a = EXPONENT
        self.C = cbar * b**self.a
        a, B, C = self.a, self.B, self.C
        self.kd = (2 * C / B) ** (1 / (2 - a))
        self.M_M = B * self.kd
        self.M_m = a * C * self.kd ** (a - 1)
        self.M_0 = (a / (2 * B * (a - 1)) * (a * C) ** (1 / (a - 1))) ** ((a - 1) / (2 - a))

    def kappa_L(self, M):
        return M / self.B

    def kappa_H(self, M):
        return np.sign(M) * (np.abs(M) / (self.a * self.C)) ** (1 / (self.a - 1))

    def f(self, M):
        P_L = -(M**2) / (2 * self.B)
        P_H = -M * self.kappa_H(M) * (self.a - 1) / self.a
        return P_L - P_H

    def thresholds(self, law):
        """(M_retreat, M_advance) of the quasi-static law."""
        return {
            "harmonic": (np.inf, np.inf),
            "energetic": (self.M_0, self.M_0),
            "frictional": (self.M_m, self.M_M),
        }[law]


def relaxed_energy(law: ReferenceLaw, curvature: float) -> float:
    """w**(κ) of MODEL.md (S12), plain Python."""
    k1, k2 = law.M_0 / law.B, law.kappa_H(law.M_0)
    k = abs(curvature)
    if k <= k1:
        return 0.5 * law.B * k * k
    if k <= k2:
        return 0.5 * law.B * k1 * k1 + law.M_0 * (k - k1)
    return law.C * k**law.a


def single_mode_frequency_ratio(tube: str, length: float, amplitude: float) -> float:
    """ω(A)/ω₁ of a one-mode Rayleigh–Ritz cantilever with the relaxed energy: the Euler–Bernoulli
    first mode φ (tip 1) at amplitude q, small rotations (κ = q φ''), V(q) = ∫ w**(q φ'') dx,
    T(q̇) = ½ m q̇² with m = ρA ∫ φ²; the period from energy conservation,
    T/4 = ∫₀^A dq / √(2 (V(A) − V(q)) / m). Independent of dynelastica (NumPy + SciPy quadrature).
    A single fixed shape cannot localise the curvature at the root, so past rippling it is stiffer
    than the beam (an upper-bound-like estimate)."""
    from scipy.integrate import quad

    law = ReferenceLaw(tube)
    bl = 1.8751040687
    beta = bl / length
    s = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))

    def d2(x):
        return beta**2 * (np.cosh(beta * x) + np.cos(beta * x) - s * (np.sinh(beta * x) + np.sin(beta * x)))

    tip = np.cosh(bl) - np.cos(bl) - s * (np.sinh(bl) - np.sin(bl))
    xs = np.linspace(0.0, length, 4001)
    shape = d2(xs) / tip

    def potential(q):
        return np.trapezoid([relaxed_energy(law, q * c) for c in shape], xs)

    k = law.B * np.trapezoid(shape**2, xs)  # ω₁² = k/m; m cancels in ω/ω₁ (taken as 1)
    top = potential(amplitude)

    def integrand(theta):  # q = A sin θ removes the end-point singularity
        return (
            amplitude
            * np.cos(theta)
            / np.sqrt(max(2.0 * (top - potential(amplitude * np.sin(theta))), 1e-300))
        )

    quarter = quad(integrand, 0.0, np.pi / 2, limit=100, epsrel=1e-8)[0]
    return (2 * np.pi / (4 * quarter)) / np.sqrt(k)
