"""The time and space evolutions: ``L_d`` and ``N_d``, their symplectic forms and momentum
maps (Secs. 3.2-3.3).

* ``L_d(φ^j, φ^{j+1}) = Σ_{a=0}^{A-1} L_a^j`` (3.16) on ``M^{A+1}``; its DEL equations (3.17)
  are the rows ``j = 1..N-1`` of (3.2): the DCEL and the zero-traction conditions (3.19).
  ``Θ^+ = Σ_a Θ^2(Δ_a^j)``, ``Θ^- = -Σ_a [Θ^1 + Θ^3](Δ_a^j)`` (Remark 3.4) and
  ``Ω_{L_d} = Σ_a Ω^2(Δ_a^j) = -Σ_a [Ω^1 + Ω^3](Δ_a^j)`` (3.22).
* ``N_d(φ_a, φ_{a+1}) = Σ_{j=0}^{N-1} L_a^j`` (3.23) on ``M^{N+1}``; (3.24)-(3.27),
  ``Θ^+ = Σ_j Θ^3``, ``Θ^- = -Σ_j [Θ^1 + Θ^2]`` (Remark 3.8), ``Ω_{N_d} = Σ_j Ω^3``.

Symplecticity of an evolution (Props. 3.5-3.7, 3.9-3.11) is ``F*Ω = Ω``: for first variations
``V, W`` of a solution (e.g. forward-mode derivatives of the stepper,
:mod:`msvi.solvers.evolution_maps`), ``Ω_{L_d}`` evaluated at ``(φ^j, φ^{j+1})`` on
``((V^j, V^{j+1}), (W^j, W^{j+1}))`` does not depend on ``j`` (and ``Ω_{N_d}`` not on ``a``).
On the restricted spaces ``M_0`` the variations vanish at the prescribed nodes and the sums
run over the free nodes, which is the same number.

The evolution momentum maps (3.28) are ``J^+_{L_d} = Σ_a J^2(Δ_a^j)``,
``J^-_{L_d} = -Σ_a [J^1 + J^3](Δ_a^j)``, ``J^+_{N_d} = Σ_j J^3(Δ_a^j)``,
``J^-_{N_d} = -Σ_j [J^1 + J^2](Δ_a^j)``. Theorem 3.13: with zero traction (3.5) on both sides
``J_{L_d}`` is conserved and ``J_{N_d}`` changes by the boundary sum (3.31); with zero momentum
(3.6) at ``j = 0, N``, ``J_{N_d}`` is conserved and ``J_{L_d}`` changes by (3.32).

Every formula is written by the cell's offsets, so it holds for any cell in the unit square:
``+`` collects the vertices on the later level (slice), ``-`` those on the earlier one. For
the rectangle ``(y1..y4) = ((j,a), (j+1,a), (j,a+1), (j+1,a+1))``:
``Θ^+_{L_d} = Σ_a [Θ^2 + Θ^4]``, ``Θ^-_{L_d} = -Σ_a [Θ^1 + Θ^3]``,
``Θ^+_{N_d} = Σ_j [Θ^3 + Θ^4]``, ``Θ^-_{N_d} = -Σ_j [Θ^1 + Θ^2]``, and the same for ``Ω`` and
``J`` (docs/rectangle.md).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from ..grid import TRIANGLE, Cell, Grid
from ..lagrangian import DiscreteLagrangian
from .cartan import cartan_one_forms, cartan_two_forms
from .momentum import Symmetry, momentum_maps

__all__ = [
    "time_lagrangian",
    "space_lagrangian",
    "time_del_residual",
    "space_del_residual",
    "time_one_forms",
    "space_one_forms",
    "time_symplectic_form",
    "space_symplectic_form",
    "symplecticity_defect",
    "time_momentum_maps",
    "space_momentum_maps",
    "time_momentum_change",
    "space_momentum_change",
]


def _unit_cell(lagrangian: DiscreteLagrangian) -> None:
    if any(dj not in (0, 1) or da not in (0, 1) for dj, da in lagrangian.cell.offsets):
        raise NotImplementedError(f"evolution Lagrangians of {lagrangian.cell.name} cells "
                                  f"{lagrangian.cell.offsets}: vertices must lie in a unit "
                                  f"square")


def _side(cell, axis: int, value: int) -> list[int]:
    """The vertices ``k`` of ``cell`` whose offset along ``axis`` (0: time, 1: space) is
    ``value``: for the triangle and ``axis = 0``, ``value = 1`` gives ``[1]`` (vertex 2),
    for the rectangle ``[1, 3]`` (vertices 2 and 4)."""
    return [k for k, offset in enumerate(cell.offsets) if offset[axis] == value]


def _sum_vertices(terms, ks):
    out = terms[ks[0]]
    for k in ks[1:]:
        out = out + terms[k]
    return out


def time_lagrangian(lagrangian: DiscreteLagrangian, grid: Grid) -> Callable:
    """``L_d(j, φ^j, φ^{j+1}) = Σ_{a=0}^{A-1} L_a^j`` (3.16): for the triangle
    ``Σ_a L_d(φ_a^j, φ_a^{j+1}, φ_{a+1}^j)``, for the rectangle
    ``Σ_a L_d(φ_a^j, φ_a^{j+1}, φ_{a+1}^j, φ_{a+1}^{j+1})``."""
    _unit_cell(lagrangian)
    f = lagrangian.flat()
    m = lagrangian.fiber_size
    offsets = lagrangian.cell.offsets
    n = len(offsets)

    def L(j, q0, q1):
        levels = (jnp.reshape(q0, (grid.A + 1, m)), jnp.reshape(q1, (grid.A + 1, m)))
        a = jnp.arange(grid.A)
        cells = jax.vmap(f, in_axes=(0,) * n + (None, None, None, 0))
        values = [levels[dj][da : da + grid.A] for dj, da in offsets]
        return jnp.sum(cells(*values, grid.dt, grid.ds, j, a))

    return L


def space_lagrangian(lagrangian: DiscreteLagrangian, grid: Grid) -> Callable:
    """``N_d(a, φ_a, φ_{a+1}) = Σ_{j=0}^{N-1} L_a^j`` (3.23), the cells of the strip between
    the space slices ``a`` and ``a + 1``."""
    _unit_cell(lagrangian)
    f = lagrangian.flat()
    m = lagrangian.fiber_size
    offsets = lagrangian.cell.offsets
    n = len(offsets)

    def Nd(a, p0, p1):
        slices = (jnp.reshape(p0, (grid.N + 1, m)), jnp.reshape(p1, (grid.N + 1, m)))
        j = jnp.arange(grid.N)
        cells = jax.vmap(f, in_axes=(0,) * n + (None, None, 0, None))
        values = [slices[da][dj : dj + grid.N] for dj, da in offsets]
        return jnp.sum(cells(*values, grid.dt, grid.ds, j, a))

    return Nd


def time_del_residual(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """``D_1 L_d(φ^j, φ^{j+1}) + D_2 L_d(φ^{j-1}, φ^j)`` for ``j = 1..N-1`` (3.17), computed
    from ``L_d`` itself: ``(N-1, A+1, *F)``."""
    L = time_lagrangian(lagrangian, grid)
    phi = jnp.asarray(phi, dtype=jnp.float64)
    j = jnp.arange(1, grid.N)
    d1 = jax.vmap(jax.grad(L, argnums=1))(j, phi[1:-1], phi[2:])
    d2 = jax.vmap(jax.grad(L, argnums=2))(j - 1, phi[:-2], phi[1:-1])
    return (d1 + d2).reshape(grid.N - 1, grid.A + 1, *lagrangian.fiber_shape)


def space_del_residual(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """``D_1 N_d(φ_a, φ_{a+1}) + D_2 N_d(φ_{a-1}, φ_a)`` for ``a = 1..A-1`` (3.24), from
    ``N_d`` itself: ``(N+1, A-1, *F)``."""
    Nd = space_lagrangian(lagrangian, grid)
    phi = jnp.swapaxes(jnp.asarray(phi, dtype=jnp.float64), 0, 1)
    a = jnp.arange(1, grid.A)
    d1 = jax.vmap(jax.grad(Nd, argnums=1))(a, phi[1:-1], phi[2:])
    d2 = jax.vmap(jax.grad(Nd, argnums=2))(a - 1, phi[:-2], phi[1:-1])
    return jnp.swapaxes(d1 + d2, 0, 1).reshape(grid.N + 1, grid.A - 1, *lagrangian.fiber_shape)


def time_one_forms(lagrangian: DiscreteLagrangian, grid: Grid, phi, V):
    """``(Θ^-_{L_d}, Θ^+_{L_d})`` at ``(φ^j, φ^{j+1})`` on ``(V^j, V^{j+1})``, each ``(N,)``
    (Remark 3.4), from the cell forms: ``Θ^+`` sums the ``Θ^k`` of the vertices at level
    ``j+1`` (the triangle's ``Θ^2``; the rectangle's ``Θ^2 + Θ^4``), ``Θ^-`` is minus the sum
    over the vertices at level ``j``."""
    theta = cartan_one_forms(lagrangian, grid, phi, V)
    cell = lagrangian.cell
    return (-jnp.sum(_sum_vertices(theta, _side(cell, 0, 0)), axis=1),
            jnp.sum(_sum_vertices(theta, _side(cell, 0, 1)), axis=1))


def space_one_forms(lagrangian: DiscreteLagrangian, grid: Grid, phi, V):
    """``(Θ^-_{N_d}, Θ^+_{N_d})`` at ``(φ_a, φ_{a+1})``, each ``(A,)`` (Remark 3.8): the
    vertices at slice ``a + 1`` (triangle ``Θ^3``; rectangle ``Θ^3 + Θ^4``) and at ``a``."""
    theta = cartan_one_forms(lagrangian, grid, phi, V)
    cell = lagrangian.cell
    return (-jnp.sum(_sum_vertices(theta, _side(cell, 1, 0)), axis=0),
            jnp.sum(_sum_vertices(theta, _side(cell, 1, 1)), axis=0))


def time_symplectic_form(lagrangian: DiscreteLagrangian, grid: Grid, phi, V, W):
    """``Ω_{L_d}`` at each level ``j = 0..N-1`` on ``(V, W)`` by (3.22): the sum over the
    cells of strip ``j`` of the ``Ω^k`` of their vertices at level ``j+1`` (triangle:
    ``Σ_a Ω^2(Δ_a^j)``; rectangle: ``Σ_a [Ω^2 + Ω^4]``).

    Returns ``(values, other, scale)``: the values, the same from the other side of (3.22)
    (minus the sum over the vertices at level ``j``, e.g. ``-Σ_a [Ω^1 + Ω^3]``), and the sum of
    the magnitudes of the terms of ``values``, each ``(N,)``.
    """
    omega = cartan_two_forms(lagrangian, grid, phi, V, W)
    up, down = _side(lagrangian.cell, 0, 1), _side(lagrangian.cell, 0, 0)
    return (jnp.sum(_sum_vertices(omega, up), axis=1),
            -jnp.sum(_sum_vertices(omega, down), axis=1),
            jnp.sum(_sum_vertices(jnp.abs(omega), up), axis=1))


def space_symplectic_form(lagrangian: DiscreteLagrangian, grid: Grid, phi, V, W):
    """``Ω_{N_d}`` at each slice ``a = 0..A-1``: the ``Ω^k`` of the vertices at slice ``a+1``
    summed over the strip (triangle ``Σ_j Ω^3``; rectangle ``Σ_j [Ω^3 + Ω^4]``); as for the
    time form."""
    omega = cartan_two_forms(lagrangian, grid, phi, V, W)
    up, down = _side(lagrangian.cell, 1, 1), _side(lagrangian.cell, 1, 0)
    return (jnp.sum(_sum_vertices(omega, up), axis=0),
            -jnp.sum(_sum_vertices(omega, down), axis=0),
            jnp.sum(_sum_vertices(jnp.abs(omega), up), axis=0))


def symplecticity_defect(values, scale) -> float:
    """``max_j |Ω_j - Ω_0| / max_j scale_j``: the relative size of ``F*Ω - Ω`` composed over
    the whole evolution."""
    values, scale = jnp.asarray(values), jnp.asarray(scale)
    top = jnp.max(jnp.abs(values - values[0]))
    return float(top / jnp.max(scale)) if float(jnp.max(scale)) > 0 else float(top)


def time_momenta(J, cell: Cell = TRIANGLE):
    """``(J^-_{L_d}, J^+_{L_d}, scale)`` at each level ``j = 0..N-1`` (3.28) from the cell
    momentum maps ``J: (n, N, A, r)``: ``J^+`` sums the ``J^k`` of the vertices at level
    ``j+1`` (triangle ``J^2``, rectangle ``J^2 + J^4``), ``J^-`` is minus the sum over those
    at level ``j``; ``scale`` is the sum of the magnitudes of the terms of ``J^+``."""
    up, down = _side(cell, 0, 1), _side(cell, 0, 0)
    return (-jnp.sum(_sum_vertices(J, down), axis=1), jnp.sum(_sum_vertices(J, up), axis=1),
            jnp.sum(_sum_vertices(jnp.abs(J), up), axis=1))


def space_momenta(J, cell: Cell = TRIANGLE):
    """``(J^-_{N_d}, J^+_{N_d}, scale)`` at each slice ``a = 0..A-1`` (3.28) from ``J``."""
    up, down = _side(cell, 1, 1), _side(cell, 1, 0)
    return (-jnp.sum(_sum_vertices(J, down), axis=0), jnp.sum(_sum_vertices(J, up), axis=0),
            jnp.sum(_sum_vertices(jnp.abs(J), up), axis=0))


def _node_sum(J, cell: Cell, j, a):
    """``Σ_{(□, k): □^(k) = (j, a)} J^k(□)``: the momentum maps of the cells that meet at the
    nodes ``(j, a)`` (index arrays of one length, or a scalar broadcast against the other)."""
    N, A = J.shape[1], J.shape[2]
    total = 0.0
    for k, (dj, da) in enumerate(cell.offsets):
        jc, ac = j - dj, a - da
        ok = (jc >= 0) & (jc < N) & (ac >= 0) & (ac < A)
        term = J[k, jnp.clip(jc, 0, N - 1), jnp.clip(ac, 0, A - 1)]
        total = total + jnp.where(ok[..., None], term, 0.0)
    return total


def space_change(J, B: int, C: int, cell: Cell = TRIANGLE):
    """The right side of (3.31), what ``J^+_{N_d}(φ_C, φ_{C+1}) - J^-_{N_d}(φ_B, φ_{B+1})``
    equals with zero traction: minus the momentum maps met at the nodes of the sides
    ``j = 0, N`` for ``a = B+1..C``. Triangle:
    ``-Σ_{a=B+1}^{C} [J^1(Δ_a^0) + J^2(Δ_a^{N-1}) + J^3(Δ_{a-1}^0)]``; rectangle:
    ``-Σ_{a=B+1}^{C} [J^1(□_a^0) + J^3(□_{a-1}^0) + J^2(□_a^{N-1}) + J^4(□_{a-1}^{N-1})]``."""
    N = J.shape[1]
    a = jnp.arange(B + 1, C + 1)
    return -jnp.sum(_node_sum(J, cell, jnp.zeros_like(a), a)
                    + _node_sum(J, cell, jnp.full_like(a, N), a), axis=0)


def time_change(J, K: int, L: int, cell: Cell = TRIANGLE):
    """The right side of (3.32), what ``J^+_{L_d}(φ^L, φ^{L+1}) - J^-_{L_d}(φ^K, φ^{K+1})``
    equals with zero momentum: minus the momentum maps met at the nodes of the sides
    ``a = 0, A`` for ``j = K+1..L``. Triangle:
    ``-Σ_{j=K+1}^{L} [J^1(Δ_0^j) + J^2(Δ_0^{j-1}) + J^3(Δ_{A-1}^j)]``; rectangle:
    ``-Σ_{j=K+1}^{L} [J^1(□_0^j) + J^2(□_0^{j-1}) + J^3(□_{A-1}^j) + J^4(□_{A-1}^{j-1})]``."""
    A = J.shape[2]
    j = jnp.arange(K + 1, L + 1)
    return -jnp.sum(_node_sum(J, cell, j, jnp.zeros_like(j))
                    + _node_sum(J, cell, j, jnp.full_like(j, A)), axis=0)


def time_momentum_maps(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry):
    """:func:`time_momenta` of the momentum maps of ``symmetry``, each ``(N, r)``."""
    return time_momenta(momentum_maps(lagrangian, grid, phi, symmetry), lagrangian.cell)


def space_momentum_maps(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry):
    """:func:`space_momenta` of the momentum maps of ``symmetry``, each ``(A, r)``."""
    return space_momenta(momentum_maps(lagrangian, grid, phi, symmetry), lagrangian.cell)


def space_momentum_change(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry,
                          B: int, C: int):
    """(3.31) for ``symmetry``: :func:`space_change` of its momentum maps."""
    return space_change(momentum_maps(lagrangian, grid, phi, symmetry), B, C, lagrangian.cell)


def time_momentum_change(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry,
                         K: int, L: int):
    """(3.32) for ``symmetry``: :func:`time_change` of its momentum maps."""
    return time_change(momentum_maps(lagrangian, grid, phi, symmetry), K, L, lagrangian.cell)
