"""The beam's closed-form time step on trapezoidal rectangles
(msvi.models.beam.trapezoidal_step): the same levels as the generic rectangle march, the rows
of the rectangle DCEL at round-off, the momentum maps conserved, both kinds of side."""

import copy

import numpy as np
import pytest

from msvi import Grid
from msvi.grid import RECTANGLE
from msvi.lie import lie_time_stepping
from msvi.lie.rectangle import (
    LieRectangleLagrangian,
    rectangle_momentum_maps,
    rectangle_stationarity,
    rectangle_stationarity_scale,
)
from msvi.models.beam import Beam, CrossSection, Material, advance, straight
from msvi.models.beam.scenarios import SPECS, build
from msvi.models.beam.midpoint_cells import CayleyTimeMidpointBeamCells
from msvi.models.beam.trapezoidal_step import CayleyTrapezoidalBeamStep
from msvi.structure.evolution import time_momenta


def rel(x, scale):
    return float(np.max(np.abs(x)) / np.max(np.abs(scale)))


def both(spec):
    sc = build(spec)
    return sc, sc.run(closed_form=True), sc.run(closed_form=False)


@pytest.fixture(scope="module")
def free_beam():
    """The free rubber beam released bent and twisted with a spin, on trapezoidal cells."""
    spec = copy.deepcopy(SPECS["free-beam"])
    spec["quadrature"] = "trapezoidal"
    spec["grid"] = {"N": 200, "A": 10, "dt": 1e-4, "ds": 0.08}
    spec["initial"]["strain"] = [0.3, 0.0, 0.1, 0.0, 0.0, 1.0]
    return both(spec)


def test_free_beam_levels_rows_and_momentum(free_beam):
    sc, fast, slow = free_beam
    assert np.max(np.abs(fast.phi - slow.phi)) <= 1e-12
    lag, grid, g, xi = sc.beam.lagrangian, sc.grid, fast.phi, fast.info["xi"]
    # every row of the rectangle DCEL (both free ends included) at round-off of its terms
    r = rectangle_stationarity(lag, grid, g, xi)
    assert rel(r[1:-1], rectangle_stationarity_scale(lag, grid, g, xi)) <= 1e-12
    J = rectangle_momentum_maps(lag, grid, g, xi=xi)
    Jm, Jp, scale = (np.asarray(x) for x in time_momenta(J, RECTANGLE))
    assert rel(Jp - Jp[0], scale) <= 1e-12 and rel(Jp - Jm, scale) <= 1e-12
    assert np.abs(Jp[0, :3]).max() >= 1e-3 * scale.max()   # a genuine angular momentum


def test_cantilever_under_gravity():
    spec = copy.deepcopy(SPECS["cantilever"])
    spec["quadrature"] = "trapezoidal"
    spec["grid"].update(N=200, A=20, ds=0.04)
    sc, fast, slow = both(spec)
    assert np.max(np.abs(fast.phi - slow.phi)) <= 1e-12
    np.testing.assert_array_equal(fast.phi[:, 0], slow.phi[:, 0])   # the clamp, exactly
    lag, grid, g, xi = sc.beam.lagrangian, sc.grid, fast.phi, fast.info["xi"]
    r = rectangle_stationarity(lag, grid, g, xi)[1:-1, 1:]   # the clamped node has no row
    assert rel(r, rectangle_stationarity_scale(lag, grid, g, xi)) <= 1e-12
    tip = g[-1, -1, :3, 3] - g[0, -1, :3, 3]
    assert tip[2] < -1e-3   # it falls


def test_both_ends_prescribed():
    """A beam clamped at s = 0 and held at s = L, released with a bending velocity."""
    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()), quadrature="trapezoidal",
                gravity=(0.0, -9.81, 0.0))
    grid = Grid(N=60, A=16, dt=1e-4, ds=0.05)
    g0 = straight(grid)
    shape = np.sin(np.pi * np.linspace(0, 1, grid.A + 1))[:, None]
    g1 = np.array(advance(g0, np.array([0.5, 0.0, 0.0, 0.0, 0.05, 0.0]) * shape, grid.dt))
    runs = [lie_time_stepping(beam.lagrangian, grid, g0, g1, left=g0[0], right=g0[-1],
                              closed_form=closed) for closed in (True, False)]
    fast, slow = runs
    assert np.max(np.abs(fast.phi - slow.phi)) <= 1e-12
    # the levels the march made hold the prescribed end exactly, as the generic march's do
    np.testing.assert_array_equal(fast.phi[2:, -1], np.broadcast_to(g0[-1], (grid.N - 1, 4, 4)))
    np.testing.assert_array_equal(fast.phi[:, -1], slow.phi[:, -1])
    assert np.abs(fast.phi[-1, grid.A // 2, :3, 3] - g0[grid.A // 2, :3, 3]).max() > 1e-5


def test_a_closed_form_step_must_be_of_its_kind_of_level():
    """A closed-form step (a node-by-node level) is refused for banded cells, closed-form
    banded cells for the trapezoidal rule, each naming what it got."""
    step = CayleyTrapezoidalBeamStep()
    midpoint = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()),
                    quadrature="midpoint")
    lag = midpoint.lagrangian
    with pytest.raises(ValueError, match="closed_form_step of 'midpoint' cells is the cells "
                                         "of the banded level solve"):
        LieRectangleLagrangian(lag.lagrangian, lag.retraction, "midpoint",
                               closed_form_step=step, params=lag.params)
    with pytest.raises(ValueError, match="closed_form_step of trapezoidal cells is a step of "
                                         "the march.*CayleyTimeMidpointBeamCells"):
        LieRectangleLagrangian(lag.lagrangian, lag.retraction, "trapezoidal",
                               closed_form_step=CayleyTimeMidpointBeamCells(),
                               params=lag.params)
