"""Discrete covariant Legendre transforms (3.11).

``F^k L_d(j¹φ(Δ_a^j)) = (y_k, D_k L_d) ∈ T*M``: the base point is the value at vertex ``k``
and the covector the partial derivative there. The DCEL (3.4) is the matching of the three
momenta that meet at a node, ``F^1(Δ_a^j) + F^2(Δ_a^{j-1}) + F^3(Δ_{a-1}^j) = 0`` (on
rectangles the four momenta ``F^1(□_a^j) + F^2(□_a^{j-1}) + F^3(□_{a-1}^j) + F^4(□_{a-1}^{j-1})``),
which is :func:`msvi.equations.stationarity` at the interior nodes.
"""

from __future__ import annotations

from ..equations import partials
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian, cell_values

__all__ = ["legendre_transforms"]


def legendre_transforms(lagrangian: DiscreteLagrangian, grid: Grid, phi):
    """``[(y_k, D_k L_d) for k]``: base points and momenta, each ``(N, A, *F)``."""
    import jax.numpy as jnp

    base = cell_values(jnp.asarray(phi, dtype=jnp.float64), lagrangian.cell, grid)
    return list(zip(base, partials(lagrangian, grid, phi), strict=True))
