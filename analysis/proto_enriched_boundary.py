"""Issue 13 design study: does an element enriched with a curvature jump hold a sharp phase boundary?

A static prototype, not yet part of the library. A cantilever (energetic law, relaxed energy w**)
under a dead transverse tip force P past rippling has one phase boundary at s_b where |M| = M₀; the
curvature jumps there from κ₂ (rippled, s < s_b) to κ₁ (smooth). Two discrete equilibria are
compared on the same Hermite meshes:

- **cell** (today's dynamic beam): w** sampled at 4 Gauss points per element; the element holding
  s_b smears the jump over the Maxwell plateau (``d.static_equilibrium``);
- **enriched**: the element e holding s_b gets r(s) += Σ_k c_k (ψ_k − I_h ψ_k)(s), c_k ∈ R², with
  ψ₂ = ½ (s − s_b)₊² (and ψ₃ = (s − s_b)₊³/6 with two jumps); I_h is the element's Hermite
  interpolant, so the enrichment and its slope vanish at both nodes and the field stays C¹. r'' then
  jumps by c₂ at s_b (and r''' by c₃). The element is integrated with 4 Gauss points on each side of
  s_b, each side with its own branch energy, and s_b itself is a coordinate: the equilibrium makes
  the energy stationary in (q, c, s_b), i.e. the Eshelby driving force at s_b vanishes (f = 0, the
  energetic law).

It first prints the linear mode-1 rippling onset two ways (the most bent Gauss point, and the clamp
node, reaching M₀), then for each mesh the tip deflection, s_b and the curvatures on both sides of
s_b, the errors against the finest enriched mesh, and the fitted mesh orders. An independent
reference is the static elastica (``d.TipLoad``, inextensible; the extensible beam differs from it
by O(P/EA)).

Measured (2026-12-21, P = 1.5 M₀/L, L = 200 nm; errors against 32 elements of the two-jump
enrichment; relative for the tip deflection, nm for s_b):

    elements   cell tip   one jump: tip   s_b     two jumps: tip   s_b
       4       2.4e-2          4.8e-3    0.56          3.5e-3     0.14
       8       3.3e-3          6.3e-4    0.22          1.1e-4     2.4e-3
      16       (failed)         2.1e-4    0.11          2.4e-6     3.6e-5
    fitted order               2.25      1.2           5.3        6.0

- **One jump** (of r'' only, ``--jumps 1``): s_b converges at order ~1.2 and the curvature just
  left of s_b stays 1.5 % above κ₂ at 32 elements. The exact curvature also has a jump of slope
  there (κ' = M'/w''(κ) differs between the branches), which a jump of r'' with a continuous r'''
  cannot hold, so the one-sided curvatures that the stationarity in s_b balances are first order.
- **Two jumps** (of r'' and r''', ``--jumps 2``, the default): each side of s_b is then its own
  cubic, joined C¹ at s_b: the same space as a Hermite node that follows the boundary. The
  curvatures at s_b reach κ₂ and κ₁ (to 5e-5 at 32 elements), and the tip deflection and s_b
  converge at order 5–6. At 8 elements the tip is 30× more accurate than the cell representation's.
- The cell equilibrium (``d.static_equilibrium``, 100 load increments) fails at 16 and 32 elements
  (Newton and Dogleg cycle on the Maxwell plateau).
- The finest enriched mesh differs from the inextensible elastica by 5.7e-4 (tip) and 1.3e-2 nm
  (s_b): the beam's extensibility (EA = 1.09e5 nN). The harmonic law on the same beam differs from
  its elastica by 2.0e-4, and is converged to 1e-7 at 8 elements.
- The enrichment degenerates as s_b nears a node (both functions vanish there), so s_b is sought
  at least 2 % of an element from the nodes; a dynamic version would move to the node itself.

- ``--relaxed-exact`` adds the issue's third design: the relaxed energy w** with its kinks at κ₁ and
  κ₂ integrated exactly inside each element (no enrichment). Measured (P = 1.5 M₀/L): tip errors
  2.4e-2, 4.0e-3, 1.2e-3, 1.4e-3 on 4/8/16/32 elements, rippled length ∫λ ds off s_b by −7.4, +2.9,
  −0.37, +0.70 nm: it stalls at ~1e-3 (a curvature smooth inside an element cannot hold the jump).

Usage: python analysis/proto_enriched_boundary.py [--elements 4 8 16 32] [--load 1.5] [--relaxed-exact]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

import dynelastica as d
import dynelastica.resonance as dr

_GX, _GW = np.polynomial.legendre.leggauss(4)
G_XI, G_W = 0.5 * (_GX + 1.0), 0.5 * _GW
#: s_b is sought this fraction of an element away from its nodes (the enrichment degenerates there)
MARGIN = 0.02


def _hermite_derivatives(x, h):
    """dN, d2N (…, 4) of the element's Hermite basis at local arc length x ∈ [0, h] (traced)."""
    xi = x / h
    dn = jnp.stack(
        [(-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / h, -2 * xi + 3 * xi**2], -1
    )
    d2n = jnp.stack([(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2, (-2 + 6 * xi) / h], -1)
    return dn, d2n


def _density(beam, d1, d2, rippled):
    """½EA ε² + w_branch(κ) with the rippled branch C|κ|^a where ``rippled`` (a bool or a mask) or the
    smooth ½Bκ². The rippled branch is evaluated at a safe curvature (κ₂) where it is not used: its
    second derivative is infinite at κ = 0, and 0 × ∞ would make the Hessian NaN."""
    stretch = jnp.sqrt(jnp.sum(d1**2, -1))
    curvature = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / stretch**3
    safe = jnp.where(rippled, curvature, beam.bending.maxwell_curvatures[1])
    w = jnp.where(rippled, beam.bending.rippled_energy(safe), beam.bending.smooth_energy(curvature))
    return 0.5 * beam.axial_stiffness * (stretch - 1.0) ** 2 + w, curvature


def _enriched_element(beam, dofs, xb, c):
    """Energy (aJ) and the curvatures at both sides of s_b of the enriched element (nodes' DOFs ``dofs``
    (2, 4), boundary at local arc length ``xb``); rippled on the left. ``c`` (2,) is the jump of r''
    (ψ₂ = ½ (s − s_b)₊²); ``c`` (4,) adds the jump of r''' (ψ₃ = (s − s_b)₊³/6)."""
    h = beam.mesh.element_length
    coef = jnp.stack([dofs[0, 0:2], dofs[0, 2:4], dofs[1, 0:2], dofs[1, 2:4]])  # (4 basis, 2 comps)
    c = c.reshape(-1, 2)
    r = h - xb
    # ψ_k and ψ_k' at the right node (both 0 at the left): k = 2, 3
    ends = [(0.5 * r**2, r), (r**3 / 6.0, 0.5 * r**2)][: c.shape[0]]

    def side(x, right):
        dn, d2n = _hermite_derivatives(x, h)
        d1, d2 = dn @ coef, d2n @ coef
        u = x - xb if right else 0.0 * x
        own = [(u, 1.0 if right else 0.0), (0.5 * u**2, u)]  # ψ_k', ψ_k'' on this side
        for k, (psi_h, dpsi_h) in enumerate(ends):
            i1 = dn[..., 2] * psi_h + dn[..., 3] * dpsi_h  # (I_h ψ_k)'
            i2 = d2n[..., 2] * psi_h + d2n[..., 3] * dpsi_h  # (I_h ψ_k)''
            d1 = d1 + (own[k][0] - i1)[..., None] * c[k]
            d2 = d2 + (own[k][1] - i2)[..., None] * c[k]
        return _density(beam, d1, d2, rippled=not right)

    left_x, right_x = xb * G_XI, xb + (h - xb) * G_XI
    (wl, _), (wr, _) = side(left_x, False), side(right_x, True)
    energy = xb * jnp.sum(G_W * wl) + (h - xb) * jnp.sum(G_W * wr)
    (_, kl), (_, kr) = side(jnp.asarray([xb]), False), side(jnp.asarray([xb]), True)
    return energy, kl[0], kr[0]


def _scales(xb, h, count):
    """Amplitude scales: the enrichment's stiffness vanishes like xb (h − xb) at the element's ends."""
    base = 1.0 / jnp.sqrt(xb * (h - xb) / h**2)
    return jnp.repeat(jnp.stack([base, base / h][:count]), 2)


def enriched_potential(beam, element, force, z, sb, count=1):
    """Π(q, c; s_b) = U − P y_tip with z = (q, c) (c: ``count`` 2-vector amplitudes); ``element``
    holds s_b; rippled on [0, s_b]."""
    q, c = z[: -2 * count], z[-2 * count :]
    nodal = beam.assemble(q)
    _, d1, d2 = beam.mesh.interpolate(nodal, G_XI)
    h = beam.mesh.element_length
    index = jnp.arange(beam.mesh.elements)[:, None] + jnp.zeros((1, G_XI.size), int)
    w, _ = _density(beam, d1, d2, rippled=index < element)
    per_element = h * jnp.sum(w * G_W[None, :], axis=1)
    xb = sb - element * h
    enriched, _, _ = _enriched_element(beam, nodal[element : element + 2], xb, _scales(xb, h, count) * c)
    u = jnp.sum(per_element) - per_element[element] + enriched
    return u - force * nodal[-1, 1]


def solve_enriched(beam, force, q0, sb0, count=1):
    """Equilibrium in (q, c) at each s_b (Newton), and s_b where ∂Π/∂s_b = 0 (the driving force
    vanishes: the energetic law), by a bracketed root in the element holding it, relocating the
    element while the root lies outside it. Returns (z, s_b, converged, element)."""
    h = beam.mesh.element_length
    state = {"z": jnp.concatenate([q0, jnp.zeros(2 * count)])}
    element = int(np.clip(np.floor(sb0 / h), 0, beam.mesh.elements - 1))

    def compiled(element):
        potential = lambda z, sb: enriched_potential(beam, element, force, z, sb, count)  # noqa: E731
        grad_s = jax.jit(jax.grad(potential, argnums=1))

        @jax.jit
        def solve(z0, sb):
            # plain Newton, a fixed 30 iterations (converges in ~6 from the harmonic equilibrium);
            # optimistix's Newton stopped on its update-size test before the roundoff floor here
            def body(_, z):
                g = jax.grad(potential)(z, sb)
                step = -jnp.linalg.solve(jax.hessian(potential)(z, sb), g)
                pi0 = potential(z, sb)

                def worse(alpha):  # backtrack while Π does not decrease (or is not finite)
                    trial = potential(z + alpha * step, sb)
                    return (alpha > 1e-4) & ~(trial <= pi0 + 1e-12 * jnp.abs(pi0))

                alpha = jax.lax.while_loop(worse, lambda a: 0.5 * a, jnp.asarray(1.0))
                return z + alpha * step

            z = jax.lax.fori_loop(0, 30, body, z0)
            update = jnp.max(jnp.abs(body(0, z) - z))  # nm (slopes: 1), at the roundoff floor
            return z, jnp.isfinite(update) & (update < 1e-8)

        return solve, grad_s

    def inner(solve, sb):
        z, ok = solve(state["z"], jnp.asarray(sb))
        return z, bool(ok)

    for _ in range(beam.mesh.elements):
        solve, grad_s = compiled(element)
        lo, hi = element * h + MARGIN * h, (element + 1) * h - MARGIN * h

        def g(sb, solve=solve, grad_s=grad_s):
            z, ok = inner(solve, sb)
            if not ok:
                raise RuntimeError(f"inner equilibrium failed at s_b = {sb}")
            state["z"] = z
            return float(grad_s(z, sb))

        g_lo, g_hi = g(lo), g(hi)
        if g_lo > 0 and g_hi > 0:  # Π*(s_b) increasing: the root is to the left
            element -= 1
            continue
        if g_lo < 0 and g_hi < 0:
            element += 1
            continue
        for _ in range(200):  # secant-bisection (Illinois) on g(s_b)
            mid = hi - g_hi * (hi - lo) / (g_hi - g_lo)
            g_mid = g(mid)
            if (g_mid > 0) == (g_hi > 0):
                hi, g_hi, g_lo = mid, g_mid, 0.5 * g_lo
            else:
                lo, g_lo, hi, g_hi = hi, g_hi, mid, g_mid
            if abs(hi - lo) < 1e-12 * h or g_mid == 0.0:
                break
        return state["z"], mid, True, element  # the last g() solved at mid
    return state["z"], float("nan"), False, element


def relaxed_exact_tip(beam, force, sub=64, increments=80):
    """The third design of issue 13, statically: the relaxed energy w** integrated finely in each
    element (``sub`` Gauss cells of 4 points per element, so that the kinks of w** at κ₁ and κ₂ cost
    ~(1/sub)² of a cell's error; ``--sub 64`` and ``--sub 256`` agree to 2e-7 at 8 elements), the equilibrium under the
    tip force by load increments and Newton with backtracking. Returns (tip deflection, rippled
    length ∫ λ ds, the last residual norm)."""
    gx, gw = np.polynomial.legendre.leggauss(4)
    xi = ((np.arange(sub)[:, None] + 0.5 * (gx[None] + 1)) / sub).ravel()
    weights = np.tile(0.5 * gw / sub, sub)
    k1, k2 = beam.bending.maxwell_curvatures

    def strains(q):
        _, d1, d2 = beam.mesh.interpolate(beam.assemble(q), xi)
        stretch = jnp.sqrt(jnp.sum(d1**2, -1))
        return stretch, (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / stretch**3

    def potential(q, load):
        stretch, kappa = strains(q)
        density = 0.5 * beam.axial_stiffness * (stretch - 1.0) ** 2 + beam.bending.relaxed_energy(kappa)
        return beam.mesh.element_length * jnp.sum(density * weights) - load * force * beam.tip(q)[1]

    grad, hess, value = (jax.jit(f(potential)) for f in (jax.grad, jax.hessian, lambda f: f))
    q = beam.rest()
    for load in np.linspace(1.0 / increments, 1.0, increments):
        for _ in range(100):
            g = grad(q, load)
            step = -jnp.linalg.solve(hess(q, load), g)
            p0, alpha = value(q, load), 1.0
            while (
                value(q + alpha * step, load) > p0 + 1e-4 * alpha * (g @ step) + 1e-13 * abs(p0)
                and alpha > 1e-10
            ):
                alpha *= 0.5
            q = q + alpha * step
            if abs(g @ step) < 1e-12 * abs(p0):
                break
    _, kappa = strains(q)
    fraction = jnp.clip((jnp.abs(kappa) - k1) / (k2 - k1), 0.0, 1.0)
    rippled = beam.mesh.element_length * jnp.sum(fraction * weights)
    return float(beam.tip(q)[1]), float(rippled), float(jnp.linalg.norm(grad(q, 1.0)))


def onset_table(elements, length: float) -> None:
    """The rippling onset of the linear mode 1 (energetic law): today's ``dr.rippling_amplitude`` (the
    most bent Gauss point reaches M₀) against the amplitude at which the clamp node does, which is
    where a sharp boundary nucleates (M = B κ(0) for a beam straight at rest)."""
    tube = d.Tube.from_preset("20-walled")
    rows = []
    for n in elements:
        system = d.dynamic_beam(tube, "energetic", length, n)
        beam = system.beam
        q = d.mode_state(beam, 1, 1.0)  # 1 nm at the tip; the linear mode scales
        nodal, h = beam.assemble(q), beam.mesh.element_length
        a, b = nodal[0], nodal[1]
        d2 = (-6 * a[0:2] - 4 * h * a[2:4] + 6 * b[0:2] - 2 * h * b[2:4]) / h**2  # r''(0)
        kappa = float((a[2] * d2[1] - a[3] * d2[0]) / jnp.linalg.norm(a[2:4]) ** 3)
        m0, stiffness = float(beam.bending.maxwell_moment), float(beam.bending.bending_stiffness)
        rows.append((n, float(dr.rippling_amplitude(system)), m0 / (stiffness * kappa)))
    print(f"rippling onset of mode 1, 20-walled, L = {length:g} nm; errors against {rows[-1][0]} elements")
    print(f"{'el':>4} {'Gauss point nm':>15} {'error':>9} {'clamp node nm':>14} {'error':>9}")
    for n, gauss, node in rows:
        print(
            f"{n:>4} {gauss:15.6f} {gauss / rows[-1][1] - 1:9.2e} {node:14.8f} {node / rows[-1][2] - 1:9.2e}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32])
    parser.add_argument("--load", type=float, default=1.5, help="P L / M0")
    parser.add_argument("--length", type=float, default=200.0)
    parser.add_argument(
        "--jumps",
        type=int,
        default=2,
        choices=(1, 2),
        help="1: a jump of r'' only; 2: also of its derivative",
    )
    parser.add_argument(
        "--relaxed-exact",
        action="store_true",
        help="also the relaxed energy integrated exactly in each element (the issue's third design)",
    )
    parser.add_argument("--sub", type=int, default=64, help="--relaxed-exact: Gauss cells per element")
    args = parser.parse_args()
    onset_table([*args.elements, 2 * args.elements[-1]], args.length)
    tube = d.Tube.from_preset("20-walled")
    bending = d.PhaseTransformingBending.from_tube(tube)
    m0 = float(bending.maxwell_moment)
    k1, k2 = (float(k) for k in bending.maxwell_curvatures)
    length = args.length
    force = args.load * m0 / length
    print(
        f"20-walled, L = {length:g} nm, tip force P = {args.load:g} M0/L = {force:.6g} nN, energetic (w**), {args.jumps} jump(s)"
    )
    rows = []
    for n in args.elements:
        start = time.perf_counter()
        system = d.dynamic_beam(
            tube, "energetic", length, n, loads=[d.NodalForce([0.0, 1.0], d.Constant(force))]
        )
        beam = system.beam
        try:
            q_cell = d.static_equilibrium(system, substeps=100)
            cell_tip = float(beam.tip(q_cell)[1])
        except d.SolverError:  # Newton and Dogleg cycle on the Maxwell plateau
            cell_tip = float("nan")
        t_cell = time.perf_counter() - start
        exact = relaxed_exact_tip(beam, force, args.sub) if args.relaxed_exact else (float("nan"),) * 3
        start = time.perf_counter()
        guess = d.static_equilibrium(
            d.dynamic_beam(tube, "harmonic", length, n, loads=[d.NodalForce([0.0, 1.0], d.Constant(force))])
        )
        count = args.jumps
        z, sb, ok, element = solve_enriched(beam, force, guess, length - m0 / force, count)
        q = z[: -2 * count]
        t_enr = time.perf_counter() - start
        h = beam.mesh.element_length
        xb = sb - element * h
        c = z[-2 * count :] * _scales(xb, h, count)
        _, kl, kr = _enriched_element(beam, beam.assemble(q)[element : element + 2], xb, c)
        rows.append(
            dict(
                n=n,
                cell_tip=cell_tip,
                tip=float(beam.tip(q)[1]),
                sb=float(sb),
                kl=float(kl),
                kr=float(kr),
                ok=ok,
                t_cell=t_cell,
                exact_tip=exact[0],
                exact_rippled=exact[1],
                exact_residual=exact[2],
                t_enr=t_enr,
            )
        )
        r = rows[-1]
        print(
            f"  {n:3d} el: cell tip {cell_tip:.9f} | enriched tip {r['tip']:.9f}, s_b {r['sb']:.7f} "
            f"(element {element}), κ⁻/κ₂ {r['kl'] / k2:.6f}, κ⁺/κ₁ {r['kr'] / k1:.6f}, converged {ok} "
            f"[{t_cell:.1f} s, {t_enr:.1f} s]",
            flush=True,
        )
    ref = rows[-1]
    elastica = d.solve_static(d.TipLoad(length), d.material(tube, "energetic"), d.LoadPath("force", [force]))
    el_tip = float(np.asarray(elastica.deflection)[0])
    el_sb = float(np.asarray(elastica.extras["boundary_arclength"])[0])
    print(
        f"static elastica (inextensible): tip {el_tip:.9f} nm, s_b {el_sb:.7f} nm; finest enriched "
        f"differs by {abs(ref['tip'] - el_tip) / abs(el_tip):.2e} (tip), {abs(ref['sb'] - el_sb):.2e} nm (s_b)"
    )
    print(f"errors against the finest enriched mesh ({ref['n']} elements)")
    print(f"{'el':>4} {'cell tip err':>13} {'enr tip err':>12} {'s_b err nm':>11}")
    ns = np.array([r["n"] for r in rows[:-1]], dtype=float)
    ec = np.array([abs(r["cell_tip"] - ref["tip"]) / abs(ref["tip"]) for r in rows[:-1]])
    ee = np.array([abs(r["tip"] - ref["tip"]) / abs(ref["tip"]) for r in rows[:-1]])
    es = np.array([abs(r["sb"] - ref["sb"]) for r in rows[:-1]])
    for i, r in enumerate(rows[:-1]):
        print(f"{r['n']:>4} {ec[i]:13.3e} {ee[i]:12.3e} {es[i]:11.3e}")
    if args.relaxed_exact:
        print(
            "relaxed energy, exact quadrature: errors against the finest enriched mesh (tip relative; ∫λ ds − s_b, nm)"
        )
        for r in rows:
            print(
                f"{r['n']:>4} tip {r['exact_tip']:.9f} ({abs(r['exact_tip'] - ref['tip']) / abs(ref['tip']):.3e}), "
                f"rippled length {r['exact_rippled']:.6f} ({r['exact_rippled'] - ref['sb']:+.3e}), "
                f"|residual| {r['exact_residual']:.1e} nN"
            )
    for name, e in (("cell tip", ec), ("enriched tip", ee), ("s_b", es)):
        keep = np.isfinite(e) & (e > 0)
        if keep.sum() >= 2:
            print(f"  fitted order {name}: {-np.polyfit(np.log(ns[keep]), np.log(e[keep]), 1)[0]:.2f}")


if __name__ == "__main__":
    main()
