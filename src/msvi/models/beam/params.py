"""The data of the beam density (5.1): what a compiled beam march takes as traced values.

``J = diag(inertia)``, ``C = diag(stiffness)``, the gravitational acceleration ``a_g`` and the
line density ``ρA`` of ``l(g, ξ, η) = ½ <J ξ, ξ> - ½ <C (η - E6), η - E6> + ρA <a_g, r>``.
A :class:`BeamParams` is a pytree (a named tuple of arrays): a march compiled for one beam runs
every other material, section and gravity with the same static structure (the cell, the
retraction, and whether gravity is zero), and derivatives with respect to the constants flow
through the marches.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["BeamParams", "beam_params", "section_params"]


class BeamParams(NamedTuple):
    """``inertia`` (6,) the diagonal of ``J`` [kg m, kg/m]; ``stiffness`` (6,) the diagonal of
    ``C`` [N m², N]; ``gravity`` (3,) [m/s²]; ``line_density`` () ``ρA`` [kg/m]. The
    translational inertia is ``ρA (1, 1, 1)``."""

    inertia: jax.Array
    stiffness: jax.Array
    gravity: jax.Array
    line_density: jax.Array


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


def beam_params(inertia, stiffness, gravity, line_density) -> BeamParams:
    """The parameters as float64 arrays, checked where they are concrete: shapes, finite
    values, positive inertia and stiffness, and ``inertia[3:] = ρA (1, 1, 1)`` (what the
    closed-form steps and the kinetic energy (5.1) assume). Traced values (a parameter being
    differentiated or identified) pass unchecked."""
    values = {"inertia": inertia, "stiffness": stiffness, "gravity": gravity,
              "line_density": line_density}
    shapes = {"inertia": (6,), "stiffness": (6,), "gravity": (3,), "line_density": ()}
    out = {}
    for name, value in values.items():
        if _is_concrete(value):
            arr = np.asarray(value, dtype=np.float64).copy()
            if arr.shape != shapes[name]:
                raise ValueError(f"{name} must have shape {shapes[name]}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite, got {arr.tolist()}")
            if name != "gravity" and not np.all(arr > 0):
                raise ValueError(f"{name} must be positive, got {arr.tolist()}")
            out[name] = arr
        else:
            out[name] = jnp.asarray(value, dtype=jnp.float64)
    mass, rho_a = out["inertia"][3:], out["line_density"]
    if all(isinstance(x, np.ndarray) for x in (mass, rho_a)) and not np.all(mass == rho_a):
        raise ValueError(f"the beam needs J = diag(J_w, rho A I); got the translational inertia "
                         f"{tuple(float(x) for x in mass)} and rho A = {float(rho_a)}")
    return BeamParams(**out)


def section_params(section, *, E, G, rho, gravity=(0.0, 0.0, 0.0)) -> BeamParams:
    """The constants of (5.1) for a cross-section and the material constants ``E``, ``G``
    [Pa], ``ρ`` [kg/m³] (numbers, or traced values to differentiate or identify them):
    ``J = ρ diag(I1, I2, I1 + I2, A, A, A)``, ``C = diag(E I1, E I2, G It, k1 G A, k2 G A,
    E A)`` (docs/beam.md)."""
    s = section
    concrete = all(_is_concrete(x) for x in (E, G, rho, gravity))
    xp = np if concrete else jnp     # numbers stay numbers, even inside a jit trace
    inertia = rho * xp.array([s.I1, s.I2, s.I1 + s.I2, s.A, s.A, s.A])
    stiffness = xp.stack([E * s.I1, E * s.I2, G * s.It, s.k1 * G * s.A, s.k2 * G * s.A,
                          E * s.A]).astype(xp.float64)
    return beam_params(inertia, stiffness, xp.asarray(gravity, dtype=xp.float64), rho * s.A)
