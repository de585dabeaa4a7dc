"""The initial data of the paper's Sec. 5 example: the motion and strain of the end ``s = 0``.

``g_0^0 = (I, 0)``, ``g_0^{j+1} = g_0^j cay(Δt ξ_0)`` with ``ξ_0 = (0, -0.85, 0; 0, -0.1, 0)``,
and ``g_1^0 = (I, (0, 0, Δs))``, ``g_1^{j+1} = g_1^j cay(Δt ξ_1)`` with
``ξ_1 = (0.06, -0.849, -0.04; -0.03, -0.1, 0)``; the strain of the end is then
``η_0^j = cay^{-1}((g_0^j)^{-1} g_1^j)/Δs``.

``deviation`` scales the part of ``ξ_1`` that is not a rigid motion of the pair: the rigid
velocity of the section at ``(0, 0, Δs)`` is ``ξ_rigid = Ad_{h^{-1}} ξ_0``,
``h = (I, (0, 0, Δs))``, and ``ξ_1(ε) = ξ_rigid + ε (ξ_1 - ξ_rigid)``; ``ε = 1`` is the
paper's data exactly, ``ε = 0`` moves the two sections as one rigid body.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ...grid import Grid
from ...lie import Cayley, se3

__all__ = ["XI_0", "XI_1", "seed_end_motion"]

XI_0 = np.array([0.0, -0.85, 0.0, 0.0, -0.1, 0.0])
XI_1 = np.array([0.06, -0.849, -0.04, -0.03, -0.1, 0.0])


def seed_end_motion(grid: Grid, deviation: float = 1.0):
    """``(g[:, 0], g[:, 1])``, each ``(N+1, 4, 4)``: the data of space stepping."""
    tau = Cayley(se3)
    h = np.asarray(se3.from_rotation_translation(np.eye(3), np.array([0.0, 0.0, grid.ds])))
    rigid = np.asarray(se3.Ad(se3.inverse(jnp.asarray(h)))) @ XI_0
    xi1 = rigid + float(deviation) * (XI_1 - rigid)
    step0 = np.asarray(tau.tau(jnp.asarray(grid.dt * XI_0)))
    step1 = np.asarray(tau.tau(jnp.asarray(grid.dt * xi1)))
    g0, g1 = [np.eye(4)], [h]
    for _ in range(grid.N):
        g0.append(g0[-1] @ step0)
        g1.append(g1[-1] @ step1)
    return np.stack(g0), np.stack(g1)
