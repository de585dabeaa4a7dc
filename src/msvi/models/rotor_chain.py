"""A chain of rigid rotors coupled by torsion springs: an ``SO(3)``-valued field.

``l(ξ, η) = ½ <I ξ, ξ> - ½ <K (η - κ), η - κ>``, ``ξ = R^{-1} R_t`` the body angular
velocity, ``η = R^{-1} R_s`` the body curvature-twist with rest value ``κ``. The density
``l_d = Δt Δs l(ξ, η)`` does not depend on ``R``: it is invariant under the left action of
``SO(3)``, and (4.19)-(4.20) are its discrete covariant Euler-Poincaré equations. Its Noether
quantity is the spatial angular momentum.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ..lie import Cayley, Retraction, so3
from ..lie.lagrangian import LieLagrangian

__all__ = ["rotor_chain"]


def _positive3(value, name):
    arr = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be three positive finite numbers, got {name}={value!r}")
    return arr


def rotor_chain(inertia=(1.0, 2.0, 3.0), stiffness=(1.0, 1.5, 2.0), rest=(0.0, 0.0, 0.0),
                retraction: Retraction | None = None) -> LieLagrangian:
    """The trivialized density of the rotor chain on ``SO(3)`` (default retraction: Cayley)."""
    I = jnp.asarray(_positive3(inertia, "inertia"))
    K = jnp.asarray(_positive3(stiffness, "stiffness"))
    kappa = jnp.asarray(np.broadcast_to(np.asarray(rest, dtype=float), (3,)))

    def density(R, xi, eta, dt, ds):
        return dt * ds * (0.5 * jnp.sum(I * xi**2) - 0.5 * jnp.sum(K * (eta - kappa) ** 2))

    return LieLagrangian(density, retraction or Cayley(so3), invariant=True,
                         name="rotor-chain")
