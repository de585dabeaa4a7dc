"""The vector-space marches, written once in the time-stepping frame, for every kind of cell.

The step depends on the cell: the triangle's explicit local solves
(:class:`~msvi.solvers.triangle_step.TriangleStepper`) or, for rectangle cells, the implicit
level step of :mod:`msvi.solvers.level_step` (a block-tridiagonal Newton solve for the whole
next level, :class:`~msvi.solvers.level_step.RectangleStepper`). The loop (chunks of compiled
steps, failure reports, progress, the whole march as one JAX program) is the driver's,
:mod:`msvi.solvers.driver`.

Space stepping is this march applied to the transposed problem
(:meth:`msvi.lagrangian.DiscreteLagrangian.transposed`).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from ..grid import TRIANGLE, Grid
from ..lagrangian import DiscreteLagrangian
from ..pytree import register
from . import driver
from .boundary import Natural, prescribed_values
from .level_step import covers_both_levels
from .progress import Progress
from .rectangle_step import RectangleStepper
from .stepper import Stepper
from .triangle_step import TriangleStepper

__all__ = ["MarchResult", "Plan", "Progress", "compiled", "evolve", "flow", "march",
           "plan_for", "stepper_for"]


class MarchResult(NamedTuple):
    phi: np.ndarray         # (n+1, A+1, m) in the march frame
    residual: np.ndarray    # (n-1,) largest relative residual of the equations of each step
    iterations: np.ndarray  # (n-1,) most Newton iterations at a node, per step


@dataclasses.dataclass(frozen=True)
class Plan:
    """One march: the density and the grid (data: their steps and ``params`` are traced
    values of the compiled step) and the sides, tolerance and iteration limit (static).

    A march is compiled once for all grids of the same shape and all parameters of the same
    density function, on triangle and rectangle cells. ``constants``: the constant blocks of
    a rectangle level system and their factors, computed from the steps and ``params`` at
    the start of each compiled program (:func:`msvi.solvers.level_step.level_constants`;
    ``None`` in the plan a march is given)."""

    lagrangian: DiscreteLagrangian
    grid: Grid
    left_natural: bool
    right_natural: bool
    rtol: float
    max_iter: int
    constants: object = None


register(Plan, data=("lagrangian", "grid", "constants"),
         static=("left_natural", "right_natural", "rtol", "max_iter"))


def compiled(fun):
    """``fun(plan, ...)`` compiled with the plan as data."""
    return driver.compiled(fun, plan_at=0)


def stepper_for(plan: Plan) -> Stepper:
    """The stepper of the plan's cell."""
    return TriangleStepper() if plan.lagrangian.cell is TRIANGLE else RectangleStepper()


def march(lagrangian: DiscreteLagrangian, grid: Grid, phi0, phi1, left, right, *,
          rtol: float, max_iter: int, chunk: int, node_of=lambda j, a: (j, a),
          level_name: str = "level", on_chunk=None) -> MarchResult:
    """March the DCEL from ``phi0, phi1`` (shape ``(A+1, m)``) over ``grid.N`` steps.

    ``node_of`` maps march-frame nodes to the caller's frame for error messages. Raises
    :class:`~msvi.errors.NewtonError` at the first node whose solve fails, keeping the levels
    computed before it. ``on_chunk(progress)`` is called after every chunk with a
    :class:`Progress` (progress reports).
    """
    plan, left_vals, right_vals = plan_for(lagrangian, grid, left, right, rtol, max_iter)
    out = driver.march(stepper_for(plan), plan, phi0, phi1,
                       (jnp.asarray(left_vals), jnp.asarray(right_vals)), chunk=chunk,
                       node_of=node_of, level_name=level_name, on_chunk=on_chunk)
    return MarchResult(out.field, out.residual, out.iterations)


def flow(plan: Plan, phi0, phi1, left_vals, right_vals):
    """The whole march as one JAX program: ``(φ^0, φ^1) -> φ``, shape ``(N+1, A+1, m)``.

    Differentiable (the local solves by the implicit function theorem) and jit-able; returns
    also whether every local solve converged and the largest relative residual.
    """
    phi, _, ok, rel = driver.flow(stepper_for(plan), plan, phi0, phi1,
                                  (left_vals, right_vals))
    return phi, ok, rel


_compiled_flow = compiled(flow)


def evolve(lagrangian: DiscreteLagrangian, grid: Grid, phi0, phi1, left_vals, right_vals, *,
           left_natural: bool, right_natural: bool, rtol: float, max_iter: int):
    """:func:`flow` of the plan of these data, compiled once per static plan (the triangle's
    plans as data): the entry point of :func:`msvi.flows.time_flow`. Slices ``(A+1, m)``,
    side values ``(N+1, m)``."""
    plan = Plan(lagrangian, grid, bool(left_natural), bool(right_natural), float(rtol),
                int(max_iter))
    return _compiled_flow(plan, phi0, phi1, left_vals, right_vals)


def plan_for(lagrangian: DiscreteLagrangian, grid: Grid, left, right, rtol: float,
             max_iter: int):
    """The static plan of a march and its side values ``(n+1, m)`` (zeros on natural sides)."""
    if lagrangian.cell is not TRIANGLE and not covers_both_levels(lagrangian.cell):
        raise NotImplementedError(f"evolution solvers for {lagrangian.cell.name} cells "
                                  f"{lagrangian.cell.offsets}")
    N, m = grid.N, lagrangian.fiber_size
    values = []
    for cond, side in ((left, "a=0"), (right, "a=A")):
        if isinstance(cond, Natural):
            values.append(np.zeros((N + 1, m)))
        else:
            values.append(prescribed_values(cond, grid.times, lagrangian.fiber_shape,
                                            side).reshape(N + 1, m))
    plan = Plan(lagrangian, grid, isinstance(left, Natural), isinstance(right, Natural),
                float(rtol), int(max_iter))
    return plan, values[0], values[1]
