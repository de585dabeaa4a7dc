"""Local Newton solves: one small nonlinear system per grid node, batched with ``vmap``.

A local equation ``E(z) = 0`` comes with the scale ``S(z)`` of its terms (the sum of the
absolute values of the partial derivatives that cancel in it). An iterate has converged when

    |E|_∞ <= rtol · S + 4 ε |∂E/∂z|_∞ |z|_∞,

the second term being the residual that rounding ``z`` to float64 already causes (it matters
where the terms of ``E`` vanish, e.g. a field at rest). The Newton correction computed at the
converged iterate is still applied, so an equation linear in ``z`` is solved to round-off
even when the first guess already passes the test. The reported *relative residual* is that
of the last iterate tested, ``|E|_∞ / (S + 4 ε |∂E/∂z|_∞ |z|_∞ / rtol)``: at most ``rtol`` on
convergence, and an upper bound for the residual of the returned value.

**Derivatives.** The solution ``z(θ)`` of ``E(z, θ) = 0`` (``θ``: everything the equation
reads besides ``z``: the known levels, the steps, the density's parameters) is differentiated
by the implicit function theorem at the returned root,

    ∂z/∂θ = -(∂E/∂z)^{-1} ∂E/∂θ,

through :func:`jax.lax.custom_root`, never through the iterations: forward and reverse mode
(``jax.jvp``, ``jax.grad``, ``jax.vjp``) and ``jax.vmap`` all work, and the derivative costs
one linear solve with the Jacobian at the root (a LAPACK solve, whose transpose is taken in
reverse mode). The values returned are those of the iteration, bit for bit. An unconverged
solve's derivative is meaningless, as its value is: it is flagged by ``converged``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from .small_solve import solve_small

__all__ = ["BlockResult", "LocalResult", "newton", "newton_blocks"]

_EPS = float(jnp.finfo(jnp.float64).eps)


def _relative(err, denom):
    """``err / denom`` (``err`` where ``denom = 0``); ``inf`` where an iterate has overflowed
    (a non-finite ``err`` or ``denom``), never NaN."""
    rel = jnp.where(denom > 0, err / jnp.where(denom > 0, denom, 1.0), err)
    return jnp.where(jnp.isnan(rel), jnp.inf, rel)


def _aux(converged, residual, iterations):
    """The diagnostics of a solve as floats (``custom_root`` gives its auxiliary outputs
    zero tangents of their own dtype, which booleans and integers cannot have)."""
    return converged.astype(jnp.float64), residual, iterations.astype(jnp.float64)


def _unaux(aux):
    converged, residual, iterations = aux
    return converged > 0.5, residual, iterations.astype(jnp.asarray(0).dtype)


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
        floor = 4.0 * _EPS * jnp.max(jnp.sum(jnp.abs(jac), axis=1)) * jnp.max(jnp.abs(z))
        done = err <= rtol * s + floor
        denom = s + floor / rtol
        rel = _relative(err, denom)
        step = solve_small(jac, e)
        z_next = jnp.where(done & ~jnp.all(jnp.isfinite(step)), z, z - step)
        return z_next, it + 1, done, rel

    def solve(_, z0):
        init = (z0, jnp.asarray(0), jnp.asarray(False), jnp.asarray(jnp.inf))
        z, it, done, rel = jax.lax.while_loop(cond, body, init)
        return z, _aux(jnp.logical_and(done, jnp.isfinite(rel)), rel, it)

    def tangent_solve(linear, y):
        """``x`` with ``∂E/∂z · x = y`` of least norm: the Jacobian from its columns (``linear``
        applied to the basis, so that ``y`` enters linearly only) and its pseudo-inverse. A
        node's system can be singular at its root (the free end of the elastic string:
        ``D_3 L = 0`` leaves the direction of the last segment to the other row), where the
        solution is a family and the least-norm tangent is that of one member."""
        n = y.shape[0]
        jac = jax.vmap(linear)(jnp.eye(n, dtype=y.dtype)).T
        return jnp.linalg.pinv(jac) @ y

    z, aux = jax.lax.custom_root(lambda z: equation(z)[0], z0, solve, tangent_solve,
                                 has_aux=True)
    return LocalResult(z, *_unaux(aux))


class BlockResult(NamedTuple):
    z: jax.Array           # (n, m) the last iterate
    converged: jax.Array   # (n,) bool
    residual: jax.Array    # (n,) relative residual of each block at its last test
    iterations: jax.Array  # () residual evaluations (the same for every block)


def newton_blocks(equation: Callable[[jax.Array], tuple[jax.Array, jax.Array]], z0: jax.Array,
                  rtol: float, max_iter: int) -> BlockResult:
    """Newton's method for ``n`` independent local systems solved together.

    ``equation(z)`` maps ``z: (n, m)`` to ``(E: (n, m), S: (n,))`` with ``E[i]`` a function
    of ``z[i]`` only, so the Jacobian is block diagonal; its ``m x m`` blocks come from ``m``
    forward-mode products with the basis vectors. The test and the reported residual are
    those of :func:`newton`, block by block; iteration stops when every block has converged.
    This is the vectorized form of ``vmap(newton)``: one array program per iteration instead
    of a batched loop, which is what keeps a split density's march fast. Derivatives: the
    implicit function theorem block by block (module docstring).
    """
    n, m = z0.shape

    def evaluate(z):
        e, s = equation(z)
        if m == 1:
            jac = jax.jvp(lambda z: equation(z)[0], (z,), (jnp.ones_like(z),))[1][:, :, None]
        else:
            basis = jnp.broadcast_to(jnp.eye(m)[:, None, :], (m, n, m))
            cols = jax.vmap(lambda v: jax.jvp(lambda z: equation(z)[0], (z,), (v,))[1])(basis)
            jac = jnp.moveaxis(cols, 0, -1)  # (n, m, m): jac[i, :, k] = dE_i/dz_ik
        return e, s, jac

    def cond(state):
        _, it, done, _ = state
        return jnp.logical_and(~jnp.all(done), it < max_iter)

    def body(state):
        z, it, _, _ = state
        e, s, jac = evaluate(z)
        err = jnp.max(jnp.abs(e), axis=1)
        floor = (4.0 * _EPS * jnp.max(jnp.sum(jnp.abs(jac), axis=2), axis=1)
                 * jnp.max(jnp.abs(z), axis=1))
        done = err <= rtol * s + floor
        denom = s + floor / rtol
        rel = _relative(err, denom)
        step = solve_small(jac, e)
        keep = done & ~jnp.all(jnp.isfinite(step), axis=1)
        return jnp.where(keep[:, None], z, z - step), it + 1, done, rel

    def solve(_, z0):
        init = (z0, jnp.asarray(0), jnp.zeros(n, dtype=bool), jnp.full(n, jnp.inf))
        z, it, done, rel = jax.lax.while_loop(cond, body, init)
        return z, _aux(jnp.logical_and(done, jnp.isfinite(rel)), rel, it)

    def tangent_solve(linear, y):
        """``x`` with ``∂E/∂z · x = y``, block by block: the ``m x m`` blocks from ``linear``
        applied to the ``m`` basis vectors of every block at once (``y`` enters linearly)."""
        if m == 1:
            return y / linear(jnp.ones_like(y))
        basis = jnp.broadcast_to(jnp.eye(m, dtype=y.dtype)[:, None, :], (m, n, m))
        jac = jnp.moveaxis(jax.vmap(linear)(basis), 0, -1)     # (n, m, m)
        return jnp.linalg.solve(jac, y[..., None])[..., 0]

    z, aux = jax.lax.custom_root(lambda z: equation(z)[0], z0, solve, tangent_solve,
                                 has_aux=True)
    return BlockResult(z, *_unaux(aux))
