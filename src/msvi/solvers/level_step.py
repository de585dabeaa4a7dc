"""One step of the march of a rectangle cell: the whole next level at once.

For the rectangle ``□_a^j = ((j,a), (j+1,a), (j,a+1), (j+1,a+1))`` with vertex partials
``D_1..D_4`` (in that order), the coefficient of ``δφ_a^j`` in (3.2) is

    R_a^j = D_1 L_a^j + D_2 L_a^{j-1} + D_3 L_{a-1}^j + D_4 L_{a-1}^{j-1},

the DCEL (3.4) of the rectangle at interior nodes, and with the absent cells dropped:

* ``a = 0``: ``D_1 L_0^j + D_2 L_0^{j-1} = 0``; ``a = A``: ``D_3 L_{A-1}^j + D_4 L_{A-1}^{j-1} = 0``
  (zero traction (3.5));
* ``j = 0``: ``D_1 L_a^0 + D_3 L_{a-1}^0 = 0``; ``j = N``: ``D_2 L_a^{N-1} + D_4 L_{a-1}^{N-1} = 0``
  (zero momentum (3.6)).

At step ``j`` the levels ``φ^{j-1}, φ^j`` are known and the unknowns are the whole level
``u = φ^{j+1}``; the equations are the rows ``R_a^j``, ``a = 0..A``, each natural (the rows
above at ``a = 0, A``) or replaced by ``u_a = b_a^{j+1}`` on a prescribed side. ``R_a^j``
involves ``u_{a-1}, u_a, u_{a+1}`` (through the cells ``(j, a-1)`` and ``(j, a)``), so the step
is a block-tridiagonal nonlinear system, solved by :func:`~msvi.solvers.banded.newton_banded`.
Unlike the triangle, the natural rows at ``a = 0, A`` are equations for level ``j+1``, so a
natural side needs no correction of level ``j``.

The rows are assembled from the cell partials by the cell's offsets (vertices with
``dj = 0`` of the cells of strip ``j``, vertices with ``dj = 1`` of strip ``j-1``), so this
step serves any cell whose vertices cover the four corners of the unit square.

**The iteration.** Each evaluation gives the rows, their scales and the blocks
``∂R_a/∂u_{a'}`` from the cells (per cell, the partials of its level-``j`` vertices and their
forward-mode derivatives with respect to its level-``j+1`` vertices, once per cell, scattered
to the rows ``a + da_k``). A Newton correction is followed by an evaluation and the project's
test ``|E_a| <= rtol S_a + 4 ε |J_a| |u|_a`` at the corrected level, until every row passes:
the level returned is the last one tested. What the plan knows about the cell decides how much
is computed (:func:`_structure`, by a data-flow analysis of the traced blocks, exact for every
value, :mod:`msvi.solvers.dependence`):

* **affine rows** (the blocks read no value of level ``j+1``: the trapezoidal rule of a split
  ``L`` with a quadratic kinetic part, the midpoint rule of a quadratic ``L``): the blocks of
  the first evaluation are the blocks everywhere, so the later evaluations compute the rows
  only; one correction solves the rows and the second evaluation confirms it. Forward-mode
  derivatives through the correction are the tangents of the implicit function (for affine
  rows one Newton step from any start gives them).
* **constant blocks** (they read no value and no step index as well: every model of the
  scalar field except for a nonlinear potential under the midpoint rule): the blocks are
  computed once, at the plan; the correction is a division when they are (block) diagonal,
  the product with the precomputed dense inverse for up to 256 unknowns, else a solve with
  their cyclic reduction, also computed at the plan (:mod:`msvi.solvers.cyclic_reduction`).
  Affine rows whose blocks change with the step factor them once per step.
* **nonlinear rows**: the chord iteration of :func:`~msvi.solvers.banded.chord_banded`. The
  first evaluation computes the rows and the blocks at the guess together; the blocks are
  factored once, by cyclic reduction (:mod:`msvi.solvers.cyclic_reduction`), and the next
  evaluations compute the rows only. Two chord steps are made as straight-line code (the
  first is Newton's; from the extrapolated guess two suffice on the sine-Gordon kink of
  ``benchmarks/rectangle.py``), each tested, and the iteration stops at the first level
  that passes, without a further correction; where two steps do not suffice Newton steps
  follow. Forward-mode derivatives of the solve are given by the implicit function theorem
  (``δu = -J^{-1} ∂R/∂p δp`` at the solution, a ``custom_jvp``), so they stay exact. The
  cell quantities of an evaluation are computed with their transcendental intermediates
  stored (:func:`_stored`), so that each ``sin`` or ``cos`` of a cell is evaluated once, not
  once per kernel that reads it.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend import core

from . import cyclic_reduction
from .banded import (block_row_sums, block_tridiagonal_dense, block_tridiagonal_solve,
                     chord_banded, row_test)
from .dependence import dependencies

__all__ = ["carries_known", "covers_both_levels", "known_part", "level_step",
           "level_step_carried"]

DENSE_LIMIT = 256
"""Most unknowns ``(A+1) m`` for which a constant Jacobian is inverted once, at the plan: the
product with a dense inverse is then cheaper than a tridiagonal solve."""


def covers_both_levels(cell) -> bool:
    """Whether the cell has a vertex at each of ``(0,0), (1,0), (0,1), (1,1)`` and no other,
    the cells this step serves."""
    return sorted(cell.offsets) == [(0, 0), (0, 1), (1, 0), (1, 1)]


class _Cells(NamedTuple):
    """The cell functions of a plan, each vectorized over the ``A`` cells of a strip:
    ``f(*vertex_values, j, a_idx)`` with each vertex value ``(A, m)``."""

    low: tuple[int, ...]     # the vertices on the lower level (dj = 0), in cell order
    high: tuple[int, ...]    # the vertices on the upper level (dj = 1)
    upper_partials: object   # -> the partials of the high vertices, one (A, m) each
    lower_partials: object   # -> the partials of the low vertices
    lower_and_blocks: object  # -> (partials of the low vertices, blocks[i][q]: (A, m, m))
    cell_blocks: object      # the same blocks of one cell, not vectorized (for the analysis)
    all_partials: object     # -> the partials of the low vertices, then of the high ones


@functools.lru_cache(maxsize=64)
def _cells(plan) -> _Cells:
    f = plan.lagrangian.flat()
    dt, ds = plan.grid.dt, plan.grid.ds
    offsets = plan.lagrangian.cell.offsets
    n = len(offsets)
    low = tuple(k for k, (dj, _) in enumerate(offsets) if dj == 0)
    high = tuple(k for k, (dj, _) in enumerate(offsets) if dj == 1)

    def cell(*args):
        return f(*args[:n], dt, ds, *args[n:])

    grad_low = jax.grad(cell, argnums=low)
    grad_high = jax.grad(cell, argnums=high)
    grad_all = jax.grad(cell, argnums=low + high)

    def blocks(*args):
        """``(∂L/∂y_k for k in low, [[∂²L/∂y_k∂y_l for l in high] for k in low])``."""
        def partials(*hv):
            full = list(args)
            for k, v in zip(high, hv, strict=True):
                full[k] = v
            g = grad_low(*full)
            return g, g

        jac, g = jax.jacfwd(partials, argnums=tuple(range(len(high))), has_aux=True)(
            *(args[k] for k in high))
        return g, jac

    def vec(fun):
        return jax.vmap(fun, in_axes=(0,) * n + (None, 0))

    return _Cells(low, high, vec(grad_high), vec(grad_low), vec(blocks), blocks, vec(grad_all))


_STORED = frozenset({
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
    "atanh", "exp", "exp2", "expm1", "log", "log1p", "logistic", "pow", "cbrt", "erf", "erfc",
    "erf_inv", "lgamma", "digamma"})
"""The primitives whose results :func:`_stored` computes once and stores (calls of the math
library, or long polynomial approximations)."""

_CALLS = {"pjit": "jaxpr", "jit": "jaxpr", "closed_call": "call_jaxpr"}


def _store(x):
    """``x / (1 + 0 x)``: exactly ``x`` for finite ``x`` (``0 x`` is not folded: it is not zero
    for an infinite or NaN ``x``). XLA's CPU fusion duplicates cheap elementwise producers into
    each consumer kernel, but not this division, whose divisor is an array as large as the
    result: ``x`` is computed once and stored, and the consumers read it. (Measured: the
    compiled sine-Gordon midpoint step then has one ``sin`` and one ``cos`` kernel per
    evaluation; with a scalar divisor, ``x / one``, as many as without, several per
    evaluation.)"""
    return x / (1.0 + 0.0 * x)


def _eval_storing(jaxpr, consts, *args):
    """Evaluate ``jaxpr`` (inlining nested ``jit`` calls) with the result of each primitive of
    :data:`_STORED` passed through :func:`_store`."""
    env = {}

    def read(v):
        return v.val if isinstance(v, core.Literal) else env[v]

    for var, val in zip(jaxpr.constvars, consts, strict=True):
        env[var] = val
    for var, val in zip(jaxpr.invars, args, strict=True):
        env[var] = val
    for eqn in jaxpr.eqns:
        invals = [read(v) for v in eqn.invars]
        name = eqn.primitive.name
        if name in _CALLS:
            inner = eqn.params[_CALLS[name]]
            outs = _eval_storing(inner.jaxpr, inner.consts, *invals)
        else:
            outs = eqn.primitive.bind(*invals, **eqn.primitive.get_bind_params(eqn.params))
            if not eqn.primitive.multiple_results:
                outs = [outs]
            if name in _STORED:
                outs = [_store(x) for x in outs]
        for var, val in zip(eqn.outvars, outs, strict=True):
            env[var] = val
    return [read(v) for v in jaxpr.outvars]


def _stored(fun):
    """``fun`` with its transcendental intermediates computed once (:func:`_eval_storing`).

    The cell quantities of a strip (one ``sin`` and one ``cos`` per cell for sine-Gordon)
    feed many kernels: the rows at both vertices of each cell, their scales, the three bands,
    the row sums and the solver's operands. XLA fuses an elementwise producer into every one
    of its consumers, so without this each transcendental function is evaluated once per
    consumer (an optimization barrier does not prevent it: the CPU pipeline removes barriers
    before fusion). The values are the same, bit for bit."""
    def wrapped(*args):
        flat, tree = jax.tree_util.tree_flatten(args)
        flat = [jnp.asarray(x) for x in flat]
        closed, shapes = jax.make_jaxpr(
            lambda *leaves: fun(*jax.tree_util.tree_unflatten(tree, leaves)), return_shape=True)(
            *(jax.ShapeDtypeStruct(jnp.shape(x), jnp.result_type(x)) for x in flat))
        outs = _eval_storing(closed.jaxpr, closed.consts, *flat)
        return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(shapes), outs)

    return wrapped


def _scatter(terms, das, A: int):
    """``Σ_k terms_k`` placed at the rows ``a + da_k``, and the same sum of magnitudes."""
    rows = scale = 0.0
    for term, da in zip(terms, das, strict=True):
        pad = [(da, 1 - da), (0, 0)]
        rows = rows + jnp.pad(term, pad)
        scale = scale + jnp.pad(jnp.abs(term), pad)
    return rows, scale


def _bands(plan, cells: _Cells, jac):
    """The blocks ``(L, D, U)``, each ``(A+1, m, m)``, of the rows from the cell blocks: the
    block of cell ``a``, vertex ``k`` (level ``j``), vertex ``l`` (level ``j+1``) belongs to row
    ``a + da_k``, column ``a + da_l``."""
    offsets = plan.lagrangian.cell.offsets
    A, m = plan.grid.A, plan.lagrangian.fiber_size
    bands = [jnp.zeros((A + 1, m, m)) for _ in range(3)]
    for i, k in enumerate(cells.low):
        dak = offsets[k][1]
        for q, l in enumerate(cells.high):
            band = offsets[l][1] - dak + 1
            bands[band] = bands[band] + jnp.pad(jac[i][q], [(dak, 1 - dak), (0, 0), (0, 0)])
    return bands


def _masks(plan):
    """Static masks of the prescribed rows: ``fixed (A+1,)`` and, for the blocks, the rows
    kept free and the lower/upper blocks kept (the columns of prescribed values vanish)."""
    A = plan.grid.A
    fixed = np.zeros(A + 1, dtype=bool)
    fixed[0] = not plan.left_natural
    fixed[A] = not plan.right_natural
    free = ~fixed
    keep_lower = free & np.roll(free, 1)
    keep_upper = free & np.roll(free, -1)
    return fixed, free, keep_lower, keep_upper


def _masked_bands(plan, lower, diag, upper):
    _fixed, free, keep_lower, keep_upper = _masks(plan)
    eye = jnp.eye(plan.lagrangian.fiber_size)
    return (jnp.where(keep_lower[:, None, None], lower, 0.0),
            jnp.where(free[:, None, None], diag, eye),
            jnp.where(keep_upper[:, None, None], upper, 0.0))


class _Structure(NamedTuple):
    linear: bool                 # the rows are affine in the level j+1
    constant: bool               # ... with blocks independent of every value and of j
    bands: tuple | None          # the masked blocks (L, D, U) when constant (numpy)
    row_sums: np.ndarray | None  # |J_a| when constant
    solver: str                  # "diagonal", "dense" or "banded"
    inverse: object | None       # the inverse diagonal blocks, the dense inverse, or the
                                 # cyclic reduction of the blocks ("banded" and constant)


def _finite_inverse(M):
    """``M^{-1}`` (batched over leading axes), or ``None`` if ``M`` is singular or the inverse
    is not finite."""
    with np.errstate(all="ignore"):
        try:
            inverse = np.linalg.inv(M)
        except np.linalg.LinAlgError:
            return None
    return inverse if np.all(np.isfinite(inverse)) else None


@functools.lru_cache(maxsize=64)
def _structure(plan) -> _Structure:
    """What the plan's cell tells about the level system, decided once per plan.

    The blocks of one cell are traced at arbitrary values; the data-flow analysis of that
    trace (:func:`msvi.solvers.dependence.dependencies`) says whether they read the values
    of the upper vertices (if not, the rows are affine in the unknowns) and whether they read
    any value or the step index ``j`` (if not, they are the same at every step and are
    evaluated here, once)."""
    cells = _cells(plan)
    offsets = plan.lagrangian.cell.offsets
    n, m, A = len(offsets), plan.lagrangian.fiber_size, plan.grid.A
    y = jax.ShapeDtypeStruct((m,), jnp.float64)
    index = jax.ShapeDtypeStruct((), jnp.int32)

    def blocks_only(*args):
        return cells.cell_blocks(*args)[1]

    deps = dependencies(blocks_only, *([y] * n), index, index)
    read = frozenset().union(*deps)
    linear = not any(k in read for k in cells.high)
    constant = linear and not any(k in read for k in range(n + 1))   # values and j
    if not constant:
        return _Structure(linear, False, None, None, "banded", None)
    with jax.ensure_compile_time_eval():
        zeros = jnp.zeros((A, m))
        _, jac = cells.lower_and_blocks(*([zeros] * n), 0, jnp.arange(A))
        bands = _masked_bands(plan, *_bands(plan, cells, jac))
        row_sums = np.asarray(block_row_sums(*bands))
    lower, diag, upper = (np.asarray(b) for b in bands)
    if not np.any(lower) and not np.any(upper):
        inverse = _finite_inverse(diag)
        if inverse is not None:
            return _Structure(True, True, (lower, diag, upper), row_sums, "diagonal", inverse)
    if (A + 1) * m <= DENSE_LIMIT:
        inverse = _finite_inverse(block_tridiagonal_dense(lower, diag, upper))
        if inverse is not None:
            return _Structure(True, True, (lower, diag, upper), row_sums, "dense", inverse)
    with jax.ensure_compile_time_eval():
        factors = cyclic_reduction.factor(*(jnp.asarray(b) for b in (lower, diag, upper)))
    factors = jax.tree_util.tree_map(np.asarray, factors)
    return _Structure(True, True, (lower, diag, upper), row_sums, "banded", factors)


def _correction(st: _Structure, factors, e):
    """``J^{-1} E`` by the structure's solver (``factors``: the cyclic reduction of the blocks,
    for ``"banded"``)."""
    if st.solver == "diagonal":
        if e.shape[1] == 1:
            return e / st.bands[1][:, :, 0]
        return jnp.einsum("aij,aj->ai", st.inverse, e)
    if st.solver == "dense":
        return (st.inverse @ e.reshape(-1)).reshape(e.shape)
    return cyclic_reduction.solve(factors, e)


class _Level:
    """The level equations of step ``j``: rows, scales and blocks as functions of
    ``u = φ^{j+1}``. With ``store``, the transcendental intermediates of the cells are computed
    once per evaluation and stored (:func:`_stored`; the nonlinear rows, whose cell quantities
    feed the blocks as well as the rows)."""

    def __init__(self, plan, prev, cur, target, j, store: bool = False, known=None):
        self.plan, self.cur, self.target, self.j = plan, cur, target, j
        self.cells = cells = _cells(plan)
        wrap = _stored if store else (lambda fun: fun)
        self._wrap = wrap
        A = plan.grid.A
        self.offsets = offsets = plan.lagrangian.cell.offsets
        self.a_idx = jnp.arange(A)
        self.fixed = _masks(plan)[0]
        # the partials of the level-j vertices of strip j-1 (all of their arguments known),
        # unless the previous step computed them (``known``: see :meth:`rows_and_next`)
        if known is None:
            strip = (prev, cur)
            values = [strip[dj][da : da + A] for dj, da in offsets]
            terms = wrap(cells.upper_partials)(*values, j - 1, self.a_idx)
            known = _scatter(terms, [offsets[k][1] for k in cells.high], A)
        self.known, self.known_scale = known

    def _values(self, u):
        A = self.plan.grid.A
        u = jnp.where(self.fixed[:, None], self.target, u)
        strip = (self.cur, u)
        return [strip[dj][da : da + A] for dj, da in self.offsets]

    def _finish(self, u, terms):
        das = [self.offsets[k][1] for k in self.cells.low]
        rows, scale = _scatter(terms, das, self.plan.grid.A)
        fixed = self.fixed
        rows = jnp.where(fixed[:, None], u - self.target, rows + self.known)
        scale = jnp.where(fixed, 0.0, jnp.max(scale + self.known_scale, axis=1))
        return rows, scale

    def rows(self, u):
        """``(E, S)``: the rows ``(A+1, m)`` and their scales ``(A+1,)``."""
        terms = self._wrap(self.cells.lower_partials)(*self._values(u), self.j, self.a_idx)
        return self._finish(u, terms)

    def blocks(self, u):
        """``(L, D, U)`` at ``u``."""
        return self.full(u)[2]

    def rows_and_next(self, u):
        """``(E, S, known)``: the rows and their scales, and from the same evaluation of the
        cells the partials of their level-``j+1`` vertices at ``u``, scattered to the rows
        (with their magnitudes): the known part of the rows of step ``j+1`` if ``u`` is the
        level, which that step then need not compute (a march of nonlinear rows carries it:
        :func:`level_step_carried`)."""
        parts = self._wrap(self.cells.all_partials)(*self._values(u), self.j, self.a_idx)
        low = len(self.cells.low)
        rows, scale = self._finish(u, parts[:low])
        nxt = _scatter(parts[low:], [self.offsets[k][1] for k in self.cells.high],
                       self.plan.grid.A)
        return rows, scale, nxt

    def cell_quantities(self, u):
        """The partials of the level-``j`` vertices of each cell of strip ``j`` and their
        blocks (all the transcendental work of an evaluation)."""
        return self._wrap(self.cells.lower_and_blocks)(*self._values(u), self.j, self.a_idx)

    def assemble(self, u, quantities):
        """``(E, S, (L, D, U))`` from :meth:`cell_quantities` (scatters only)."""
        terms, jac = quantities
        rows, scale = self._finish(u, terms)
        bands = tuple(_masked_bands(self.plan, *_bands(self.plan, self.cells, jac)))
        return rows, scale, bands

    def full(self, u):
        """``(E, S, (L, D, U))``."""
        return self.assemble(u, self.cell_quantities(u))


def _iterate(plan, st: _Structure, level: _Level, guess):
    """Correct and test until every row passes (at most ``max_iter`` evaluations); returns
    ``(u, converged, rel, evaluations)``, ``u`` the last level tested."""
    if not st.linear:
        res = _iterate_nonlinear(plan, level, guess)
        return res.z, res.converged, res.residual, res.iterations
    rtol, max_iter = plan.rtol, plan.max_iter
    if st.constant:
        factors, row_sums = st.inverse, st.row_sums
        e, s = level.rows(guess)
    else:
        e, s, bands = level.full(guess)
        factors, row_sums = cyclic_reduction.factor(*bands), block_row_sums(*bands)
    done, rel = row_test(e, s, row_sums, guess, rtol)

    def body(state):
        u, e, _, _, it, _ = state
        step = _correction(st, factors, e)
        # a non-finite correction (a singular Jacobian, an overflow) ends the iteration at
        # the last finite iterate, whose residuals then name the rows that failed
        finite = jnp.all(jnp.isfinite(step))
        u = jnp.where(finite, u - step, u)
        e, s = level.rows(u)       # the blocks do not depend on u
        done, rel = row_test(e, s, row_sums, u, rtol)
        return u, e, done, rel, it + 1, ~finite

    def cond(state):
        *_, done, _, it, stuck = state
        return jnp.logical_and(jnp.logical_and(~jnp.all(done), it < max_iter), ~stuck)

    state = (guess, e, done, rel, jnp.asarray(1), jnp.asarray(False))
    if max_iter > 1:
        # the first correction and test unconditionally, outside the loop (so that what the
        # two evaluations share, e.g. the potential at level j, is computed once)
        state = body(state)
        state = jax.lax.while_loop(cond, body, state)
    u, _, done, rel, it, _ = state
    return u, jnp.logical_and(done, jnp.isfinite(rel)), rel, it


def _iterate_nonlinear(plan, level: _Level, guess, carry: bool = False):
    """:func:`_iterate` for rows nonlinear in ``u``: two chord steps of
    :func:`~msvi.solvers.banded.chord_banded` from the blocks at the guess (computed with the
    first rows, their cell quantities shared), factored by cyclic reduction, then Newton
    steps where two do not suffice. With ``carry`` the result's ``aux`` is the known part of
    the next step's rows (:meth:`_Level.rows_and_next`)."""
    e, s, bands = level.full(guess)
    if carry:
        # (the guess's own known part of the next step is needed only if no step is made)
        equation, first = level.rows_and_next, (e, s, bands, level.rows_and_next(guess)[2])
    else:
        equation, first = level.rows, (e, s, bands)
    return chord_banded(equation, level.blocks, guess, plan.rtol, plan.max_iter, first=first,
                        unrolled=2, aux=carry)


def _implicit_solve(plan, st: _Structure):
    """The nonlinear level solve ``(φ^{j-1}, φ^j, b^{j+1}, j) -> φ^{j+1}`` with the derivative
    of the implicit function: ``δu = -J(u)^{-1} (∂R/∂(φ^{j-1}, φ^j, b) · δ)`` at the solution."""

    @jax.custom_jvp
    def solve(prev, cur, target, j):
        level = _Level(plan, prev, cur, target, j, store=True)
        guess = jnp.where(level.fixed[:, None], target, 2.0 * cur - prev)
        u, ok, rel, it = _iterate(plan, st, level, guess)
        return u, ok.astype(jnp.float64), rel, it.astype(jnp.float64)

    @solve.defjvp
    def solve_jvp(primals, tangents):
        prev, cur, target, j = primals
        d_prev, d_cur, d_target, _ = tangents
        out = solve(prev, cur, target, j)
        u = out[0]

        def rows(prev, cur, target):
            return _Level(plan, prev, cur, target, j).rows(u)[0]

        _, d_rows = jax.jvp(rows, (prev, cur, target), (d_prev, d_cur, d_target))
        _, _, bands = _Level(plan, prev, cur, target, j, store=True).full(u)
        du = -block_tridiagonal_solve(*bands, d_rows)
        return out, (du, *(jnp.zeros_like(x) for x in out[1:]))

    return solve


def _target(plan, cur, j, left_vals, right_vals):
    """The prescribed values of level ``j+1`` at the sides, zero elsewhere, and the mask."""
    A = plan.grid.A
    fixed = _masks(plan)[0]
    target = jnp.zeros_like(cur)
    if fixed[0]:
        target = target.at[0].set(left_vals[j + 1])
    if fixed[A]:
        target = target.at[A].set(right_vals[j + 1])
    return target, fixed


def _outputs(cur, u, converged, rel, it, fixed, details, nodes=False):
    ok = converged | fixed
    rel = jnp.where(fixed, 0.0, rel)
    if details:
        return ok, rel
    if nodes:
        return cur[-1], u, ok, rel, it
    return cur[-1], u, jnp.all(ok), jnp.max(rel), it


def level_step(plan, prev, cur, j, left_vals, right_vals, details: bool = False,
               nodes: bool = False):
    """``(φ^{j-1}, φ^j) -> (φ_A^j, φ^{j+1}, converged, residual, iterations)`` (``φ_A^j`` is
    unchanged here); the test of the whole level, or with ``nodes`` of each row, ``(A+1,)``
    (with ``details``: those tests alone)."""
    st = _structure(plan)
    target, fixed = _target(plan, cur, j, left_vals, right_vals)
    if st.linear:
        level = _Level(plan, prev, cur, target, j)
        guess = jnp.where(fixed[:, None], target, 2.0 * cur - prev)
        u, converged, rel, it = _iterate(plan, st, level, guess)
    else:
        u, converged, rel, it = _implicit_solve(plan, st)(prev, cur, target, j)
        converged, it = converged > 0.5, it.astype(jnp.int32)
    return _outputs(cur, u, converged, rel, it, fixed, details, nodes)


def carries_known(plan) -> bool:
    """Whether a march of this plan carries the known part of the rows from step to step
    (:func:`level_step_carried`): the nonlinear rows, whose known part costs a transcendental
    evaluation of the cells that the previous step's last evaluation has already made."""
    return not _structure(plan).linear


def known_part(plan, prev, cur, j):
    """The known part of the rows of step ``j`` (the partials of the level-``j`` vertices of
    strip ``j - 1``, with their magnitudes), as :func:`level_step_carried` takes it."""
    level = _Level(plan, prev, cur, jnp.zeros_like(cur), j, store=True)
    return level.known, level.known_scale


def level_step_carried(plan, prev, cur, j, left_vals, right_vals, known, nodes: bool = False):
    """:func:`level_step` for nonlinear rows, given the known part of its rows (from
    :func:`known_part`, or from the previous step) and returning that of the next step as
    well: ``(φ_A^j, φ^{j+1}, ok, rel, iterations, known^{j+1})``. Its level equals
    :func:`level_step`'s to the rounding of a differently compiled program; it is not
    differentiable (the march's steps are not: :func:`level_step` is, through the implicit
    function). With ``nodes``: the tests of each row, as :func:`level_step` returns them."""
    target, fixed = _target(plan, cur, j, left_vals, right_vals)
    level = _Level(plan, prev, cur, target, j, store=True, known=known)
    guess = jnp.where(fixed[:, None], target, 2.0 * cur - prev)
    res = _iterate_nonlinear(plan, level, guess, carry=True)
    return (*_outputs(cur, res.z, res.converged, res.residual, res.iterations, fixed, False,
                      nodes), res.aux)

