"""Issue 13, the backbone row: B_eff/B of a one-mode reduction, cells against the sharp boundary, by mesh.

The undamped ring-down of the full beam does not settle with the step (docs/benchmarks.md, "node
crossings without a jump"), and the periodic orbits of the full sharp step form a family that is only
piecewise smooth ("periodic orbits with the sharp step"). This script measures a backbone that is
well posed on every mesh: the free vibration of the beam held to its linear mode 1 (energetic law,
20-walled 200 nm cantilever, as the main job):

- the transverse DOFs are a φ₁ (φ₁ the mesh's own linear mode 1, a the tip deflection, nm); the axial
  DOFs are in equilibrium at each a (so they follow quasi-statically), and so is the phase: the
  cells' relaxed energy w** at the Gauss points, or the sharp boundary at the least energy over all
  elements (``MechanicalSystem.initial_phase``) with the axial DOFs relaxed on the sharp energy;
- the reduced Lagrangian ½ m(a) ȧ² − V(a), with V(a) the elastic energy on that path and
  m(a) = q'(a)ᵀ M q'(a) (the axial DOFs' motion included, q' by central differences);
- its period at amplitude A, T = 4 ∫₀^A √(m / (2 (V(A) − V(a)))) da, by composite Gauss–Legendre in
  θ (a = A sin θ); B_eff/B = (2π / (T ω₁))², ω₁ the mesh's linear frequency.

This is not the full beam's backbone: the higher modes are held at zero (the library's reduced
shooting with ``modes`` is the multi-mode analogue for the cells). It is a definition of the row
that converges, offered for the issue's author to accept or not.

Printed: for each representation, mesh and amplitude, B_eff/B, the quadrature's own error (the same
integral on half the panels), the axial relaxation's largest residual, and the difference from the
finest sharp mesh with the fitted mesh order.

Usage: python analysis/reduced_backbone.py [--elements 4 8 16 32] [--amplitudes 25 39] [--panels 128]
"""

from __future__ import annotations

import argparse
import itertools
import time

import jax
import jax.numpy as jnp
import numpy as np

import dynelastica as d
from dynelastica import transverse_modes

TUBE = d.Tube.from_preset("20-walled")
LENGTH = 200.0
#: Newton iterations of the axial relaxation (a fixed count, so that it vmaps; its residual is printed)
AXIAL_ITERATIONS = 12
#: the relative step of the central difference for q'(a)
DIFFERENCE = 1e-5


def reduced_model(boundaries: str, elements: int):
    """(path, ω₁): ``path(a)`` → (V(a) aJ, q(a), largest axial residual) at tip amplitudes ``a``."""
    system = d.dynamic_beam(TUBE, "energetic", LENGTH, elements, boundaries=boundaries)
    beam = system.beam
    omega, shapes = transverse_modes(beam)
    tip = int(np.flatnonzero(beam.free == 4 * elements + 1)[0])
    phi = jnp.asarray(shapes[:, 0] / shapes[tip, 0])
    axial = jnp.asarray(np.flatnonzero(np.isin(beam.free % 4, (0, 2))))
    rest = beam.rest()
    sharp = boundaries == "sharp"

    def phase_at(q):
        return system.initial_phase(q) if sharp else None

    def energy(x, q, phase):
        return system.elastic_energy(q.at[axial].set(x), phase)

    def relaxed(a):
        # Newton on the axial DOFs, the phase placed again at each iterate (for the sharp boundary
        # z = z*(q) at its least energy; at fixed z the Hessian in x leaves out z's response, so the
        # iteration contracts linearly, by the coupling)
        q = (rest + a * phi).at[axial].set(rest[axial])

        def step(_, q):
            phase = phase_at(q)
            x = q[axial]
            g = jax.grad(energy)(x, q, phase)
            k = jax.hessian(energy)(x, q, phase)
            return q.at[axial].set(x - jnp.linalg.solve(k, g))

        q = jax.lax.fori_loop(0, AXIAL_ITERATIONS, step, q)
        phase = phase_at(q)
        residual = jnp.max(jnp.abs(jax.grad(energy)(q[axial], q, phase))) / beam.axial_stiffness
        return system.elastic_energy(q, phase), q, residual

    return jax.jit(jax.vmap(relaxed)), float(omega[0]), np.asarray(beam.mass_matrix())


def period(path, mass, amplitude: float, panels: int, nodes: int = 4):
    """(T ps, largest axial residual) of the reduced model at ``amplitude`` nm."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.linspace(0.0, 0.5 * np.pi, panels + 1)
    mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * (edges[1:] - edges[:-1])
    theta = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    weights = (half[:, None] * w[None, :]).ravel()
    a = amplitude * np.sin(theta)
    delta = DIFFERENCE * amplitude
    points = np.concatenate([a, a - delta, a + delta, [amplitude]])
    v, q, residual = (np.asarray(r) for r in path(jnp.asarray(points)))
    n = a.size
    tangent = (q[2 * n : 3 * n] - q[n : 2 * n]) / (2.0 * delta)
    m = np.einsum("ki,ij,kj->k", tangent, mass, tangent)
    drop = v[-1] - v[:n]
    integrand = amplitude * np.cos(theta) * np.sqrt(m / (2.0 * drop))
    return 4.0 * float(np.sum(weights * integrand)), float(np.max(residual))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32])
    parser.add_argument("--amplitudes", type=float, nargs="+", default=[25.0, 39.0])
    parser.add_argument("--panels", type=int, default=128, help="Gauss panels in θ (4 nodes each)")
    parser.add_argument("--representations", nargs="+", default=["cells", "sharp"])
    args = parser.parse_args()
    rows = {}
    print(
        f"one-mode reduced backbone, 20-walled {LENGTH:g} nm cantilever, energetic law; {args.panels} panels"
        f" × 4 Gauss nodes in θ (quadrature error: against {args.panels // 2} panels)"
    )
    print(
        f"{'boundaries':>10} {'el':>3} {'A nm':>5} {'B_eff/B':>13} {'quadrature':>10} {'axial res':>9} {'wall s':>6}"
    )
    for boundaries in args.representations:
        for n in args.elements:
            start = time.perf_counter()
            path, omega1, mass = reduced_model(boundaries, n)
            for amplitude in args.amplitudes:
                t, residual = period(path, mass, amplitude, args.panels)
                t_half, _ = period(path, mass, amplitude, args.panels // 2)
                ratio = (2.0 * np.pi / (t * omega1)) ** 2
                quadrature = abs(ratio - (2.0 * np.pi / (t_half * omega1)) ** 2)
                rows[boundaries, n, amplitude] = ratio
                print(
                    f"{boundaries:>10} {n:3d} {amplitude:5.1f} {ratio:13.10f} {quadrature:10.1e} {residual:9.1e}"
                    f" {time.perf_counter() - start:6.1f}",
                    flush=True,
                )
    finest = max(args.elements)
    if "sharp" not in args.representations:
        return
    print(f"\ndifference from sharp {finest} elements, and the fitted order between successive meshes")
    for boundaries in args.representations:
        for amplitude in args.amplitudes:
            errors = [
                abs(rows[boundaries, n, amplitude] - rows["sharp", finest, amplitude]) for n in args.elements
            ]
            text = " ".join(f"{n}: {e:.2e}" for n, e in zip(args.elements, errors, strict=True))
            pairs = list(zip(args.elements, errors, strict=True))
            orders = [
                np.log(e0 / e1) / np.log(n1 / n0)
                for (n0, e0), (n1, e1) in itertools.pairwise(pairs)
                if e0 > 0 and e1 > 0
            ]
            print(
                f"{boundaries:>10} A = {amplitude:g} nm: {text}; orders "
                + " ".join(f"{o:.2f}" for o in orders)
            )


if __name__ == "__main__":
    main()
