"""Cantilever with a vertical (non-follower) force at a fixed abscissa x = ℓ (docs/model.md §5)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._custom_types import Scalar, ScalarLike
from .._errors import DynelasticaError, _concrete, check_positive
from .._jax import compiled
from . import _monge
from .base import AbstractStaticProblem, PathSolution, Shapes

_CONTROLS = ("force", "deflection")
_MONGE_HINT = (
    "the slope at the load point reaches vertical (sin θ = 1), beyond which the Monge "
    "form (eq. (13)) has no solution; lower the largest force or deflection"
)


def _check_control(problem: str, control: str) -> None:
    if control not in _CONTROLS:
        raise DynelasticaError(f"a {problem} path must prescribe force or deflection; got path.{control}")


def _geometry(load_at: ScalarLike, length: ScalarLike | None, span: int, bound: str) -> tuple[Scalar, Scalar]:
    """``(load_at, length)`` as float arrays, checked: both > 0 and, where both are concrete, length ≥
    ``span``·load_at (``bound`` names that minimum in the error); length defaults to ``span``·load_at."""
    check_positive("geometry.load_at", load_at, unit="nm")
    if length is None:
        length = span * load_at
    check_positive("geometry.length", length, unit="nm")
    ll, lt = _concrete(load_at), _concrete(length)
    if ll is not None and lt is not None and lt < span * ll:
        raise DynelasticaError(f"geometry.length ({lt} nm) must be >= {bound} ({span * ll} nm)")
    return jnp.asarray(load_at, dtype=float), jnp.asarray(length, dtype=float)


class Cantilever(AbstractStaticProblem):
    """Clamped at x = 0, vertical force F at abscissa x = ℓ, Monge form (eqs. (13)–(14)).

    Attributes:
        load_at: ℓ, abscissa of the load, nm.
        length: tube length L ≥ ℓ, nm (the part beyond ℓ carries no moment and stays straight).

    Force control prescribes F (nN); deflection control prescribes y(ℓ) (nm). Solutions exist while
    sin θ(ℓ) < 1; beyond that the force has no Monge equilibrium and NaN is returned for that point.
    """

    scene_name = "cantilever"
    geometry_keys = ("load_at", "length")
    required_keys = ("load_at",)
    path_controls = _CONTROLS
    failure_hint = _MONGE_HINT

    load_at: Scalar
    length: Scalar

    def __init__(self, load_at: ScalarLike, length: ScalarLike | None = None):
        self.load_at, self.length = _geometry(load_at, length, 1, "geometry.load_at")

    def solve(self, material, path):
        _check_control("cantilever", path.control)
        force, deflection, boundary, rippled, converged = _monge.solve_path(
            material, self.load_at, path.control, path.values
        )
        return PathSolution(
            force=force,
            deflection=deflection,
            rippled_length=rippled,
            extras={"boundary_abscissa": boundary, "converged": converged},
            units={"boundary_abscissa": "nm", "converged": "-"},
        )

    def shapes(self, material, path, solution, indices):
        return _shapes(
            material,
            self.load_at,
            self.length,
            solution.force[indices],
            solution.extras["boundary_abscissa"][indices],
            indices,
            mirror=False,
        )


class ThreePoint(AbstractStaticProblem):
    """Three-point bending: supports 2ℓ apart on which the tube slides, central force 2F.

    By symmetry each half is the cantilever of :class:`Cantilever` clamped at the centre with the
    support reaction F at abscissa ℓ (docs/model.md §5); y(−x) = y(x). As in Arroyo & Arias 2008 the
    support reactions are taken vertical.

    Attributes:
        load_at: ℓ, the half-span, nm.
        length: tube length ≥ 2ℓ, nm (overhangs beyond the supports stay straight).

    Paths prescribe the TOTAL central force 2F (nN) or the central deflection relative to the
    supports (nm); reported forces are totals and rippled lengths cover the whole tube.
    """

    scene_name = "three-point"
    geometry_keys = ("load_at", "length")
    required_keys = ("load_at",)
    path_controls = _CONTROLS
    failure_hint = _MONGE_HINT

    load_at: Scalar
    length: Scalar

    def __init__(self, load_at: ScalarLike, length: ScalarLike | None = None):
        self.load_at, self.length = _geometry(load_at, length, 2, "the support span 2·load_at")

    def solve(self, material, path):
        _check_control("three-point", path.control)
        values = path.values / 2 if path.control == "force" else path.values
        half_force, deflection, boundary, rippled, converged = _monge.solve_path(
            material, self.load_at, path.control, values
        )
        return PathSolution(
            force=2 * half_force,
            deflection=deflection,
            rippled_length=2 * rippled,
            extras={"boundary_abscissa": boundary, "converged": converged},
            units={"boundary_abscissa": "nm (from the centre)", "converged": "-"},
        )

    def shapes(self, material, path, solution, indices):
        return _shapes(
            material,
            self.load_at,
            self.length / 2,
            solution.force[indices] / 2,
            solution.extras["boundary_abscissa"][indices],
            indices,
            mirror=True,
        )


@compiled
def _shapes(material, load_at, length, forces, boundaries, indices, mirror: bool) -> Shapes:
    def one(force, boundary):
        x, y, rippled = _monge.shape(material, load_at, length, force, boundary)
        if mirror:
            # Centre at x = 0 with the supports at ±ℓ; deflection measured from the supports.
            y_support = _monge.deflection(material, load_at, jnp.abs(force), boundary, load_at)
            y = jnp.sign(force) * y_support - y
            x = jnp.concatenate([-x[::-1], x[1:]])
            y = jnp.concatenate([y[::-1], y[1:]])
            rippled = jnp.concatenate([rippled[::-1], rippled[1:]])
        return x, y, rippled

    x, y, rippled = jax.vmap(one)(forces, boundaries)
    return Shapes(path_index=jnp.asarray(indices), x=x, y=y, rippled=rippled)
