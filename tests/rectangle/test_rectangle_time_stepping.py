"""Time stepping on rectangle cells: the implicit level march (block-tridiagonal Newton),
its accuracy (measured orders), its natural boundary rows and its failures."""

import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid, NewtonError, time_stepping
from msvi.equations import dcel_residual, stationarity_scale, zero_traction_residual
from msvi.models import (breather, kink, klein_gordon, plane_wave, sine_gordon,
                         sine_gordon_energy, wave)
from msvi.quadrature import discretize

from rectangle_helpers import RECTANGLE_RULES, coupled_lagrangian, order


@pytest.mark.parametrize("quadrature", RECTANGLE_RULES)
def test_sine_gordon_kink_converges_at_second_order(quadrature):
    """Error at t = 4 of the moving kink, prescribed ends, Δt = Δs/2, four refinements."""
    T, errors, steps = 4.0, [], [0.2, 0.1, 0.05, 0.025]
    exact = kink(velocity=0.5)
    for ds in steps:
        dt = 0.5 * ds
        g = Grid(N=round(T / dt), A=round(20 / ds), dt=dt, ds=ds, s0=-10.0)
        sol = time_stepping(sine_gordon(quadrature), g, exact(0.0, g.positions),
                            exact(dt, g.positions), left=lambda t: exact(t, -10.0),
                            right=lambda t: exact(t, 10.0))
        errors.append(np.abs(sol.phi[-1] - np.asarray(exact(T, g.positions))).max())
    assert abs(order(steps, errors) - 2.0) <= 0.15, errors


@pytest.mark.slow
@pytest.mark.parametrize("quadrature", RECTANGLE_RULES)
def test_klein_gordon_plane_wave_converges_at_second_order(quadrature):
    """Error at t = 2 of A cos(k s - ω t), ω² = c² k² + m², prescribed ends, Δt = 0.8 Δs."""
    c, m, k = 1.0, 2.0, 2 * np.pi
    exact = plane_wave(k, c, m)
    T, errors, steps = 2.0, [], [1 / 20, 1 / 40, 1 / 80, 1 / 160]
    for ds in steps:
        dt = 0.8 * ds
        g = Grid(N=round(T / dt), A=round(1 / ds), dt=dt, ds=ds)
        sol = time_stepping(klein_gordon(c, m, quadrature), g, exact(0.0, g.positions),
                            exact(dt, g.positions), left=lambda t: exact(t, 0.0),
                            right=lambda t: exact(t, 1.0))
        errors.append(np.abs(sol.phi[-1] - np.asarray(exact(T, g.positions))).max())
    assert abs(order(steps, errors) - 2.0) <= 0.15, errors


@pytest.mark.slow
@pytest.mark.parametrize("quadrature", RECTANGLE_RULES)
def test_breather_energy_error_is_second_order_with_free_ends(quadrature):
    """Free ends (zero traction (3.5)): the strip energy E^{j+1/2} stays within O(h²) of the
    breather's energy 16 sqrt(1 - ω²) over t in [0, 6], four refinements."""
    omega, T = 0.5, 6.0
    exact = breather(omega)
    energy = 16 * np.sqrt(1 - omega**2)
    errors, steps = [], [0.2, 0.1, 0.05, 0.025]
    for ds in steps:
        dt = 0.5 * ds
        g = Grid(N=round(T / dt), A=round(30 / ds), dt=dt, ds=ds, s0=-15.0)
        sol = time_stepping(sine_gordon(quadrature), g, exact(0.0, g.positions),
                            exact(dt, g.positions))
        errors.append(np.abs(sine_gordon_energy(sol.phi, g, quadrature) - energy).max())
    assert abs(order(steps, errors) - 2.0) <= 0.15, errors


def leapfrog(phi0, phi1, n_steps, r2, left, right):
    """The classical five-point scheme, written independently of msvi."""
    levels = [np.array(phi0, float), np.array(phi1, float)]
    for j in range(1, n_steps):
        p, q = levels[-2], levels[-1]
        nxt = np.empty_like(q)
        nxt[1:-1] = 2 * q[1:-1] - p[1:-1] + r2 * (q[2:] - 2 * q[1:-1] + q[:-2])
        nxt[0], nxt[-1] = left[j + 1], right[j + 1]
        levels.append(nxt)
    return np.stack(levels)


def box_scheme(phi0, phi1, n_steps, dt, ds, c, left, right):
    """The nine-point box scheme of the wave equation, written independently of msvi:
    μ_s² δ_t² φ / Δt² = c² μ_t² δ_s² φ / Δs², solved for each level by a dense solve."""
    n = len(phi0)

    def mu(v):  # (v_{a-1} + 2 v_a + v_{a+1}) / 4 at the interior nodes
        return (v[:-2] + 2 * v[1:-1] + v[2:]) / 4

    def d2(v):
        return v[:-2] - 2 * v[1:-1] + v[2:]

    M = np.zeros((n - 2, n))
    for i in range(n - 2):
        M[i, i:i + 3] = [0.25 / dt**2 - 0.25 * c**2 / ds**2, 0.5 / dt**2 + 0.5 * c**2 / ds**2,
                         0.25 / dt**2 - 0.25 * c**2 / ds**2]
    levels = [np.array(phi0, float), np.array(phi1, float)]
    for j in range(1, n_steps):
        p, q = levels[-2], levels[-1]
        rhs = (2 * mu(q) - mu(p)) / dt**2 + c**2 / ds**2 * (2 * d2(q) + d2(p)) / 4
        nxt = np.empty(n)
        nxt[0], nxt[-1] = left[j + 1], right[j + 1]
        rhs = rhs - M[:, 0] * nxt[0] - M[:, -1] * nxt[-1]
        nxt[1:-1] = np.linalg.solve(M[:, 1:-1], rhs)
        levels.append(nxt)
    return np.stack(levels)


@pytest.fixture(scope="module")
def wave_problem():
    c, g = 1.3, Grid(N=60, A=50, dt=0.011, ds=0.02)
    rng = np.random.default_rng(7)
    phi0 = np.sin(np.pi * g.positions / g.L) + 0.1 * rng.standard_normal(g.A + 1)
    phi1 = phi0 + g.dt * rng.standard_normal(g.A + 1)
    bl, br = 0.3 * np.sin(3 * g.times), 0.2 * np.cos(2 * g.times)
    phi0[0], phi1[0], phi0[-1], phi1[-1] = bl[0], bl[1], br[0], br[1]
    return c, g, phi0, phi1, bl, br


def test_trapezoidal_wave_with_prescribed_ends_is_the_leapfrog_scheme(wave_problem):
    """Inside, the trapezoidal DCEL is the five-point scheme (every edge and node of the
    grid gets the triangle's weight), solved here by the implicit level march."""
    c, g, phi0, phi1, bl, br = wave_problem
    ours = time_stepping(wave(c, "trapezoidal"), g, phi0, phi1, left=bl, right=br).phi
    ref = leapfrog(phi0, phi1, g.N, (c * g.dt / g.ds) ** 2, bl, br)
    assert np.abs(ours - ref).max() <= 1e-13 * np.abs(ref).max()


def test_midpoint_wave_is_the_nine_point_box_scheme(wave_problem):
    c, g, phi0, phi1, bl, br = wave_problem
    ours = time_stepping(wave(c, "midpoint"), g, phi0, phi1, left=bl, right=br).phi
    ref = box_scheme(phi0, phi1, g.N, g.dt, g.ds, c, bl, br)
    assert np.abs(ours - ref).max() <= 1e-12 * np.abs(ref).max()


def test_midpoint_wave_is_stable_beyond_the_courant_limit(wave_problem):
    """The box scheme is implicit and unconditionally stable: at c Δt = 4 Δs the energy of
    the free wave stays bounded, where the leapfrog scheme blows up."""
    c, g0, phi0, phi1, _, _ = wave_problem
    g = Grid(N=400, A=g0.A, dt=4 * g0.ds / c, ds=g0.ds)
    s = g.positions
    start = np.cos(np.pi * s / g.L)
    sol = time_stepping(wave(c, "midpoint"), g, start, start)
    assert np.abs(sol.phi).max() <= 2.0
    from msvi.models import wave_energy
    energy = wave_energy(sol.phi, g, c, "midpoint")
    assert np.abs(energy - energy[0]).max() <= 1e-10 * energy[0]  # linear + midpoint: exact


@pytest.mark.parametrize("quadrature, left, right", [
    pytest.param("trapezoidal", "natural", "natural", marks=pytest.mark.slow),
    pytest.param("midpoint", "natural", "natural", marks=pytest.mark.slow),
    ("trapezoidal", 0.1, "natural"), ("midpoint", "natural", -0.2)])
def test_natural_sides_satisfy_zero_traction_and_the_dcel(quadrature, left, right):
    """(3.4) inside and (3.5) on the natural sides, D_1 L_0^j + D_2 L_0^{j-1} = 0 and
    D_3 L_{A-1}^j + D_4 L_{A-1}^{j-1} = 0, to round-off, split and coupled densities."""
    g = Grid(N=40, A=25, dt=0.04, ds=0.1)
    s = g.positions
    phi0 = 0.3 * np.cos(2 * s)
    phi1 = phi0 + g.dt * 0.5 * np.sin(s)
    split = klein_gordon(1.0, 2.0, quadrature) if left == "natural" else None
    for lag in (split, discretize(coupled_lagrangian, (), quadrature)):
        if lag is None:
            continue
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
        # the initial levels are kept as given: no correction of level j at a natural side
        np.testing.assert_array_equal(sol.phi[1], phi1)
        assert sol.residual.max() <= 1e-12


@pytest.mark.parametrize("quadrature", ["midpoint",
                                        pytest.param("trapezoidal", marks=pytest.mark.slow)])
def test_vector_fiber_march_uses_block_tridiagonal_solves(quadrature):
    """A coupled R^2-valued density: 2x2 blocks, the block Thomas algorithm."""
    def L(y, vt, vs):
        return (0.5 * jnp.sum(vt**2) - 0.5 * jnp.sum(vs**2) + 0.1 * vt[0] * vs[1]
                - 0.5 * (1 - jnp.cos(y[0] - y[1])) - 0.1 * jnp.sum(y**2))

    g = Grid(N=12, A=9, dt=0.05, ds=0.1)
    s = g.positions
    phi0 = np.stack([0.3 * np.sin(s), 0.2 * np.cos(2 * s)], axis=-1)
    phi1 = phi0 + g.dt * np.stack([np.cos(s), 0 * s], axis=-1)
    lag = discretize(L, (2,), quadrature)
    sol = time_stepping(lag, g, phi0, phi1, left="natural", right=np.array([0.1, 0.0]))
    scale = np.abs(np.asarray(stationarity_scale(lag, g, sol.phi))).max()
    assert np.abs(np.asarray(dcel_residual(lag, g, sol.phi))).max() <= 1e-12 * scale
    assert np.abs(np.asarray(zero_traction_residual(lag, g, sol.phi)[0])).max() <= 1e-12 * scale


def bounded(y, vt, vs):
    """Relativistic kinetic term: the momentum is bounded, so under the trapezoidal rule large
    forces have no solution. The midpoint rule's rows are unbounded in the new level (through
    the gradient in s at the cell centre): its first step on the data below has a solution,
    of large velocity, that takes 10 residual evaluations to reach, so there the failure is
    that of a lower iteration limit."""
    return -jnp.sqrt(1 + vt**2) - 0.5 * vs**2 - 0.5 * jnp.cos(y)


@pytest.mark.parametrize("quadrature,max_iter", [
    ("trapezoidal", 12), pytest.param("midpoint", 6, marks=pytest.mark.slow)])
def test_newton_failure_names_the_node_and_keeps_the_levels_computed(quadrature, max_iter):
    g = Grid(N=60, A=10, dt=0.1, ds=0.1)
    lag = discretize(bounded, (), quadrature)
    phi0 = np.linspace(0.0, 0.5, g.A + 1)
    with pytest.raises(NewtonError) as info:
        time_stepping(lag, g, phi0, phi0, left=0.0, right=0.5, max_iter=max_iter)
    err = info.value
    j, a = err.node
    assert 1 <= j < g.N and 1 <= a < g.A
    assert f"(j, a) = ({j}, {a})" in str(err) and "relative residual" in str(err)
    assert np.isfinite(err.residual) and err.residual > 1e-12 and err.iterations <= max_iter
    assert err.phi.shape == (j + 1, g.A + 1)
    np.testing.assert_array_equal(err.phi[:2], [phi0, phi0])
    if j >= 2:  # the kept levels are those of the shorter run that stops before the failure
        short = time_stepping(lag, g.with_steps(j), phi0, phi0, left=0.0, right=0.5,
                              max_iter=max_iter)
        np.testing.assert_array_equal(err.phi, short.phi)
