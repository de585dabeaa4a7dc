"""Helpers shared by the stability tests."""

import jax
import jax.numpy as jnp
import numpy as np


def library_jacobian(evolve, step, n, direction):
    """The one-step matrix of the library's march ``evolve`` by forward-mode
    differentiation, for comparison with ``step.M``."""
    free = step.free

    def f(x):
        p0 = jnp.zeros(n + 1).at[free].set(x[: len(free)])
        p1 = jnp.zeros(n + 1).at[free].set(x[len(free):])
        phi, _, _ = evolve(p0, p1)
        if direction == "space":
            phi = phi.T
        return jnp.concatenate([phi[1][free], phi[2][free]])

    return np.asarray(jax.jacfwd(f)(jnp.zeros(2 * len(free))))
