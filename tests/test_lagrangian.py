import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi import DiscreteLagrangian, Grid
from msvi.equations import action, assemble, partials, stationarity
from msvi.models import klein_gordon, sine_gordon, wave


def coupled(y0, y1, y2, dt, ds):
    """A density that is not split: the time and space differences interact."""
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 + 0.1 * vt * vs - 0.05 * jnp.sin(y0))


def explicit(y0, y1, y2, dt, ds, j, a):
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * (1.0 + 0.1 * a) * vs**2 - 0.01 * j * y0)


def test_split_detection():
    assert wave().split and sine_gordon().split and klein_gordon().split
    assert not DiscreteLagrangian(coupled).split
    assert DiscreteLagrangian(explicit, explicit=True).split


def test_density_must_return_a_scalar():
    with pytest.raises(ValueError, match="must return a scalar, got shape \\(2,\\)"):
        DiscreteLagrangian(lambda y0, y1, y2, dt, ds: y0 + y1, fiber_shape=(2,))
    with pytest.raises(ValueError, match="failed to evaluate"):
        DiscreteLagrangian(lambda y0, y1, dt, ds: y0)
    with pytest.raises(TypeError, match="density must be callable"):
        DiscreteLagrangian(3.0)
    with pytest.raises(ValueError, match="fiber_shape must have positive sizes"):
        DiscreteLagrangian(coupled, fiber_shape=(0,))


def test_partials_are_the_derivatives_of_the_density_at_each_triangle():
    g = Grid(N=3, A=4, dt=0.3, ds=0.2)
    lag = DiscreteLagrangian(explicit, explicit=True)
    phi = np.random.default_rng(1).standard_normal(g.shape)
    D1, D2, D3 = (np.asarray(d) for d in partials(lag, g, phi))
    for j in range(g.N):
        for a in range(g.A):
            grads = jax.grad(explicit, argnums=(0, 1, 2))(
                phi[j, a], phi[j + 1, a], phi[j, a + 1], g.dt, g.ds, j, a)
            np.testing.assert_allclose([D1[j, a], D2[j, a], D3[j, a]], grads, rtol=1e-14)


@pytest.mark.parametrize("lag", [wave(2.0), sine_gordon(), DiscreteLagrangian(coupled)])
def test_stationarity_is_the_gradient_of_the_action(lag):
    """(3.2): the coefficients of δφ_a^j are the partial derivatives of S_d."""
    g = Grid(N=5, A=6, dt=0.1, ds=0.15)
    phi = np.random.default_rng(2).standard_normal(g.shape)
    r = np.asarray(stationarity(lag, g, phi))
    grad = np.asarray(jax.grad(lambda p: action(lag, g, p))(jnp.asarray(phi)))
    np.testing.assert_allclose(r, grad, rtol=1e-13, atol=1e-13 * np.abs(grad).max())


def test_vector_fiber_partials_and_assemble_shapes():
    g = Grid(N=3, A=2, dt=0.1, ds=0.1)
    lag = DiscreteLagrangian(lambda y0, y1, y2, dt, ds: jnp.sum((y1 - y0) ** 2 - (y2 - y0) ** 2),
                             fiber_shape=(2, 3))
    phi = np.random.default_rng(3).standard_normal((*g.shape, 2, 3))
    ds = partials(lag, g, phi)
    assert all(d.shape == (3, 2, 2, 3) for d in ds)
    assert assemble(ds, lag.cell, g).shape == (4, 3, 2, 3)


def test_transposed_density_exchanges_time_and_space():
    lag = DiscreteLagrangian(explicit, explicit=True)
    t = lag.transposed()
    y0, y1, y2 = 0.3, -0.2, 0.7
    assert t(y0, y1, y2, dt=0.2, ds=0.5, j=3, a=1) == explicit(y0, y2, y1, 0.5, 0.2, 1, 3)
