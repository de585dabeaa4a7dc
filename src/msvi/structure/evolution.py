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
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from ..grid import TRIANGLE, Grid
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


def _triangle(lagrangian: DiscreteLagrangian) -> None:
    if lagrangian.cell is not TRIANGLE:
        raise NotImplementedError(f"evolution Lagrangians of {lagrangian.cell.name} cells")


def time_lagrangian(lagrangian: DiscreteLagrangian, grid: Grid) -> Callable:
    """``L_d(j, φ^j, φ^{j+1}) = Σ_{a=0}^{A-1} L_d(φ_a^j, φ_a^{j+1}, φ_{a+1}^j)`` (3.16)."""
    _triangle(lagrangian)
    f = lagrangian.flat()
    m = lagrangian.fiber_size

    def L(j, q0, q1):
        q0, q1 = jnp.reshape(q0, (grid.A + 1, m)), jnp.reshape(q1, (grid.A + 1, m))
        a = jnp.arange(grid.A)
        cells = jax.vmap(f, in_axes=(0, 0, 0, None, None, None, 0))
        return jnp.sum(cells(q0[:-1], q1[:-1], q0[1:], grid.dt, grid.ds, j, a))

    return L


def space_lagrangian(lagrangian: DiscreteLagrangian, grid: Grid) -> Callable:
    """``N_d(a, φ_a, φ_{a+1}) = Σ_{j=0}^{N-1} L_d(φ_a^j, φ_a^{j+1}, φ_{a+1}^j)`` (3.23)."""
    _triangle(lagrangian)
    f = lagrangian.flat()
    m = lagrangian.fiber_size

    def Nd(a, p0, p1):
        p0, p1 = jnp.reshape(p0, (grid.N + 1, m)), jnp.reshape(p1, (grid.N + 1, m))
        j = jnp.arange(grid.N)
        cells = jax.vmap(f, in_axes=(0, 0, 0, None, None, 0, None))
        return jnp.sum(cells(p0[:-1], p0[1:], p1[:-1], grid.dt, grid.ds, j, a))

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
    (Remark 3.4), from the cell forms."""
    theta = cartan_one_forms(lagrangian, grid, phi, V)
    return -jnp.sum(theta[0] + theta[2], axis=1), jnp.sum(theta[1], axis=1)


def space_one_forms(lagrangian: DiscreteLagrangian, grid: Grid, phi, V):
    """``(Θ^-_{N_d}, Θ^+_{N_d})`` at ``(φ_a, φ_{a+1})``, each ``(A,)`` (Remark 3.8)."""
    theta = cartan_one_forms(lagrangian, grid, phi, V)
    return -jnp.sum(theta[0] + theta[1], axis=0), jnp.sum(theta[2], axis=0)


def time_symplectic_form(lagrangian: DiscreteLagrangian, grid: Grid, phi, V, W):
    """``Ω_{L_d}`` at each level ``j = 0..N-1`` on ``(V, W)`` by (3.22), ``Σ_a Ω^2(Δ_a^j)``.

    Returns ``(values, minus_13, scale)``: the values, the same from the other side of (3.22)
    ``-Σ_a [Ω^1 + Ω^3]``, and ``Σ_a |Ω^2|``, each ``(N,)``.
    """
    omega = cartan_two_forms(lagrangian, grid, phi, V, W)
    return (jnp.sum(omega[1], axis=1), -jnp.sum(omega[0] + omega[2], axis=1),
            jnp.sum(jnp.abs(omega[1]), axis=1))


def space_symplectic_form(lagrangian: DiscreteLagrangian, grid: Grid, phi, V, W):
    """``Ω_{N_d}`` at each slice ``a = 0..A-1``: ``Σ_j Ω^3(Δ_a^j)``; as for the time form."""
    omega = cartan_two_forms(lagrangian, grid, phi, V, W)
    return (jnp.sum(omega[2], axis=0), -jnp.sum(omega[0] + omega[1], axis=0),
            jnp.sum(jnp.abs(omega[2]), axis=0))


def symplecticity_defect(values, scale) -> float:
    """``max_j |Ω_j - Ω_0| / max_j scale_j``: the relative size of ``F*Ω - Ω`` composed over
    the whole evolution."""
    values, scale = jnp.asarray(values), jnp.asarray(scale)
    top = jnp.max(jnp.abs(values - values[0]))
    return float(top / jnp.max(scale)) if float(jnp.max(scale)) > 0 else float(top)


def time_momenta(J):
    """``(J^-_{L_d}, J^+_{L_d}, scale)`` at each level ``j = 0..N-1`` (3.28) from the cell
    momentum maps ``J: (3, N, A, r)``; ``scale`` is the sum of the magnitudes of the terms of
    ``J^+``."""
    return (-jnp.sum(J[0] + J[2], axis=1), jnp.sum(J[1], axis=1),
            jnp.sum(jnp.abs(J[1]), axis=1))


def space_momenta(J):
    """``(J^-_{N_d}, J^+_{N_d}, scale)`` at each slice ``a = 0..A-1`` (3.28) from ``J``."""
    return (-jnp.sum(J[0] + J[1], axis=0), jnp.sum(J[2], axis=0),
            jnp.sum(jnp.abs(J[2]), axis=0))


def space_change(J, B: int, C: int):
    """The right side of (3.31): ``-Σ_{a=B+1}^{C} [J^1(Δ_a^0) + J^2(Δ_a^{N-1}) + J^3(Δ_{a-1}^0)]``,
    what ``J^+_{N_d}(φ_C, φ_{C+1}) - J^-_{N_d}(φ_B, φ_{B+1})`` equals with zero traction."""
    a = jnp.arange(B + 1, C + 1)
    return -jnp.sum(J[0, 0, a] + J[1, -1, a] + J[2, 0, a - 1], axis=0)


def time_change(J, K: int, L: int):
    """The right side of (3.32): ``-Σ_{j=K+1}^{L} [J^1(Δ_0^j) + J^2(Δ_0^{j-1}) + J^3(Δ_{A-1}^j)]``,
    what ``J^+_{L_d}(φ^L, φ^{L+1}) - J^-_{L_d}(φ^K, φ^{K+1})`` equals with zero momentum."""
    j = jnp.arange(K + 1, L + 1)
    return -jnp.sum(J[0, j, 0] + J[1, j - 1, 0] + J[2, j, -1], axis=0)


def time_momentum_maps(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry):
    """:func:`time_momenta` of the momentum maps of ``symmetry``, each ``(N, r)``."""
    return time_momenta(momentum_maps(lagrangian, grid, phi, symmetry))


def space_momentum_maps(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry):
    """:func:`space_momenta` of the momentum maps of ``symmetry``, each ``(A, r)``."""
    return space_momenta(momentum_maps(lagrangian, grid, phi, symmetry))


def space_momentum_change(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry,
                          B: int, C: int):
    """(3.31) for ``symmetry``: :func:`space_change` of its momentum maps."""
    return space_change(momentum_maps(lagrangian, grid, phi, symmetry), B, C)


def time_momentum_change(lagrangian: DiscreteLagrangian, grid: Grid, phi, symmetry: Symmetry,
                         K: int, L: int):
    """(3.32) for ``symmetry``: :func:`time_change` of its momentum maps."""
    return time_change(momentum_maps(lagrangian, grid, phi, symmetry), K, L)
