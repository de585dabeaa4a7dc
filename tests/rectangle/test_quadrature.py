"""The quadratures of msvi.quadrature: their formulas, their order as quadratures of the
action, the transposition of rectangle densities and (3.2) on rectangle cells."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi import RECTANGLE, TRIANGLE, DiscreteLagrangian, Grid
from msvi.equations import action, stationarity
from msvi.models import klein_gordon, sine_gordon, wave
from msvi.quadrature import cell_of, discretize, energy_density, rule, strip_energy

from rectangle_helpers import RECTANGLE_RULES, coupled_lagrangian, order


def test_rules_and_their_cells():
    assert cell_of("triangle") is TRIANGLE
    assert cell_of("trapezoidal") is RECTANGLE and cell_of("midpoint") is RECTANGLE
    assert discretize(coupled_lagrangian, (), "midpoint").cell is RECTANGLE
    with pytest.raises(ValueError, match="unknown quadrature 'simpson'"):
        discretize(coupled_lagrangian, (), "simpson")
    with pytest.raises(ValueError, match="unknown quadrature 'box'"):
        wave(quadrature="box")


def test_trapezoidal_is_the_average_of_the_four_corner_triangles():
    """Each corner triangle is the triangle rule in its own orientation, with the differences
    taken towards increasing t and s."""
    tri = rule(coupled_lagrangian, "triangle")
    trap = rule(coupled_lagrangian, "trapezoidal")
    y00, y10, y01, y11 = 0.3, -0.4, 0.9, 0.2
    dt, ds = 0.3, 0.7
    L = coupled_lagrangian
    corners = [L(y00, (y10 - y00) / dt, (y01 - y00) / ds), L(y10, (y10 - y00) / dt, (y11 - y10) / ds),
               L(y01, (y11 - y01) / dt, (y01 - y00) / ds), L(y11, (y11 - y01) / dt, (y11 - y10) / ds)]
    expected = 0.25 * dt * ds * sum(corners)
    assert abs(float(trap(y00, y10, y01, y11, dt, ds)) - float(expected)) <= 1e-15
    assert abs(float(tri(y00, y10, y01, dt, ds)) - dt * ds * float(corners[0])) <= 1e-15


def test_midpoint_is_L_at_the_centre():
    mid = rule(coupled_lagrangian, "midpoint")
    y00, y10, y01, y11 = 0.3, -0.4, 0.9, 0.2
    dt, ds = 0.3, 0.7
    expected = dt * ds * coupled_lagrangian(
        (y00 + y10 + y01 + y11) / 4, (y10 - y00 + y11 - y01) / (2 * dt),
        (y01 - y00 + y11 - y10) / (2 * ds))
    assert abs(float(mid(y00, y10, y01, y11, dt, ds)) - float(expected)) <= 1e-15


def field(t, s):
    return jnp.sin(1.3 * s + 0.4) * jnp.cos(0.7 * t) + 0.3 * s * t


@functools.cache
def exact_action() -> float:
    """∫∫_{[0,1]²} L of :func:`field` with its exact derivatives: the midpoint rule on 512²
    and 256² cells, extrapolated (Richardson), error ~1e-10."""
    def midpoint_sum(n):
        h = 1.0 / n
        t = (np.arange(n) + 0.5) * h
        T, S = (jnp.asarray(x) for x in np.meshgrid(t, t, indexing="ij"))
        vt = jax.vmap(jax.vmap(jax.grad(field, 0)))(T, S)
        vs = jax.vmap(jax.vmap(jax.grad(field, 1)))(T, S)
        return float(jnp.sum(coupled_lagrangian(field(T, S), vt, vs)) * h * h)

    return (4 * midpoint_sum(512) - midpoint_sum(256)) / 3


@pytest.mark.parametrize("quadrature, expected", [("triangle", 1.0), ("trapezoidal", 2.0),
                                                  ("midpoint", 2.0)])
def test_order_of_the_discrete_action(quadrature, expected):
    """S_d of a smooth field approximates ∫∫ L dt ds: first order on triangles, second on
    rectangles (4 refinements)."""
    L = coupled_lagrangian
    reference = exact_action()
    lag = discretize(L, (), quadrature)
    steps, errors = [], []
    for n in (16, 32, 64, 128):
        g = Grid(N=n, A=n, dt=1.0 / n, ds=1.0 / n)
        t, s = g.mesh()
        errors.append(abs(float(action(lag, g, field(jnp.asarray(t), jnp.asarray(s)))) - reference))
        steps.append(1.0 / n)
    assert abs(order(steps, errors) - expected) <= 0.15, errors


@pytest.mark.parametrize("quadrature", RECTANGLE_RULES)
def test_stationarity_is_the_gradient_of_the_action_on_rectangles(quadrature):
    """(3.2) on four-vertex cells: R_a^j = D_1 L_a^j + D_2 L_a^{j-1} + D_3 L_{a-1}^j + D_4 L_{a-1}^{j-1}."""
    g = Grid(N=5, A=6, dt=0.1, ds=0.15)
    lag = discretize(coupled_lagrangian, (), quadrature)
    phi = np.random.default_rng(2).standard_normal(g.shape)
    r = np.asarray(stationarity(lag, g, phi))
    grad = np.asarray(jax.grad(lambda p: action(lag, g, p))(jnp.asarray(phi)))
    np.testing.assert_allclose(r, grad, rtol=1e-13, atol=1e-13 * np.abs(grad).max())


@pytest.mark.parametrize("quadrature", ("triangle",) + RECTANGLE_RULES)
def test_transposed_density_exchanges_time_and_space(quadrature):
    """The action of the transposed density on the transposed field is the action."""
    lag = discretize(coupled_lagrangian, (), quadrature)
    g = Grid(N=4, A=6, dt=0.2, ds=0.3)
    phi = np.random.default_rng(3).standard_normal(g.shape)
    here = float(action(lag, g, phi))
    there = float(action(lag.transposed(), g.transposed(), phi.T))
    assert abs(here - there) <= 1e-14 * abs(here)
    assert lag.transposed() is lag.transposed()  # cached: compiled marches are reused


def test_explicit_rectangle_density_transposes_its_indices():
    def density(y0, y1, y2, y3, dt, ds, j, a):
        return dt * ds * (y1 - y0) * (1 + a) + ds * (y2 - y0) * (2 + j) + y3 * dt

    lag = DiscreteLagrangian(density, cell=RECTANGLE, explicit=True)
    t = lag.transposed()
    assert t(0.3, -0.2, 0.7, 0.5, dt=0.2, ds=0.5, j=3, a=1) == density(
        0.3, 0.7, -0.2, 0.5, 0.5, 0.2, 1, 3)


def test_rectangle_density_takes_four_values():
    lag = sine_gordon("midpoint")
    with pytest.raises(TypeError, match="takes 4 vertex values, got 3"):
        lag(0.1, 0.2, 0.3, dt=0.1, ds=0.1)


@pytest.mark.parametrize("quadrature", RECTANGLE_RULES)
def test_strip_energy_of_a_plane_wave_is_second_order(quadrature):
    """E^{j+1/2} of the exact Klein–Gordon plane wave approaches its energy, at order 2."""
    k, c, m = 2.0, 1.0, 1.5
    omega = np.sqrt(c**2 * k**2 + m**2)
    L_box = 2 * np.pi / k
    exact_energy = L_box * 0.25 * (omega**2 + c**2 * k**2 + m**2)  # ∫ over one wavelength
    steps, errors = [], []
    from msvi.models.scalar_field import scalar_field_lagrangian
    L = scalar_field_lagrangian(c, lambda y: 0.5 * m**2 * y**2)
    for n in (16, 32, 64, 128):
        g = Grid(N=4, A=n, dt=0.5 * L_box / n, ds=L_box / n)
        t, s = g.mesh()
        phi = np.cos(k * s - omega * t)
        errors.append(np.abs(np.asarray(strip_energy(L, g, phi, quadrature)) - exact_energy).max())
        steps.append(L_box / n)
    assert abs(order(steps, errors) - 2.0) <= 0.15, errors


def test_energy_density_is_the_legendre_transform_in_time():
    H = energy_density(coupled_lagrangian)
    y, vt, vs = 0.4, 1.3, -0.6
    expected = 0.5 * vt**2 + 0.5 * vs**2 + 0.5 * (1 - np.cos(y))
    assert abs(float(H(y, vt, vs)) - expected) <= 1e-15
    assert klein_gordon(quadrature="trapezoidal").cell is RECTANGLE
