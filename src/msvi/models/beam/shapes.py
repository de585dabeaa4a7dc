"""Initial configurations and velocities of a beam on a grid's nodes ``s_a``."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ...grid import Grid
from ...lie import se3

__all__ = ["straight", "from_strain", "advance"]


def straight(grid: Grid, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The straight unstressed beam along the spatial ``z`` axis: ``(A+1, 4, 4)``."""
    s = grid.positions - grid.s0
    R = np.broadcast_to(np.eye(3), (grid.A + 1, 3, 3))
    p = np.asarray(origin, float) + np.stack([0 * s, 0 * s, s], axis=-1)
    return np.asarray(se3.from_rotation_translation(R, p))


def from_strain(grid: Grid, eta, start=None, retraction=None) -> np.ndarray:
    """The shape with constant (or per-segment ``(A, 6)``) strain ``η``:
    ``g_{a+1} = g_a τ(Δs η_a)``; e.g. ``η = (κ1, 0, τ, 0, 0, 1)`` is a helix of curvature
    ``κ1`` and twist ``τ``, ``(κ1, 0, 0, 0, 0, 1)`` a circular arc."""
    from ...lie import Cayley

    tau = retraction or Cayley(se3)
    eta = np.broadcast_to(np.asarray(eta, float), (grid.A, 6))
    g = [np.eye(4) if start is None else np.asarray(start, float)]
    steps = np.asarray(tau.tau(jnp.asarray(grid.ds * eta)))
    for a in range(grid.A):
        g.append(g[-1] @ steps[a])
    return np.stack(g)


def advance(g, twist, dt: float, retraction=None) -> np.ndarray:
    """The next level ``g τ(Δt ξ)`` for body velocities ``ξ`` (``(6,)`` or one per node)."""
    from ...lie import Cayley

    tau = retraction or Cayley(se3)
    twist = np.broadcast_to(np.asarray(twist, float), (*np.shape(g)[:-2], 6))
    return np.asarray(jnp.matmul(jnp.asarray(g), tau.tau(jnp.asarray(dt * twist))))
