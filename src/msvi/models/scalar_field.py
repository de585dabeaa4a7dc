"""Nonlinear wave equations ``φ_tt - c² φ_ss + V'(φ) = 0`` on the triangle.

The triangle density of ``L = ½ φ_t² - ½ c² φ_s² - V(φ)`` is

    L_d(y0, y1, y2) = Δt Δs [ ½ ((y1 - y0)/Δt)² - ½ c² ((y2 - y0)/Δs)² - V(y0) ],

kinetic energy on the time edge of ``Δ_a^j``, strain energy on its space edge and the
potential at its corner. It is split (``∂²L_d/∂y1∂y2 = 0``), and its DCEL (3.4) is the
five-point leapfrog scheme

    (φ_a^{j+1} - 2φ_a^j + φ_a^{j-1})/Δt² - c² (φ_{a+1}^j - 2φ_a^j + φ_{a-1}^j)/Δs² + V'(φ_a^j) = 0,

second order in ``(Δt, Δs)``, stable for time stepping iff ``c Δt <= Δs`` (for ``V = 0``).
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian

__all__ = ["scalar_field_density", "scalar_field_energy"]


def _check_speed(c: float) -> float:
    c = float(c)
    if not np.isfinite(c) or c <= 0:
        raise ValueError(f"wave speed c must be positive and finite, got c={c!r}")
    return c


def scalar_field_density(c: float, potential: Callable, name: str) -> DiscreteLagrangian:
    """The triangle density of ``½ φ_t² - ½ c² φ_s² - V(φ)`` for a scalar field."""
    c = _check_speed(c)

    def density(y0, y1, y2, dt, ds):
        vt = (y1 - y0) / dt
        vs = (y2 - y0) / ds
        return dt * ds * (0.5 * vt**2 - 0.5 * c**2 * vs**2 - potential(y0))

    return DiscreteLagrangian(density, (), split=True, name=name)


def scalar_field_energy(phi, grid: Grid, c: float, potential: Callable) -> np.ndarray:
    """Discrete energy of each level ``j = 0..N-1``:

        E^j = Σ_{a=0}^{A-1} Δs [ ½ ((φ_a^{j+1} - φ_a^j)/Δt)² + ½ c² ((φ_{a+1}^j - φ_a^j)/Δs)² + V(φ_a^j) ],

    the energy ``∫ ½ φ_t² + ½ c² φ_s² + V(φ) ds`` summed over the triangles of level ``j``.
    """
    phi = jnp.asarray(phi)
    vt = (phi[1:, :-1] - phi[:-1, :-1]) / grid.dt
    vs = (phi[:-1, 1:] - phi[:-1, :-1]) / grid.ds
    density = 0.5 * vt**2 + 0.5 * c**2 * vs**2 + jax.vmap(jax.vmap(potential))(phi[:-1, :-1])
    return np.asarray(grid.ds * jnp.sum(density, axis=1))
