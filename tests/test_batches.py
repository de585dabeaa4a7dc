"""Ensembles in one program: ``jax.vmap`` of a flow over initial data and parameters equals the
separate marches (to 1e-13), and the flows equal the chunked marches of the same steps."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scalar_fields import field_lagrangian

import msvi
from msvi import DiscreteLagrangian, Grid
from msvi.lie import lie_time_stepping
from msvi.models.beam import Beam, CrossSection, Material, from_strain
from msvi.quadrature import discretize


def sine_gordon(y0, y1, y2, dt, ds, p):
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 - p * (1 - jnp.cos(y0)))


def test_vmap_over_initial_data_and_parameters_of_a_scalar_flow():
    lag = DiscreteLagrangian(sine_gordon, params=1.0, split=True)
    grid = Grid(N=40, A=24, dt=0.04, ds=0.1)
    s = grid.positions
    rng = np.random.default_rng(8)
    amplitudes = jnp.asarray(0.2 + 0.3 * rng.random(8))
    masses = jnp.asarray(0.5 + rng.random(8))

    def run(amplitude, mass):
        phi0 = amplitude * jnp.sin(np.pi * s / s[-1])
        out = msvi.time_flow(lag.with_params(mass), grid, phi0, 1.01 * phi0)
        return out.field, out.converged

    fields, ok = jax.jit(jax.vmap(run))(amplitudes, masses)
    assert bool(jnp.all(ok))
    for k in range(8):
        phi0 = float(amplitudes[k]) * np.sin(np.pi * s / s[-1])
        one = msvi.time_stepping(lag.with_params(float(masses[k])), grid, phi0, 1.01 * phi0)
        scale = np.abs(one.phi).max()
        assert np.abs(np.asarray(fields[k]) - one.phi).max() <= 1e-13 * scale


@pytest.mark.parametrize("potential", ["klein-gordon", "sine-gordon"])
def test_vmap_over_initial_data_steps_and_parameters_of_a_rectangle_flow(potential):
    """The midpoint rectangle: a batch of levels, time steps and masses in one program (the
    constant blocks of Klein–Gordon and their dense inverse computed per member of the
    batch; the Newton solve of sine-Gordon) equals the separate chunked marches."""
    lag = discretize(field_lagrangian(potential), (), "midpoint", params={"c": 1.0, "m": 1.0})
    rng = np.random.default_rng(10)
    amplitudes = jnp.asarray(0.2 + 0.3 * rng.random(8))
    steps = jnp.asarray(0.03 + 0.02 * rng.random(8))
    masses = jnp.asarray(0.5 + rng.random(8))
    s = Grid(N=40, A=24, dt=0.04, ds=0.1).positions

    def run(amplitude, dt, mass):
        phi0 = amplitude * jnp.sin(np.pi * s / s[-1])
        out = msvi.time_flow(lag.with_params({"c": 1.0, "m": mass}),
                             Grid(N=40, A=24, dt=dt, ds=0.1), phi0, 1.01 * phi0, right=0.0)
        return out.field, out.converged

    fields, ok = jax.jit(jax.vmap(run))(amplitudes, steps, masses)
    assert bool(jnp.all(ok))
    for k in range(8):
        phi0 = float(amplitudes[k]) * np.sin(np.pi * s / s[-1])
        one = msvi.time_stepping(lag.with_params({"c": 1.0, "m": float(masses[k])}),
                                 Grid(N=40, A=24, dt=float(steps[k]), ds=0.1), phi0,
                                 1.01 * phi0, right=0.0)
        scale = np.abs(one.phi).max()
        assert np.abs(np.asarray(fields[k]) - one.phi).max() <= 1e-13 * scale


def test_vmap_over_initial_data_of_a_beam_flow():
    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()), gravity=(0.0, 0.0, -9.81))
    grid = Grid(N=20, A=8, dt=1e-4, ds=0.1)
    rng = np.random.default_rng(9)
    curvatures = 0.1 + 0.4 * rng.random(8)

    def start(kappa):
        eta = np.zeros((grid.A, 6))
        eta[:, 0], eta[:, 5] = kappa, 1.0
        return from_strain(grid, eta)

    starts = jnp.asarray(np.stack([start(k) for k in curvatures]))

    def run(g0):
        out = msvi.time_flow(beam.lagrangian, grid, g0, g0, left=g0[0], closed_form=True)
        return out.field, out.converged

    fields, ok = jax.jit(jax.vmap(run))(starts)
    assert bool(jnp.all(ok))
    for k in range(8):
        one = lie_time_stepping(beam.lagrangian, grid, starts[k], starts[k], left=starts[k][0],
                                closed_form=True)
        assert np.abs(np.asarray(fields[k]) - one.phi).max() <= 1e-13
