"""Identification (msvi.inverse): a cantilever's E and G from its tip trajectory.

The rubber cantilever of the shipped scenario (clamped at s = 0, horizontal, gravity), on 20
triangle elements with the closed-form step, released with a twist rate that grows along the
beam: the tip falls (E) and twists (G). Measured: the positions of the tip and of a marker
5 cm from the axis on a rigid arm at the tip (so that the twist is seen as a displacement),
every 10th step over 0.1 s.
"""

import numpy as np
import pytest

import jax.numpy as jnp

from msvi import Grid
from msvi.inverse import beam_parameters, least_squares
from msvi.lie import Cayley, se3
from msvi.models.beam import Beam, CrossSection, Material, from_strain
from msvi.models.beam.scenarios import HORIZONTAL

TRUTH = {"E": 1e6, "G": 1e6 / 2.9}
ARM = 0.05


def observe(g):
    tip = g[::10, -1]
    marker = tip[:, :3, 3] + ARM * tip[:, :3, 0]
    return jnp.stack([tip[:, :3, 3], marker], axis=1)


@pytest.fixture(scope="module")
def experiment():
    rubber = Material(E=TRUTH["E"], G=TRUTH["G"], rho=1100.0)
    beam = Beam(rubber, CrossSection.square(0.01, rubber), gravity=(0.0, 0.0, -9.81))
    grid = Grid(N=1000, A=20, dt=1e-4, ds=0.04)
    g0 = np.einsum("ij,ajk->aik", HORIZONTAL, from_strain(grid, [0, 0, 0, 0, 0, 1.0]))
    xi = np.zeros((grid.A + 1, 6))
    xi[:, 2] = 20.0 * grid.positions / grid.L                    # twist rate [rad/s]
    g1 = np.asarray(se3.compose(g0, Cayley(se3).tau(grid.dt * xi)))
    model = beam_parameters(beam, grid, g0, g1, left=g0[0], names=("E", "G"), observe=observe,
                            closed_form=True)
    data = np.asarray(model(jnp.array([TRUTH["E"], TRUTH["G"]])))
    return model, data


def test_noiseless_tip_trajectory_gives_back_E_and_G(experiment):
    model, data = experiment
    fit = least_squares(model, data, {"E": 1.3 * TRUTH["E"], "G": 0.7 * TRUTH["G"]})
    assert fit.converged
    for name, value in zip(fit.names, fit.estimate, strict=True):
        assert abs(value / TRUTH[name] - 1.0) <= 1e-8, (name, value)


@pytest.mark.slow
def test_estimates_with_noise_lie_within_three_standard_errors(experiment):
    model, data = experiment
    deflection = np.abs(data[:, 0] - data[0, 0]).max()
    sigma = 0.01 * deflection
    inside = 0
    for seed in range(10):
        noisy = data + sigma * np.random.default_rng(seed).standard_normal(data.shape)
        fit = least_squares(model, noisy, {"E": 1.3 * TRUTH["E"], "G": 0.7 * TRUTH["G"]})
        assert fit.converged
        # the residual's standard deviation estimates the noise
        assert 0.8 * sigma <= fit.noise <= 1.2 * sigma
        errors = np.abs(fit.estimate - np.array([TRUTH["E"], TRUTH["G"]]))
        inside += bool(np.all(errors <= 3 * fit.standard_error))
    assert inside >= 9
