"""The Newton iteration of the implicit step (dynelastica/_dynamics/newton.py) on a small algebraic
system: the predictor's residual evaluated before the loop or as the loop's first pass
(``first_in_loop``, the sharp step's) is one and the same iteration."""

from __future__ import annotations

import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from dynelastica._dynamics.implicit import ImplicitMidpoint
from dynelastica._dynamics.newton import _Attempt, _newton, _Residual


class _Cubic(_Attempt):
    """R(x) = x³ + x − b, componentwise (J = 3x² + 1 diagonal): Newton with the line search of
    :class:`_Attempt`, none of the beam's pieces."""

    def evaluate(self, x):
        r = x**3 + x - self.u0
        zero = jnp.zeros_like(x)
        # J rides in the residual (as the sharp one's Hessians do): a factorisation from the first
        # pass's placeholder residual would divide by 0
        jacobian = 3.0 * x**2 + 1.0
        return _Residual(
            r=r,
            external=zero,
            g=jnp.zeros(()),
            u=jacobian,
            v=zero,
            merit=0.5 * jnp.sum(r**2),
            floor=0.0 * r[0],
        )

    def factorise(self, x, res):
        return res.u

    def direction(self, factors, res):
        return -res.r / factors

    def advance(self, x, alpha, delta):
        return x + alpha * delta

    def size(self, delta):
        return jnp.max(jnp.abs(delta))

    def scale(self, x):
        return jnp.max(jnp.abs(x))


class _CubicInLoop(_Cubic):
    first_in_loop = True


def _attempt(kind, b, **solver):
    step = types.SimpleNamespace(solver=ImplicitMidpoint(**solver))
    zero = jnp.zeros(())
    return kind(step, zero, zero, None, zero, zero, zero, b)


def _solve(kind, b, x0, **solver):
    attempt = _attempt(kind, b, **solver)
    return jax.jit(lambda x: _newton(attempt, x))(x0)


@pytest.mark.parametrize("solver", [{}, {"exact_newton": False}, {"max_iterations": 3}])
def test_the_predictor_s_residual_in_the_loop_is_the_same_iteration(solver):
    b = jnp.array([1.0, -30.0, 1e3, 0.0])
    x0 = jnp.array([0.0, 1.0, -2.0, 0.5])  # far: the line search shortens the first updates
    before = _solve(_Cubic, b, x0, **solver)
    inside = _solve(_CubicInLoop, b, x0, **solver)
    x, res, count, converged, bad = before
    # the same iterates to the last bit, the same count (the first pass is not an iteration)
    np.testing.assert_array_equal(np.asarray(inside[0]), np.asarray(x))
    np.testing.assert_array_equal(np.asarray(inside[1].r), np.asarray(res.r))
    assert int(inside[2]) == int(count) and bool(inside[3]) == bool(converged) and not bool(inside[4])
    if solver.get("max_iterations") == 3:  # stopped by the count, not converged
        assert int(count) == 3 and not bool(converged)
    else:
        # the iteration before the predictor's residual could move into the loop (commit d261ded's
        # _newton and line search, run on this system) took 7 and 9 iterations here
        assert bool(converged) and int(count) == (9 if solver.get("exact_newton") is False else 7)
        np.testing.assert_allclose(np.asarray(x**3 + x), np.asarray(b), rtol=1e-12, atol=1e-12)


def test_a_non_finite_predictor_is_reported_diverged_after_its_first_pass():
    b, x0 = jnp.array([1.0, 2.0]), jnp.array([jnp.nan, 0.0])
    for kind in (_Cubic, _CubicInLoop):
        _, _, count, converged, bad = _solve(kind, b, x0)
        assert bool(bad) and not bool(converged) and int(count) == 1


def _cubes(jaxpr) -> int:
    """How many x³ of the residual a jaxpr holds, its loops' and conds' bodies included."""
    found = 0
    for eqn in jaxpr.eqns:
        found += eqn.primitive.name == "integer_pow" and eqn.params["y"] == 3
        for param in eqn.params.values():
            for sub in param if isinstance(param, (tuple, list)) else (param,):
                if isinstance(sub, jax.extend.core.ClosedJaxpr):
                    found += _cubes(sub.jaxpr)
                elif isinstance(sub, jax.extend.core.Jaxpr):
                    found += _cubes(sub)
    return found


def test_the_residual_is_in_the_graph_once_where_it_is_evaluated_in_the_loop():
    b, x0 = jnp.array([1.0, 2.0]), jnp.array([0.0, 0.0])
    copies = {}
    for kind in (_Cubic, _CubicInLoop):
        attempt = _attempt(kind, b)
        copies[kind] = _cubes(jax.make_jaxpr(lambda x, attempt=attempt: _newton(attempt, x))(x0).jaxpr)
    assert copies == {_Cubic: 2, _CubicInLoop: 1}  # before the loop and in the line search; there only
