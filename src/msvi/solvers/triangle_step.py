"""The triangle step of a vector-space field: the DCEL (3.4) at the nodes of one level.

At step ``j`` the levels ``φ^{j-1}, φ^j`` are known and the DCEL (3.4) at the nodes
``(j, a)`` is solved for ``u_a = φ_a^{j+1}``:

    E_a = D_1 L_a^j(φ_a^j, u_a, φ_{a+1}^j) + D_2 L_a^{j-1} + D_3 L_{a-1}^j(φ_{a-1}^j, u_{a-1}, φ_a^j) = 0.

``u_a`` enters the first term only, ``u_{a-1}`` the last, through ``∂²L_d/∂y1∂y2``. For a split
density (``L_d = K(y0,y1) + P(y0,y2)``) that derivative vanishes, every node is an independent
local solve and all of them are done at once; otherwise the nodes are solved in the order
``a = 0, 1, ..., A-1`` (the system is lower bidiagonal).

Sides (see :mod:`msvi.solvers.boundary`):

* ``a = 0`` prescribed: ``u_0`` is the given value. Natural: (3.5) ``D_1 L_0^j + D_2 L_0^{j-1} = 0``,
  which is ``E_0`` without its last term.
* ``a = A`` prescribed: ``φ_A^{j+1}`` is the given value. Natural: (3.5) ``D_3 L_{A-1}^j = 0``
  involves ``φ_{A-1}^j, u_{A-1}, φ_A^j`` and no value at level ``j+1``: it determines
  ``φ_A^j``. So step ``j`` solves ``E_{A-1} = 0`` and ``D_3 L_{A-1}^j = 0`` together for
  ``(u_{A-1}, φ_A^j)``; the supplied ``φ_A^1`` is only a first guess, and ``φ_A^N``, which
  lies in no triangle and enters no equation, completes the parallelogram
  ``φ_A^N = φ_{A-1}^N + φ_A^{N-1} - φ_{A-1}^{N-1}`` (a formula symmetric in ``t`` and ``s``).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from .newton import newton, newton_blocks
from .stepper import Step, Stepper

__all__ = ["TriangleStepper", "vector_triangle_step"]


def _node_partials(plan):
    f = plan.lagrangian.flat()
    dt, ds = plan.grid.dt, plan.grid.ds
    grads = [jax.grad(f, argnums=k) for k in range(3)]

    def D(k):
        return lambda y0, y1, y2, j, a: grads[k](y0, y1, y2, dt, ds, j, a)

    return D(0), D(1), D(2)


def vector_triangle_step(plan, prev, cur, j, left_vals, right_vals):
    """``(φ^{j-1}, φ^j) -> (φ_A^j corrected, φ^{j+1}, converged, residual, iterations)``:
    node by node (split) or swept in ``a`` (module docstring); ``converged``, ``residual``
    ``(A,)`` per equation (the last one: the natural side's pair of equations)."""
    D1, D2, D3 = _node_partials(plan)
    A = plan.grid.A
    rtol, max_iter = plan.rtol, plan.max_iter
    a_idx = jnp.arange(A)
    guess = 2.0 * cur - prev

    # D_2 L_a^{j-1} for a = 0..A-1: all of its arguments are known.
    d2 = jax.vmap(D2, in_axes=(0, 0, 0, None, 0))(prev[:-1], cur[:-1], prev[1:], j - 1, a_idx)

    def term3(a, u_before):
        """D_3 L_{a-1}^j(φ_{a-1}^j, u_{a-1}, φ_a^j), zero at a = 0."""
        d3 = D3(cur[a - 1], u_before, cur[a], j, a - 1)
        return jnp.where(a >= 1, d3, 0.0)

    def node_equation(a, u_before, y2):
        """``u -> (E_a, scale)`` at node (j, a), with φ_{a+1}^j = y2."""
        t3 = term3(a, u_before)

        def eq(u):
            t1 = D1(cur[a], u, y2, j, a)
            return t1 + d2[a] + t3, jnp.max(jnp.abs(t1) + jnp.abs(d2[a]) + jnp.abs(t3))

        return eq

    left_fixed = not plan.left_natural
    u0_value = left_vals[j + 1]

    # -- the nodes solved one at a time: a = 0..A-1, or 0..A-2 when a = A is natural --------
    n_bulk = A - 1 if plan.right_natural else A
    bulk = jnp.arange(n_bulk)
    if plan.lagrangian.split:
        # split: D_3 L_{a-1}^j does not depend on u_{a-1}; evaluate it at the level-j value.
        at_nodes = jax.vmap(D1, in_axes=(0, 0, 0, None, 0))
        t3 = jax.vmap(term3)(bulk, cur[jnp.maximum(bulk - 1, 0)])
        known = d2[:n_bulk] + t3
        known_scale = jnp.abs(d2[:n_bulk]) + jnp.abs(t3)

        def bulk_equation(u):
            t1 = at_nodes(cur[:n_bulk], u, cur[1 : n_bulk + 1], j, bulk)
            return t1 + known, jnp.max(jnp.abs(t1) + known_scale, axis=1)

        u_bulk, ok_bulk, rel_bulk, it_bulk = newton_blocks(bulk_equation, guess[:n_bulk], rtol,
                                                           max_iter)
    else:
        def scan_node(u_before, a):
            res = newton(node_equation(a, u_before, cur[a + 1]), guess[a], rtol, max_iter)
            z = res.z
            if left_fixed:
                z = jnp.where(a == 0, u0_value, z)
            return z, res

        _, res = jax.lax.scan(scan_node, u0_value if left_fixed else guess[0], bulk)
        u_bulk, ok_bulk, rel_bulk, it_bulk = res
        it_bulk = jnp.max(it_bulk)
    if left_fixed:
        u_bulk = u_bulk.at[0].set(u0_value)
        ok_bulk = ok_bulk.at[0].set(True)
        rel_bulk = rel_bulk.at[0].set(0.0)

    if not plan.right_natural:
        nxt = jnp.concatenate([u_bulk, right_vals[j + 1][None]], axis=0)
        return cur[A], nxt, ok_bulk, rel_bulk, it_bulk

    # -- a = A natural: (u_{A-1}, φ_A^j) from E_{A-1} = 0 and D_3 L_{A-1}^j = 0 together ----
    last, m = A - 1, cur.shape[-1]
    u_before = u_bulk[last - 1]

    def tail(z):
        u, v = z[:m], z[m:]
        e, s = node_equation(last, u_before, v)(u)
        rbc = D3(cur[last], u, v, j, last)
        return jnp.concatenate([e, rbc]), s

    res = newton(tail, jnp.concatenate([guess[last], cur[A]]), rtol, max_iter)
    u_last, v = res.z[:m], res.z[m:]
    nxt = jnp.concatenate([u_bulk, u_last[None], (2.0 * v - prev[A])[None]], axis=0)
    return (v, nxt, jnp.concatenate([ok_bulk, res.converged[None]]),
            jnp.concatenate([rel_bulk, res.residual[None]]), jnp.maximum(it_bulk, res.iterations))


@dataclasses.dataclass(frozen=True)
class TriangleStepper(Stepper):
    """The vector-space triangle march (module docstring). State: the levels
    ``(φ^{j-1}, φ^j)``, ``(A+1, m)`` each, the last node of ``φ^j`` as the step ``j-1`` left
    it (a natural side ``a = A`` corrects it at step ``j``); no rates."""

    def init(self, plan, first, second):
        return (first, second), None

    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        prev, cur = state
        v, nxt, ok, rel, its = vector_triangle_step(plan, prev, cur, j, *sides)
        return Step((cur.at[-1].set(v), nxt), ok, rel, its, end=v)

    def level(self, state):
        return state[1]

    def last_node(self, plan, before, last):
        """``φ_A^N`` lies in no triangle: with a natural side ``a = A`` it completes the
        parallelogram of the last cell."""
        if not plan.right_natural:
            return None
        return last[-2] + before[-1] - before[-2]
