import numpy as np

from msvi import Grid
from msvi.equations import (dcel_residual, relative, stationarity, stationarity_scale,
                            zero_momentum_residual, zero_traction_residual)
from msvi.models import wave


def test_wave_dcel_is_the_five_point_leapfrog_stencil():
    """(3.4) for the wave density, divided by Δt Δs, is the classical leapfrog stencil."""
    c, g = 1.7, Grid(N=6, A=7, dt=0.13, ds=0.29)
    phi = np.random.default_rng(4).standard_normal(g.shape)
    r = np.asarray(dcel_residual(wave(c), g, phi)) / (g.dt * g.ds)
    stencil = (-(phi[2:, 1:-1] - 2 * phi[1:-1, 1:-1] + phi[:-2, 1:-1]) / g.dt**2
               + c**2 * (phi[1:-1, 2:] - 2 * phi[1:-1, 1:-1] + phi[1:-1, :-2]) / g.ds**2)
    np.testing.assert_allclose(r, stencil, rtol=1e-12, atol=1e-12 * np.abs(stencil).max())


def test_natural_conditions_are_the_sides_of_the_stationarity_array():
    """(3.5), (3.6) written out for the wave density."""
    c, g = 1.0, Grid(N=5, A=4, dt=0.1, ds=0.2)
    phi = np.random.default_rng(5).standard_normal(g.shape)
    left, right = (np.asarray(x) for x in zero_traction_residual(wave(c), g, phi))
    bottom, top = (np.asarray(x) for x in zero_momentum_residual(wave(c), g, phi))
    k, p = g.ds / g.dt, c**2 * g.dt / g.ds
    j = np.arange(1, g.N)
    a = np.arange(1, g.A)
    # D1 L_0^j + D2 L_0^{j-1} and D3 L_{A-1}^j
    np.testing.assert_allclose(left, -k * (phi[j + 1, 0] - 2 * phi[j, 0] + phi[j - 1, 0])
                               + p * (phi[j, 1] - phi[j, 0]), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(right, -p * (phi[j, -1] - phi[j, -2]), rtol=1e-13, atol=1e-13)
    # D1 L_a^0 + D3 L_{a-1}^0 and D2 L_a^{N-1}
    np.testing.assert_allclose(bottom, -k * (phi[1, a] - phi[0, a])
                               + p * (phi[0, a + 1] - 2 * phi[0, a] + phi[0, a - 1]),
                               rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(top, k * (phi[-1, a] - phi[-2, a]), rtol=1e-13, atol=1e-13)


def test_relative_residual_scale():
    g = Grid(N=3, A=3, dt=0.1, ds=0.1)
    phi = np.random.default_rng(6).standard_normal(g.shape)
    r, s = stationarity(wave(), g, phi), stationarity_scale(wave(), g, phi)
    assert np.all(np.abs(np.asarray(r)) <= np.asarray(s) * (1 + 1e-15))
    assert 0 < float(relative(r, s)) <= 1
    assert float(relative(np.zeros(3), np.zeros(3))) == 0.0
