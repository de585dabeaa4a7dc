"""Shared helpers of the rectangle-cell tests."""

import jax
import jax.numpy as jnp
import numpy as np

import msvi  # noqa: F401

RECTANGLE_RULES = ("trapezoidal", "midpoint")


def coupled_lagrangian(y, vt, vs):
    """A nonlinear Lagrangian whose time and space derivatives interact (not split)."""
    return 0.5 * vt**2 - 0.5 * vs**2 + 0.1 * vt * vs - 0.5 * (1 - jnp.cos(y))


def string_lagrangian(rho=1.0, k=1.0, kappa=0.5):
    """The elastic string ``½ρ|y_t|² - ½k(|y_s| - 1)² - ½κ|y|²`` in R^3: SO(3)-invariant."""
    def L(y, vt, vs):
        return (0.5 * rho * jnp.sum(vt**2) - 0.5 * k * (jnp.sqrt(jnp.sum(vs**2)) - 1.0) ** 2
                - 0.5 * kappa * jnp.sum(y**2))

    return L


def helix(s, radius=0.3, pitch=0.8, stretch=1.1):
    s = np.asarray(s, dtype=float)
    turn = stretch / np.sqrt(radius**2 + (pitch / (2 * np.pi)) ** 2)
    return np.stack([radius * np.cos(turn * s), radius * np.sin(turn * s),
                     pitch / (2 * np.pi) * turn * s], axis=-1)


def first_variations(evolve, phi0, phi1, seed, n=2, fixed=None):
    """A solution and ``n`` first variations, by forward-mode derivatives of ``evolve``;
    ``fixed`` masks the slice nodes whose variation vanishes (M_0)."""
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


def order(steps, errors):
    """The least-squares slope of ``log error`` against ``log step``."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])
