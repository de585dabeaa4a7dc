"""Shared helpers of the structure tests."""

import jax
import jax.numpy as jnp
import numpy as np

import msvi  # noqa: F401


def coupled_density(y0, y1, y2, dt, ds):
    """A nonlinear density that is not split (time and space differences interact)."""
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 + 0.1 * vt * vs - 0.5 * (1 - jnp.cos(y0)))


def first_variations(evolve, phi0, phi1, seed, n=2, fixed=None):
    """A solution and ``n`` first variations, by forward-mode derivatives of ``evolve``.

    ``fixed`` is a boolean mask over the slice nodes whose variation must vanish (M_0).
    """
    rng = np.random.default_rng(seed)
    phi0, phi1 = jnp.asarray(phi0), jnp.asarray(phi1)
    out = []
    for _ in range(n):
        d0 = rng.standard_normal(phi0.shape)
        d1 = rng.standard_normal(phi1.shape)
        if fixed is not None:
            d0[fixed] = 0.0
            d1[fixed] = 0.0
        (phi, ok, _), (V, _, _) = jax.jvp(evolve, (phi0, phi1), (jnp.asarray(d0), jnp.asarray(d1)))
        assert bool(ok)
        out.append(V)
    return phi, out
