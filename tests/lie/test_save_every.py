"""The Lie time march keeping every s-th level only (``save_every``), on triangles and on
rectangles: the kept levels, their velocities and every step's residual are those of the full
history, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from msvi import NewtonError
from msvi.lie import lie_time_stepping
from msvi.models.beam import Beam
from msvi.models.beam.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def problem():
    sc = SCENARIOS["cantilever"]   # clamped at a = 0, natural at a = A (its last node corrected)
    grid = dataclasses.replace(sc.grid, N=90, A=6, ds=0.12)
    g0, g1 = sc.data(grid)
    return sc.beam.lagrangian, grid, g0, g1


_FULL = {}


def full_history(problem, chunk, closed_form):
    lag, grid, g0, g1 = problem
    key = chunk, closed_form
    if key not in _FULL:
        _FULL[key] = lie_time_stepping(lag, grid, g0, g1, left=g0[0], chunk=chunk,
                                       closed_form=closed_form)
    return _FULL[key]


@pytest.mark.parametrize("closed_form, save_every, chunk",
                         [(False, 7, 16), (True, 7, 16), (True, 30, 89), (True, 500, 16)])
def test_kept_levels_are_those_of_the_full_history(problem, closed_form, save_every, chunk):
    # chunk 89 = N - 1: the last chunk ends with step N - 1; chunk 16: it runs past N (and
    # 500 > N keeps the first and last levels only); the generic and the closed-form step
    lag, grid, g0, g1 = problem
    full = full_history(problem, chunk, closed_form)
    kept = lie_time_stepping(lag, grid, g0, g1, left=g0[0], chunk=chunk,
                             closed_form=closed_form, save_every=save_every)
    levels = kept.info["levels"]
    expected = sorted(set(range(0, grid.N + 1, save_every)) | {grid.N})
    assert levels.tolist() == expected
    assert kept.phi.shape == (len(expected), grid.A + 1, 4, 4)
    np.testing.assert_array_equal(kept.phi, full.phi[levels])
    np.testing.assert_array_equal(kept.info["xi"], full.info["xi"][levels[:-1]])
    np.testing.assert_array_equal(kept.residual, full.residual)
    np.testing.assert_array_equal(kept.iterations, full.iterations)
    assert kept.info["save_every"] == save_every


@pytest.mark.parametrize("quadrature, closed_form", [("trapezoidal", True),
                                                     ("midpoint", False)])
def test_rectangle_marches_keep_the_levels_of_the_full_history(problem, quadrature,
                                                               closed_form):
    """The rectangle cells (the trapezoidal closed-form step, the midpoint banded solve), the
    last chunk running past N: the kept levels, the velocities of all A+1 time edges at the
    kept j < N, and every step's residual and iterations, bit for bit."""
    _, grid, g0, g1 = problem
    beam = SCENARIOS["cantilever"].beam
    lag = Beam(beam.material, beam.section, gravity=beam.gravity,
               quadrature=quadrature).lagrangian
    grid = dataclasses.replace(grid, N=40)
    run = dict(left=g0[0], chunk=16, closed_form=closed_form)
    full = lie_time_stepping(lag, grid, g0, g1, **run)
    kept = lie_time_stepping(lag, grid, g0, g1, save_every=7, **run)
    levels = kept.info["levels"]
    assert levels.tolist() == [0, 7, 14, 21, 28, 35, 40]
    np.testing.assert_array_equal(kept.phi, full.phi[levels])
    assert kept.info["xi"].shape == (6, grid.A + 1, 6)
    np.testing.assert_array_equal(kept.info["xi"], full.info["xi"][levels[:-1]])
    np.testing.assert_array_equal(kept.residual, full.residual)
    np.testing.assert_array_equal(kept.iterations, full.iterations)
    assert kept.info["save_every"] == 7
    assert np.abs(full.phi[-1] - full.phi[0]).max() > 1e-6        # the beam moved


def test_a_failed_step_keeps_the_levels_kept_before_it(problem):
    lag, grid, g0, g1 = problem
    left = np.repeat(g0[0][None], grid.N + 1, axis=0)
    left[40:, :3, 3] += np.array([0.0, 0.0, 2.0])        # the clamp jumps 2 m at step 40
    run = dict(left=left, chunk=16, closed_form=True)
    with pytest.raises(NewtonError) as full:
        lie_time_stepping(lag, grid, g0, g1, **run)
    j = full.value.node[0]
    assert j > 40                                         # (66 here: in the fifth chunk)
    kept_levels = np.arange(0, j, 7)
    with pytest.raises(NewtonError, match=rf"levels 0, 7, \.\.\., {kept_levels[-1]} "
                                          rf"\(save_every = 7\)") as kept:
        lie_time_stepping(lag, grid, g0, g1, save_every=7, **run)
    assert kept.value.node == full.value.node
    assert kept.value.residual == full.value.residual
    np.testing.assert_array_equal(kept.value.phi, full.value.phi[kept_levels])


def test_save_every_refuses_bad_values_and_what_needs_every_level(problem):
    lag, grid, g0, g1 = problem
    for bad in (0, -3, 2.5, True, "7"):
        with pytest.raises(ValueError, match=f"save_every must be a positive integer, got "
                                             f"{bad!r}"):
            lie_time_stepping(lag, grid, g0, g1, left=g0[0], save_every=bad)
    with pytest.raises(ValueError, match="on_chunk and resume need every level"):
        lie_time_stepping(lag, grid, g0, g1, left=g0[0], save_every=5, on_chunk=print)
    beam = SCENARIOS["cantilever"].beam
    box = Beam(beam.material, beam.section, quadrature="midpoint").lagrangian
    with pytest.raises(ValueError, match="on_chunk and resume need every level"):
        lie_time_stepping(box, grid, g0, g1, left=g0[0], save_every=5, on_chunk=print)
