"""Discrete covariant Euler–Lagrange equations and natural boundary conditions (Sec. 3.1.1).

For a field ``phi: (N+1, A+1, *F)`` the derivative of the discrete action
``S_d = Σ_{j,a} L_a^j`` is (3.2)

    δS_d = Σ_{j,a} R_a^j · δφ_a^j,    R = stationarity(L_d, grid, phi),

where ``R_a^j`` collects the partial derivatives ``D_k L`` of every cell that has ``(j, a)``
as its vertex ``k``. For the triangle this is, row by row of (3.2):

* interior nodes, ``1 <= j <= N-1``, ``1 <= a <= A-1``: the DCEL (3.4)
  ``D_1 L_a^j + D_2 L_a^{j-1} + D_3 L_{a-1}^j``;
* ``a = 0`` and ``a = A``: the zero-traction conditions (3.5)
  ``D_1 L_0^j + D_2 L_0^{j-1}`` and ``D_3 L_{A-1}^j``;
* ``j = 0`` and ``j = N``: the zero-momentum conditions (3.6)
  ``D_1 L_a^0 + D_3 L_{a-1}^0`` and ``D_2 L_a^{N-1}``;
* the corners of (3.2).

For the rectangle ``□_a^j = ((j,a),(j+1,a),(j,a+1),(j+1,a+1))`` the same scatter gives the DCEL
``D_1 L_a^j + D_2 L_a^{j-1} + D_3 L_{a-1}^j + D_4 L_{a-1}^{j-1}``, the zero-traction rows
``D_1 L_0^j + D_2 L_0^{j-1}`` and ``D_3 L_{A-1}^j + D_4 L_{A-1}^{j-1}``, and the zero-momentum
rows ``D_1 L_a^0 + D_3 L_{a-1}^0`` and ``D_2 L_a^{N-1} + D_4 L_{a-1}^{N-1}`` (docs/rectangle.md).

Residuals come with a *scale*, the same sum taken over the absolute values of its terms, so
that ``|R| / scale`` is a relative residual independent of the units of ``L_d``.
"""

from __future__ import annotations


import jax
import jax.numpy as jnp

from .grid import Cell, Grid
from .lagrangian import DiscreteLagrangian, cell_indices, cell_values

__all__ = [
    "action",
    "densities",
    "partials",
    "assemble",
    "stationarity",
    "stationarity_scale",
    "dcel_residual",
    "zero_traction_residual",
    "zero_momentum_residual",
    "relative",
]


def _flat(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    phi = jnp.asarray(phi, dtype=jnp.float64)
    expected = (*grid.shape, *lagrangian.fiber_shape)
    if phi.shape == (*grid.shape, lagrangian.fiber_size):
        return phi
    if phi.shape != expected:
        raise ValueError(f"phi must have shape {expected}, got {phi.shape}")
    return phi.reshape(*grid.shape, lagrangian.fiber_size)


def _cell_map(lagrangian: DiscreteLagrangian, grid: Grid, fn, phi):
    """Apply ``fn(*values, dt, ds, j, a)`` at every cell, vectorized over ``(N, A)``."""
    flat = _flat(lagrangian, grid, phi)
    values = cell_values(flat, lagrangian.cell, grid)
    j, a = cell_indices(grid)
    n = lagrangian.cell.n_vertices

    def at(*args):
        return fn(*args[:n], grid.dt, grid.ds, *args[n:])

    return jax.vmap(jax.vmap(at))(*values, j, a)


def densities(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """``L_a^j`` at every cell, shape ``(N, A)``."""
    return _cell_map(lagrangian, grid, lagrangian.flat(), phi)


def action(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """The discrete action ``S_d(φ_d) = Σ_{j=0}^{N-1} Σ_{a=0}^{A-1} L_a^j`` (Sec. 3.1.1)."""
    return jnp.sum(densities(lagrangian, grid, phi))


def partials(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> tuple[jax.Array, ...]:
    """``(D_1 L_a^j, D_2 L_a^j, D_3 L_a^j)`` at every cell, each of shape ``(N, A, *F)``.

    Obtained by reverse-mode automatic differentiation of the density, vectorized over all
    cells; ``D_k`` is the derivative with respect to the value at the cell's vertex ``k``.
    """
    return _partials(lagrangian, grid, _flat(lagrangian, grid, phi))


@jax.jit
def _partials(lagrangian: DiscreteLagrangian, grid: Grid, flat):
    n = lagrangian.cell.n_vertices
    grad = jax.grad(lagrangian.flat(), argnums=tuple(range(n)))
    ds = _cell_map(lagrangian, grid, grad, flat)
    shape = (grid.N, grid.A, *lagrangian.fiber_shape)
    return tuple(d.reshape(shape) for d in ds)


def assemble(terms, cell: Cell, grid: Grid) -> jax.Array:
    """Scatter cell terms to nodes: ``R[j, a] = Σ_k terms_k[j - dj_k, a - da_k]``.

    ``terms`` is one array ``(N, A, *F)`` per vertex of ``cell``; the result has shape
    ``(N+1, A+1, *F)``. Applied to the partials this gives the coefficients of (3.2).
    """
    out = None
    for term, (dj, da) in zip(terms, cell.offsets, strict=True):
        pad = [(dj, 1 - dj), (da, 1 - da)] + [(0, 0)] * (term.ndim - 2)
        padded = jnp.pad(term, pad)
        out = padded if out is None else out + padded
    return out


def stationarity(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """Coefficients ``R_a^j`` of ``δφ_a^j`` in the variation of the action (3.2).

    Shape ``(N+1, A+1, *F)``. Its interior is the DCEL (3.4), its sides are the natural
    boundary conditions (3.5) and (3.6); with no boundary condition at all, (3.2) says that
    the whole array vanishes.
    """
    return assemble(partials(lagrangian, grid, phi), lagrangian.cell, grid)


def stationarity_scale(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """The sums of (3.2) taken over ``|D_k L|``: the size of the terms that cancel in ``R``."""
    return assemble([jnp.abs(d) for d in partials(lagrangian, grid, phi)], lagrangian.cell, grid)


def dcel_residual(lagrangian: DiscreteLagrangian, grid: Grid, phi) -> jax.Array:
    """The DCEL (3.4) at the interior nodes, shape ``(N-1, A-1, *F)``."""
    return stationarity(lagrangian, grid, phi)[1:-1, 1:-1]


def zero_traction_residual(lagrangian: DiscreteLagrangian, grid: Grid, phi):
    """The zero-traction conditions (3.5) at ``a = 0`` and ``a = A``, each ``(N-1, *F)``."""
    r = stationarity(lagrangian, grid, phi)
    return r[1:-1, 0], r[1:-1, -1]


def zero_momentum_residual(lagrangian: DiscreteLagrangian, grid: Grid, phi):
    """The zero-momentum conditions (3.6) at ``j = 0`` and ``j = N``, each ``(A-1, *F)``."""
    r = stationarity(lagrangian, grid, phi)
    return r[0, 1:-1], r[-1, 1:-1]


def relative(residual, scale) -> jax.Array:
    """``max |residual| / max scale``: a residual relative to the size of its terms."""
    top = jnp.max(jnp.abs(residual))
    bottom = jnp.max(jnp.abs(scale))
    return jnp.where(bottom > 0, top / jnp.where(bottom > 0, bottom, 1.0), top)
