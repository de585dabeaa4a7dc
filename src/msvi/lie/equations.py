"""The Lie group DCEL (4.7) and its natural boundary conditions (4.8)-(4.10).

With the trivialized partials of the triangle density (4.3),

    T^1 = g^{-1} D_g l̄ - μ/Δt - λ/Δs,   T^2 = Ad*_{τ(Δt ξ)} μ / Δt,   T^3 = Ad*_{τ(Δs η)} λ / Δs,

(``T^k = g_k^{-1} D_k L_d`` at the vertex ``k`` of the cell), the variation of the action is
(4.6) ``δS = Σ_{j,a} R_a^j · ζ_a^j`` with ``ζ = g^{-1} δg`` and ``R`` assembled from the
``T^k`` exactly as in the vector-space case: its interior is minus the Lie group DCEL (4.7),
its sides the natural conditions (4.8) (``a = 0, A``), (4.9) (``j = 0, N``), and its corners
(4.10).
"""

from __future__ import annotations


import jax
import jax.numpy as jnp

from ..equations import assemble
from ..grid import TRIANGLE, Grid
from .lagrangian import LieLagrangian

__all__ = ["relative_rates", "level_strains", "velocities", "strains", "cell_terms",
           "trivialized_partials", "stationarity", "stationarity_scale", "check_group_field"]


def check_group_field(lagrangian: LieLagrangian, grid: Grid, g, name: str = "g"):
    n = lagrangian.matrix_size
    g = jnp.asarray(g, dtype=jnp.float64)
    if g.shape != (*grid.shape, n, n):
        raise ValueError(f"{name} must have shape (N+1, A+1, {n}, {n}) = "
                         f"{(*grid.shape, n, n)}, got {g.shape}")
    return g


def relative_rates(lagrangian, a, b, step) -> jax.Array:
    """``τ^{-1}(a^{-1} b)/h`` (4.2), element by element: the velocities of the edges from
    ``a`` to ``b`` for ``h = Δt`` (``b`` the later level), their strains for ``h = Δs`` (``b``
    the next node). The one formula of the rates of a group field; ``lagrangian``: anything
    with a ``group`` and a ``retraction`` (triangle or rectangle densities)."""
    group = lagrangian.group
    return lagrangian.retraction.tau_inv(group.compose(group.inverse(a), b)) / step


def level_strains(lagrangian, g, ds) -> jax.Array:
    """``η_a = τ^{-1}(g_a^{-1} g_{a+1})/Δs`` of one level ``g: (A+1, n, n)``, ``(A, dim)``."""
    return relative_rates(lagrangian, g[:-1], g[1:], ds)


def velocities(lagrangian: LieLagrangian, grid: Grid, g) -> jax.Array:
    """``ξ_a^j = τ^{-1}((g_a^j)^{-1} g_a^{j+1})/Δt`` (4.2), shape ``(N, A+1, dim)``."""
    g = check_group_field(lagrangian, grid, g)
    return relative_rates(lagrangian, g[:-1], g[1:], grid.dt)


def strains(lagrangian: LieLagrangian, grid: Grid, g) -> jax.Array:
    """``η_a^j = τ^{-1}((g_a^j)^{-1} g_{a+1}^j)/Δs`` (4.2), shape ``(N+1, A, dim)``."""
    g = check_group_field(lagrangian, grid, g)
    return relative_rates(lagrangian, g[:, :-1], g[:, 1:], grid.ds)


def cell_terms(lagrangian: LieLagrangian, grid: Grid, g, xi=None, eta=None,
               deviations: bool = False):
    """``(g^{-1} D_g l̄, μ, λ, ξ, η)`` at every cell, each ``(N, A, dim)`` (4.6).

    ``xi`` (``eta``), ``(N, A, dim)``: the velocities (strains) a march solved for, used
    instead of recomputing them from ``g`` (see :func:`msvi.lie.lie_time_stepping`); with
    ``deviations=True`` the given ones are their deviations from the density's origin (a
    march's ``info["eta_deviation"]``: the momenta then keep all their digits).
    """
    g = check_group_field(lagrangian, grid, g)
    dev = lagrangian.deviation
    x = dev(velocities(lagrangian, grid, g)[:, :-1], 0) if xi is None \
        else (jnp.asarray(xi) if deviations else dev(jnp.asarray(xi), 0))
    e = dev(strains(lagrangian, grid, g)[:-1], 1) if eta is None \
        else (jnp.asarray(eta) if deviations else dev(jnp.asarray(eta), 1))
    return _cell_terms(lagrangian, grid, g, x, e)


@jax.jit
def _cell_terms(lagrangian: LieLagrangian, grid: Grid, g, x, e):
    j, a = jnp.meshgrid(jnp.arange(grid.N), jnp.arange(grid.A), indexing="ij")

    def at(gc, xc, ec, jc, ac):
        return lagrangian.momenta_of_deviations(gc, xc, ec, grid.dt, grid.ds, jc, ac)

    d_g, mu, lam = jax.vmap(jax.vmap(at))(g[:-1, :-1], x, e, j, a)
    return d_g, mu, lam, lagrangian.rate(x, 0), lagrangian.rate(e, 1)


def trivialized_partials(lagrangian: LieLagrangian, grid: Grid, g, xi=None, eta=None,
                         deviations: bool = False):
    """``(T^1, T^2, T^3)`` of (4.3) at every cell, each ``(N, A, dim)``: the left-trivialized
    partial derivatives ``g_k^{-1} D_k L_d`` of the untrivialized density (``xi``, ``eta``,
    ``deviations``: :func:`cell_terms`)."""
    group, tau = lagrangian.group, lagrangian.retraction
    d_g, mu, lam, xi, eta = cell_terms(lagrangian, grid, g, xi, eta, deviations)
    t1 = d_g - mu / grid.dt - lam / grid.ds
    t2 = group.coAd(tau.tau(grid.dt * xi), mu) / grid.dt
    t3 = group.coAd(tau.tau(grid.ds * eta), lam) / grid.ds
    return t1, t2, t3


def stationarity(lagrangian: LieLagrangian, grid: Grid, g, xi=None, eta=None,
                 deviations: bool = False) -> jax.Array:
    """The coefficients ``R_a^j`` of ``ζ_a^j`` in (4.6), shape ``(N+1, A+1, dim)``; ``xi``,
    ``eta``, ``deviations``: the rates of a march (see :func:`cell_terms`)."""
    return assemble(trivialized_partials(lagrangian, grid, g, xi, eta, deviations), TRIANGLE,
                    grid)


def stationarity_scale(lagrangian: LieLagrangian, grid: Grid, g, xi=None, eta=None,
                       deviations: bool = False) -> jax.Array:
    """The same sums over the magnitudes of the terms of (4.6), each split into its parts."""
    group, tau = lagrangian.group, lagrangian.retraction
    d_g, mu, lam, xi, eta = cell_terms(lagrangian, grid, g, xi, eta, deviations)
    t1 = jnp.abs(d_g) + jnp.abs(mu) / grid.dt + jnp.abs(lam) / grid.ds
    t2 = jnp.abs(group.coAd(tau.tau(grid.dt * xi), mu)) / grid.dt
    t3 = jnp.abs(group.coAd(tau.tau(grid.ds * eta), lam)) / grid.ds
    return assemble((t1, t2, t3), TRIANGLE, grid)
