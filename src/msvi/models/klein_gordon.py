"""The Klein–Gordon equation ``φ_tt - c² φ_ss + m² φ = 0`` (``V = ½ m² φ²``)."""

from __future__ import annotations

import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from .scalar_field import scalar_field_density, scalar_field_energy

__all__ = ["klein_gordon", "klein_gordon_energy", "plane_wave"]


def _mass(mass: float) -> float:
    mass = float(mass)
    if not np.isfinite(mass) or mass < 0:
        raise ValueError(f"mass must be non-negative and finite, got mass={mass!r}")
    return mass


def klein_gordon(c: float = 1.0, mass: float = 1.0,
                 quadrature: str = "triangle") -> DiscreteLagrangian:
    """Density of ``½ φ_t² - ½ c² φ_s² - ½ m² φ²`` by ``quadrature`` (triangle, trapezoidal
    or midpoint; :mod:`msvi.quadrature`)."""
    m2 = _mass(mass) ** 2
    return scalar_field_density(c, lambda y: 0.5 * m2 * y**2,
                                name=f"klein-gordon(c={c:g}, m={mass:g})", quadrature=quadrature)


def klein_gordon_energy(phi, grid: Grid, c: float = 1.0, mass: float = 1.0,
                        quadrature: str = "triangle") -> np.ndarray:
    """The discrete energy (:func:`~msvi.models.scalar_field.scalar_field_energy`)."""
    m2 = _mass(mass) ** 2
    return scalar_field_energy(phi, grid, c, lambda y: 0.5 * m2 * y**2, quadrature)


def plane_wave(k: float, c: float = 1.0, mass: float = 1.0, amplitude: float = 1.0):
    """Exact solution ``A cos(k s - ω t)`` with the dispersion relation ``ω² = c² k² + m²``."""
    import jax.numpy as jnp

    omega = float(np.sqrt(c**2 * k**2 + _mass(mass) ** 2))

    def solution(t, s):
        return amplitude * jnp.cos(k * s - omega * t)

    return solution
