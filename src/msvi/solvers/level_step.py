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
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .banded import newton_banded

__all__ = ["level_step", "covers_both_levels"]


def covers_both_levels(cell) -> bool:
    """Whether the cell has a vertex at each of ``(0,0), (1,0), (0,1), (1,1)`` and no other,
    the cells this step serves."""
    return sorted(cell.offsets) == [(0, 0), (0, 1), (1, 0), (1, 1)]


def _upper_partials(plan):
    """``(low, high, j) -> (rows, scale)``: the partials ``D_k L_a^j`` of the vertices on the
    upper level (``dj_k = 1``) of the cells of the strip between ``low = φ^j`` and
    ``high = φ^{j+1}``, placed at their rows ``a + da_k`` of level ``j+1``."""
    f = plan.lagrangian.flat()
    dt, ds = plan.grid.dt, plan.grid.ds
    offsets = plan.lagrangian.cell.offsets
    n = len(offsets)
    A = plan.grid.A
    upper = [k for k, (dj, _) in enumerate(offsets) if dj == 1]
    grad = jax.grad(f, argnums=tuple(upper))
    cells = jax.vmap(lambda *args: grad(*args[:n], dt, ds, *args[n:]),
                     in_axes=(0,) * n + (None, 0))

    def strip(low, high, j):
        levels = (low, high)
        values = [levels[dj][da : da + A] for dj, da in offsets]
        terms = cells(*values, j, jnp.arange(A))
        return _scatter_some(terms, [offsets[k] for k in upper], A)

    return strip


def _scatter_some(terms, offsets, A: int):
    """``Σ_k terms_k`` placed at the rows ``a + da_k``, and the same sum of magnitudes."""
    rows = scale = 0.0
    for term, (_, da) in zip(terms, offsets, strict=True):
        pad = [(da, 1 - da), (0, 0)]
        rows = rows + jnp.pad(term, pad)
        scale = scale + jnp.pad(jnp.abs(term), pad)
    return rows, scale


def _strip_blocks(plan, low, j, fixed, target):
    """``u -> (rows, scale, L, D, U)`` of the level equations at level ``j`` from the cells of
    strip ``j``: the rows of their vertices on level ``j`` and, by ``2 m`` forward-mode
    products of the cell partials (one per unknown vertex and component), the blocks
    ``∂R_a/∂u_{a'}``: vertex ``k`` on level ``j`` and vertex ``l`` on level ``j+1`` of cell
    ``a`` give the block of row ``a + da_k``, column ``a + da_l``."""
    f = plan.lagrangian.flat()
    dt, ds = plan.grid.dt, plan.grid.ds
    offsets = plan.lagrangian.cell.offsets
    n = len(offsets)
    A = plan.grid.A
    m = low.shape[-1]
    a_idx = jnp.arange(A)
    rows_k = [k for k, (dj, _) in enumerate(offsets) if dj == 0]
    cols_l = [k for k, (dj, _) in enumerate(offsets) if dj == 1]
    # only the partials of the vertices on level j enter the rows of level j
    grad = jax.grad(f, argnums=tuple(rows_k))
    cells = jax.vmap(lambda *args: grad(*args[:n], dt, ds, *args[n:]),
                     in_axes=(0,) * n + (None, 0))
    fixed_col = fixed[:, None]

    def at_cells(high_values):
        values, it = [], iter(high_values)
        for dj, da in offsets:
            values.append(next(it) if dj == 1 else low[da : da + A])
        return cells(*values, j, a_idx)

    eye = jnp.eye(m)
    seeds = []
    for i in range(len(cols_l)):
        for c in range(m):
            seeds.append([jnp.broadcast_to(eye[c], (A, m)) if q == i else jnp.zeros((A, m))
                          for q in range(len(cols_l))])
    seeds = [jnp.stack([s[q] for s in seeds]) for q in range(len(cols_l))]

    def evaluate(u):
        u = jnp.where(fixed_col, target, u)
        high = [u[offsets[l][1] : offsets[l][1] + A] for l in cols_l]
        terms, lin = jax.linearize(at_cells, high)
        tangents = jax.vmap(lin)(seeds)          # per vertex in rows_k: (len(cols_l) m, A, m)
        rows, scale = _scatter_some(terms, [offsets[k] for k in rows_k], A)
        bands = [jnp.zeros((A + 1, m, m)) for _ in range(3)]
        for i_k, k in enumerate(rows_k):
            dak = offsets[k][1]
            t = tangents[i_k].reshape(len(cols_l), m, A, m)      # [l, c, a, r]
            for i, l in enumerate(cols_l):
                block = jnp.transpose(t[i], (1, 2, 0))            # [a, r, c]
                band = offsets[l][1] - dak + 1
                bands[band] = bands[band] + jnp.pad(block, [(dak, 1 - dak), (0, 0), (0, 0)])
        return rows, scale, bands

    return evaluate


def level_step(plan, prev, cur, j, left_vals, right_vals, details: bool = False):
    """``(φ^{j-1}, φ^j) -> (φ_A^j, φ^{j+1})`` and diagnostics, as the triangle step returns
    them (``φ_A^j`` is unchanged here)."""
    A = plan.grid.A
    offsets = plan.lagrangian.cell.offsets
    known, known_scale = _upper_partials(plan)(prev, cur, j - 1)   # from strip j-1
    fixed = jnp.zeros(A + 1, dtype=bool)
    target = jnp.zeros_like(cur)
    if not plan.left_natural:
        fixed = fixed.at[0].set(True)
        target = target.at[0].set(left_vals[j + 1])
    if not plan.right_natural:
        fixed = fixed.at[A].set(True)
        target = target.at[A].set(right_vals[j + 1])
    fixed_col = fixed[:, None]

    evaluate = _strip_blocks(plan, cur, j, fixed, target)
    free = (~fixed)[:, None, None]
    eye = jnp.eye(cur.shape[-1])
    # the prescribed values enter the other rows as constants (their columns vanish): the
    # prescribed rows u_a - b_a decouple from the system and are solved exactly
    keep_lower = free & jnp.roll(free, 1, axis=0)
    keep_upper = free & jnp.roll(free, -1, axis=0)

    def jacobian(u):
        rows, scale, (lower, diag, upper) = evaluate(u)
        rows = jnp.where(fixed_col, u - target, rows + known)
        scale = jnp.where(fixed, 0.0, jnp.max(scale + known_scale, axis=1))
        diag = jnp.where(free, diag, eye)
        return (rows, scale, jnp.where(keep_lower, lower, 0.0), diag,
                jnp.where(keep_upper, upper, 0.0))

    guess = jnp.where(fixed_col, target, 2.0 * cur - prev)
    res = newton_banded(None, guess, plan.rtol, plan.max_iter, jacobian=jacobian)
    ok = res.converged | fixed
    rel = jnp.where(fixed, 0.0, res.residual)
    if details:
        return ok, rel
    return cur[A], res.z, jnp.all(ok), jnp.max(rel), res.iterations
