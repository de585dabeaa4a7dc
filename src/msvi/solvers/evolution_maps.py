"""The time and space evolutions as differentiable JAX functions.

:func:`time_evolution` returns ``evolve(φ^0, φ^1) -> φ``, the same march as
:func:`~msvi.solvers.time_stepping.time_stepping` written as one JAX program, so that
``jax.jvp(evolve, (φ^0, φ^1), (δφ^0, δφ^1))`` gives a solution together with a *first
variation*: a solution of the linearized equations (3.4)-(3.5), obtained by forward-mode
differentiation of the stepper. These are the vector fields ``V, W`` on which the
multisymplectic form formula (3.10) and the symplecticity of the flows (Props. 3.5-3.11) are
evaluated. Convergence is not checked inside; use the returned flag.
"""

from __future__ import annotations

from collections.abc import Callable

import jax.numpy as jnp

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ._validate import check_problem, check_tolerances
from .boundary import as_condition
from .marching import compiled, flow, plan_for

__all__ = ["time_evolution", "space_evolution"]


def time_evolution(lagrangian: DiscreteLagrangian, grid: Grid, *, left="natural",
                   right="natural", rtol: float = 1e-12, max_iter: int = 25) -> Callable:
    """``evolve(phi0, phi1) -> (phi, converged, residual)``; slices ``(A+1, *F)``, field
    ``(N+1, A+1, *F)``. Sides as for :func:`~msvi.solvers.time_stepping.time_stepping`."""
    check_problem(lagrangian, grid)
    check_tolerances(rtol, max_iter)
    plan, lv, rv = plan_for(lagrangian, grid, as_condition(left, "a=0"),
                            as_condition(right, "a=A"), rtol, max_iter)
    lv, rv = jnp.asarray(lv), jnp.asarray(rv)

    def evolve(phi0, phi1):
        return _evolve(plan, phi0, phi1, lv, rv)

    return evolve


@compiled
def _evolve(plan, phi0, phi1, lv, rv):
    """The flow of ``plan`` on slices of the fiber shape (one program for every plan of
    the same static data, :func:`~msvi.solvers.marching.compiled`)."""
    F, m = plan.lagrangian.fiber_shape, plan.lagrangian.fiber_size
    phi, ok, rel = flow(plan, jnp.reshape(phi0, (-1, m)), jnp.reshape(phi1, (-1, m)), lv, rv)
    return phi.reshape(*plan.grid.shape, *F), ok, rel


def space_evolution(lagrangian: DiscreteLagrangian, grid: Grid, *, initial="natural",
                    final="natural", rtol: float = 1e-12, max_iter: int = 25) -> Callable:
    """``evolve(phi0, phi1) -> (phi, converged, residual)`` from the space slices
    ``phi[:, 0], phi[:, 1]`` (each ``(N+1, *F)``): the time evolution of the transposed
    problem. Sides as for :func:`~msvi.solvers.space_stepping.space_stepping`."""
    inner = time_evolution(lagrangian.transposed(), grid.transposed(), left=initial,
                           right=final, rtol=rtol, max_iter=max_iter)

    def evolve(phi0, phi1):
        phi, ok, rel = inner(phi0, phi1)
        return jnp.swapaxes(phi, 0, 1), ok, rel

    return evolve
