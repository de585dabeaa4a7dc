"""Discrete covariant momentum maps and the discrete Noether theorems (Sec. 3.1.3).

A symmetry is a (vertical) action of a Lie group ``G`` on the fiber, given by the
infinitesimal generators ``ξ_M(y)`` of a basis ``ξ_1..ξ_r`` of its Lie algebra. The momentum
maps (3.12) are

    <J^k(Δ), ξ_i> = D_k L_d · ξ_{i,M}(y_k),

the local Noether theorem (3.13) says ``J^1 + J^2 + J^3 = 0`` (on rectangles
``J^1 + J^2 + J^3 + J^4 = 0``) on every cell of an invariant density, and the global one (Theorem 3.3) says that the quantity (3.15) ``J_{B,C}^{K,L}``,
the sum of the ``J^k`` of the cells of the rectangle ``U = {K <= j <= L, B <= a <= C}`` at
its boundary nodes, vanishes on solutions of the DCEL.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
from ..equations import partials
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian, cell_values
from ._regions import boundary_sum, check_region

__all__ = ["Symmetry", "translations", "rotations", "momentum_maps", "local_noether",
           "noether_rectangle", "rectangle_sum"]


@dataclasses.dataclass(frozen=True, eq=False)
class Symmetry:
    """A Lie group action on the fiber by its infinitesimal generators.

    Args:
        generators: ``y -> (r, *F)``, the generators ``ξ_{i,M}(y)`` of a basis of ``g``.
        dim: ``r = dim g``.
        name: a label.
    """

    generators: Callable
    dim: int
    name: str = "symmetry"


def translations(fiber_shape=()) -> Symmetry:
    """Translations of ``R^F``: ``ξ_{i,M}(y) = e_i`` (the shift symmetry of the wave equation)."""
    shape = tuple(int(n) for n in fiber_shape)
    m = math.prod(shape)
    basis = jnp.eye(m).reshape((m, *shape))
    return Symmetry(lambda y: basis, m, name=f"translations of R^{m}")


def rotations() -> Symmetry:
    """Rotations of ``R^3`` about the origin: ``ξ_{i,M}(y) = e_i × y``."""
    def generators(y):
        return jnp.stack([jnp.cross(jnp.eye(3)[i], y) for i in range(3)])

    return Symmetry(generators, 3, name="rotations SO(3) of R^3")


def momentum_maps(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry):
    """``<J^k(Δ_a^j), ξ_i>`` (3.12) for every vertex ``k`` and cell: ``(n, N, A, r)``."""
    phi = jnp.asarray(phi, dtype=jnp.float64)
    ds = partials(lagrangian, grid, phi)
    values = cell_values(phi, lagrangian.cell, grid)
    gen = jax.vmap(jax.vmap(symmetry.generators))
    out = []
    for d, y in zip(ds, values, strict=True):
        xi = gen(y)  # (N, A, r, *F)
        axes = tuple(range(3, xi.ndim))
        out.append(jnp.sum(xi * d[:, :, None], axis=axes))
    return jnp.stack(out)


def local_noether(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry):
    """``(J^1 + J^2 + J^3)(Δ_a^j)`` (3.13), ``(N, A, r)``, and the sum of the magnitudes."""
    J = momentum_maps(lagrangian, grid, phi, symmetry)
    return jnp.sum(J, axis=0), jnp.sum(jnp.abs(J), axis=0)


def noether_rectangle(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry,
                      region=None):
    """``J_{B,C}^{K,L}(φ_d)`` (3.15) for ``region = (K, L, B, C)`` (default: whole grid).

    Returns ``(value, scale)``, each ``(r,)``: the quantity and the sum of the magnitudes of
    its terms. Theorem 3.3: ``value = 0`` for a solution of the DCEL and an invariant density.
    """
    return rectangle_sum(momentum_maps(lagrangian, grid, phi, symmetry), lagrangian.cell, grid,
                         region)


def rectangle_sum(J, cell, grid: Grid, region=None):
    """(3.15) from cell momentum maps ``J: (n, N, A, r)``: ``(value, scale)``."""
    return boundary_sum(list(J), cell, grid, check_region(grid, region))
