"""Boundary conditions at s = 0, one class each: which DOFs of the first node they hold at their
reference value (docs/dynamics.md §1). Cf. PyElastica's constraint classes, one per condition.

Node DOFs are [x, y, x', y'] (position and arc-length tangent). A new condition is one new class
here with its ``fixed_dofs``; the beam's layout, mass, stiffness and solvers read nothing else.
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx


class AbstractSupport(eqx.Module):
    """A boundary condition at s = 0: the DOFs of node 0 it fixes (indices into [x, y, x', y'])."""

    fixed_dofs: ClassVar[tuple[int, ...]]


class Clamped(AbstractSupport):
    """Clamped along +x: x_0, y_0 and y'_0 fixed; x'_0 stays free so that the axial strain at the
    clamp is not constrained (a cantilever, a tip-loaded tube)."""

    fixed_dofs: ClassVar[tuple[int, ...]] = (0, 1, 3)


class SymmetryPlane(AbstractSupport):
    """The centre of a symmetric half model: x_0 = 0 and y'_0 = 0, y_0 free (three-point bending)."""

    fixed_dofs: ClassVar[tuple[int, ...]] = (0, 3)


class Free(AbstractSupport):
    """No DOF held (a free–free beam; its rigid-body modes have zero frequency)."""

    fixed_dofs: ClassVar[tuple[int, ...]] = ()
