import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from msvi import DiscreteLagrangian, Grid, NewtonError, space_stepping, time_stepping
from msvi.equations import dcel_residual, stationarity_scale, zero_momentum_residual
from msvi.models import kink, sine_gordon


@pytest.fixture(scope="module")
def truth():
    """A sine-Gordon solution by time stepping at c Δt = Δs, with prescribed ends."""
    g = Grid(N=48, A=40, dt=0.1, ds=0.1, s0=-2.0)
    exact = kink(velocity=0.3)
    sol = time_stepping(sine_gordon(), g, exact(0.0, g.positions), exact(g.dt, g.positions),
                        left=lambda t: exact(t, -2.0), right=lambda t: exact(t, 2.0))
    return g, sol.phi


def test_space_stepping_reproduces_time_stepping_inside_its_domain_of_dependence(truth):
    """From φ_0, φ_1 alone (natural conditions at j = 0, N, which the truth does not satisfy),
    the nodes j in [a, N - a] depend only on the data and are reproduced."""
    g, phi = truth
    sol = space_stepping(sine_gordon(), g, phi[:, 0], phi[:, 1])
    j, a = np.meshgrid(np.arange(g.N + 1), np.arange(g.A + 1), indexing="ij")
    cone = (j >= a) & (j <= g.N - a)
    assert cone.sum() > 500
    assert np.abs(sol.phi - phi)[cone].max() <= 1e-10 * np.abs(phi).max()
    assert np.abs(sol.phi - phi).max() > 1e-3  # outside the cone the natural conditions differ
    # and the natural conditions (3.6) hold to round-off
    scale = np.abs(np.asarray(stationarity_scale(sine_gordon(), g, sol.phi))).max()
    bottom, top = (np.abs(np.asarray(x)).max() for x in
                   zero_momentum_residual(sine_gordon(), g, sol.phi))
    assert max(bottom, top) <= 1e-12 * scale


def test_space_stepping_with_prescribed_times_reproduces_everything(truth):
    g, phi = truth
    sol = space_stepping(sine_gordon(), g, phi[:, 0], phi[:, 1], initial=phi[0], final=phi[-1])
    assert np.abs(sol.phi - phi).max() <= 1e-10 * np.abs(phi).max()


def coupled(y0, y1, y2, dt, ds):
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 + 0.2 * vt * vs - 0.5 * (1 - jnp.cos(y0)))


def test_space_stepping_of_a_non_split_density_solves_the_dcel():
    g = Grid(N=20, A=12, dt=0.1, ds=0.08)
    lag = DiscreteLagrangian(coupled)
    t = g.times
    sol = space_stepping(lag, g, 0.2 * np.sin(t), 0.2 * np.sin(t) + 0.01 * np.cos(t),
                         initial="natural", final=0.0)
    scale = np.abs(np.asarray(stationarity_scale(lag, g, sol.phi))).max()
    assert np.abs(np.asarray(dcel_residual(lag, g, sol.phi))).max() <= 1e-12 * scale
    assert np.abs(np.asarray(zero_momentum_residual(lag, g, sol.phi)[0])).max() <= 1e-12 * scale
    np.testing.assert_array_equal(sol.phi[-1, 2:], 0.0)


def test_space_stepping_failure_names_node_in_the_original_frame():
    """Space stepping of the wave equation with c Δt < Δs amplifies without bound; a
    bounded-momentum density then fails at a node (j, a) and keeps the slices before it."""
    def bounded(y0, y1, y2, dt, ds):
        vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
        return dt * ds * (0.5 * vt**2 + jnp.sqrt(1 + vs**2))

    g = Grid(N=8, A=40, dt=0.1, ds=0.1)
    lag = DiscreteLagrangian(bounded)
    with pytest.raises(NewtonError) as info:
        space_stepping(lag, g, np.zeros(9), 1e-3 * np.sin(np.arange(9.0)) ** 2, max_iter=15)
    j, a = info.value.node
    assert 0 <= j <= g.N and 3 <= a < g.A
    assert f"(j, a) = ({j}, {a})" in str(info.value)
    kept = info.value.phi
    assert kept.shape == (g.N + 1, a + 1)
    short = space_stepping(lag, dataclasses.replace(g, A=a), np.zeros(9),
                           1e-3 * np.sin(np.arange(9.0)) ** 2, max_iter=15)
    # the last kept slice is the one the failed step started from: its entry j = N is not
    # yet corrected by the natural condition of that step
    np.testing.assert_array_equal(kept[:, :-1], short.phi[:, :-1])
    np.testing.assert_array_equal(kept[:-1, -1], short.phi[:-1, -1])
