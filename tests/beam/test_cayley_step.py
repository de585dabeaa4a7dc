"""The beam's closed-form time step (msvi.models.beam.cayley_step): a clamp and gravity, its
configuration key, its validation (the free beam is in test_beam.py)."""

import copy

import numpy as np
import pytest

from msvi import Grid
from msvi.lie import Exponential, lie_time_stepping, se3
from msvi.models.beam import Beam, CrossSection, Material, straight
from msvi.models.beam.params import beam_params
from msvi.models.beam.scenarios import SPECS, build


def test_closed_form_step_with_a_clamp_and_gravity():
    spec = copy.deepcopy(SPECS["cantilever"])
    spec["grid"].update(N=400, A=20, ds=0.04)
    sc = build(spec)
    fast, slow = sc.run(closed_form=True), sc.run(closed_form=False)
    assert np.max(np.abs(fast.phi - slow.phi)) <= 1e-11
    np.testing.assert_array_equal(fast.phi[:, 0], slow.phi[:, 0])  # the clamped node
    tip = fast.phi[-1, -1, :3, 3] - fast.phi[0, -1, :3, 3]
    assert tip[2] < -1e-3  # it falls under gravity


def test_local_solve_key_of_the_beam_march():
    spec = copy.deepcopy(SPECS["cantilever"])
    spec["march"]["local_solve"] = "closed-form"
    assert build(spec).options["closed_form"] is True
    spec["quadrature"] = "trapezoidal"
    assert build(spec).options["closed_form"] is True
    spec["quadrature"] = "midpoint"
    with pytest.raises(ValueError, match="quadrature 'midpoint'"):
        build(spec)
    space = copy.deepcopy(SPECS["seed-beam"])
    space["march"]["local_solve"] = "closed-form"
    with pytest.raises(ValueError, match="direction 'space'"):
        build(space)
    spec["march"]["local_solve"] = "fast"
    with pytest.raises(ValueError, match="'fast'"):
        build(spec)


def test_beam_params_need_the_translational_inertia_rho_A():
    with pytest.raises(ValueError, match=r"rho A = 2\.0"):
        beam_params((1.0, 1.0, 2.0, 3.0, 3.0, 3.0), (1.0,) * 6, (0.0, 0.0, 0.0), 2.0)



@pytest.mark.parametrize("kwargs", [{"retraction": Exponential(se3)},
                                    {"retraction": Exponential(se3), "quadrature": "trapezoidal"},
                                    {"quadrature": "midpoint"}])
def test_closed_form_is_refused_for_a_density_without_one(kwargs):
    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()), **kwargs)
    grid = Grid(N=4, A=4, dt=1e-4, ds=0.2)
    g0 = straight(grid)
    with pytest.raises(ValueError, match="has no closed_form_step"):
        lie_time_stepping(beam.lagrangian, grid, g0, g0, closed_form=True)
