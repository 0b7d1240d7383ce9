"""Indentation of a forest of vertical tubes by a rigid three-sided pyramid (docs/model.md §5).

Tubes of length L stand clamped on a substrate at the sites of a hexagonal lattice (density ρ,
spacing a = √(2/(√3 ρ))). The pyramid's axis is vertical; each face makes the half-angle h with it, so
at height z above the apex a face lies at the horizontal distance (z − z_apex)·tan h from the axis
along its outward normal n_k (azimuths rotation + 0°, 120°, 240°). A tube at horizontal position r
belongs to the face that maximises ρ_i = r·n_k (frictionless contact at its free end only, as in Arroyo
& Arias 2008). At penetration d (apex at height L − d) the gap closes when
g_i = d sin h − ρ_i cos h > 0; the face then pushes the tip with a force N_i normal to the face,
(cos h) n_k − (sin h) e_z: in the tube's own plane a dead tip load at ψ = 90° + h from its axis, whose
tip slides on the face, i.e. whose tip displacement along the load direction equals g_i. Each touching
tube is solved as a tip-loaded elastica (``_elastica.py``), all tubes at once (vmap), along the path
(scan, the phase state of every tube carried). The indenter force is the vertical resultant Σ N_i sin h.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._errors import DynelasticaError, check_positive
from .._jax import compiled
from . import _elastica
from .base import AbstractStaticProblem, PathSolution, Shapes


def lattice_sites(density: float, radius: float, offset=(0.0, 0.0), rotation: float = 0.0):
    """Horizontal positions (nm) of hexagonal-lattice sites within ``radius`` of the pyramid axis.

    ``density`` in tubes/nm²; ``offset`` is the axis position relative to a lattice site; the face
    normals are at ``rotation`` + 0°, 120°, 240° (degrees). Returns (positions (n, 2), ρ (n,), face (n,)).
    """
    a = math.sqrt(2.0 / (math.sqrt(3.0) * density))
    n = int(radius / a) + 3
    i, j = np.meshgrid(np.arange(-2 * n, 2 * n + 1), np.arange(-2 * n, 2 * n + 1), indexing="ij")
    sites = np.stack([a * (i + 0.5 * j), a * (math.sqrt(3) / 2) * j], -1).reshape(-1, 2) - np.asarray(offset)
    sites = sites[np.hypot(sites[:, 0], sites[:, 1]) <= radius]
    angles = np.deg2rad(rotation + np.array([0.0, 120.0, 240.0]))
    normals = np.stack([np.cos(angles), np.sin(angles)], -1)
    projections = sites @ normals.T
    return sites, projections.max(axis=1), projections.argmax(axis=1)


class Forest(AbstractStaticProblem):
    """Forest indentation (docs/model.md §5).

    Attributes:
        length: tube length L, nm (default 500).
        density: tubes per nm² (default 2e-4 = 200 per µm²).
        half_angle: degrees between the pyramid axis and each face (default 30).
        apex_offset: pyramid axis relative to a lattice site, nm (default: the centroid of a lattice
            triangle, so no tube sits exactly under the apex).
        rotation: degrees, rotation of the pyramid about its axis (default 0).
        max_penetration: nm; the tubes the pyramid can touch up to this depth are the ones solved
            (a static set, so that a path is one compiled call); default: the tube length.

    The path prescribes the penetration d (control ``deflection``, nm), at most ``max_penetration``.
    """

    scene_name = "forest"
    geometry_keys = ("length", "density", "half_angle", "apex_offset", "rotation")
    #: ``penetration`` is the scene's alias of ``deflection``
    path_controls = ("deflection", "penetration")

    length: float = eqx.field(static=True)
    density: float = eqx.field(static=True)
    half_angle: float = eqx.field(static=True)
    apex_offset: tuple[float, float] = eqx.field(static=True)
    rotation: float = eqx.field(static=True)
    max_penetration: float = eqx.field(static=True)

    def __init__(
        self,
        length=500.0,
        density=2e-4,
        half_angle=30.0,
        apex_offset=None,
        rotation=0.0,
        max_penetration=None,
    ):
        check_positive("geometry.length", length, unit="nm")
        check_positive("geometry.density", density, unit="tubes/nm²")
        if not 0.0 < float(half_angle) < 90.0:
            raise DynelasticaError(f"geometry.half_angle must lie in (0, 90) degrees; got {half_angle!r}")
        a = math.sqrt(2.0 / (math.sqrt(3.0) * float(density)))
        if apex_offset is None:
            apex_offset = (0.5 * a, 0.5 * a / math.sqrt(3.0))
        self.length, self.density, self.half_angle = float(length), float(density), float(half_angle)
        self.apex_offset = (float(apex_offset[0]), float(apex_offset[1]))
        self.rotation = float(rotation)
        self.max_penetration = float(length if max_penetration is None else max_penetration)
        check_positive("forest max_penetration", self.max_penetration, unit="nm")

    @classmethod
    def from_tables(cls, geometry, path=None):
        """Scene units: ``density`` in tubes/µm²; the solved tubes reach the path's largest penetration."""
        g = dict(geometry)
        kwargs = dict(
            length=g.get("length", 500.0),
            density=g.get("density", 200.0) * 1e-6,
            half_angle=g.get("half_angle", 30.0),
            rotation=g.get("rotation", 0.0),
        )
        if "apex_offset" in g:
            kwargs["apex_offset"] = tuple(float(v) for v in g["apex_offset"])
        if path is not None:
            kwargs["max_penetration"] = max(float(np.max(np.asarray(path.values))), 1e-9)
        return cls(**kwargs)

    def tubes(self):
        """(positions, ρ, face) of the tubes the pyramid touches up to ``max_penetration`` (nm)."""
        h = math.radians(self.half_angle)
        reach = self.max_penetration * math.tan(h)
        sites, rho, face = lattice_sites(
            self.density, reach / math.cos(math.pi / 3) + 1.0, self.apex_offset, self.rotation
        )
        keep = rho < reach
        return sites[keep], rho[keep], face[keep]

    def solve(self, material, path):
        if path.control != "deflection":
            raise DynelasticaError(
                f"a forest path prescribes the penetration (path.deflection or path.penetration, nm); "
                f"got path.{path.control}"
            )
        values = path.values
        _, rho, _ = self.tubes()
        h = math.radians(self.half_angle)
        psi = math.pi / 2 + h
        gaps = jnp.asarray(values)[:, None] * math.sin(h) - jnp.asarray(rho)[None, :] * math.cos(h)
        alpha, _, rippled, _, _, ok, _ = _solve_tubes(material, self.length, psi, gaps)
        scale = material.bending.branch_moment(1.0) / self.length**2  # B/L², nN
        force = alpha * scale
        return PathSolution(
            force=jnp.sum(force, axis=1) * math.sin(h),
            deflection=jnp.asarray(values),
            rippled_length=jnp.sum(rippled, axis=1),
            extras={
                "contacts": jnp.sum(gaps > 0, axis=1),
                "tube_force": force,
                "tube_rippled_length": rippled,
                "converged": jnp.all(ok, axis=1),
            },
            units={
                "contacts": "-",
                "tube_force": "nN (normal to the face)",
                "tube_rippled_length": "nm",
                "converged": "-",
            },
        )

    def shapes(self, material, path, solution, indices):
        """The most loaded tube at each index, in its own plane (x along the tube axis)."""
        h = math.radians(self.half_angle)
        psi = math.pi / 2 + h
        xs, ys, rs = [], [], []
        _, rho, _ = self.tubes()
        for i in np.asarray(indices):
            forces = np.asarray(solution.extras["tube_force"][i])
            k = int(np.argmax(forces)) if forces.size else 0
            gaps = np.asarray(path.values)[: i + 1] * math.sin(h) - (rho[k] if rho.size else 0.0) * math.cos(
                h
            )
            x, y, rippled = _centreline(material, self.length, psi, jnp.asarray(gaps))
            xs.append(x), ys.append(y), rs.append(rippled)
        return Shapes(
            path_index=jnp.asarray(indices), x=jnp.stack(xs), y=jnp.stack(ys), rippled=jnp.stack(rs)
        )


@compiled
def _solve_tubes(material, length, psi, gaps):
    per_tube = jax.vmap(lambda g: _elastica.solve_path(material, length, psi, g), in_axes=1, out_axes=1)
    return per_tube(gaps)


@compiled
def _centreline(material, length, psi, gaps, nodes: int = 101):
    alpha, theta_l, _, _, _, _, theta_b = _elastica.solve_path(material, length, psi, gaps)
    return _elastica.centreline(material, length, psi, alpha[-1], theta_l[-1], theta_b[-1], nodes)
