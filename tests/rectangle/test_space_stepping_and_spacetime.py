"""Space stepping (the march of the transposed rectangle density) and the global spacetime
solve on rectangle cells."""

import numpy as np
import pytest

from msvi import Grid, NewtonError, SingularJacobianError, solve_spacetime, space_stepping, time_stepping
from msvi.equations import (dcel_residual, stationarity, stationarity_scale,
                            zero_momentum_residual, zero_traction_residual)
from msvi.models import kink, sine_gordon, wave
from msvi.quadrature import discretize
from msvi.solvers import time_evolution
from msvi.structure import symplecticity_defect, time_symplectic_form

from rectangle_helpers import RECTANGLE_RULES, coupled_lagrangian, first_variations


@pytest.fixture(scope="module", params=RECTANGLE_RULES)
def truth(request):
    """A sine-Gordon kink by time stepping on rectangles, prescribed ends."""
    quadrature = request.param
    g = Grid(N=24, A=20, dt=0.1, ds=0.1, s0=-1.0)
    exact = kink(velocity=0.3)
    lag = sine_gordon(quadrature)
    sol = time_stepping(lag, g, exact(0.0, g.positions), exact(g.dt, g.positions),
                        left=lambda t: exact(t, -1.0), right=lambda t: exact(t, 1.0))
    return lag, g, sol.phi


def test_space_stepping_with_prescribed_times_reproduces_time_stepping(truth):
    """From φ_0, φ_1 and the values at j = 0, N, the rows of each slice determine the next
    slice: the space march returns the time-stepping solution."""
    lag, g, phi = truth
    sol = space_stepping(lag, g, phi[:, 0], phi[:, 1], initial=phi[0], final=phi[-1])
    assert np.abs(sol.phi - phi).max() <= 1e-9 * np.abs(phi).max()


def test_space_stepping_with_zero_momentum_solves_3_6_and_the_dcel(truth):
    """Natural conditions at j = 0, N: D_1 L_a^0 + D_3 L_{a-1}^0 = 0 and
    D_2 L_a^{N-1} + D_4 L_{a-1}^{N-1} = 0 to round-off; the given slices are kept."""
    lag, g, phi = truth
    sol = space_stepping(lag, g, phi[:, 0], phi[:, 1])
    scale = np.abs(np.asarray(stationarity_scale(lag, g, sol.phi))).max()
    assert np.abs(np.asarray(dcel_residual(lag, g, sol.phi))).max() <= 1e-12 * scale
    bottom, top = (np.abs(np.asarray(x)).max() for x in zero_momentum_residual(lag, g, sol.phi))
    assert max(bottom, top) <= 1e-12 * scale
    np.testing.assert_array_equal(sol.phi[:, :2], phi[:, :2])
    assert np.abs(sol.phi - phi).max() > 1e-3  # the truth has other conditions at j = 0, N


@pytest.mark.slow
def test_space_stepping_failure_names_the_node_in_the_original_frame():
    import jax.numpy as jnp

    def bounded(y, vt, vs):  # bounded space momentum: large forces have no solution
        return 0.5 * vt**2 + jnp.sqrt(1 + vs**2) - 0.5 * jnp.cos(y)

    lag = discretize(bounded, (), "trapezoidal")
    g = Grid(N=10, A=40, dt=0.1, ds=0.1)
    phi0 = np.linspace(0.0, 0.5, g.N + 1)
    with pytest.raises(NewtonError) as info:
        space_stepping(lag, g, phi0, phi0, initial=0.0, final=0.5, max_iter=12)
    err = info.value
    j, a = err.node
    assert 1 <= j < g.N and 1 <= a < g.A
    assert err.phi.shape == (g.N + 1, a + 1)
    np.testing.assert_array_equal(err.phi[:, 0], phi0)


@pytest.mark.parametrize("quadrature", ["midpoint",
                                        pytest.param("trapezoidal", marks=pytest.mark.slow)])
def test_class_A_spacetime_solve_is_reproduced_by_time_stepping(quadrature):
    """The global Newton solve works on rectangles: its solution satisfies (3.2) at every
    free node and is the time march from its first two levels; the march is symplectic on
    M_0 (values at a = 0, A constant in time, Prop. 3.7)."""
    lag = sine_gordon(quadrature)
    g = Grid(N=17, A=13, dt=0.05, ds=0.1)
    guess = np.zeros(g.shape)
    guess[0], guess[-1] = np.linspace(0.3, 2.5, g.A + 1), np.linspace(0.3, 2.5, g.A + 1) ** 1.2
    guess[:, 0], guess[:, -1] = 0.3, 2.5
    sol = solve_spacetime(lag, g, guess, fixed="A")
    r = np.asarray(stationarity(lag, g, sol.phi))
    s = np.asarray(stationarity_scale(lag, g, sol.phi))
    assert np.abs(r[1:-1, 1:-1]).max() <= 1e-12 * s.max()
    assert sol.info["condition"] < 1e6
    evolve = time_evolution(lag, g, left=0.3, right=2.5)
    fixed = np.zeros(g.A + 1, dtype=bool)
    fixed[[0, -1]] = True
    phi, (V, W) = first_variations(evolve, sol.phi[0], sol.phi[1], seed=6, fixed=fixed)
    assert np.abs(np.asarray(phi) - sol.phi).max() <= 1e-9
    values, _, scale = time_symplectic_form(lag, g, phi, V, W)
    assert symplecticity_defect(values, scale) <= 1e-11


def test_class_B_spacetime_solve_has_zero_traction_on_rectangles():
    """Class B (prescribed at j = 0, N; natural at a = 0, A): (3.5) on rectangles at the free
    sides, including the corners' neighbours; every node of a rectangle grid is in a cell."""
    lag = discretize(coupled_lagrangian, (), "midpoint")
    g = Grid(N=11, A=9, dt=0.05, ds=0.1)
    guess = np.zeros(g.shape)
    guess[0] = 0.2 * np.sin(g.positions)
    guess[-1] = 0.1 * np.cos(g.positions)
    sol = solve_spacetime(lag, g, guess, fixed="B")
    scale = np.abs(np.asarray(stationarity_scale(lag, g, sol.phi))).max()
    left, right = (np.abs(np.asarray(x)).max() for x in zero_traction_residual(lag, g, sol.phi))
    assert max(left, right) <= 1e-12 * scale
    assert sol.info["unknowns"] == (g.N - 1) * (g.A + 1)


def test_wave_class_A_singular_grid_is_detected_on_rectangles():
    """The box scheme of the wave equation at c Δt = Δs: its symbol
    tan²(θ_t/2)/Δt² - tan²(θ_s/2)/Δs² vanishes for θ_t = θ_s, i.e. for the modes
    sin(pπj/N) sin(qπa/A) with p/N = q/A; N = A gives a kernel and the solve says so."""
    g = Grid(N=8, A=8, dt=0.1, ds=0.1)
    guess = np.zeros(g.shape)
    guess[0] = np.sin(np.pi * g.positions / g.L)
    with pytest.raises(SingularJacobianError):
        solve_spacetime(wave(1.0, "midpoint"), g, guess, fixed="A")
