"""Nonlinear wave equations ``φ_tt - c² φ_ss + V'(φ) = 0`` on the triangle.

The triangle density of ``L = ½ φ_t² - ½ c² φ_s² - V(φ)`` is

    L_d(y0, y1, y2) = Δt Δs [ ½ ((y1 - y0)/Δt)² - ½ c² ((y2 - y0)/Δs)² - V(y0) ],

kinetic energy on the time edge of ``Δ_a^j``, strain energy on its space edge and the
potential at its corner. It is split (``∂²L_d/∂y1∂y2 = 0``), and its DCEL (3.4) is the
five-point leapfrog scheme

    (φ_a^{j+1} - 2φ_a^j + φ_a^{j-1})/Δt² - c² (φ_{a+1}^j - 2φ_a^j + φ_{a-1}^j)/Δs² + V'(φ_a^j) = 0,

second order in ``(Δt, Δs)``, stable for time stepping iff ``c Δt <= Δs`` (for ``V = 0``).

With ``quadrature="trapezoidal"`` or ``"midpoint"`` the same ``L`` is discretized on rectangle
cells (:mod:`msvi.quadrature`). The trapezoidal DCEL is this leapfrog scheme at interior
nodes, with half weights (the trapezoidal rule) in the natural boundary rows; the midpoint
(box) DCEL is the nine-point scheme

    μ_s² δ_t² φ/Δt² - c² μ_t² δ_s² φ/Δs² + μ_t μ_s [V'(μ_t μ_s φ)] = 0,

``μ`` the averages of neighbouring nodes and cells, implicit across ``a`` (tridiagonal) and
unconditionally stable for ``V = 0`` (its time step has the symbol
``cos²(θ/2)/Δt² + c² sin²(θ/2)/Δs² > 0``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ..quadrature import discretize, strip_energy

__all__ = ["TriangleDensity", "scalar_field_density", "scalar_field_energy",
           "scalar_field_lagrangian"]


def _check_speed(c: float) -> float:
    c = float(c)
    if not np.isfinite(c) or c <= 0:
        raise ValueError(f"wave speed c must be positive and finite, got c={c!r}")
    return c


def scalar_field_lagrangian(c: float, potential: Callable) -> Callable:
    """The continuous Lagrangian ``L(y, y_t, y_s) = ½ y_t² - ½ c² y_s² - V(y)``."""
    c = _check_speed(c)

    def L(y, vt, vs):
        return 0.5 * vt**2 - 0.5 * c**2 * vs**2 - potential(y)

    return L


def scalar_field_density(c: float, potential: Callable, name: str,
                         quadrature: str = "triangle") -> DiscreteLagrangian:
    """The density of ``½ φ_t² - ½ c² φ_s² - V(φ)`` for a scalar field by ``quadrature``
    (``"triangle"``, ``"trapezoidal"`` or ``"midpoint"``; see :mod:`msvi.quadrature`)."""
    c = _check_speed(c)
    if quadrature != "triangle":
        return discretize(scalar_field_lagrangian(c, potential), (), quadrature,
                          name=f"{name} [{quadrature}]")

    return DiscreteLagrangian(TriangleDensity(potential), (), split=True, name=name,
                              params={"c": c})


@dataclasses.dataclass(frozen=True)
class TriangleDensity:
    """``L_d(y0, y1, y2) = Δt Δs [½ ((y1 - y0)/Δt)² - ½ c² ((y2 - y0)/Δs)² - V(y0)]`` with
    ``params = {"c": c}``: a value (equal for the same potential), so that every density of
    the same ``V`` shares the compiled marches, whatever ``c``."""

    potential: Callable

    def __call__(self, y0, y1, y2, dt, ds, params):
        vt = (y1 - y0) / dt
        vs = (y2 - y0) / ds
        return dt * ds * (0.5 * vt**2 - 0.5 * params["c"] ** 2 * vs**2 - self.potential(y0))


def scalar_field_energy(phi, grid: Grid, c: float, potential: Callable,
                        quadrature: str = "triangle") -> np.ndarray:
    """Discrete energy of each level ``j = 0..N-1``:

        E^j = Σ_{a=0}^{A-1} Δs [ ½ ((φ_a^{j+1} - φ_a^j)/Δt)² + ½ c² ((φ_{a+1}^j - φ_a^j)/Δs)² + V(φ_a^j) ],

    the energy ``∫ ½ φ_t² + ½ c² φ_s² + V(φ) ds`` summed over the triangles of level ``j``.
    For a rectangle ``quadrature`` it is the energy of the strip of cells between ``t_j`` and
    ``t_{j+1}`` by the same rule (:func:`msvi.quadrature.strip_energy`), a second-order
    approximation of the energy at ``t_j + Δt/2``.
    """
    if quadrature != "triangle":
        L = scalar_field_lagrangian(c, potential)
        return np.asarray(strip_energy(L, grid, phi, quadrature))
    phi = jnp.asarray(phi)
    vt = (phi[1:, :-1] - phi[:-1, :-1]) / grid.dt
    vs = (phi[:-1, 1:] - phi[:-1, :-1]) / grid.ds
    density = 0.5 * vt**2 + 0.5 * c**2 * vs**2 + jax.vmap(jax.vmap(potential))(phi[:-1, :-1])
    return np.asarray(grid.ds * jnp.sum(density, axis=1))
