"""Discrete Cartan forms and the multisymplectic form formula (Sec. 3.1.2).

On a cell ``Δ = Δ_a^j`` with vertex values ``(y_1, y_2, y_3) = (φ_a^j, φ_a^{j+1}, φ_{a+1}^j)``
(on a rectangle, four values, ``y_4 = φ_{a+1}^{j+1}``, and every sum runs over ``k = 1..4``):

    Θ^k(Δ) = D_k L_d dy_k                                                   (3.7)
    dL_d = Θ^1 + Θ^2 + Θ^3                                                   (3.8)
    Ω^k = -dΘ^k,   Ω^k(V, W) = (D(D_k L_d)·W)·V_k - (D(D_k L_d)·V)·W_k,   Σ_k Ω^k = 0

where ``D(D_k L_d)·V = Σ_l ∂²L_d/∂y_l∂y_k V_l`` is a forward-mode derivative of the
autodiff partial along the jet extension ``j¹V`` of a field variation ``V: (N+1, A+1, *F)``.
For first variations ``V, W`` of a solution (solutions of the linearized DCEL at the interior
nodes of a region ``U``), the multisymplectic form formula (3.10) says

    Σ_{n ∈ ∂U} Σ_{(Δ ∈ U, k): Δ^(k) = n} Ω^k(Δ)(V, W) = 0.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..equations import densities, partials
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian, cell_values
from ._regions import boundary_sum, check_region

__all__ = ["cartan_one_forms", "cartan_two_forms", "exterior_derivative_of_density",
           "multisymplectic_form_formula"]


def _pair(x, y):
    """``<x, y>`` over the fiber axes of ``(N, A, *F)`` arrays."""
    return jnp.sum(x * y, axis=tuple(range(2, x.ndim)))


def _lift(lagrangian: DiscreteLagrangian, grid: Grid, V):
    """The jet extension ``j¹V``: the values of ``V`` at the vertices of every cell."""
    return cell_values(jnp.asarray(V), lagrangian.cell, grid)


def cartan_one_forms(lagrangian: DiscreteLagrangian, grid: Grid, phi, V) -> jax.Array:
    """``Θ^k(j¹φ(Δ))·j¹V = D_k L_d · V_k`` for every vertex ``k`` and cell: ``(n, N, A)``."""
    ds = partials(lagrangian, grid, phi)
    return jnp.stack([_pair(d, v) for d, v in zip(ds, _lift(lagrangian, grid, V), strict=True)])


def exterior_derivative_of_density(lagrangian: DiscreteLagrangian, grid: Grid, phi, V):
    """``dL_d · j¹V`` at every cell, ``(N, A)``: the left side of (3.8)."""
    phi = jnp.asarray(phi, dtype=jnp.float64)
    return jax.jvp(lambda p: densities(lagrangian, grid, p), (phi,),
                   (jnp.asarray(V, dtype=jnp.float64),))[1]


def cartan_two_forms(lagrangian: DiscreteLagrangian, grid: Grid, phi, V, W) -> jax.Array:
    """``Ω^k(j¹φ(Δ))(j¹V, j¹W)`` for every vertex ``k`` and cell: ``(n, N, A)``."""
    phi = jnp.asarray(phi, dtype=jnp.float64)
    V = jnp.asarray(V, dtype=jnp.float64)
    W = jnp.asarray(W, dtype=jnp.float64)

    def dd(direction):
        return jax.jvp(lambda p: partials(lagrangian, grid, p), (phi,), (direction,))[1]

    dV, dW = dd(V), dd(W)
    Vk, Wk = _lift(lagrangian, grid, V), _lift(lagrangian, grid, W)
    return jnp.stack([_pair(dw, v) - _pair(dv, w)
                      for dv, dw, v, w in zip(dV, dW, Vk, Wk, strict=True)])


def multisymplectic_form_formula(lagrangian: DiscreteLagrangian, grid: Grid, phi, V, W,
                                 region=None):
    """The boundary sum (3.10) on ``region = (K, L, B, C)`` (default: the whole grid).

    Returns ``(value, scale)``: the sum and the sum of the magnitudes of its terms, so that
    ``|value| / scale`` is its relative size; zero when ``V, W`` are first variations.
    """
    region = check_region(grid, region)
    omega = cartan_two_forms(lagrangian, grid, phi, V, W)
    return boundary_sum(list(omega), lagrangian.cell, grid, region)
