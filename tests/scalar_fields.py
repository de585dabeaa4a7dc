"""Continuous Lagrangians of scalar fields with parameters, shared by the tests of the
parameters' compilation and derivatives."""

import jax.numpy as jnp

POTENTIALS = {"klein-gordon": lambda y: 0.5 * y**2, "sine-gordon": lambda y: 1.0 - jnp.cos(y)}


def field_lagrangian(potential):
    """``L(φ, φ_t, φ_s, p) = ½ φ_t² - ½ c² φ_s² - m V(φ)``, ``p = {"c", "m"}``, ``V`` the
    Klein–Gordon ``φ²/2`` (on rectangles: affine rows with constant blocks, solved by a
    division under the trapezoidal rule and by the dense inverse under the midpoint rule) or
    the sine-Gordon ``1 - cos φ`` (a Newton solve under the midpoint rule)."""
    V = POTENTIALS[potential]

    def L(y, vt, vs, p):
        return 0.5 * vt**2 - 0.5 * p["c"] ** 2 * vs**2 - p["m"] * V(y)

    return L
