"""The evolution Lagrangians on a Lie group: ``L̄_d`` and ``N̄_d`` (Sec. 4).

``L̄_d(g^j, ξ^j) = Σ_{a=0}^{A-1} l̄_d(g_a^j, ξ_a^j, η_a^j)`` with ``η^j`` the strains of the level
``g^j`` and ``N̄_d(g_a, η_a) = Σ_{j=0}^{N-1} l̄_d(g_a^j, ξ_a^j, η_a^j)``: the trivialized forms of
``L_d(g^j, g^{j+1})`` and ``N_d(g_a, g_{a+1})`` of (3.16), (3.23). Their DEL equations,
written with left-trivialized derivatives, are the rows (columns) of (4.6).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..grid import Grid
from .equations import level_strains, relative_rates
from .lagrangian import LieLagrangian

__all__ = ["lie_time_lagrangian", "lie_space_lagrangian", "trivialized_gradient"]


def lie_time_lagrangian(lagrangian: LieLagrangian, grid: Grid):
    """``L̄_d(j, g^j, ξ^j)``: ``g^j: (A+1, n, n)``, ``ξ^j: (A, dim)``."""

    def L(j, g, xi):
        eta = level_strains(lagrangian, g, grid.ds)
        a = jnp.arange(grid.A)
        cell = jax.vmap(lambda gc, x, e, ac: lagrangian(gc, x, e, grid.dt, grid.ds, j, ac))
        return jnp.sum(cell(g[:-1], xi, eta, a))

    return L


def lie_space_lagrangian(lagrangian: LieLagrangian, grid: Grid):
    """``N̄_d(a, g_a, η_a)``: ``g_a: (N+1, n, n)``, ``η_a: (N, dim)``."""

    def Nd(a, g, eta):
        xi = relative_rates(lagrangian, g[:-1], g[1:], grid.dt)
        j = jnp.arange(grid.N)
        cell = jax.vmap(lambda gc, x, e, jc: lagrangian(gc, x, e, grid.dt, grid.ds, jc, a))
        return jnp.sum(cell(g[:-1], xi, eta, j))

    return Nd


def trivialized_gradient(fn, g, group):
    """``g^{-1} D_g fn`` for ``fn`` of a stack of elements ``g: (k, n, n)``: ``(k, dim)``,
    ``<·, ζ_i> = d/dε fn(g_i (I + ε ζ^))``."""
    dim = group.dim

    def perturbed(z):
        return fn(group.compose(g, jnp.eye(g.shape[-1]) + group.hat(z)))

    return jax.grad(perturbed)(jnp.zeros((g.shape[0], dim)))
