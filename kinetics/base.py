"""The abstract kinetic law f = φ(ṡ) of a phase boundary (docs/model.md §4, docs/kinetics.md).

A kinetic law says how fast a boundary between the smooth (L) and the rippled (H) phase moves
under the driving force f (aJ/nm, energy released per nm of advance of H into L); ṡ (nm/ps) is
positive when H grows. Laws come in two families, told apart by marker base classes rather than by
attribute probing:

- :class:`AbstractRateIndependentLaw`: the boundary is at rest while f lies between two
  thresholds and moves as fast as the load requires on reaching one (energetic, frictional).
- :class:`AbstractRateDependentLaw`: a finite velocity ṡ = v(f), the mobility (viscous, power law,
  user laws).

Every law provides
- its quasi-static limit, the pair of driving forces (f_retreat, f_advance) at which a boundary
  retreats or advances when the loading is infinitely slow (static solvers need only that);
- its kinetic relation for the dynamics: :meth:`~AbstractKineticLaw.velocity` (the mobility, ṡ as a
  function of f; zero between the thresholds of a rate-independent law, whose motion is then set by
  well destruction) and :meth:`~AbstractKineticLaw.drag` (φ, f as a function of ṡ ≠ 0), used by the
  admissibility check f·ṡ ≥ 0.

Subclasses with a class attribute ``name`` are registered under it: that is the ``law`` a scene file
names (``law = "viscous"``), and the scene's ``[kinetics]`` table gives the constructor's keyword
arguments. Any module placed in the ``kinetics`` package is imported with it, so a new law is one
new file (docs/kinetics.md has an example).
"""

from __future__ import annotations

import abc
import functools
from typing import TYPE_CHECKING, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

if TYPE_CHECKING:  # no runtime import: dynelastica imports this package while it initialises
    from dynelastica._bending.base import AbstractBendingLaw
    from dynelastica._custom_types import Scalar

#: name → class of every registered kinetic law (filled by ``__init_subclass__``).
REGISTRY: dict[str, type[AbstractKineticLaw]] = {}


class AbstractKineticLaw(eqx.Module):
    """A phase-boundary kinetic law.

    Class attributes:
        has_phase_state: whether a solver must carry the phase of each material point through the
            load history (False for the energetic law, whose relaxed energy is exact).
        name: the scene-file name of a concrete law (registered on definition).
    """

    has_phase_state: ClassVar[bool]
    name: ClassVar[str | None] = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("name")
        if isinstance(name, str):
            other = REGISTRY.get(name)
            if other is not None and other.__qualname__ != cls.__qualname__:
                raise TypeError(
                    f"kinetic law name {name!r} is taken by {other.__module__}.{other.__qualname__}"
                )
            REGISTRY[name] = cls

    @abc.abstractmethod
    def static_driving_forces(self, bending: AbstractBendingLaw) -> tuple[Scalar, Scalar]:
        """(f_retreat, f_advance) in aJ/nm: in the rate → 0 limit a boundary moves back (H → L)
        when f falls to f_retreat and forward (L → H) when f reaches f_advance."""

    def static_moments(self, bending: AbstractBendingLaw) -> tuple[Scalar, Scalar]:
        """(M_retreat, M_advance) in aJ: the |M| at which the static driving forces are reached.

        Rippled material reverts to smooth where |M| < M_retreat and smooth material ripples where
        |M| > M_advance. Well destruction always wins: both lie in [M_m, M_M] by construction.
        A single-phase (harmonic) law gives +inf for both.
        """
        f_retreat, f_advance = self.static_driving_forces(bending)
        return bending.moment_at_driving_force(f_retreat), bending.moment_at_driving_force(f_advance)

    @abc.abstractmethod
    def velocity(self, driving_force, bending: AbstractBendingLaw):
        """Boundary velocity ṡ (nm/ps) under the driving force f (aJ/nm): non-decreasing in f, of the
        sign of f − threshold. Rate-independent laws return 0 (their boundaries move only by well
        destruction, in the beam) — except the energetic law, which needs no phase state."""

    @abc.abstractmethod
    def drag(self, velocity, bending: AbstractBendingLaw):
        """The driving force f = φ(ṡ) (aJ/nm) that moves a boundary at ṡ ≠ 0 (nm/ps)."""


class AbstractRateIndependentLaw(AbstractKineticLaw):
    """Marker: the boundary velocity is not a function of f (it is set by the loading)."""

    def velocity(self, driving_force, bending):
        return jnp.zeros_like(jnp.asarray(driving_force, dtype=float))

    def drag(self, velocity, bending):
        f_retreat, f_advance = self.static_driving_forces(bending)
        return jnp.where(jnp.asarray(velocity) > 0, f_advance, f_retreat)


class AbstractRateDependentLaw(AbstractKineticLaw):
    """Marker: a finite mobility ṡ = v(f); the phase state evolves with it (docs/kinetics.md)."""

    has_phase_state: ClassVar[bool] = True

    def dissipation_potential(self, velocity, bending):
        """Ψ(ṡ) = ∫₀^ṡ φ(v) dv, aJ/ps: the potential of the drag, Ψ' = φ (a sharp boundary's
        step, dynelastica/_dynamics/implicit_sharp.py). This default integrates :meth:`drag` by
        Gauss–Legendre quadrature (its value, used only to compare trial steps), with the derivative
        φ itself, exact; a law with a closed form overrides it."""
        v = jnp.asarray(velocity, dtype=float)
        # what the drag closes over (the law's parameters, the bending law) becomes arguments, so
        # that Ψ is differentiable in them too (as a closure, jax.grad in a traced parameter raised
        # UnexpectedTracerError)
        speeds = jax.ShapeDtypeStruct((_NODES.size + 1, *v.shape), v.dtype)  # _speeds(v)'s shape
        drag, constants = jax.closure_convert(lambda u: self.drag(u, bending), speeds)
        return _drag_potential(drag, v, *constants)


#: Gauss–Legendre nodes and weights on [0, 1], for the default dissipation potential
_LEGENDRE = np.polynomial.legendre.leggauss(16)
_NODES, _WEIGHTS = 0.5 * (_LEGENDRE[0] + 1.0), 0.5 * _LEGENDRE[1]


def _speeds(v):
    """The quadrature's speeds on [0, ṡ], then ṡ itself: (17, *ṡ.shape)."""
    return jnp.concatenate([jnp.asarray(_NODES).reshape((-1,) + (1,) * v.ndim) * v, v[None]])


def _quadrature(drag, v, *constants):
    """(Ψ(ṡ) by quadrature, φ(ṡ))."""
    phi = drag(_speeds(v), *constants)
    return v * jnp.tensordot(jnp.asarray(_WEIGHTS), phi[:-1], axes=1), phi[-1]


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _drag_potential(drag, v, *constants):
    return _quadrature(drag, v, *constants)[0]


@_drag_potential.defjvp
def _drag_potential_jvp(drag, primals, tangents):
    # ∂Ψ/∂ṡ = φ exactly; in the constants, the quadrature's own derivative
    (v, *constants), (dv, *d_constants) = primals, tangents
    (value, phi), (through_constants, _) = jax.jvp(
        lambda *c: _quadrature(drag, v, *c), tuple(constants), tuple(d_constants)
    )
    return value, phi * dv + through_constants
