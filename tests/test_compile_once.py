"""Parameters are data: a new step size, material or model parameter reuses the compiled
march (no jaxpr is traced again), and the march with the new values solves the new equations.

A compiled program is keyed on what changes its shapes or code only (``N``, ``A``, the cell,
the retraction, the sides, the density's function); ``dt``, ``ds``, a density's ``params`` and
the beam's constants are traced values (docs/design.md, "Static and traced").
"""

import contextlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import msvi
from msvi import DiscreteLagrangian, Grid, space_stepping, time_stepping
from msvi.lie import lie_space_stepping, lie_time_stepping, stationarity
from msvi.lie.equations import stationarity_scale
from msvi.lie.rectangle import rectangle_stationarity, rectangle_stationarity_scale
from msvi.models.beam import Beam, CrossSection, Material, from_strain
from msvi.quadrature import discretize
from scalar_fields import field_lagrangian

_TRACE = "/jax/core/compile/jaxpr_trace_duration"


@contextlib.contextmanager
def traces():
    """Count the jaxprs traced inside the block (each jit cache miss traces one)."""
    count = []

    def listener(event, duration, **kwargs):
        if event == _TRACE:
            count.append(event)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        yield count
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)


def sine_gordon(y0, y1, y2, dt, ds, p):
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * p["c"] ** 2 * vs**2 - p["m"] * (1 - jnp.cos(y0)))


def scalar_problem(direction, dt, ds, c, m):
    """The density with its parameters, the grid and the two first levels (or slices)."""
    lag = DiscreteLagrangian(sine_gordon, params={"c": c, "m": m})
    grid = Grid(N=24, A=16, dt=dt, ds=ds)
    s = grid.positions if direction == "time" else grid.times
    y0 = 0.3 * np.sin(np.pi * s / s[-1])
    return lag, grid, y0, 1.001 * y0


def scalar_march(direction, lag, grid, y0, y1):
    return (time_stepping if direction == "time" else space_stepping)(lag, grid, y0, y1)


@pytest.mark.parametrize("direction", ["time", "space"])
def test_scalar_march_compiles_once_for_all_steps_and_parameters(direction):
    scalar_march(direction, *scalar_problem(direction, 0.02, 0.05, 1.0, 1.0))
    lag, grid, y0, y1 = scalar_problem(direction, 0.017, 0.043, 0.8, 1.7)  # (checks trace)
    with traces() as count:
        sol = scalar_march(direction, lag, grid, y0, y1)
    assert count == []
    # the new values are the ones solved for: the DCEL (3.4) of the new density holds
    r = msvi.equations.dcel_residual(lag, grid, sol.phi)
    s = msvi.equations.stationarity_scale(lag, grid, sol.phi)[1:-1, 1:-1]
    assert float(jnp.max(jnp.abs(r))) <= 1e-13 * float(jnp.max(s))
    # ... and they differ from those of the first run's density
    other = DiscreteLagrangian(sine_gordon, params={"c": 1.0, "m": 1.0})
    assert float(jnp.max(jnp.abs(msvi.equations.dcel_residual(other, grid, sol.phi)))) > 1e-6


RECTANGLE_CASES = [("klein-gordon", "trapezoidal"), ("klein-gordon", "midpoint"),
                   ("sine-gordon", "midpoint")]


@pytest.mark.parametrize(("potential", "quadrature"), RECTANGLE_CASES)
def test_scalar_rectangle_march_compiles_once_for_all_steps_and_parameters(potential,
                                                                           quadrature):
    """The level step's constant blocks and their factors (Klein–Gordon) are computed in the
    compiled program from the traced steps and parameters: a new ``dt``, ``ds``, ``c`` or
    ``m`` traces nothing, and the march solves the new DCEL."""
    density = discretize(field_lagrangian(potential), (), quadrature, params={"c": 1.0, "m": 1.0})

    def problem(dt, ds, c, m):
        grid = Grid(N=24, A=16, dt=dt, ds=ds)
        y0 = 0.3 * np.sin(np.pi * grid.positions / grid.positions[-1])
        return density.with_params({"c": c, "m": m}), grid, y0, 1.001 * y0

    time_stepping(*problem(0.02, 0.05, 1.0, 1.0), right=0.0)
    lag, grid, y0, y1 = problem(0.017, 0.043, 0.8, 1.7)
    with traces() as count:
        sol = time_stepping(lag, grid, y0, y1, right=0.0)
    assert count == []
    r = msvi.equations.dcel_residual(lag, grid, sol.phi)
    s = msvi.equations.stationarity_scale(lag, grid, sol.phi)[1:-1, 1:-1]
    assert float(jnp.max(jnp.abs(r))) <= 1e-13 * float(jnp.max(s))
    assert float(jnp.max(jnp.abs(msvi.equations.dcel_residual(density, grid, sol.phi)))) > 1e-6


def beam_problem(material, side, dt, ds, quadrature, direction):
    """The beam (its density built: the constructor's checks trace), grid and first levels."""
    beam = Beam(material, CrossSection.square(side, material), gravity=(0.0, 0.0, -9.81),
                quadrature=quadrature)
    beam.lagrangian
    grid = Grid(N=8, A=6, dt=dt, ds=ds)
    eta = np.zeros((grid.A, 6))
    eta[:, 1], eta[:, 5] = 0.2, 1.0
    g0 = from_strain(grid, eta)
    if direction == "space":
        g0 = np.stack([g0[0]] * (grid.N + 1))
    return beam, grid, g0


def beam_march(beam, grid, g0, closed_form, direction):
    if direction == "space":
        return lie_space_stepping(beam.lagrangian, grid, g0, g0)
    return lie_time_stepping(beam.lagrangian, grid, g0, g0, left=g0[0], closed_form=closed_form)


CASES = [("triangle", False, "time"), ("triangle", True, "time"), ("triangle", False, "space"),
         ("trapezoidal", True, "time"), ("midpoint", False, "time")]


@pytest.mark.parametrize(("quadrature", "closed_form", "direction"), CASES)
def test_beam_march_compiles_once_for_all_materials_and_steps(quadrature, closed_form,
                                                             direction):
    rubber = Material(E=1e6, nu=0.45, rho=1100.0, name="rubber")
    stiffer = Material(E=3e6, G=1.2e6, rho=1300.0, name="stiffer")
    dt = 2e-4 if direction == "time" else 1e-3
    beam_march(*beam_problem(rubber, 0.01, dt, 0.1, quadrature, direction), closed_form,
               direction)
    beam, grid, g0 = beam_problem(stiffer, 0.012, 0.9 * dt, 0.09, quadrature, direction)
    with traces() as count:
        sol = beam_march(beam, grid, g0, closed_form, direction)
    assert count == []
    lag = beam.lagrangian
    if quadrature == "triangle":
        rates = {"xi": sol.info["xi"]} if direction == "time" else {"eta": sol.info["eta"]}
        r = stationarity(lag, grid, sol.phi, **rates)[1:-1, 1:-1]
        s = stationarity_scale(lag, grid, sol.phi, **rates)[1:-1, 1:-1]
    else:
        r = rectangle_stationarity(lag, grid, sol.phi, xi=sol.info["xi"])[1:-1, 1:-1]
        s = rectangle_stationarity_scale(lag, grid, sol.phi, xi=sol.info["xi"])[1:-1, 1:-1]
    assert float(jnp.max(jnp.abs(r))) <= 1e-11 * float(jnp.max(s))
