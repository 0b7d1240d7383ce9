"""Peer benchmark: linear cantilever free vibration with PyElastica (``pip install pyelastica``).

A PyElastica ``CosseratRod`` is clamped at node 0 / element 0 (``OneEndFixedBC``) and free at the
other end, released at rest from the Euler–Bernoulli mode shape, and integrated with
``PositionVerlet``. The tip transverse displacement is recorded every step and its angular
frequency is measured from zero crossings and compared with the Euler–Bernoulli value.

Units are the project's: length nm, time ps, mass zg, energy aJ, force nN. Hence bending stiffness
B = E·I in aJ·nm (= nN·nm²), mass per length ρA in zg/nm, axial stiffness EA in nN, E in
nN/nm² (GPa), density in zg/nm³, angular frequency in rad/ps.

PyElastica takes a solid circular section (radius r, density ρ, Young's modulus E); the tube's B, ρA
and EA are matched exactly by r = 2·sqrt(B/EA), A = πr², I = πr⁴/4, E = B/I, ρ = ρA/A. The shear
modulus follows from a Poisson ratio (default 0.5, PyElastica's own default), with PyElastica's
shear correction 27/28; twist stiffness is G·2I. Rotary inertia is PyElastica's ρ·I per length.

``pyelastica`` is an optional dependency (extra ``bench``); it is imported lazily.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

# βₙL for a clamped–free Euler–Bernoulli beam (roots of cos x cosh x = −1).
_BETA_L_TABLE: tuple[float, ...] = (1.8751041, 4.6940911, 7.8547574)

#: Fraction of the linear stability limit 2/ω_max used when ``dt`` is not given.
DEFAULT_DT_SAFETY: float = 0.9


def beta_l(mode: int) -> float:
    """Dimensionless βₙL of clamped–free mode ``mode`` (1-based).

    Modes 1–3 use the tabulated values; higher modes are found by bisection of
    cos x + 1/cosh x = 0 on [(n−1)π, nπ].
    """
    if mode < 1:
        raise ValueError(f"mode must be >= 1, got {mode}")
    if mode <= len(_BETA_L_TABLE):
        return _BETA_L_TABLE[mode - 1]
    lo, hi = (mode - 1) * math.pi, mode * math.pi

    def f(x: float) -> float:
        return math.cos(x) + 1.0 / math.cosh(x)

    f_lo = f(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        f_mid = f(mid)
        if (f_mid > 0.0) == (f_lo > 0.0):
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def eb_frequency(mode: int, bending_stiffness: float, mass_per_length: float, length: float) -> float:
    """Euler–Bernoulli angular frequency ωₙ = (βₙL)²·sqrt(B/(ρA·L⁴)) in rad/ps.

    ``bending_stiffness`` B in aJ·nm, ``mass_per_length`` ρA in zg/nm, ``length`` L in nm.
    """
    return beta_l(mode) ** 2 * math.sqrt(bending_stiffness / (mass_per_length * length**4))


def eb_mode_slope(s: NDArray[np.float64], mode: int, length: float) -> NDArray[np.float64]:
    """Slope w'(s) (1/nm) of the clamped–free EB mode shape normalised to w(L) = 1 (dimensionless w).

    w(s) = cosh βs − cos βs − σ (sinh βs − sin βs), σ = (cosh βL + cos βL)/(sinh βL + sin βL).
    """
    bl = beta_l(mode)
    beta = bl / length
    sigma = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
    tip = math.cosh(bl) - math.cos(bl) - sigma * (math.sinh(bl) - math.sin(bl))
    x = beta * s
    slope = beta * (np.sinh(x) + np.sin(x) - sigma * (np.cosh(x) - np.cos(x)))
    return slope / tip


def _section(
    bending_stiffness: float, axial_stiffness: float, mass_per_length: float, poisson_ratio: float
) -> dict[str, float]:
    """Solid circular section matching B (aJ·nm), EA (nN) and ρA (zg/nm) exactly.

    Returns radius (nm), area (nm²), I (nm⁴), E (nN/nm²), density (zg/nm³), G (nN/nm²).
    """
    radius = 2.0 * math.sqrt(bending_stiffness / axial_stiffness)
    area = math.pi * radius**2
    inertia = math.pi * radius**4 / 4.0
    youngs = bending_stiffness / inertia
    return {
        "radius": radius,
        "area": area,
        "inertia": inertia,
        "youngs_modulus": youngs,
        "density": mass_per_length / area,
        "shear_modulus": youngs / (2.0 * (1.0 + poisson_ratio)),
    }


def _make_rod(elements: int, length: float, section: dict[str, float]) -> Any:
    """Straight PyElastica rod along +x from the origin, normal +y (bending in the x–y plane)."""
    import elastica as ea

    return ea.CosseratRod.straight_rod(
        elements,
        start=np.zeros(3),
        direction=np.array([1.0, 0.0, 0.0]),
        normal=np.array([0.0, 1.0, 0.0]),
        base_length=length,
        base_radius=section["radius"],
        density=section["density"],
        youngs_modulus=section["youngs_modulus"],
        shear_modulus=section["shear_modulus"],
    )


def _mode_shape_state(
    elements: int, length: float, tip_amplitude: float, mode: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Nodes (3, n+1) in nm and directors (3, 3, n) of the EB mode shape, inextensible and unsheared.

    Element k (k ≥ 1) is inclined at θₖ = atan(a·w'(s_mid,k)); element 0 stays straight because the
    clamp fixes it. Nodes are chained with the rest element length, so there is no initial stretch
    or shear; the amplitude a is iterated until the tip's y equals ``tip_amplitude``.
    """
    h = length / elements
    s_mid = (np.arange(elements) + 0.5) * h
    slope = eb_mode_slope(s_mid, mode, length)
    slope[0] = 0.0
    amplitude = tip_amplitude
    for _ in range(20):
        theta = np.arctan(amplitude * slope)
        tip_y = h * float(np.sum(np.sin(theta)))
        if abs(tip_y - tip_amplitude) <= 1e-14 * max(abs(tip_amplitude), 1.0):
            break
        amplitude *= tip_amplitude / tip_y
    theta = np.arctan(amplitude * slope)
    positions = np.zeros((3, elements + 1))
    positions[0, 1:] = h * np.cumsum(np.cos(theta))
    positions[1, 1:] = h * np.cumsum(np.sin(theta))
    c, s = np.cos(theta), np.sin(theta)
    directors = np.zeros((3, 3, elements))
    # Rows are d1 (normal), d2 = d3 × d1 (= +z for a planar rod), d3 (tangent); PyElastica's layout.
    directors[0, 0], directors[0, 1] = -s, c
    directors[1, 2] = 1.0
    directors[2, 0], directors[2, 1] = c, s
    return positions, directors


def linearised_frequencies(
    elements: int,
    bending_stiffness: float,
    mass_per_length: float,
    axial_stiffness: float,
    length: float,
    poisson_ratio: float = 0.5,
    eps: float = 1e-6,
) -> NDArray[np.float64]:
    """Angular frequencies (rad/ps, ascending) of PyElastica's rod linearised about the straight clamp.

    The Jacobian of (nodal accelerations, element angular accelerations) with respect to (nodal
    positions, element rotations) is taken by central differences of PyElastica's own force and
    acceleration kernels, with rotations applied the way ``PositionVerlet`` applies them, and with
    node 0 and element 0 removed (clamped). Its eigenvalues are −ω². ``eps`` is the perturbation
    relative to the element length (positions) or in radians (rotations).
    """
    from elastica._rotations import _get_rotation_matrix

    section = _section(bending_stiffness, axial_stiffness, mass_per_length, poisson_ratio)
    rod = _make_rod(elements, length, section)
    x0 = rod.position_collection.copy()
    q0 = rod.director_collection.copy()
    h = length / elements
    t0 = np.float64(0.0)

    def accelerations() -> NDArray[np.float64]:
        rod.compute_internal_forces_and_torques(t0)
        rod.update_accelerations(t0, t0)
        return np.concatenate(
            [
                rod.acceleration_collection[:, 1:].ravel(order="F"),
                rod.alpha_collection[:, 1:].ravel(order="F"),
            ]
        )

    n_pos = 3 * elements  # nodes 1..n
    n_rot = 3 * (elements - 1)  # elements 1..n-1
    jac = np.zeros((n_pos + n_rot, n_pos + n_rot))
    for col in range(n_pos + n_rot):
        columns = []
        for sign in (1.0, -1.0):
            rod.position_collection[:] = x0
            rod.director_collection[:] = q0
            if col < n_pos:
                node, axis = 1 + col // 3, col % 3
                rod.position_collection[axis, node] += sign * eps * h
                step = eps * h
            else:
                elem, axis = 1 + (col - n_pos) // 3, (col - n_pos) % 3
                omega = np.zeros((3, 1))
                omega[axis, 0] = sign * eps
                rot = _get_rotation_matrix(np.float64(1.0), omega)
                rod.director_collection[..., elem] = rot[..., 0] @ q0[..., elem]
                step = eps
            columns.append(accelerations())
        jac[:, col] = (columns[0] - columns[1]) / (2.0 * step)
    rod.position_collection[:] = x0
    rod.director_collection[:] = q0
    omega_sq = -np.linalg.eigvals(jac).real
    return np.sqrt(np.sort(np.clip(omega_sq, 0.0, None)))


def stability_limit(*rod: float, **options: float) -> float:
    """Linear stability limit 2/ω_max (ps) of ``PositionVerlet`` for this rod.

    Arguments as for :func:`linearised_frequencies` (elements, bending_stiffness, mass_per_length,
    axial_stiffness, length, poisson_ratio = 0.5). ω_max is the largest frequency it returns; measured
    sharp: runs at 0.99× the limit stay bounded, at 1.01× they blow up within a fraction of a period
    (19, 39, 79 elements).
    """
    return 2.0 / float(linearised_frequencies(*rod, **options)[-1])


def zero_crossing_frequency(t: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Angular frequency (rad/unit of t) of an oscillation from its zero crossings.

    Each sign change is located by the root of the cubic through the four samples around it
    (linear interpolation where fewer are available), refined by Newton from the linear root. The
    frequency is π·(K − 1)/(t_K − t_1) over all K crossings, i.e. averaged over the whole record;
    the mean of ``y`` is not removed (a free vibration about 0 is assumed). Needs ≥ 2 crossings.
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    idx = np.nonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))[0]
    idx = idx[y[idx] != 0.0]  # y exactly 0 at a sample: counted once, by the next pair
    crossings: list[float] = []
    for i in idx:
        t_lin = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
        if i >= 1 and i + 2 < len(t):
            tt = t[i - 1 : i + 3] - t[i]
            coeffs = np.polyfit(tt, y[i - 1 : i + 3], 3)
            deriv = np.polyder(coeffs)
            root = t_lin - t[i]
            for _ in range(8):
                root -= np.polyval(coeffs, root) / np.polyval(deriv, root)
            if tt[1] - 1e-9 * (tt[2] - tt[1]) <= root <= tt[2] * (1 + 1e-9):
                crossings.append(t[i] + root)
                continue
        crossings.append(t_lin)
    if len(crossings) < 2:
        raise ValueError("fewer than two zero crossings: record longer than half a period")
    return math.pi * (len(crossings) - 1) / (crossings[-1] - crossings[0])


def run_pyelastica_cantilever(
    elements: int,
    periods: float,
    bending_stiffness: float,
    mass_per_length: float,
    axial_stiffness: float,
    length: float,
    tip_amplitude: float,
    mode: int = 1,
    dt: float | None = None,
) -> dict:
    """Free vibration of a clamped–free PyElastica Cosserat rod released from EB mode ``mode``.

    Parameters (project units)
    --------------------------
    elements: number of rod elements n (nodes n + 1); element length h = L/n.
    periods: integration time in periods of the EB frequency, T = periods·2π/ωₙ.
    bending_stiffness: B = E·I in aJ·nm.
    mass_per_length: ρA in zg/nm.
    axial_stiffness: EA in nN.
    length: L in nm.
    tip_amplitude: initial transverse (y) tip displacement in nm; the rod starts at rest.
    mode: EB mode number of the initial shape (1-based).
    dt: time step in ps; default ``DEFAULT_DT_SAFETY`` × the linear stability limit 2/ω_max.

    Returns
    -------
    dict with
      ``wall_time_s``: wall time of the stepping loop only (s; rod set-up, stability analysis and a
      numba warm-up excluded; the per-step tip read-out is included),
      ``steps``, ``dt`` (ps), ``frequency`` (measured, rad/ps), ``frequency_error`` |ω/ωₙ − 1|,
      ``elements``, and in addition ``frequency_eb`` (rad/ps), ``dt_limit`` (ps, 2/ω_max of the
      linearised rod, computed only when ``dt`` is None, else NaN) and ``tip_final`` (nm).
    """
    import elastica as ea

    section = _section(bending_stiffness, axial_stiffness, mass_per_length, 0.5)
    omega_eb = eb_frequency(mode, bending_stiffness, mass_per_length, length)
    dt_limit = float("nan")
    if dt is None:
        dt_limit = stability_limit(elements, bending_stiffness, mass_per_length, axial_stiffness, length)
        dt = DEFAULT_DT_SAFETY * dt_limit
    final_time = periods * 2.0 * math.pi / omega_eb
    steps = int(math.ceil(final_time / dt))

    class _Simulator(ea.BaseSystemCollection, ea.Constraints):
        pass

    def build(bent: bool) -> tuple[Any, Any]:
        sim = _Simulator()
        rod = _make_rod(elements, length, section)
        if bent:
            positions, directors = _mode_shape_state(elements, length, tip_amplitude, mode)
            rod.position_collection[:] = positions
            rod.director_collection[:] = directors
        sim.append(rod)
        sim.constrain(rod).using(
            ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,)
        )
        sim.finalize()
        return sim, rod

    stepper = ea.PositionVerlet()
    # Warm-up: compile/load numba kernels on a throwaway system so the timed loop is steady-state.
    warm_sim, _ = build(bent=False)
    t_warm = np.float64(0.0)
    for _ in range(3):
        t_warm = stepper.step(warm_sim, t_warm, np.float64(dt))

    sim, rod = build(bent=True)
    position = rod.position_collection  # view into the finalized memory block
    tip = np.empty(steps + 1)
    tip[0] = position[1, -1]
    sim_time = np.float64(0.0)
    dt64 = np.float64(dt)
    start = time.perf_counter()
    for k in range(1, steps + 1):
        sim_time = stepper.step(sim, sim_time, dt64)
        tip[k] = position[1, -1]
    wall = time.perf_counter() - start
    # Free vibration cannot grow: a tip beyond 5× its initial amplitude means dt is past the limit.
    if not np.all(np.isfinite(tip)) or np.max(np.abs(tip)) > 5.0 * abs(tip_amplitude):
        raise FloatingPointError(f"PyElastica run diverged (dt = {dt} ps, linear limit {dt_limit} ps)")

    times = dt * np.arange(steps + 1)
    omega = zero_crossing_frequency(times, tip)
    return {
        "wall_time_s": wall,
        "steps": steps,
        "dt": float(dt),
        "frequency": omega,
        "frequency_error": abs(omega / omega_eb - 1.0),
        "elements": elements,
        "frequency_eb": omega_eb,
        "dt_limit": dt_limit,
        "tip_final": float(tip[-1]),
    }
