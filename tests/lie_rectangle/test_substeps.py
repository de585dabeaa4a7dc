"""The fallback of the implicit rectangle marches: a step whose level solve fails is retaken
in 2, 4, ... parts of its step (``max_halvings``), reported, and the march goes on from it.

The bookkeeping and the structure are checked on a stepper whose step is *reported* failed
at chosen steps (its parts, which the fallback takes at ``j = 0`` of a grid of their own,
pass), so that the split steps are known in advance; the fallback itself is checked on a
genuine failure: a clamp turned by 2.3 rad within one step."""

from __future__ import annotations

import copy
import dataclasses
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid, NewtonError
from msvi.errors import SubstepWarning
from msvi.grid import RECTANGLE
from msvi.lie import lie_time_stepping
from msvi.lie.rectangle import rectangle_momentum_maps
from msvi.lie.rectangle_step import RectanglePlan, RectangleStepper, refined_part
from msvi.models.beam import advance
from msvi.models.beam.scenarios import SCENARIOS, SPECS, build
from msvi.solvers import driver
from msvi.structure.evolution import time_momenta

SPLIT = (3, 9, 10, 17)       # the steps reported failed at the full step


@dataclasses.dataclass(frozen=True)
class FailingAt(RectangleStepper):
    """The generic rectangle step, reported failed at the steps ``at``; its parts, which the
    fallback takes at ``j = 0``, pass."""

    at: tuple = SPLIT

    def step(self, plan, state, j, sides, carry=None, first=True):
        s = super().step(plan, state, j, sides, carry, first)
        return s._replace(converged=s.converged & ~jnp.isin(j, jnp.array(self.at)))


def free_beam_scenario(N=24, A=8, **march):
    """The rubber free beam (no gravity: ``J_L`` is conserved) released bent and twisted, on
    time-midpoint cells."""
    spec = copy.deepcopy(SPECS["free-beam"])
    spec["quadrature"] = "time-midpoint"
    spec["initial"]["strain"] = [0.3, 0.0, 0.1, 0.0, 0.0, 1.0]
    spec["march"] = {**spec.get("march", {}), **march}
    scenario = build(spec)
    return dataclasses.replace(scenario, grid=Grid(N=N, A=A, dt=2e-4, ds=0.8 / A))


def free_beam(N=24, A=8):
    """The march data of :func:`free_beam_scenario`: ``(lag, grid, plan, g0, g1, sides)``."""
    scenario = free_beam_scenario(N, A)
    grid = scenario.grid
    g0, g1 = scenario.data(grid)
    lag = scenario.beam.lagrangian
    plan = RectanglePlan(lag, grid, True, True, 1e-12, 25)
    eye = jnp.broadcast_to(jnp.eye(4), (N + 1, 4, 4))
    return lag, grid, plan, jnp.asarray(g0), jnp.asarray(g1), (eye, eye)


@pytest.fixture(scope="module")
def problem():
    return free_beam()


@pytest.fixture(scope="module")
def split_march(problem):
    lag, grid, plan, g0, g1, sides = problem
    return driver.march(FailingAt(), plan, g0, g1, sides, chunk=8, max_halvings=2)


def test_failed_steps_are_retaken_in_two_parts_and_reported(problem, split_march):
    lag, grid, plan, g0, g1, sides = problem
    out = split_march
    expected = np.ones(grid.N, dtype=int)
    expected[list(SPLIT)] = 2
    np.testing.assert_array_equal(out.substeps, expected)
    assert out.residual.max() <= plan.rtol
    # every stored rate is that of its whole step: g^{j+1} = g^j τ(Δt ξ^j) to round-off
    g, xi = out.field, out.rates
    again = np.asarray(advance(g[:-1].reshape(-1, 4, 4), xi.reshape(-1, 6), grid.dt))
    assert np.abs(again.reshape(g[1:].shape) - g[1:]).max() <= 1e-13
    # a split step moves the beam as the steps around it do (not a restart or a jump)
    step = np.abs(np.diff(g[:, :, :3, 3], axis=0)).max(axis=(1, 2))
    assert step[list(SPLIT)].max() <= 2 * step.max(initial=0, where=expected == 1)


def test_momentum_map_is_conserved_through_split_steps(problem, split_march):
    """Each part solves the rows of its level with the partials of the part below: the rows
    telescope through a split step, and J_L^+ of every strip taken whole (at the step Δt) is
    the same to 1e-12 of its terms, before and after the split steps."""
    lag, grid, plan, g0, g1, sides = problem
    out = split_march
    J, scale = (np.asarray(x) for x in time_momenta(
        rectangle_momentum_maps(lag, grid, out.field, xi=out.rates), RECTANGLE)[1:])
    whole = out.substeps == 1
    assert whole.sum() == grid.N - len(SPLIT)
    drift = np.abs(J[whole] - J[whole][0]).max() / scale.max()
    assert drift <= 1e-12, drift
    # a split strip evaluated at the step Δt is not a strip the march took: its J_L^+ differs
    assert np.abs(J[~whole] - J[whole][0]).max() / scale.max() > 1e-9


def test_resume_and_save_every_through_split_steps(problem, split_march):
    """A march resumed from a checkpoint taken after a split step ends bit for bit where the
    uninterrupted one does, with the parts of the steps before the checkpoint; keeping every
    3rd level keeps those of the full history bit for bit (levels 3 and 9 are both kept
    and split)."""
    lag, grid, plan, g0, g1, sides = problem
    stepper = FailingAt()
    states = []
    full = driver.march(stepper, plan, g0, g1, sides, chunk=8, max_halvings=2,
                        on_chunk=states.append)
    np.testing.assert_array_equal(full.field, split_march.field)
    checkpoint = next(s for s in states if s.level > 11)
    np.testing.assert_array_equal(checkpoint.substeps, split_march.substeps[:checkpoint.level])
    again = type(checkpoint).from_arrays(checkpoint.arrays())
    resumed = driver.march(stepper, plan, g0, g1, sides, chunk=8, max_halvings=2,
                           resume=again)
    for name in ("field", "rates", "residual", "iterations", "substeps"):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(full, name))
    kept = driver.march(stepper, plan, g0, g1, sides, chunk=8, max_halvings=2, save_every=3)
    np.testing.assert_array_equal(kept.field, full.field[kept.levels])
    np.testing.assert_array_equal(kept.rates, full.rates[kept.levels[:-1]])
    np.testing.assert_array_equal(kept.substeps, full.substeps)


def test_the_outputs_report_the_split_steps(problem, split_march):
    """``solution.nc`` holds the parts of every step, and the run's summary counts them and
    leaves the split strips (evaluated at the full step) out of its drift figures."""
    from msvi.io.results import beam_dataset
    from msvi.runner import _beam_figures
    from msvi.solvers.solution import Solution

    lag, grid, plan, g0, g1, sides = problem
    out = split_march
    beam = free_beam_scenario().beam
    method = "lie time stepping (time-midpoint rectangles)"
    info = {"xi": out.rates, "substeps": out.substeps}
    sol = Solution(out.field, grid, method, out.residual, out.iterations, info=info)
    figures = _beam_figures(beam, sol)
    assert figures["steps_taken_in_parts"] == len(SPLIT)
    assert figures["most_parts_of_a_step"] == 2
    assert figures["momentum_map_drift"] <= 1e-12
    unmarked = Solution(out.field, grid, method, out.residual, out.iterations,
                        info={"xi": out.rates})
    assert _beam_figures(beam, unmarked)["momentum_map_drift"] > 1e-9
    np.testing.assert_array_equal(beam_dataset(beam, sol)["substeps"].values, out.substeps)
    assert "substeps" not in beam_dataset(beam, unmarked)


@pytest.fixture(scope="module")
def whip():
    """The small cantilever on time-midpoint cells whose clamp turns by 2.3 rad about the
    beam's axis between levels 29 and 30: the level solve of the whip that follows fails at
    the full step."""
    sc = SCENARIOS["cantilever"]
    grid = dataclasses.replace(sc.grid, N=60, A=6, ds=0.12)
    g0, g1 = sc.data(grid)
    lag = dataclasses.replace(sc.beam, quadrature="time-midpoint").lagrangian
    left = np.repeat(g0[0][None], grid.N + 1, axis=0)
    c, s = np.cos(2.3), np.sin(2.3)
    left[30:, :3, :3] = np.array([[1, 0, 0], [0, c, -s], [0, s, c]]) @ left[30:, :3, :3]
    return lag, grid, g0, g1, left


def test_a_genuine_failure_is_retaken_in_parts_with_a_warning(whip):
    lag, grid, g0, g1, left = whip
    with pytest.raises(NewtonError) as info:
        lie_time_stepping(lag, grid, g0, g1, left=left, chunk=16, max_halvings=0)
    j = info.value.node[0]
    assert j > 30 and "parts" not in str(info.value)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = lie_time_stepping(lag, grid, g0, g1, left=left, chunk=16)   # default: 3
    parts = sol.info["substeps"]
    assert parts.shape == (grid.N,) and parts[j] > 2 and parts.max() <= 8
    assert sol.residual.max() <= 1e-12 and np.isfinite(sol.phi).all()
    np.testing.assert_array_equal(sol.phi[:j + 1], info.value.phi)      # the same march
    np.testing.assert_array_equal(sol.phi[:, 0], left)                   # the clamp held
    message = [str(w.message) for w in caught if issubclass(w.category, SubstepWarning)]
    assert len(message) == 1 and f"steps {j} ({parts[j]} parts)" in message[0]
    # where step j needs more parts than the fallback may take, the march stops there and
    # says what it tried
    with pytest.raises(NewtonError, match=rf"node \(j, a\) = \({j}, \d+\) .*; taken again "
                                          rf"in 2 parts, it failed too; levels 0..{j} are "
                                          rf"kept") as once:
        lie_time_stepping(lag, grid, g0, g1, left=left, chunk=16, max_halvings=1)
    np.testing.assert_array_equal(once.value.phi, info.value.phi)


def test_the_parts_are_consistent_at_third_order(whip):
    """From one state, the step taken whole and in two parts differ by the local error of
    the midpoint rule, O(Δt^3): a ratio near 8 when Δt halves (measured 7.11 and 7.78). The
    beam starts bending from its shape at rest with a velocity (from rest the third
    derivative of the motion vanishes at the start, and with it the leading term of that
    error); above Δt = 1e-4 its stiff modes are not resolved and the ratio is not yet that
    of the order."""
    lag, grid, g0, g1, left = whip
    plan = RectanglePlan(lag, grid, False, True, 1e-12, 25)   # the plan of the march above
    sides = (jnp.asarray(left), jnp.broadcast_to(jnp.eye(4), left.shape))
    stepper = RectangleStepper()
    s = np.linspace(0.0, 1.0, grid.A + 1)[:, None]
    twist = s * np.array([0.0, 2.0, 0.0, 0.0, 0.0, 0.0])
    diffs = []
    for dt in (5e-5, 2.5e-5, 1.25e-5):
        sub = dataclasses.replace(plan, grid=dataclasses.replace(grid, dt=dt))
        state, _ = stepper.init(sub, jnp.asarray(g0), advance(g0, twist, dt))
        whole = refined_part(stepper, sub, state, 1, sides, 1.0, 0.0)
        parts = stepper.refined_step(sub, state, 1, sides, 2)
        assert bool(np.all(whole.converged)) and bool(np.all(parts.converged))
        diffs.append(float(np.abs(np.asarray(whole.state.g) - np.asarray(parts.state.g)).max()))
    ratios = np.array(diffs[:-1]) / np.array(diffs[1:])
    assert np.all((6.0 <= ratios) & (ratios <= 10.0)), (diffs, ratios)


def test_max_halvings_is_checked(whip):
    lag, grid, g0, g1, left = whip
    for bad in (-1, 11, 2.0, True, "3"):
        with pytest.raises(ValueError, match=f"max_halvings must be an integer in 0..10 .*"
                                             f"got {bad!r}"):
            lie_time_stepping(lag, grid, g0, g1, left=left, max_halvings=bad)
    # a config's march.max_halvings reaches the march of rectangle cells only
    assert free_beam_scenario(max_halvings=5).options["max_halvings"] == 5
    spec = copy.deepcopy(SPECS["free-beam"])
    spec["march"] = {"max_halvings": 2}
    with pytest.raises(ValueError, match="march.max_halvings: failed steps are retaken in "
                                         "parts by the time march on rectangle cells only; "
                                         "got direction 'time', quadrature 'triangle'"):
        build(spec)
    spec["march"] = {"max_halvings": 0}
    assert "max_halvings" not in build(spec).options
    tri = SCENARIOS["cantilever"]
    g0t, g1t = tri.data(tri.grid)
    with pytest.raises(ValueError, match="max_halvings=2: the triangle march does not"):
        lie_time_stepping(tri.beam.lagrangian, tri.grid, g0t, g1t, max_halvings=2)
