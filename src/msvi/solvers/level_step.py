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
the level returned is the last one tested. What the cell's function tells about its rows
decides how much is computed (:func:`_structure`, by a data-flow analysis of the blocks of one
cell traced with its values, the step index, the steps and ``params`` abstract: exact for
every value of each, :mod:`msvi.solvers.dependence`; decided once per static plan):

* **affine rows** (the blocks read no value of level ``j+1``: the trapezoidal rule of a split
  ``L`` with a quadratic kinetic part, the midpoint rule of a quadratic ``L``): the blocks of
  the first evaluation are the blocks everywhere, so the later evaluations compute the rows
  only; one correction solves the rows and the second evaluation confirms it.
* **constant blocks** (they read no value and no step index as well: every model of the
  scalar field except for a nonlinear potential under the midpoint rule): the blocks are
  computed once per compiled program from its traced steps and ``params``
  (:func:`level_constants`, through the stepper's prepared plan); the correction is a
  division when the blocks coupling neighbouring nodes are structural zeros, the product
  with the dense inverse for up to 256 unknowns, else a solve with their cyclic reduction
  (:mod:`msvi.solvers.cyclic_reduction`), computed with the blocks. Affine rows whose
  blocks change with the step factor them once per step.
* **nonlinear rows**: the chord iteration of :func:`~msvi.solvers.banded.chord_banded`. The
  first evaluation computes the rows and the blocks at the guess together; the blocks are
  factored once, by cyclic reduction (:mod:`msvi.solvers.cyclic_reduction`), and the next
  evaluations compute the rows only. Two chord steps are made as straight-line code (the
  first is Newton's; from the extrapolated guess two suffice on the sine-Gordon kink of
  ``benchmarks/rectangle.py``), each tested, and the iteration stops at the first level
  that passes, without a further correction; where two steps do not suffice Newton steps
  follow. The cell quantities of an evaluation are computed with their transcendental
  intermediates stored (:func:`_stored`), so that each ``sin`` or ``cos`` of a cell is
  evaluated once, not once per kernel that reads it.

The derivatives of every level solve are those of the implicit function at the solution,
``δu = -J^{-1} ∂R/∂p δp`` (a ``custom_jvp``, :func:`_solve`, with the plan an argument:
``p`` includes the steps and ``params``), so forward and reverse mode stay exact and never
differentiate the iterations.
"""

from __future__ import annotations

import dataclasses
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

__all__ = ["Constants", "carries_known", "covers_both_levels", "known_part", "level_constants",
           "level_step", "level_step_carried"]

DENSE_LIMIT = 256
"""Most unknowns ``(A+1) m`` for which a constant Jacobian is inverted (once per compiled
program): the product with a dense inverse is then cheaper than a tridiagonal solve."""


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
    density: object          # L_d of one cell, (*vertex_values, j, a) -> ()


def _cells(plan) -> _Cells:
    """The cell functions of ``plan``, reading its steps and the density's ``params`` (which
    may be traced) when called."""
    f = plan.lagrangian.flat()
    offsets = plan.lagrangian.cell.offsets
    n = len(offsets)
    low = tuple(k for k, (dj, _) in enumerate(offsets) if dj == 0)
    high = tuple(k for k, (dj, _) in enumerate(offsets) if dj == 1)

    def cell(*args):
        return f(*args[:n], plan.grid.dt, plan.grid.ds, *args[n:])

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

    return _Cells(low, high, vec(grad_high), vec(grad_low), vec(blocks), blocks, vec(grad_all),
                  cell)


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
    """What the cell tells about the level system, for every value of the steps and
    ``params`` (static: a key of the compiled programs)."""

    linear: bool                 # the rows are affine in the level j+1
    constant: bool               # ... with blocks independent of the values and of j
    solver: str                  # "diagonal", "dense" or "banded"


class Constants(NamedTuple):
    """The constant blocks of a level system and what solves with them, computed from the
    plan's steps and ``params`` (:func:`level_constants`): the masked blocks ``(L, D, U)``,
    ``(A+1, m, m)`` each, their row sums ``|J_a|`` ``(A+1,)``, and the inverse diagonal
    blocks (``"diagonal"``), the dense inverse (``"dense"``) or the cyclic reduction of the
    blocks (``"banded"``)."""

    bands: tuple
    row_sums: jax.Array
    inverse: object


def _key(plan):
    """The static part of a plan and the shapes of its data (its steps and ``params``, not its
    ``constants``): what its structure depends on."""
    if getattr(plan, "constants", None) is not None:
        plan = dataclasses.replace(plan, constants=None)
    leaves, tree = jax.tree_util.tree_flatten(plan)
    return tree, tuple((jnp.shape(x), jnp.result_type(x)) for x in leaves)


def _structure(plan) -> _Structure:
    """What the plan's cell tells about the level system (:func:`_structure_of`), decided
    once per static plan: the same for every value of its steps and ``params``."""
    return _structure_of(_key(plan))


@functools.lru_cache(maxsize=64)
def _structure_of(key) -> _Structure:
    """The blocks of one cell are traced at arbitrary values, steps and parameters; the
    data-flow analysis of that trace (:func:`msvi.solvers.dependence.dependencies`) says
    whether they read the values of the upper vertices (if not, the rows are affine in the
    unknowns) and whether they read any value or the step index ``j`` (if not, they are the
    same at every step of a march, and are computed once per compiled program,
    :func:`level_constants`). Constant blocks are solved by division when the blocks that
    couple neighbouring nodes read nothing at all and are zero (the structural zeros of the
    cell's Hessian), by the product with the dense inverse for up to :data:`DENSE_LIMIT`
    unknowns, else by their cyclic reduction."""
    tree, specs = key
    data = [jax.ShapeDtypeStruct(shape, dtype) for shape, dtype in specs]
    plan = jax.tree_util.tree_unflatten(tree, data)
    offsets = plan.lagrangian.cell.offsets
    n, m, A = len(offsets), plan.lagrangian.fiber_size, plan.grid.A
    y = jax.ShapeDtypeStruct((m,), jnp.float64)
    index = jax.ShapeDtypeStruct((), jnp.int32)

    def blocks_only(*args):
        cells = _cells(jax.tree_util.tree_unflatten(tree, args[n + 2:]))
        return cells.cell_blocks(*args[: n + 2])[1]

    deps = dependencies(blocks_only, *([y] * n), index, index, *data)
    read = frozenset().union(*deps)
    cells = _cells(plan)
    linear = not any(k in read for k in cells.high)
    constant = linear and not any(k in read for k in range(n + 1))   # values and j
    if not constant:
        return _Structure(linear, False, "banded")
    # the blocks of a cell that couple the nodes a and a+1, each differentiated on its own
    # (the blocks of one Jacobian would read what any of them reads)
    coupling = [(k, l) for k in cells.low for l in cells.high if offsets[k][1] != offsets[l][1]]

    def block(k, l, *args):
        values, rest = list(args[:n]), args[n:n + 2]
        density = _cells(jax.tree_util.tree_unflatten(tree, args[n + 2:])).density

        def partial(v):
            values[l] = v
            return jax.grad(density, argnums=k)(*values, *rest)

        return jax.jacfwd(partial)(values[l])

    args = (*([y] * n), index, index, *data)
    if all(not frozenset().union(*dependencies(functools.partial(block, k, l), *args))
           for k, l in coupling):
        with jax.ensure_compile_time_eval():
            ones = [jnp.ones(x.shape, x.dtype) for x in args]
            if all(not np.any(np.asarray(block(k, l, *ones))) for k, l in coupling):
                return _Structure(True, True, "diagonal")
    if (A + 1) * m <= DENSE_LIMIT:
        return _Structure(True, True, "dense")
    return _Structure(True, True, "banded")


def level_constants(plan) -> Constants:
    """The constant blocks of the plan's level system and their inverse or factors
    (:class:`Constants`), from its steps and ``params``: a JAX function of the plan, which a
    compiled march calls once (its steps then solve with them). For a plan whose blocks are
    not constant (:func:`_structure`): ``None``."""
    st = _structure(plan)
    if not st.constant:
        return None
    cells = _cells(plan)
    n, m, A = len(plan.lagrangian.cell.offsets), plan.lagrangian.fiber_size, plan.grid.A
    zeros = jnp.zeros((A, m))
    _, jac = cells.lower_and_blocks(*([zeros] * n), 0, jnp.arange(A))
    bands = tuple(_masked_bands(plan, *_bands(plan, cells, jac)))
    row_sums = block_row_sums(*bands)
    lower, diag, upper = bands
    if st.solver == "diagonal":
        inverse = None if m == 1 else jnp.linalg.inv(diag)      # m = 1: a division
    elif st.solver == "dense":
        inverse = jnp.linalg.inv(block_tridiagonal_dense(lower, diag, upper))
    else:
        inverse = cyclic_reduction.factor(lower, diag, upper)
    return Constants(bands, row_sums, inverse)


def _correction(st: _Structure, factors, e):
    """``J^{-1} E`` by the structure's solver (``factors``: the :class:`Constants` of constant
    blocks, else the cyclic reduction of the step's blocks)."""
    if st.solver == "diagonal":
        if e.shape[1] == 1:
            return e / factors.bands[1][:, :, 0]
        return jnp.einsum("aij,aj->ai", factors.inverse, e)
    if st.solver == "dense":
        return (factors.inverse @ e.reshape(-1)).reshape(e.shape)
    if isinstance(factors, Constants):
        factors = factors.inverse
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
    ``(u, converged, rel, evaluations)``, ``u`` the last level tested (constant blocks: the
    plan's ``constants``)."""
    if not st.linear:
        res = _iterate_nonlinear(plan, level, guess)
        return res.z, res.converged, res.residual, res.iterations
    rtol, max_iter = plan.rtol, plan.max_iter
    if st.constant:
        factors, row_sums = plan.constants, plan.constants.row_sums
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


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _solve(st: _Structure, plan, prev, cur, target, j):
    """The level solve ``(plan, φ^{j-1}, φ^j, b^{j+1}, j) -> (φ^{j+1}, ok, rel,
    evaluations)``, with the derivative of the implicit function at the solution:
    ``δu = -J(u)^{-1} (∂R/∂(plan, φ^{j-1}, φ^j, b) · δ)``. The plan is an argument, not a
    closure: its steps and ``params`` may be traced, and are differentiated (its
    ``constants``, computed from them, only solve: the tangent is that of the rows)."""
    level = _Level(plan, prev, cur, target, j, store=not st.linear)
    guess = jnp.where(level.fixed[:, None], target, 2.0 * cur - prev)
    u, ok, rel, it = _iterate(plan, st, level, guess)
    return u, ok.astype(jnp.float64), rel, it.astype(jnp.float64)


@_solve.defjvp
def _solve_jvp(st, primals, tangents):
    plan, prev, cur, target, j = primals
    d_plan, d_prev, d_cur, d_target, _ = tangents
    out = _solve(st, *primals)
    u = out[0]

    def rows(plan, prev, cur, target):
        return _Level(plan, prev, cur, target, j).rows(u)[0]

    _, d_rows = jax.jvp(rows, (plan, prev, cur, target), (d_plan, d_prev, d_cur, d_target))
    if st.constant:
        du = -_correction(st, plan.constants, d_rows)
    else:
        _, _, bands = _Level(plan, prev, cur, target, j, store=not st.linear).full(u)
        du = -block_tridiagonal_solve(*bands, d_rows)
    return out, (du, *(jnp.zeros_like(x) for x in out[1:]))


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
    (with ``details``: those tests alone). Constant blocks are the plan's ``constants``
    (:func:`level_constants`), computed here where the plan has none. Differentiable in
    every argument and in the plan's data, by the implicit function."""
    st = _structure(plan)
    if st.constant and plan.constants is None:
        plan = dataclasses.replace(plan, constants=level_constants(plan))
    target, fixed = _target(plan, cur, j, left_vals, right_vals)
    u, converged, rel, it = _solve(st, plan, prev, cur, target, j)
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

