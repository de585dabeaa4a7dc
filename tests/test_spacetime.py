import numpy as np
import pytest

from msvi import (Grid, NewtonError, SingularJacobianError, solve_spacetime, space_stepping,
                  time_stepping)
from msvi.equations import dcel_residual, stationarity_scale, zero_momentum_residual
from msvi.models import kink, klein_gordon, sine_gordon, wave
from msvi.solvers import prescribed_mask


def kink_run(g, **sides):
    exact = kink(velocity=0.3)
    return time_stepping(sine_gordon(), g, exact(0.0, g.positions), exact(g.dt, g.positions),
                         **sides).phi


def test_class_A_reproduces_a_time_stepping_solution():
    g = Grid(N=41, A=30, dt=0.05, ds=0.1, s0=-2.0)
    exact = kink(velocity=0.3)
    truth = kink_run(g, left=lambda t: exact(t, -2.0), right=lambda t: exact(t, 1.0))
    guess = truth.copy()
    guess[1:-1, 1:-1] = np.linspace(0.0, 6.0, g.A - 1)  # far from the solution
    sol = solve_spacetime(sine_gordon(), g, guess, fixed="A")
    assert np.abs(sol.phi - truth).max() <= 1e-10 * np.abs(truth).max()
    assert sol.iterations >= 3 and sol.residual[-1] <= 1e-12
    assert 1 < sol.info["condition"] < 1e12


def test_class_B_reproduces_a_free_ended_time_stepping_solution():
    """Prescribed at j = 0, N; the sides a = 0, A are unknowns with zero traction (3.5)."""
    g = Grid(N=41, A=30, dt=0.05, ds=0.1, s0=-2.0)
    truth = kink_run(g)
    guess = truth.copy()
    guess[1:-1, :] = np.linspace(0.0, 6.0, g.A + 1)
    sol = solve_spacetime(sine_gordon(), g, guess, fixed="B")
    assert np.abs(sol.phi - truth).max() <= 1e-10 * np.abs(truth).max()


def test_class_C_reproduces_a_space_stepping_solution_with_zero_momentum():
    """Prescribed at a = 0, A; the rows j = 0, N are unknowns with zero momentum (3.6)."""
    g = Grid(N=30, A=30, dt=0.1, ds=0.1)
    t = g.times
    truth = space_stepping(klein_gordon(1.0, 0.7), g, 0.5 * np.cos(t), 0.5 * np.cos(t) - 0.02).phi
    guess = truth.copy()
    guess[:, 1:-1] = 0.0
    sol = solve_spacetime(klein_gordon(1.0, 0.7), g, guess, fixed="C")
    scale = np.abs(np.asarray(stationarity_scale(klein_gordon(1.0, 0.7), g, sol.phi))).max()
    assert np.abs(np.asarray(zero_momentum_residual(klein_gordon(1.0, 0.7), g, sol.phi)[0])).max() <= 1e-12 * scale
    assert np.abs(sol.phi - truth).max() <= 1e-10 * np.abs(truth).max()


@pytest.mark.parametrize("N, A, singular", [(20, 30, True), (21, 30, True), (20, 31, False)])
def test_wave_class_A_at_courant_one_is_singular_iff_gcd_exceeds_one(N, A, singular):
    g = Grid(N=N, A=A, dt=0.1, ds=0.1)
    phi = np.random.default_rng(8).standard_normal(g.shape)
    assert (np.gcd(N, A) > 1) == singular
    if singular:
        with pytest.raises(SingularJacobianError, match="singular") as info:
            solve_spacetime(wave(), g, phi)
        assert info.value.phi.shape == g.shape
    else:
        sol = solve_spacetime(wave(), g, phi)
        scale = np.abs(np.asarray(stationarity_scale(wave(), g, sol.phi))).max()
        assert np.abs(np.asarray(dcel_residual(wave(), g, sol.phi))).max() <= 1e-12 * scale


def test_global_solve_with_1e5_unknowns():
    g = Grid(N=320, A=320, dt=0.005, ds=0.01)
    lag = klein_gordon(1.0, 3.0)
    s = g.positions
    truth = time_stepping(lag, g, np.sin(np.pi * s), np.sin(np.pi * s) * np.cos(3.2 * g.dt),
                          left=0.0, right=0.0).phi
    guess = truth.copy()
    guess[1:-1, 1:-1] = 0.0
    sol = solve_spacetime(lag, g, guess, fixed="A")
    assert sol.info["unknowns"] >= 1e5
    assert np.abs(sol.phi - truth).max() <= 1e-10 * np.abs(truth).max()


def test_nonconvergence_keeps_the_last_iterate():
    g = Grid(N=20, A=15, dt=0.05, ds=0.1, s0=-1.0)
    truth = kink_run(g, left=2.0, right=4.0)
    guess = truth.copy()
    guess[1:-1, 1:-1] = 0.0
    with pytest.raises(NewtonError, match=r"did not converge in 1 iterations.*node \(j, a\)") as info:
        solve_spacetime(sine_gordon(), g, guess, max_iter=1)
    assert info.value.phi.shape == g.shape
    assert np.abs(info.value.phi - guess).max() > 0  # one Newton step was taken and kept


def test_prescribed_mask_classes_and_errors():
    g = Grid(N=3, A=4, dt=0.1, ds=0.1)
    a, b, c = (prescribed_mask(g, k) for k in "ABC")
    assert a.sum() == 2 * 5 + 2 * 2 and b[:, 1:-1].sum() == 2 * 3 and c[1:-1].sum() == 2 * 2
    with pytest.raises(ValueError, match="boundary class must be 'A', 'B', 'C' or a mask"):
        prescribed_mask(g, "D")
    with pytest.raises(ValueError, match="bool array of shape \\(4, 5\\)"):
        prescribed_mask(g, np.zeros((4, 5)))
