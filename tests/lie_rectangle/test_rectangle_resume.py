"""Resuming the rectangle march (trapezoidal and midpoint cells) from the state its
``on_chunk`` received, or from that state saved and read back, repeats the uninterrupted
march bit for bit; a state of another problem is refused with an error naming it."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid
from msvi.io.checkpoint import read_checkpoint, write_checkpoint
from msvi.lie import Cayley, MarchState, so3
from msvi.lie.marching import lie_time_stepping
from msvi.lie.rectangle import QUADRATURES, LieRectangleLagrangian
from msvi.lie.rectangle_marching import (
    RectangleMarchState,
    rectangle_space_stepping,
    rectangle_time_stepping,
)

I3 = jnp.array([1.0, 2.0, 3.0])
K3 = jnp.array([1.0, 1.5, 2.0])
GRID = Grid(N=23, A=6, dt=0.05, ds=0.1)
CHUNK = 5


def rotor(R, xi, eta):
    """The rotor chain ``½<Iξ,ξ> - ½<Kη,η>`` on SO(3)."""
    return 0.5 * jnp.sum(I3 * xi**2) - 0.5 * jnp.sum(K3 * eta**2)


LAGS = {q: LieRectangleLagrangian(rotor, Cayley(so3), q, invariant=True) for q in QUADRATURES}
#: the cells with a time march (the space-midpoint cell is refused: see the test below)
MARCHED = tuple(q for q in QUADRATURES if q != "space-midpoint")


def start(grid):
    s = grid.positions
    R0 = so3.exp(jnp.asarray(np.stack([0.3 * s, 0 * s, 0.1 * s], -1)))
    w = np.stack([0.5 * np.sin(s), 0.3 * np.cos(2 * s), 0.2 + 0 * s], -1)
    return np.array(R0), np.array(jnp.matmul(R0, so3.exp(jnp.asarray(grid.dt * w))))


def clamp(t):
    """A prescribed, turning end a = 0 (so both side kinds are resumed: clamp and natural)."""
    return np.asarray(so3.exp(jnp.asarray([0.0, 0.0, 0.4 * t])))


def march(quadrature, **options):
    g0, g1 = start(GRID)
    g0[0], g1[0] = clamp(0.0), clamp(GRID.dt)
    return rectangle_time_stepping(LAGS[quadrature], GRID, g0, g1, left=clamp, chunk=CHUNK,
                                   **options), (g0, g1)


@pytest.fixture(scope="module", params=MARCHED)
def full(request):
    states = []
    sol, data = march(request.param, on_chunk=states.append)
    return request.param, sol, states, data


def same(a, b):
    np.testing.assert_array_equal(a.phi, b.phi)
    np.testing.assert_array_equal(a.info["xi"], b.info["xi"])
    np.testing.assert_array_equal(a.residual, b.residual)
    np.testing.assert_array_equal(a.iterations, b.iterations)


def test_states_report_every_chunk(full):
    quadrature, sol, states, _ = full
    assert [s.level for s in states] == [6, 11, 16, 21, 23]
    for s in states:
        assert isinstance(s, RectangleMarchState) and isinstance(s, MarchState)
        assert s.quadrature == quadrature and s.direction == "time"
        assert s.xi.shape == (s.level, GRID.A + 1, 3)
        np.testing.assert_array_equal(s.g, sol.phi[: s.level + 1])
        np.testing.assert_array_equal(s.carried[0], sol.phi[s.level])   # g^level
        np.testing.assert_array_equal(s.carried[1], sol.info["xi"][s.level - 1])
    assert sol.residual.max() <= 1e-12


def test_resume_from_every_chunk_is_exact(full):
    quadrature, sol, states, _ = full
    for state in states[:-1]:
        copy = RectangleMarchState.from_arrays({k: np.array(v)
                                                for k, v in state.arrays().items()})
        resumed, _ = march(quadrature, resume=copy)
        same(resumed, sol)


def test_resume_through_lie_time_stepping_and_a_checkpoint_file(full, tmp_path):
    quadrature, sol, states, (g0, g1) = full
    path = write_checkpoint(tmp_path / "checkpoint.npz", states[1], "x = 1\n", "0")
    state, text = read_checkpoint(path)
    assert isinstance(state, RectangleMarchState) and text == "x = 1\n"
    assert state.quadrature == quadrature and state.level == 11
    resumed = lie_time_stepping(LAGS[quadrature], GRID, g0, g1, left=clamp, chunk=CHUNK,
                                resume=state)
    same(resumed, sol)


def test_resume_refuses_a_state_of_another_problem(full):
    quadrature, _, states, _ = full
    state = states[0]
    other = "midpoint" if quadrature == "trapezoidal" else "trapezoidal"
    with pytest.raises(ValueError, match=f"state is of a '{other}' rectangle march, this march "
                                         f"uses quadrature '{quadrature}'"):
        march(quadrature, resume=dataclasses.replace(state, quadrature=other))
    with pytest.raises(ValueError, match="state is of a space march, this is a time march"):
        march(quadrature, resume=dataclasses.replace(state, direction="space"))
    triangle = MarchState(state.level, state.g, state.xi[:, :-1], state.residual,
                          state.iterations, state.carried[:3])
    with pytest.raises(ValueError, match="got the state of a triangle march"):
        march(quadrature, resume=triangle)
    with pytest.raises(ValueError, match="got a value of type dict"):
        march(quadrature, resume={"level": 6})
    moved = state.g.copy()
    moved[1, 2] = so3.exp(jnp.asarray([1e-3, 0.0, 0.0])) @ moved[1, 2]
    with pytest.raises(ValueError, match="first two levels differ"):
        march(quadrature, resume=dataclasses.replace(state, g=moved))
    with pytest.raises(ValueError, match="level 6, outside 1..N-1 = 1..4"):
        g0, g1 = start(dataclasses.replace(GRID, N=5))
        rectangle_time_stepping(LAGS[quadrature], dataclasses.replace(GRID, N=5), g0, g1,
                                resume=state)
    bad = list(state.carried)
    bad[2] = np.where(np.arange(3) == 1, np.nan, bad[2])
    with pytest.raises(ValueError, match=r"known has a non-finite value at index \(0, 1\)"):
        march(quadrature, resume=dataclasses.replace(state, carried=tuple(bad)))
    with pytest.raises(ValueError, match="array 'known_scale' is missing"):
        RectangleMarchState.from_arrays({k: v for k, v in state.arrays().items()
                                         if k != "known_scale"})
    with pytest.raises(ValueError, match="array 'cell' is missing"):
        RectangleMarchState.from_arrays(triangle.arrays())


@pytest.mark.parametrize("quadrature", [
    "trapezoidal", pytest.param("midpoint", marks=pytest.mark.slow)])
def test_space_march_resumes_exactly(quadrature):
    """Space stepping (the transposed march, zero momentum at j = 0, N) resumes from the state
    of a slice as well."""
    lag = LAGS[quadrature]
    grid = Grid(N=6, A=13, dt=0.1, ds=0.04)
    t = grid.times
    G0 = so3.exp(jnp.asarray(np.stack([0.3 * t, 0 * t, 0.1 * t], -1)))
    G1 = jnp.matmul(G0, so3.exp(jnp.asarray(
        grid.ds * np.stack([0.1 + 0 * t, 0.2 * np.sin(t), 0 * t], -1))))
    states = []
    sol = rectangle_space_stepping(lag, grid, G0, G1, chunk=4, on_chunk=states.append)
    assert [s.level for s in states] == [5, 9, 13]
    assert all(s.direction == "space" and s.quadrature == quadrature for s in states)
    resumed = rectangle_space_stepping(lag, grid, G0, G1, chunk=4, resume=states[1])
    np.testing.assert_array_equal(resumed.phi, sol.phi)
    np.testing.assert_array_equal(resumed.info["eta"], sol.info["eta"])
    np.testing.assert_array_equal(resumed.residual, sol.residual)
    with pytest.raises(ValueError, match="state is of a space march, this is a time march"):
        rectangle_time_stepping(lag, grid.transposed(), G0, G1, chunk=4, resume=states[0])


def test_the_space_midpoint_cell_is_not_marched():
    """The space-midpoint cell sees the marched rates only through their averages over
    neighbouring nodes. Its time march (the space march of a time-midpoint field) is refused,
    in both directions, before its march is compiled: on this chain with its clamp the largest
    velocity grew from 0.40 to 3.2 and 54.8 rad/s in the first two steps, and with natural
    sides the level solve failed at step 2 (docs/rectangle_lie.md)."""
    g0, g1 = start(GRID)
    with pytest.raises(ValueError, match="the space-midpoint cell is not marched"):
        rectangle_time_stepping(LAGS["space-midpoint"], GRID, g0, g1)
    grid = Grid(N=6, A=13, dt=0.1, ds=0.04)
    G = np.array(so3.exp(jnp.zeros((grid.N + 1, 3))))
    with pytest.raises(ValueError, match="march time-midpoint cells in time, and trapezoidal "
                                         "or midpoint cells in space"):
        rectangle_space_stepping(LAGS["time-midpoint"], grid, G, G)
