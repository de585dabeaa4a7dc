"""The evolution marches, written once in the time-stepping frame, for every kind of cell.

The driver (chunks of compiled steps, failure reports, the whole march as one JAX program)
is shared; the step depends on the cell. Rectangle cells take the implicit level step of
:mod:`msvi.solvers.level_step` (a block-tridiagonal Newton solve for the whole next level).
The triangle step follows.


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

Space stepping is this march applied to the transposed problem
(:meth:`msvi.lagrangian.DiscreteLagrangian.transposed`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import march_failure
from ..grid import TRIANGLE, Grid
from ..lagrangian import DiscreteLagrangian
from ..pytree import register
from .boundary import Natural, prescribed_values
from .level_step import (carries_known, covers_both_levels, known_part, level_step,
                         level_step_carried)
from .newton import newton, newton_blocks

__all__ = ["MarchResult", "evolve", "flow", "march", "plan_for"]


class MarchResult(NamedTuple):
    phi: np.ndarray         # (n+1, A+1, m) in the march frame
    residual: np.ndarray    # (n-1,) largest relative residual of the equations of each step
    iterations: np.ndarray  # (n-1,) most Newton iterations at a node, per step


@dataclasses.dataclass(frozen=True)
class _Plan:
    """One march: the density and the grid (data: their steps and ``params`` are traced
    values of the compiled step) and the sides, tolerance and iteration limit (static).

    A march of triangle cells is compiled once for all grids of the same shape and all
    parameters of the same density function. The rectangle level step analyses its cell and
    factors constant blocks at the plan (:func:`msvi.solvers.level_step._structure`), with
    the concrete steps: it is compiled per plan."""

    lagrangian: DiscreteLagrangian
    grid: Grid
    left_natural: bool
    right_natural: bool
    rtol: float
    max_iter: int

    @property
    def traced(self) -> bool:
        """Whether the compiled step takes the grid and the density as data."""
        return self.lagrangian.cell is TRIANGLE


register(_Plan, data=("lagrangian", "grid"),
         static=("left_natural", "right_natural", "rtol", "max_iter"))


def compiled(fun):
    """``fun(plan, ...)`` compiled twice over: with the plan as data (triangle cells) or as
    a static argument (rectangle cells, see :class:`_Plan`)."""
    as_data, as_static = jax.jit(fun), jax.jit(fun, static_argnums=0)

    @functools.wraps(fun)
    def call(plan, *args):
        return (as_data if plan.traced else as_static)(plan, *args)

    return call


def _node_partials(plan: _Plan):
    f = plan.lagrangian.flat()
    dt, ds = plan.grid.dt, plan.grid.ds
    grads = [jax.grad(f, argnums=k) for k in range(3)]

    def D(k):
        return lambda y0, y1, y2, j, a: grads[k](y0, y1, y2, dt, ds, j, a)

    return D(0), D(1), D(2)


def _step(plan: _Plan, prev, cur, j, left_vals, right_vals, details: bool = False):
    """One step of the march: ``(φ^{j-1}, φ^j) -> (φ_A^j corrected, φ^{j+1})`` and diagnostics
    (with ``details``: whether each equation converged and its relative residual)."""
    if plan.lagrangian.cell is not TRIANGLE:
        return level_step(plan, prev, cur, j, left_vals, right_vals, details)
    return _triangle_step(plan, prev, cur, j, left_vals, right_vals, details)


def _triangle_step(plan: _Plan, prev, cur, j, left_vals, right_vals, details: bool = False):
    """The triangle step: node by node (split) or swept in ``a`` (see the module docstring)."""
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
        if details:
            return ok_bulk, rel_bulk
        return cur[A], nxt, jnp.all(ok_bulk), jnp.max(rel_bulk), it_bulk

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
    if details:
        return (jnp.concatenate([ok_bulk, res.converged[None]]),
                jnp.concatenate([rel_bulk, res.residual[None]]))
    ok = jnp.logical_and(jnp.all(ok_bulk), res.converged)
    rel = jnp.maximum(jnp.max(rel_bulk), res.residual)
    return v, nxt, ok, rel, jnp.maximum(it_bulk, res.iterations)


@compiled
def _failed_node(plan: _Plan, prev, cur, j, left_vals, right_vals):
    """The transverse index of the worst failed equation of step ``j`` (recomputed on failure
    only: a per-step argmax would cost as much as the step)."""
    ok, rel = _step(plan, prev, cur, j, left_vals, right_vals, details=True)
    bad = jnp.where(ok, -1.0, jnp.where(jnp.isfinite(rel), rel, jnp.inf))
    return jnp.argmax(bad)


@compiled
def _run_chunk(plan: _Plan, prev, cur, js, left_vals, right_vals):
    """The steps ``js`` of a chunk. Nonlinear rows of a rectangle cell carry the known part of
    each step's rows from the step before (:func:`~msvi.solvers.level_step.level_step_carried`);
    a chunk computes it at its first step, so a march resumed at a chunk's end starts the
    next chunk as the uninterrupted march does."""
    if plan.lagrangian.cell is not TRIANGLE and carries_known(plan):
        def carried(carry, j):
            prev, cur, known = carry
            v, nxt, ok, rel, its, known = level_step_carried(plan, prev, cur, j, left_vals,
                                                             right_vals, known)
            return (cur, nxt, known), (v, nxt, ok, rel, its)

        known = known_part(plan, prev, cur, js[0])
        (prev, cur, _), out = jax.lax.scan(carried, (prev, cur, known), js)
        return prev, cur, out

    def body(carry, j):
        prev, cur = carry
        v, nxt, ok, rel, its = _step(plan, prev, cur, j, left_vals, right_vals)
        if plan.lagrangian.cell is TRIANGLE:   # a rectangle step leaves φ_A^j as it is
            cur = cur.at[-1].set(v)
        return (cur, nxt), (v, nxt, ok, rel, its)

    (prev, cur), out = jax.lax.scan(body, (prev, cur), js)
    return prev, cur, out


class Progress(NamedTuple):
    """What ``on_chunk`` receives after each chunk: the levels ``0..level`` are computed
    (march frame); ``residual``, ``iterations``: those of the steps ``1..level-1``."""

    level: int
    residual: np.ndarray
    iterations: np.ndarray


def march(lagrangian: DiscreteLagrangian, grid: Grid, phi0, phi1, left, right, *,
          rtol: float, max_iter: int, chunk: int, node_of=lambda j, a: (j, a),
          level_name: str = "level", on_chunk=None) -> MarchResult:
    """March the DCEL from ``phi0, phi1`` (shape ``(A+1, m)``) over ``grid.N`` steps.

    ``node_of`` maps march-frame nodes to the caller's frame for error messages. Raises
    :class:`~msvi.errors.NewtonError` at the first node whose solve fails, keeping the levels
    computed before it. ``on_chunk(progress)`` is called after every chunk with a
    :class:`Progress` (progress reports).
    """
    N, A = grid.N, grid.A
    m = lagrangian.fiber_size
    plan, left_vals, right_vals = plan_for(lagrangian, grid, left, right, rtol, max_iter)
    phi = np.empty((N + 1, A + 1, m))
    phi[0], phi[1] = phi0, phi1
    residual = np.zeros(N - 1)
    iterations = np.zeros(N - 1, dtype=np.int64)
    prev, cur = jnp.asarray(phi0), jnp.asarray(phi1)
    lv, rv = jnp.asarray(left_vals), jnp.asarray(right_vals)
    steps = N - 1
    chunk = max(1, min(int(chunk), steps))
    for start in range(1, N, chunk):
        js = jnp.arange(start, start + chunk)
        prev, cur, (v, nxt, ok, rel, its) = _run_chunk(plan, prev, cur, js, lv, rv)
        count = min(chunk, N - start)
        v, nxt, ok, rel, its = (np.asarray(x[:count]) for x in (v, nxt, ok, rel, its))
        failed = np.flatnonzero(~ok)
        good = count if failed.size == 0 else int(failed[0])
        # step `start + i` corrects φ_A at its level j and produces level j + 1
        phi[start + 1 : start + 1 + good] = nxt[:good]
        phi[start : start + good, -1] = v[:good]
        residual[start - 1 : start - 1 + good] = rel[:good]
        iterations[start - 1 : start - 1 + good] = its[:good]
        if failed.size:
            j = start + good
            a = int(_failed_node(plan, jnp.asarray(phi[j - 1]), jnp.asarray(phi[j]), j, lv, rv))
            node = node_of(j, a)
            raise march_failure(node, float(rel[good]), int(its[good]), rtol, level_name,
                                phi[: j + 1].copy())
        if on_chunk is not None:
            level = start + count
            on_chunk(Progress(level, residual[: level - 1], iterations[: level - 1]))
        if count < chunk:
            break
    if isinstance(right, Natural) and lagrangian.cell is TRIANGLE:
        # φ_A^N lies in no triangle: complete the parallelogram of the last cell.
        phi[N, -1] = phi[N, -2] + phi[N - 1, -1] - phi[N - 1, -2]
    return MarchResult(phi, residual, iterations)


def flow(plan: _Plan, phi0, phi1, left_vals, right_vals):
    """The whole march as one JAX program: ``(φ^0, φ^1) -> φ``, shape ``(N+1, A+1, m)``.

    Differentiable (forward mode through the Newton iterations: the correction applied at the
    converged iterate makes the tangent that of the implicit function) and jit-able; returns
    also whether every local solve converged and the largest relative residual.
    """
    N = plan.grid.N

    @jax.checkpoint     # reverse mode recomputes a step instead of storing its intermediates
    def body(carry, j):
        prev, cur = carry
        v, nxt, ok, rel, _ = _step(plan, prev, cur, j, left_vals, right_vals)
        return (cur.at[-1].set(v), nxt), (v, nxt, ok, rel)

    _, (v, nxt, ok, rel) = jax.lax.scan(body, (phi0, phi1), jnp.arange(1, N))
    phi = jnp.concatenate([phi0[None], phi1[None], nxt], axis=0)
    phi = phi.at[1:N, -1].set(v)
    if plan.right_natural and plan.lagrangian.cell is TRIANGLE:
        phi = phi.at[N, -1].set(phi[N, -2] + phi[N - 1, -1] - phi[N - 1, -2])
    return phi, jnp.all(ok), jnp.max(rel)


_compiled_flow = compiled(flow)


def evolve(lagrangian: DiscreteLagrangian, grid: Grid, phi0, phi1, left_vals, right_vals, *,
           left_natural: bool, right_natural: bool, rtol: float, max_iter: int):
    """:func:`flow` of the plan of these data, compiled once per static plan (the triangle's
    plans as data): the entry point of :func:`msvi.flows.time_flow`. Slices ``(A+1, m)``,
    side values ``(N+1, m)``."""
    plan = _Plan(lagrangian, grid, bool(left_natural), bool(right_natural), float(rtol),
                 int(max_iter))
    return _compiled_flow(plan, phi0, phi1, left_vals, right_vals)


def plan_for(lagrangian: DiscreteLagrangian, grid: Grid, left, right, rtol: float,
             max_iter: int):
    """The static plan of a march and its side values ``(n+1, m)`` (zeros on natural sides)."""
    if lagrangian.cell is not TRIANGLE and not covers_both_levels(lagrangian.cell):
        raise NotImplementedError(f"evolution solvers for {lagrangian.cell.name} cells "
                                  f"{lagrangian.cell.offsets}")
    N, m = grid.N, lagrangian.fiber_size
    values = []
    for cond, side in ((left, "a=0"), (right, "a=A")):
        if isinstance(cond, Natural):
            values.append(np.zeros((N + 1, m)))
        else:
            values.append(prescribed_values(cond, grid.times, lagrangian.fiber_shape,
                                            side).reshape(N + 1, m))
    plan = _Plan(lagrangian, grid, isinstance(left, Natural), isinstance(right, Natural),
                 float(rtol), int(max_iter))
    return plan, values[0], values[1]
