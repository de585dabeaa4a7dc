"""Sums of cell terms over the boundary of a rectangle of cells (Theorem 3.3)."""

from __future__ import annotations

import jax.numpy as jnp

from ..equations import assemble
from ..grid import Grid


def full_region(grid: Grid) -> tuple[int, int, int, int]:
    return (0, grid.N - 1, 0, grid.A - 1)


def check_region(grid: Grid, region) -> tuple[int, int, int, int]:
    """``region = (K, L, B, C)``: the cells with origin ``K <= j <= L``, ``B <= a <= C``."""
    if region is None:
        return full_region(grid)
    try:
        K, L, B, C = (int(x) for x in region)
    except (TypeError, ValueError):
        raise ValueError(f"region must be (K, L, B, C), got {region!r}") from None
    if not (0 <= K <= L <= grid.N - 1 and 0 <= B <= C <= grid.A - 1):
        raise ValueError(
            f"region (K, L, B, C) = {(K, L, B, C)} must satisfy 0 <= K <= L <= N-1 = "
            f"{grid.N - 1} and 0 <= B <= C <= A-1 = {grid.A - 1}")
    return K, L, B, C


def boundary_sum(terms, cell, grid: Grid, region):
    """``Σ_{n ∈ ∂U} Σ_{(Δ ∈ U, k): Δ^(k) = n} terms_k(Δ)`` and the same sum of ``|terms|``.

    ``terms`` is one array ``(N, A, ...)`` per vertex; ``U`` is the set of cells of
    ``region`` and ``∂U`` the nodes on the sides of the box ``[K, L+1] x [B, C+1]`` that holds
    their vertices. For the triangle this is the sum of (3.9), (3.10) and (3.15).
    """
    K, L, B, C = region
    j = jnp.arange(grid.N)[:, None]
    a = jnp.arange(grid.A)[None, :]
    inside = (j >= K) & (j <= L) & (a >= B) & (a <= C)

    def masked(t):
        return jnp.where(inside.reshape(inside.shape + (1,) * (t.ndim - 2)), t, 0.0)

    nodes = assemble([masked(t) for t in terms], cell, grid)
    sizes = assemble([jnp.abs(masked(t)) for t in terms], cell, grid)
    jn = jnp.arange(grid.N + 1)[:, None]
    an = jnp.arange(grid.A + 1)[None, :]
    in_box = (jn >= K) & (jn <= L + 1) & (an >= B) & (an <= C + 1)
    on_side = (jn == K) | (jn == L + 1) | (an == B) | (an == C + 1)
    edge = (in_box & on_side).reshape((grid.N + 1, grid.A + 1) + (1,) * (nodes.ndim - 2))
    return jnp.sum(jnp.where(edge, nodes, 0.0), axis=(0, 1)), jnp.sum(
        jnp.where(edge, sizes, 0.0), axis=(0, 1))
