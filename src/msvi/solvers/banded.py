"""Banded (block-tridiagonal) nonlinear systems: one Newton solve for a whole level.

The implicit marches of the rectangle cells solve at each step a system ``E(u) = 0`` in the
unknowns ``u = (u_0, ..., u_{n-1})``, ``u_a ∈ R^d``, in which the equation ``E_a`` depends on
``u_{a-1}, u_a, u_{a+1}`` only. Its Jacobian is block tridiagonal,

    J = tridiag(L_a, D_a, U_a),   L_a = ∂E_a/∂u_{a-1},  D_a = ∂E_a/∂u_a,  U_a = ∂E_a/∂u_{a+1},

each block ``d x d``. It is obtained from ``3 d`` forward-mode products (*colored* JVPs): the
seed of color ``c ∈ {0, 1, 2}`` and component ``k`` is ``e_k`` at every node ``a ≡ c (mod 3)``;
two nodes of one color are never neighbours of the same row, so the product's row ``a``
holds exactly the column ``k`` of the block ``∂E_a/∂u_{a'}`` with ``a' ≡ c``. The Newton
correction solves ``J δ = E`` by the block Thomas algorithm (block LU without pivoting
between blocks, a ``lax.scan`` forward and back), or, for ``d = 1``, by
``jax.lax.linalg.tridiagonal_solve`` (LAPACK ``gtsv``). The cost is ``O(n d^3)``, not the
``O(n^3 d^3)`` of a dense solve.

The convergence test and the relative residual are those of :mod:`msvi.solvers.newton`, row
by row: row ``a`` has converged when ``|E_a| <= rtol S_a + 4 ε |J_a| |u|_a``, with ``|J_a|``
the largest absolute row sum of the blocks of row ``a`` and ``|u|_a`` the largest value of
``u_{a-1}, u_a, u_{a+1}``; iteration stops when every row has converged, and the correction
computed at the converged iterate is still applied. A non-finite correction stops the
iteration at the last finite iterate (the rows not converged there are reported as failed).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import cyclic_reduction

__all__ = [
    "BandedResult",
    "banded_jacobian",
    "block_row_sums",
    "block_tridiagonal_dense",
    "block_tridiagonal_solve",
    "ChordJacobian",
    "chord_banded",
    "chord_jacobian_shape",
    "newton_banded",
    "row_test",
]

_EPS = float(jnp.finfo(jnp.float64).eps)


def block_tridiagonal_solve(lower: jax.Array, diag: jax.Array, upper: jax.Array,
                            rhs: jax.Array) -> jax.Array:
    """Solve ``L_a x_{a-1} + D_a x_a + U_a x_{a+1} = r_a``, ``a = 0..n-1``.

    Args:
        lower, diag, upper: the blocks, each ``(n, d, d)``; ``lower[0]`` and ``upper[n-1]``
            are ignored.
        rhs: ``(n, d)``.

    Returns:
        ``x: (n, d)``. Block LU without pivoting between blocks (the forward sweep
        ``C_a = (D_a - L_a C_{a-1})^{-1} U_a``, ``y_a = (D_a - L_a C_{a-1})^{-1}(r_a - L_a y_{a-1})``,
        then ``x_a = y_a - C_a x_{a+1}``); stable for the block diagonally dominant matrices
        of the marches (the inertia term dominates). Differentiable and jit-able.
    """
    _n, d = rhs.shape
    if d == 1:
        dl = lower[:, 0, 0].at[0].set(0.0)
        du = upper[:, 0, 0].at[-1].set(0.0)
        return jax.lax.linalg.tridiagonal_solve(dl, diag[:, 0, 0], du, rhs)
    lower = lower.at[0].set(0.0)
    upper = upper.at[-1].set(0.0)

    # the factors (C_a and the pivots) in a sweep of their own, so that the solution is a
    # linear function of rhs alone (transposable: reverse mode through a tangent solve)
    def factor(c_prev, blocks):
        low, dia, up = blocks
        pivot = dia - low @ c_prev
        c = jnp.linalg.solve(pivot, up)
        return c, (c, pivot)

    _, (c, pivots) = jax.lax.scan(factor, jnp.zeros((d, d), rhs.dtype), (lower, diag, upper))

    def forward(y_prev, blocks):
        low, pivot, r = blocks
        y = jnp.linalg.solve(pivot, r - low @ y_prev)
        return y, y

    _, y = jax.lax.scan(forward, jnp.zeros((d,), rhs.dtype), (lower, pivots, rhs))

    def backward(x_next, blocks):
        c_a, y_a = blocks
        x = y_a - c_a @ x_next
        return x, x

    _, x = jax.lax.scan(backward, jnp.zeros((d,), rhs.dtype), (c, y), reverse=True)
    return x


def banded_jacobian(linear: Callable[[jax.Array], jax.Array], n: int, d: int):
    """The blocks ``(L, D, U)``, each ``(n, d, d)``, of the block-tridiagonal linear map
    ``linear: (n, d) -> (n, d)`` (a JVP), from ``3 d`` colored products."""
    color = jnp.arange(n) % 3
    seeds = (color[None, None, :, None] == jnp.arange(3)[:, None, None, None]) & (
        jnp.arange(d)[None, :, None, None] == jnp.arange(d)[None, None, None, :])
    seeds = seeds.astype(jnp.float64).reshape(3 * d, n, d)      # [c*d + k, a, l] = e_k at a ≡ c
    prods = jax.vmap(linear)(seeds).reshape(3, d, n, d)          # [c, k, a, l] = ∂E_al/∂u_a'k
    prods = jnp.transpose(prods, (0, 2, 3, 1))                   # [c, a, l, k]
    a = jnp.arange(n)
    diag = prods[a % 3, a]
    lower = prods[(a - 1) % 3, a]
    upper = prods[(a + 1) % 3, a]
    return lower, diag, upper


class ChordJacobian(NamedTuple):
    """A factored Jacobian of :func:`chord_banded`, to be used again by a later solve."""
    factors: cyclic_reduction.CyclicReduction
    row_sums: jax.Array    # (n,) |J_a| of :func:`block_row_sums`


class BandedResult(NamedTuple):
    z: jax.Array           # (n, d) the last iterate
    converged: jax.Array   # (n,) bool, row by row
    residual: jax.Array    # (n,) relative residual of each row at its last test
    iterations: jax.Array  # () residual evaluations
    jacobian: ChordJacobian | None = None   # chord_banded: the last factored Jacobian
    aux: object = None     # chord_banded with aux: what equation returned with E at z


def newton_banded(equation: Callable[[jax.Array], tuple[jax.Array, jax.Array]], z0: jax.Array,
                  rtol: float, max_iter: int, jacobian: Callable | None = None) -> BandedResult:
    """Newton's method for a block-tridiagonal system ``E(z) = 0``, ``z: (n, d)``.

    ``equation(z)`` returns ``(E: (n, d), S: (n,))``, the rows and their scales; ``E_a`` may
    depend on ``z_{a-1}, z_a, z_{a+1}`` only (this is not checked: a wider coupling gives a
    wrong Jacobian and a Newton failure, not a wrong answer). The Jacobian comes from one
    linearization and ``3 d`` colored JVPs (:func:`banded_jacobian`), the correction from
    :func:`block_tridiagonal_solve`. ``jacobian(z) -> (E, S, L, D, U)``, when given, replaces
    both: it returns the rows, their scales and the blocks at once (e.g. from derivatives of
    the cells, which know their own sparsity).
    """
    n, d = z0.shape

    def body(state):
        z, it, _, _, _ = state
        if jacobian is None:
            e, linear, s = _linearize(equation, z)
            lower, diag, upper = banded_jacobian(linear, n, d)
        else:
            e, s, lower, diag, upper = jacobian(z)
        done, rel = row_test(e, s, block_row_sums(lower, diag, upper), z, rtol)
        step = block_tridiagonal_solve(lower, diag, upper, e)
        # a non-finite correction (a singular Jacobian, an overflow) ends the iteration at
        # the last finite iterate, whose residuals then name the rows that failed
        finite = jnp.all(jnp.isfinite(step))
        return jnp.where(finite, z - step, z), it + 1, done, rel, ~finite

    def cond(state):
        _, it, done, _, stuck = state
        return jnp.logical_and(jnp.logical_and(~jnp.all(done), it < max_iter), ~stuck)

    init = (z0, jnp.asarray(0), jnp.zeros(n, dtype=bool), jnp.full(n, jnp.inf),
            jnp.asarray(False))
    z, it, done, rel, _ = jax.lax.while_loop(cond, body, init)
    return BandedResult(z, jnp.logical_and(done, jnp.isfinite(rel)), rel, it)


def chord_banded(equation: Callable[[jax.Array], tuple[jax.Array, jax.Array]],
                 blocks: Callable[[jax.Array], tuple[jax.Array, jax.Array, jax.Array]],
                 z0: jax.Array, rtol: float, max_iter: int,
                 refresh: float = 0.25, noise: jax.Array | None = None,
                 jacobian: ChordJacobian | None = None,
                 refactor: jax.Array | bool = True,
                 first: tuple | None = None, unrolled: int = 0,
                 aux: bool = False, globalized: bool = False,
                 min_step: float = 2.0 ** -8) -> BandedResult:
    """The chord (simplified Newton) iteration for a block-tridiagonal system ``E(z) = 0``.

    ``equation(z) -> (E: (n, d), S: (n,))`` as for :func:`newton_banded`; ``blocks(z) ->
    (L, D, U)`` the blocks of its Jacobian. ``noise: (n, d)``, when given, is a rounding
    floor of the components of ``E`` that the test adds to its own (see :func:`row_test`): a
    quantity ``y(z)`` inside ``E`` that is large next to its variation (a strain near its
    reference value ``E6``) is rounded to ``ε |y|``, ``E`` is then a staircase in ``z`` with
    steps ``|∂E/∂y| ε |y|`` which no correction resolves, and ``noise = 4 ε |∂E/∂y| |y|``
    is the residual it lets one reach.

    The Jacobian is evaluated and factored (:func:`msvi.solvers.cyclic_reduction.factor`)
    at ``z0`` only, and every iteration

        z_{k+1} = z_k - J(z_0)^{-1} E(z_k)

    costs one evaluation of ``E`` and one solve with the stored factors. Its first step is
    Newton's; it then converges linearly with the rate ``|I - J(z_0)^{-1} J(z_k)|``, small when
    the Jacobian is dominated by terms that do not depend on ``z`` (the inertia and the
    stiffness of the marches). When the largest relative residual falls by less than the
    factor ``refresh`` in an iteration (and has not converged), the Jacobian is evaluated and
    factored again at the new iterate (that iteration is a Newton step).

    ``jacobian``: a factored Jacobian of an earlier solve (its result's ``jacobian``), used in
    place of ``J(z_0)`` unless ``refactor`` (a traced boolean allowed) is true: a march whose
    levels change little from step to step then factors a Jacobian only when the contraction
    slows, not at every step. The first iteration is then a chord step too, and the same
    refresh rule applies. The result's ``jacobian`` is the last one factored (or the one
    given), for the next solve.

    Each iterate is tested (the test of :func:`newton_banded`, with ``|J_a|`` of the last
    factored Jacobian, and ``noise``) right after it is computed, and the iteration stops at
    the first one that passes: no correction follows the last test, so the result is the
    tested iterate. A non-finite correction stops the iteration at the last finite iterate.
    ``iterations`` counts the evaluations of ``E``.

    ``first = (E, S, (L, D, U))``, when given, are the rows, scales and blocks at ``z0``
    computed together (e.g. by cells that share their transcendental intermediates between
    the rows and the blocks); they replace the first calls of ``equation`` and ``blocks``
    (and ``jacobian``).

    ``aux``: ``equation(z)`` returns ``(E, S, X)``, ``X`` any pytree computed with ``E`` (the
    known part of the next level's rows, for a march), and the result's ``aux`` is the ``X``
    of the iterate returned; ``first`` then ends with the ``X`` at ``z0``.

    ``unrolled``: the number of first chord steps made as straight-line code (each tested, none
    made once an iterate has passed; a non-finite component of one of their corrections
    leaves its unknown as it was), followed, where they do not reach an iterate that passes,
    by Newton steps (the Jacobian factored at each iterate). The loop then carries no factors
    and costs little to enter and to skip; the result's ``jacobian`` is the one at ``z0``.
    A loop iteration is a sequence of separately dispatched kernels and a refresh a
    conditional: this pays where a solve is known to take about that many steps (the level
    step of a march, :mod:`msvi.solvers.level_step`).

    ``globalized``: every step must pass Deuflhard's natural monotonicity test (a chord step
    that fails it is discarded and the Jacobian refactored, a Newton step is halved, down to
    ``min_step``; :func:`_globalized`), for the first guesses far from the solution of the
    implicit marches at large time steps (docs/rectangle_lie.md, "Stiff beams"). Not with
    ``unrolled``.
    """
    if globalized and unrolled:
        raise ValueError(f"globalized=True takes no unrolled steps, got unrolled={unrolled!r}")

    def factored(lower, diag, upper):
        return cyclic_reduction.factor(lower, diag, upper), block_row_sums(lower, diag, upper)

    def prepare(z):
        return factored(*blocks(z))

    def test(e, s, sums, z):
        done, rel = row_test(e, s, sums, z, rtol, noise)
        return done, rel, jnp.all(done), jnp.max(rel)

    def result(z, done, rel, it, factors, sums, extra):
        return BandedResult(z, jnp.logical_and(done, jnp.isfinite(rel)), rel, it,
                            ChordJacobian(factors, sums), extra)

    def evaluate(z):
        out = equation(z)
        return out if aux else (*out, None)

    if first is not None:
        e0, s0, bands0, *rest = first
        x0 = rest[0] if aux else None
        factors0, sums0 = factored(*bands0)
    else:
        e0, s0, x0 = evaluate(z0)
        if jacobian is None:
            factors0, sums0 = prepare(z0)
        else:
            factors0, sums0 = jax.lax.cond(refactor, lambda: prepare(z0),
                                           lambda: tuple(jacobian))
    done, rel, passed, worst = test(e0, s0, sums0, z0)

    def step(factors, z, e):
        """``z - J^{-1} E`` and whether the correction is finite: a non-finite one (a
        singular Jacobian, an overflow) ends the iteration at the last finite iterate, whose
        residuals then name the rows that failed."""
        correction = cyclic_reduction.solve(factors, e)
        finite = jnp.all(jnp.isfinite(correction))
        return jnp.where(finite, z - correction, z), finite

    def going(state):
        it, stuck, passed = state[-3:]
        return jnp.logical_and(jnp.logical_and(~passed, it < max_iter), ~stuck)

    if unrolled:
        z, e, x, it = z0, e0, x0, jnp.asarray(1)
        for _ in range(min(unrolled, max_iter - 1)):
            go = ~passed
            correction = cyclic_reduction.solve(factors0, e)
            z = jnp.where(go & jnp.isfinite(correction), z - correction, z)
            e, s, x = evaluate(z)       # at the same z once it has passed
            done, rel, passed, _ = test(e, s, sums0, z)
            it = it + go.astype(it.dtype)

        def newton(state):
            z, e, _, _, _, it, _, _ = state
            factors, sums = prepare(z)
            z, finite = step(factors, z, e)
            e, s, x = evaluate(z)
            done, rel, passed, _ = test(e, s, sums, z)
            return z, e, x, done, rel, it + 1, ~finite, passed

        z, _, x, done, rel, it, _, _ = jax.lax.while_loop(
            going, newton, (z, e, x, done, rel, it, jnp.asarray(False), passed))
        return result(z, done, rel, it, factors0, sums0, x)

    if globalized:
        return _globalized(evaluate, prepare, test, result, z0, e0, x0, factors0, sums0,
                           done, rel, passed, fresh=(jnp.asarray(True) if first is not None
                                                     or jacobian is None else refactor),
                           max_iter=max_iter, refresh=refresh, min_step=min_step)

    def chord(state):
        z, e, _, factors, sums, _, _, worst, slow, it, _, _ = state
        # refactored at the iterate after a slow step: this step is then Newton's
        factors, sums = jax.lax.cond(slow, lambda: prepare(z), lambda: (factors, sums))
        z, finite = step(factors, z, e)
        e, s, x = evaluate(z)
        done, rel, passed, worst_new = test(e, s, sums, z)
        slow = ~passed & (worst_new > refresh * worst) & finite
        return z, e, x, factors, sums, done, rel, worst_new, slow, it + 1, ~finite, passed

    z, _, x, factors, sums, done, rel, _, _, it, _, _ = jax.lax.while_loop(
        going, chord, (z0, e0, x0, factors0, sums0, done, rel, worst, jnp.asarray(False),
                       jnp.asarray(1), jnp.asarray(False), passed))
    return result(z, done, rel, it, factors, sums, x)


def _globalized(evaluate, prepare, test, result, z0, e0, x0, factors0, sums0, done0, rel0,
                passed0, *, fresh, max_iter, refresh, min_step) -> BandedResult:
    """The chord iteration of :func:`chord_banded` with ``globalized=True``: every step is
    accepted by the natural monotonicity test (Deuflhard), on the corrections of the
    factored Jacobian ``F`` in use,

        Δ_k = F^{-1} E(z_k),   z_t = z_k - α Δ_k,   accepted when
        ‖F^{-1} E(z_t)‖ <= (1 - α/4) ‖Δ_k‖,

    a test invariant under a scaling of the rows (the relative residuals of the rows, which
    saturate near 1 far from the solution, are not a merit function), with ``‖·‖`` the RMS
    norm of the unknowns scaled component by component (by the largest value of the
    component in ``z_0`` or in its first correction, at least ``1e-3`` of the largest
    component's). The correction at the accepted iterate is the next step's, so that a
    chord step costs one evaluation of ``E`` and one solve, as without the test.

    * A chord step (``F`` factored at an earlier iterate or an earlier solve) that fails the
      test is discarded, and ``F`` is refactored at ``z_k``: the next step is Newton's.
    * A Newton step (``F`` factored at ``z_k``) that fails it is cut back, ``α = 1/2, 1/4,
      ...``; the iteration stops (the rows not converged reported as failed) when ``α``
      would fall below ``min_step``.
    * An accepted step whose contraction ``‖F^{-1} E(z_t)‖/‖Δ_k‖`` exceeds ``refresh``
      refactors ``F`` at ``z_t``.

    Every trial point is tested (the row test of :func:`chord_banded`) and the iteration stops
    at the first that passes. ``iterations`` counts the evaluations of ``E``."""
    delta0 = cyclic_reduction.solve(factors0, e0)
    scale = jnp.maximum(jnp.max(jnp.abs(z0), axis=0), jnp.max(jnp.abs(delta0), axis=0))
    scale = jnp.where(jnp.isfinite(scale), scale, 0.0)
    # a component that vanishes to first order (the axial velocity of a beam bending from
    # rest) is measured against 1e-3 of the largest, not against its own rounding
    scale = jnp.maximum(scale, 1e-3 * jnp.max(scale))
    scale = jnp.where(scale > 0, scale, 1.0)

    def size(v):
        return jnp.sqrt(jnp.mean(jnp.square(v / scale)))

    def going(state):
        it, stuck, passed = state[-3:]
        return ~passed & (it < max_iter) & ~stuck

    def body(state):
        z, e, x, delta, factors, sums, fresh, alpha, done, rel, it, _, _ = state
        trial = z - alpha * delta
        e_t, s_t, x_t = evaluate(trial)
        done_t, rel_t, passed_t, _ = test(e_t, s_t, sums, trial)
        delta_t = cyclic_reduction.solve(factors, e_t)
        theta = size(delta_t) / size(delta)
        finite = jnp.all(jnp.isfinite(delta_t)) & jnp.isfinite(theta)
        accept = passed_t | (finite & (theta <= 1.0 - 0.25 * alpha))
        pick = functools.partial(jnp.where, accept)
        z, e = pick(trial, z), pick(e_t, e)
        x = jax.tree_util.tree_map(pick, x_t, x)
        done, rel = pick(done_t, done), pick(rel_t, rel)
        # refactor at the new iterate after a slow contraction, or at the old one after a
        # chord step that failed the test; cut a Newton step that failed it
        renew = ~passed_t & ((accept & (theta > refresh)) | (~accept & ~fresh))
        cut = ~accept & fresh
        stuck = cut & (0.5 * alpha < min_step)

        def refactored():
            factors, sums = prepare(z)
            return factors, sums, cyclic_reduction.solve(factors, e)

        factors, sums, delta = jax.lax.cond(
            renew, refactored, lambda: (factors, sums, pick(delta_t, delta)))
        alpha = jnp.where(cut, 0.5 * alpha, 1.0)
        fresh = renew | (fresh & ~accept)
        return (z, e, x, delta, factors, sums, fresh, alpha, done, rel, it + 1, stuck,
                passed_t)

    state = (z0, e0, x0, delta0, factors0, sums0, jnp.asarray(fresh), jnp.asarray(1.0), done0,
             rel0, jnp.asarray(1), jnp.asarray(False), passed0)
    z, _, x, _, factors, sums, _, _, done, rel, it, _, _ = jax.lax.while_loop(going, body,
                                                                               state)
    return result(z, done, rel, it, factors, sums, x)


def chord_jacobian_shape(blocks: Callable, z: jax.Array) -> ChordJacobian:
    """A :class:`ChordJacobian` of zeros with the shapes that ``blocks`` at ``z`` factors to
    (the placeholder a march carries before its first factorization)."""
    def prepare(z):
        lower, diag, upper = blocks(z)
        return ChordJacobian(cyclic_reduction.factor(lower, diag, upper),
                             block_row_sums(lower, diag, upper))

    shapes = jax.eval_shape(prepare, z)
    return jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)


def block_row_sums(lower: jax.Array, diag: jax.Array, upper: jax.Array) -> jax.Array:
    """``|J_a|``, ``(n,)``: the largest absolute row sum of the blocks of row ``a``
    (``lower[0]`` and ``upper[n-1]`` ignored)."""
    rows = jnp.sum(jnp.abs(diag), axis=2) + jnp.sum(jnp.abs(lower.at[0].set(0.0)), axis=2) \
        + jnp.sum(jnp.abs(upper.at[-1].set(0.0)), axis=2)
    return jnp.max(rows, axis=1)


def row_test(e: jax.Array, s: jax.Array, row_sums: jax.Array, z: jax.Array, rtol: float,
             noise: jax.Array | None = None):
    """The project's convergence test, row by row: ``(done, rel)``, each ``(n,)``.

    Row ``a`` has converged when ``|E_a| <= rtol S_a + 4 ε |J_a| |z|_a``, with ``|J_a|`` from
    :func:`block_row_sums` and ``|z|_a`` the largest value of ``z_{a-1}, z_a, z_{a+1}``;
    ``rel = |E_a| / (S_a + 4 ε |J_a| |z|_a / rtol)`` is its relative residual.

    ``noise: (n, d)``, when given, is a further rounding floor of each component, from
    intermediate quantities whose rounding no change of ``z`` resolves (e.g. a strain near
    its reference value, see :func:`chord_banded`): component ``i`` of row ``a`` has
    converged when ``|E_ai| <= rtol S_a + 4 ε |J_a| |z|_a + noise_ai``, and
    ``rel = max_i |E_ai| / (S_a + (4 ε |J_a| |z|_a + noise_ai) / rtol)``. Without it the
    test is the row-wise one above, bit for bit."""
    size = jnp.max(jnp.abs(z), axis=1)
    near = jnp.maximum(size, jnp.maximum(jnp.pad(size[:-1], (1, 0)), jnp.pad(size[1:], (0, 1))))
    floor = 4.0 * _EPS * row_sums * near
    if noise is not None:
        err = jnp.abs(e)
        done = jnp.all(err <= (rtol * s + floor)[:, None] + noise, axis=1)
        denom = s[:, None] + (floor[:, None] + noise) / rtol
        rel = jnp.max(jnp.where(denom > 0, err / jnp.where(denom > 0, denom, 1.0), err),
                      axis=1)
        return done, rel
    err = jnp.max(jnp.abs(e), axis=1)
    done = err <= rtol * s + floor
    denom = s + floor / rtol
    rel = jnp.where(denom > 0, err / jnp.where(denom > 0, denom, 1.0), err)
    return done, rel


def _linearize(equation, z):
    """``(E(z), v -> ∂E(z)·v, S(z))`` from one linearization of ``equation``."""
    (e, s), lin = jax.linearize(equation, z)

    def linear(v):
        return lin(v)[0]

    return e, linear, s


def block_tridiagonal_dense(lower, diag, upper) -> jax.Array:
    """The dense ``(n d, n d)`` matrix of the blocks ``lower, diag, upper: (n, d, d)`` (row ``a``:
    ``lower[a]`` in block column ``a-1``, ``diag[a]`` in ``a``, ``upper[a]`` in ``a+1``;
    ``lower[0]`` and ``upper[n-1]`` are ignored), for checks and small systems (a JAX
    function of the blocks)."""
    lower, diag, upper = (jnp.asarray(x, dtype=jnp.float64) for x in (lower, diag, upper))
    n, d, _ = diag.shape
    eye = jnp.eye(n)
    M = (jnp.einsum("ab,aij->aibj", eye, diag)
         + jnp.einsum("ab,aij->aibj", jnp.eye(n, k=-1), lower)
         + jnp.einsum("ab,aij->aibj", jnp.eye(n, k=1), upper))
    return M.reshape(n * d, n * d)
