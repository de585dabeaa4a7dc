"""A user's closed-form step, written to the public contracts of
:class:`msvi.lie.triangle_step.ClosedFormTriangleStepper` and
:class:`msvi.lie.rectangle_step.ClosedFormRectangleStepper`: here the generic step itself,
called through ``closed_form=True``. The march (chunks, failures, progress, resume) is the
driver's, so the levels, rates and tests are those of the generic march."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from msvi.lagrangian import replaced
from msvi.lie import lie_time_stepping
from msvi.lie.rectangle_step import generic_step as rectangle_generic_step
from msvi.lie.triangle_step import generic_step as triangle_generic_step
from msvi.models.beam.scenarios import SCENARIOS, SPECS, build


@dataclasses.dataclass(frozen=True)
class UserTriangleStep:
    """A closed-form triangle step: ``step(plan, state, j, left_vals, right_vals) -> Step``."""

    def __call__(self, plan, state, j, left_vals, right_vals):
        return triangle_generic_step(plan, state, j, left_vals, right_vals)


@dataclasses.dataclass(frozen=True)
class UserRectangleStep:
    """A closed-form rectangle step, the same contract with the rectangle's plan and state
    (nothing carried: the generic solve factors its Jacobian at every step)."""

    def __call__(self, plan, state, j, left_vals, right_vals):
        return rectangle_generic_step(plan, state, j, left_vals, right_vals)


def _same(user, generic):
    np.testing.assert_allclose(user.phi, generic.phi, rtol=0, atol=1e-13)
    np.testing.assert_allclose(user.info["xi"], generic.info["xi"], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(user.iterations, generic.iterations)


def test_a_user_triangle_step_runs_in_the_march():
    sc = SCENARIOS["cantilever"]   # clamped at a = 0, natural at a = A (its last node corrected)
    grid = dataclasses.replace(sc.grid, N=40, A=6, ds=0.12)
    g0, g1 = sc.data(grid)
    lag = replaced(sc.beam.lagrangian, closed_form_step=UserTriangleStep())
    generic = lie_time_stepping(sc.beam.lagrangian, grid, g0, g1, left=g0[0], chunk=16)
    states = []
    user = lie_time_stepping(lag, grid, g0, g1, left=g0[0], chunk=16, closed_form=True,
                             on_chunk=states.append)
    _same(user, generic)
    assert [s.level for s in states] == [17, 33, 40]
    resumed = lie_time_stepping(lag, grid, g0, g1, left=g0[0], chunk=16, closed_form=True,
                                resume=states[0])
    np.testing.assert_array_equal(resumed.phi, user.phi)


@pytest.mark.parametrize("sides", ["free", "clamped"])
def test_a_user_rectangle_step_runs_in_the_march(sides):
    spec = copy.deepcopy(SPECS["cantilever" if sides == "clamped" else "free-beam"])
    spec["quadrature"] = "trapezoidal"
    spec["grid"] = {"N": 30, "A": 6, "dt": 1e-4, "ds": 0.08}
    sc = build(spec)
    g0, g1 = sc.data(sc.grid)
    left = g0[0] if sides == "clamped" else "natural"
    lag = replaced(sc.beam.lagrangian, closed_form_step=UserRectangleStep())
    generic = lie_time_stepping(sc.beam.lagrangian, sc.grid, g0, g1, left=left, chunk=16)
    user = lie_time_stepping(lag, sc.grid, g0, g1, left=left, chunk=16, closed_form=True)
    _same(user, generic)
