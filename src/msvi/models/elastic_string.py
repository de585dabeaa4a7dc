"""A geometrically nonlinear elastic string in ``R^3`` held to the origin by a spring.

``L = ½ ρ |φ_t|² - ½ k (|φ_s| - 1)² - ½ κ |φ|²`` on the triangle,

    L_d(y0, y1, y2) = Δt Δs [ ½ ρ |(y1 - y0)/Δt|² - ½ k (|(y2 - y0)/Δs| - 1)² - ½ κ |y0|² ],

a string of unit rest length per unit parameter ``s`` with tension ``k (|φ_s| - 1)``. The
density is invariant under the rotations ``y -> R y`` of ``SO(3)`` (but not under
translations unless ``κ = 0``), so the angular momentum ``Σ y × p`` is its Noether quantity.
Longitudinal waves travel at ``sqrt(k/ρ)``.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..lagrangian import DiscreteLagrangian

__all__ = ["elastic_string", "helix"]


def _positive(value: float, name: str, allow_zero: bool = False) -> float:
    value = float(value)
    ok = value >= 0 if allow_zero else value > 0
    if not np.isfinite(value) or not ok:
        raise ValueError(f"{name} must be {'non-negative' if allow_zero else 'positive'} and "
                         f"finite, got {name}={value!r}")
    return value


def elastic_string(rho: float = 1.0, stiffness: float = 1.0, anchor: float = 0.5) -> DiscreteLagrangian:
    """The triangle density of the string; ``anchor = κ >= 0``."""
    rho = _positive(rho, "rho")
    k = _positive(stiffness, "stiffness")
    kappa = _positive(anchor, "anchor", allow_zero=True)

    def density(y0, y1, y2, dt, ds):
        vt = (y1 - y0) / dt
        stretch = jnp.sqrt(jnp.sum(((y2 - y0) / ds) ** 2))
        return dt * ds * (0.5 * rho * jnp.sum(vt**2) - 0.5 * k * (stretch - 1.0) ** 2
                          - 0.5 * kappa * jnp.sum(y0**2))

    return DiscreteLagrangian(density, (3,), split=True,
                              name=f"elastic-string(rho={rho:g}, k={k:g}, kappa={kappa:g})")


def helix(s, radius: float = 0.3, pitch: float = 0.8, stretch: float = 1.1):
    """Points of a helix about the ``z`` axis parametrized by ``s`` with ``|φ_s| = stretch``:
    an initial shape for the string, shape ``(len(s), 3)``."""
    s = np.asarray(s, dtype=float)
    turn = stretch / np.sqrt(radius**2 + (pitch / (2 * np.pi)) ** 2)
    return np.stack([radius * np.cos(turn * s), radius * np.sin(turn * s),
                     pitch / (2 * np.pi) * turn * s], axis=-1)
