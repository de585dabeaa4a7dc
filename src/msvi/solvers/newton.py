"""Local Newton solves: one small nonlinear system per grid node, batched with ``vmap``.

A local equation ``E(z) = 0`` comes with the scale ``S(z)`` of its terms (the sum of the
absolute values of the partial derivatives that cancel in it). A node has converged when

    |E|_∞ <= rtol · S + 16 ε |∂E/∂z|_∞ |z|_∞,

the second term being the residual that rounding ``z`` to float64 already causes (it matters
where the terms of ``E`` vanish, e.g. a field at rest). The reported *relative residual* is
``|E|_∞ / (S + 16 ε |∂E/∂z|_∞ |z|_∞ / rtol)``, at most ``rtol`` on convergence.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

__all__ = ["LocalResult", "newton"]

_EPS = float(jnp.finfo(jnp.float64).eps)


class LocalResult(NamedTuple):
    z: jax.Array           # (n,) the last iterate
    converged: jax.Array   # () bool
    residual: jax.Array    # () relative residual at z
    iterations: jax.Array  # () number of residual evaluations


def newton(equation: Callable[[jax.Array], tuple[jax.Array, jax.Array]], z0: jax.Array,
           rtol: float, max_iter: int) -> LocalResult:
    """Solve ``E(z) = 0`` for one node by Newton's method with an autodiff Jacobian.

    Args:
        equation: ``z -> (E(z), S(z))`` with ``z, E: (n,)`` and the scale ``S: ()``.
        z0: initial guess ``(n,)``.
        rtol: relative tolerance on the residual.
        max_iter: most residual evaluations.
    """
    n = z0.shape[0]

    def evaluate(z):
        def fun(z):
            e, s = equation(z)
            return e, (e, s)

        jac, (e, s) = jax.jacfwd(fun, has_aux=True)(z)
        return e, s, jac

    def cond(state):
        _, it, done, _ = state
        return jnp.logical_and(~done, it < max_iter)

    def body(state):
        z, it, _, _ = state
        e, s, jac = evaluate(z)
        err = jnp.max(jnp.abs(e))
        floor = 16.0 * _EPS * jnp.max(jnp.sum(jnp.abs(jac), axis=1)) * jnp.max(jnp.abs(z))
        done = err <= rtol * s + floor
        denom = s + floor / rtol
        rel = jnp.where(denom > 0, err / jnp.where(denom > 0, denom, 1.0), err)
        if n == 1:
            step = e / jac[:, 0]
        else:
            step = jnp.linalg.solve(jac, e)
        z_next = jnp.where(done, z, z - step)
        return z_next, it + 1, done, rel

    init = (z0, jnp.asarray(0), jnp.asarray(False), jnp.asarray(jnp.inf))
    z, it, done, rel = jax.lax.while_loop(cond, body, init)
    done = jnp.logical_and(done, jnp.isfinite(rel))
    return LocalResult(z, done, rel, it)
