"""The sine-Gordon equation ``φ_tt - φ_ss + sin φ = 0`` (``V = 1 - cos φ``, ``c = 1``)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from .scalar_field import scalar_field_density, scalar_field_energy

__all__ = ["sine_gordon", "sine_gordon_energy", "kink", "breather"]


def _potential(y):
    return 1.0 - jnp.cos(y)


def sine_gordon(quadrature: str = "triangle") -> DiscreteLagrangian:
    """Density of ``½ φ_t² - ½ φ_s² - (1 - cos φ)`` by ``quadrature`` (triangle,
    trapezoidal or midpoint; :mod:`msvi.quadrature`)."""
    return scalar_field_density(1.0, _potential, name="sine-gordon", quadrature=quadrature)


def sine_gordon_energy(phi, grid: Grid, quadrature: str = "triangle") -> np.ndarray:
    """The discrete energy (:func:`~msvi.models.scalar_field.scalar_field_energy`)."""
    return scalar_field_energy(phi, grid, 1.0, _potential, quadrature)


def kink(velocity: float = 0.0, position: float = 0.0):
    """The kink ``φ = 4 arctan exp(γ (s - s0 - v t))``, ``γ = 1/sqrt(1 - v²)``, ``|v| < 1``."""
    v = float(velocity)
    if not abs(v) < 1:
        raise ValueError(f"kink velocity must satisfy |v| < 1, got velocity={velocity!r}")
    gamma = 1.0 / np.sqrt(1.0 - v**2)

    def solution(t, s):
        return 4.0 * jnp.arctan(jnp.exp(gamma * (s - position - v * t)))

    return solution


def breather(omega: float = 0.5):
    """The breather ``φ = 4 arctan( sqrt(1-ω²)/ω · sin(ω t) / cosh(sqrt(1-ω²) s) )``, ``0 < ω < 1``."""
    w = float(omega)
    if not 0 < w < 1:
        raise ValueError(f"breather frequency must satisfy 0 < omega < 1, got omega={omega!r}")
    k = np.sqrt(1.0 - w**2)

    def solution(t, s):
        return 4.0 * jnp.arctan(k / w * jnp.sin(w * t) / jnp.cosh(k * s))

    return solution
