import jax.numpy as jnp
import numpy as np
import pytest

from msvi import DiscreteLagrangian, Grid, NewtonError, time_stepping
from msvi.equations import dcel_residual, stationarity_scale, zero_traction_residual
from msvi.models import (breather, dalembert, kink, klein_gordon, on_grid, sine_gordon,
                         sine_gordon_energy, wave)


def leapfrog(phi0, phi1, n_steps, r2, left, right):
    """The classical five-point scheme, written independently of msvi."""
    levels = [np.array(phi0, float), np.array(phi1, float)]
    for j in range(1, n_steps):
        p, q = levels[-2], levels[-1]
        nxt = np.empty_like(q)
        nxt[1:-1] = 2 * q[1:-1] - p[1:-1] + r2 * (q[2:] - 2 * q[1:-1] + q[:-2])
        nxt[0], nxt[-1] = left(j + 1), right(j + 1)
        levels.append(nxt)
    return np.stack(levels)


def test_wave_equals_classical_leapfrog():
    c, g = 1.3, Grid(N=60, A=50, dt=0.011, ds=0.02)
    rng = np.random.default_rng(7)
    phi0 = np.sin(np.pi * g.positions / g.L) + 0.1 * rng.standard_normal(g.A + 1)
    phi1 = phi0 + g.dt * rng.standard_normal(g.A + 1)
    bl, br = 0.3 * np.sin(3 * g.times), 0.2 * np.cos(2 * g.times)
    phi0[0], phi1[0], phi0[-1], phi1[-1] = bl[0], bl[1], br[0], br[1]
    ours = time_stepping(wave(c), g, phi0, phi1, left=bl, right=br).phi
    ref = leapfrog(phi0, phi1, g.N, (c * g.dt / g.ds) ** 2, lambda j: bl[j], lambda j: br[j])
    assert np.abs(ours - ref).max() <= 1e-14 * np.abs(ref).max()


def test_wave_at_courant_one_reproduces_dalembert():
    g = Grid(N=80, A=60, dt=0.05, ds=0.05)
    exact = dalembert(lambda x: np.exp(-20 * (x - 1.0) ** 2),
                      lambda x: 0.5 * jnp.sin(3 * x) * jnp.exp(-5 * (x - 2.0) ** 2))
    ref = on_grid(exact, g)
    sol = time_stepping(wave(1.0), g, ref[0], ref[1],
                        left=lambda t: exact(t, 0.0), right=lambda t: exact(t, g.L))
    assert np.abs(sol.phi - ref).max() <= 1e-12 * np.abs(ref).max()


def test_sine_gordon_kink_converges_at_second_order():
    T, errors, steps = 4.0, [], [0.2, 0.1, 0.05, 0.025]
    exact = kink(velocity=0.5)
    for ds in steps:
        dt = 0.5 * ds
        g = Grid(N=round(T / dt), A=round(20 / ds), dt=dt, ds=ds, s0=-10.0)
        sol = time_stepping(sine_gordon(), g, exact(0.0, g.positions), exact(dt, g.positions),
                            left=lambda t: exact(t, -10.0), right=lambda t: exact(t, 10.0))
        errors.append(np.abs(sol.phi[-1] - np.asarray(exact(T, g.positions))).max())
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert abs(order - 2.0) <= 0.15, (errors, order)


def test_sine_gordon_energy_oscillates_without_drift_over_1e4_steps():
    g = Grid(N=10_000, A=400, dt=0.05, ds=0.1, s0=-20.0)
    exact = breather(omega=0.5)
    sol = time_stepping(sine_gordon(), g, exact(0.0, g.positions), exact(g.dt, g.positions),
                        left=0.0, right=0.0)
    energy = sine_gordon_energy(sol.phi, g)
    error = np.abs(energy - energy[0])
    tenth = len(error) // 10
    assert error[-tenth:].max() <= 2 * error[:tenth].max()
    assert error.max() <= 0.05 * energy[0]  # bounded, O(dt) oscillation


def coupled(y0, y1, y2, dt, ds):
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (0.5 * vt**2 - 0.5 * vs**2 + 0.2 * vt * vs - 0.5 * (1 - jnp.cos(y0)))


@pytest.mark.parametrize("left, right", [("natural", "natural"), (0.1, "natural"),
                                         ("natural", -0.2)])
def test_natural_sides_satisfy_zero_traction_and_the_dcel(left, right):
    """Split (vectorized) and non-split (swept) marches solve (3.4) and (3.5) to round-off."""
    g = Grid(N=40, A=25, dt=0.04, ds=0.1)
    s = g.positions
    phi0 = 0.3 * np.cos(2 * s)
    phi1 = phi0 + g.dt * 0.5 * np.sin(s)
    for lag in (klein_gordon(1.0, 2.0), DiscreteLagrangian(coupled)):
        sol = time_stepping(lag, g, phi0, phi1, left=left, right=right)
        scale = np.abs(np.asarray(stationarity_scale(lag, g, sol.phi))).max()
        assert np.abs(np.asarray(dcel_residual(lag, g, sol.phi))).max() <= 1e-12 * scale
        rl, rr = (np.abs(np.asarray(x)).max() for x in zero_traction_residual(lag, g, sol.phi))
        if left == "natural":
            assert rl <= 1e-12 * scale
        else:
            np.testing.assert_array_equal(sol.phi[2:, 0], left)
        if right == "natural":
            assert rr <= 1e-12 * scale
        else:
            np.testing.assert_array_equal(sol.phi[2:, -1], right)
        assert sol.residual.max() <= 1e-12


def test_split_and_swept_marches_agree_on_a_split_density():
    g = Grid(N=30, A=20, dt=0.05, ds=0.1)
    lag = sine_gordon()
    swept = DiscreteLagrangian(lag.density, split=False, params=lag.params)
    phi0 = np.sin(g.positions)
    phi1 = phi0 + 0.02
    a = time_stepping(lag, g, phi0, phi1).phi
    b = time_stepping(swept, g, phi0, phi1).phi
    assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max()


def bounded(y0, y1, y2, dt, ds):
    """Relativistic kinetic term: the momentum D_1 is bounded, so large forces have no
    solution for φ^{j+1}."""
    vt, vs = (y1 - y0) / dt, (y2 - y0) / ds
    return dt * ds * (-jnp.sqrt(1 + vt**2) - 0.5 * vs**2 - 0.5 * jnp.cos(y0))


def test_newton_failure_names_the_node_and_keeps_the_levels_computed():
    g = Grid(N=60, A=10, dt=0.1, ds=0.1)
    lag = DiscreteLagrangian(bounded)
    phi0 = np.linspace(0.0, 0.5, g.A + 1)
    with pytest.raises(NewtonError) as info:
        time_stepping(lag, g, phi0, phi0, left=0.0, right=0.5, max_iter=12)
    err = info.value
    j, a = err.node
    assert 3 <= j < g.N and 1 <= a < g.A
    assert f"(j, a) = ({j}, {a})" in str(err) and "relative residual" in str(err)
    assert err.residual > 1e-12 and err.iterations == 12
    assert err.phi.shape == (j + 1, g.A + 1)
    # the kept levels are the solution of the shorter run that stops before the failure
    short = time_stepping(lag, g.with_steps(j), phi0, phi0, left=0.0, right=0.5, max_iter=12)
    np.testing.assert_array_equal(err.phi, short.phi)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(phi0=np.zeros(5)), ValueError, r"phi0 must have shape \(11,\), got \(5,\)"),
        (dict(phi1=np.full(11, np.nan)), ValueError, "phi1 has a non-finite value nan at index"),
        (dict(left=np.zeros(3)), ValueError, "prescribed values for side a=0 must have shape"),
        (dict(right="free"), ValueError, "unknown condition 'free' for side a=A"),
        (dict(rtol=0.0), ValueError, "rtol must be a number in \\(0, 1\\), got rtol=0.0"),
        (dict(max_iter=0), ValueError, "max_iter must be a positive integer, got max_iter=0"),
        (dict(left=lambda t: np.zeros(2)), ValueError, "must return shape \\(\\)"),
        (dict(lagrangian="wave"), TypeError, "lagrangian must be a msvi.DiscreteLagrangian"),
    ],
)
def test_time_stepping_rejects_bad_input(kwargs, error, match):
    args = dict(lagrangian=wave(), grid=Grid(N=5, A=10, dt=0.1, ds=0.1), phi0=np.zeros(11),
                phi1=np.zeros(11))
    args.update(kwargs)
    with pytest.raises(error, match=match):
        time_stepping(args.pop("lagrangian"), args.pop("grid"), args.pop("phi0"),
                      args.pop("phi1"), **args)
