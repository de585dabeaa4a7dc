"""Momentum maps of left translations (4.16) and the Noether theorems on a Lie group.

For the action ``g -> h g`` of ``G`` (or of a subgroup ``H`` with Lie algebra basis
``b_1..b_r``), the generator is ``ζ_G(g) = ζ g``, and with the trivialized partials ``T^k``
of :func:`msvi.lie.equations.trivialized_partials`

    J^k(Δ) = i* Ad*_{g_k^{-1}} T^k,

with ``g_k`` the element at vertex ``k``; since ``g_a^{j+1} = g_a^j τ(Δt ξ)`` this is (4.16):
``J^2 = Ad*_{(g_a^j)^{-1}} μ / Δt``, ``J^3 = Ad*_{(g_a^j)^{-1}} λ / Δs``. The covariant Noether
quantities (3.13)-(3.15) (Theorem 4.2) and the evolution momentum maps (3.28) are the same sums
of these ``J^k`` as in the vector-space case.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..grid import Grid
from .equations import check_group_field, trivialized_partials
from .lagrangian import LieLagrangian

__all__ = ["lie_momentum_maps"]


def lie_momentum_maps(lagrangian: LieLagrangian, grid: Grid, g, basis=None, xi=None,
                      eta=None, deviations: bool = False):
    """``<J^k(Δ_a^j), b_i>`` for every vertex and cell: ``(3, N, A, r)``.

    ``basis``: ``(r, dim)`` rows spanning the Lie algebra of the subgroup ``H``; default the
    whole group (``r = dim``). ``xi``, ``eta``: the rates a march solved for, or with
    ``deviations=True`` their deviations from the density's origin (see
    :func:`msvi.lie.equations.cell_terms`).
    """
    g = check_group_field(lagrangian, grid, g)
    group = lagrangian.group
    basis = jnp.eye(lagrangian.dim) if basis is None else jnp.asarray(basis, dtype=jnp.float64)
    vertices = (g[:-1, :-1], g[1:, :-1], g[:-1, 1:])
    out = []
    terms = trivialized_partials(lagrangian, grid, g, xi, eta, deviations)
    for t, gk in zip(terms, vertices, strict=True):
        out.append(group.coAd(group.inverse(gk), t) @ basis.T)
    return jnp.stack(out)
