"""The linear wave equation ``φ_tt = c² φ_ss`` (``V = 0``) and d'Alembert's solution."""

from __future__ import annotations

from collections.abc import Callable

import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from .scalar_field import _check_speed, scalar_field_density, scalar_field_energy

__all__ = ["wave", "wave_energy", "dalembert"]


def _zero(y):
    return 0.0 * y


def wave(c: float = 1.0, quadrature: str = "triangle") -> DiscreteLagrangian:
    """Density of ``½ φ_t² - ½ c² φ_s²`` by ``quadrature``; on the triangle its DCEL is the
    leapfrog scheme."""
    return scalar_field_density(c, _zero, name=f"wave(c={c:g})", quadrature=quadrature)


def wave_energy(phi, grid: Grid, c: float = 1.0, quadrature: str = "triangle") -> np.ndarray:
    """The discrete energy of :func:`~msvi.models.scalar_field.scalar_field_energy`, ``V = 0``."""
    return scalar_field_energy(phi, grid, c, _zero, quadrature)


def dalembert(right: Callable, left: Callable, c: float = 1.0) -> Callable:
    """d'Alembert's solution ``φ(t, s) = f(s - c t) + g(s + c t)``.

    At ``c Δt = Δs`` the leapfrog scheme is exact at the nodes: ``φ_a^{j+1} = φ_{a+1}^j +
    φ_{a-1}^j - φ_a^{j-1}`` holds for every such solution.
    """
    c = _check_speed(c)

    def solution(t, s):
        return right(s - c * t) + left(s + c * t)

    return solution


def on_grid(solution: Callable, grid: Grid):
    """``solution(t, s)`` at every node, shape ``(N+1, A+1)``."""
    t, s = grid.mesh()
    return np.asarray(solution(jnp.asarray(t), jnp.asarray(s)))
