"""Resuming the Lie time march from a MarchState repeats the uninterrupted run bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from msvi.lie import MarchState, lie_time_stepping
from msvi.models.beam.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def problem():
    sc = SCENARIOS["cantilever"]   # clamped at a = 0, natural at a = A: both side kinds
    grid = dataclasses.replace(sc.grid, N=90, A=6, ds=0.12)
    g0, g1 = sc.data(grid)
    return sc.beam.lagrangian, grid, g0, g1, g0[0]


def test_resume_from_every_chunk_is_exact(problem):
    lag, grid, g0, g1, clamp = problem
    states = []
    full = lie_time_stepping(lag, grid, g0, g1, left=clamp, chunk=16, on_chunk=states.append)
    assert [s.level for s in states] == [17, 33, 49, 65, 81, 90]
    for state in states[:-1]:
        copy = MarchState.from_arrays({k: np.array(v) for k, v in state.arrays().items()})
        resumed = lie_time_stepping(lag, grid, g0, g1, left=clamp, chunk=16, resume=copy)
        np.testing.assert_array_equal(resumed.phi, full.phi)
        np.testing.assert_array_equal(resumed.info["xi"], full.info["xi"])
        np.testing.assert_array_equal(resumed.residual, full.residual)
        np.testing.assert_array_equal(resumed.iterations, full.iterations)


def test_resume_refuses_a_state_of_another_problem(problem):
    lag, grid, g0, g1, clamp = problem
    states = []
    lie_time_stepping(lag, grid, g0, g1, left=clamp, chunk=30, on_chunk=states.append)
    state = states[0]
    moved = state.g.copy()
    moved[1, 2, :3, 3] += 1e-3                      # another second level
    with pytest.raises(ValueError, match="first two levels differ"):
        lie_time_stepping(lag, grid, g0, g1, left=clamp, resume=dataclasses.replace(state, g=moved))
    shorter = dataclasses.replace(grid, N=20)
    with pytest.raises(ValueError, match="level 31, outside 1..N-1"):
        lie_time_stepping(lag, shorter, g0, g1, left=clamp, resume=state)
    with pytest.raises(ValueError, match="array 'g_prev' is missing"):
        MarchState.from_arrays({k: v for k, v in state.arrays().items() if k != "g_prev"})
