"""The Lie group integrator of Sec. 4: (4.3), the DCEL (4.7)-(4.10) solved by time and space
stepping, momentum maps (4.16), local and global Noether (Theorem 4.2), Theorem 3.13."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid, NewtonError
from msvi.grid import TRIANGLE
from msvi.lie import Cayley, Exponential, se3, so3
from msvi.lie.equations import stationarity, stationarity_scale, trivialized_partials
from msvi.lie.lagrangian import LieLagrangian
from msvi.lie.marching import lie_space_stepping, lie_time_stepping
from msvi.lie.momentum import lie_momentum_maps
from msvi.models.rotor_chain import rotor_chain
from msvi.structure.evolution import space_change, space_momenta, time_change, time_momenta
from msvi.structure.momentum import rectangle_sum

RETRACTIONS = {"cayley": Cayley, "exp": Exponential}

J6 = jnp.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
C6 = jnp.array([2.0, 3.0, 1.0, 5.0, 4.0, 7.0])
E6 = jnp.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def heavy_rod(g, xi, eta, dt, ds):
    """A beam-like SE(3) density with a potential depending on g (not invariant)."""
    return dt * ds * (0.5 * jnp.sum(J6 * xi**2) - 0.5 * jnp.sum(C6 * (eta - E6) ** 2)
                      - 0.3 * g[2, 3] - 0.1 * g[0, 2] * g[1, 2])


@pytest.mark.parametrize("retraction", RETRACTIONS)
@pytest.mark.parametrize("group", ["so3", "se3"])
def test_relations_4_3_between_partials_of_L_d_and_trivialized_density(retraction, group):
    """(4.3): g_k^{-1} D_k L_d by autodiff of the untrivialized density equals the formulas in
    μ, λ and D_g l̄, at every cell of a random field, to 1e-12."""
    module = {"so3": so3, "se3": se3}[group]
    tau = RETRACTIONS[retraction](module)
    if group == "se3":
        lag = LieLagrangian(heavy_rod, tau)
    else:
        base = rotor_chain(retraction=tau).density
        lag = LieLagrangian(lambda R, x, e, dt, ds: base(R, x, e, dt, ds) - dt * ds * R[0, 1] ** 2,
                            tau)
    grid = Grid(N=3, A=3, dt=0.1, ds=0.2)
    rng = np.random.default_rng(5)
    g = module.exp(jnp.asarray(0.4 * rng.standard_normal((*grid.shape, module.dim))))
    terms = np.stack([np.asarray(t) for t in trivialized_partials(lag, grid, g)])
    L = lag.untrivialized()
    n = lag.matrix_size

    @jax.jit
    @jax.vmap
    def autodiff(g0, g1, g2):
        """d/dz_k L_d(g_0 (I + z_0^), g_1 (I + z_1^), g_2 (I + z_2^)) at z = 0."""
        def f(z):
            return L(*(gk @ (jnp.eye(n) + module.hat(zk)) for gk, zk in zip((g0, g1, g2), z)),
                     grid.dt, grid.ds)
        return jax.grad(f)(jnp.zeros((3, module.dim)))

    cells = (g[:-1, :-1], g[1:, :-1], g[:-1, 1:])
    exact = autodiff(*(c.reshape(-1, n, n) for c in cells))      # (cells, 3, dim)
    exact = np.moveaxis(np.asarray(exact).reshape(grid.N, grid.A, 3, -1), 2, 0)
    size = np.abs(exact).max(axis=-1, keepdims=True)
    assert np.all(np.abs(terms - exact) <= 1e-12 * size)


def chain_start(grid, tau_group=so3):
    s = grid.positions
    R0 = so3.exp(jnp.asarray(np.stack([0.3 * s, 0 * s, 0.1 * s], -1)))
    w = np.stack([0.5 * np.sin(s), 0.3 * np.cos(2 * s), 0.2 + 0 * s], -1)
    return R0, jnp.matmul(R0, so3.exp(jnp.asarray(grid.dt * w)))


def rel(x, scale):
    return float(jnp.max(jnp.abs(x)) / jnp.max(jnp.abs(scale)))


@pytest.mark.parametrize("retraction", RETRACTIONS)
def test_time_stepping_rotor_chain_noether_and_theorem_3_13(retraction):
    lag = rotor_chain(retraction=RETRACTIONS[retraction](so3))
    grid = Grid(N=120, A=16, dt=0.01, ds=0.05)
    sol = lie_time_stepping(lag, grid, *chain_start(grid))
    r, sc = stationarity(lag, grid, sol.phi), stationarity_scale(lag, grid, sol.phi)
    assert rel(r[1:-1, 1:-1], sc) <= 1e-12            # (4.7)
    assert rel(r[1:-1, [0, -1]], sc) <= 1e-12         # (4.8) zero traction
    J = lie_momentum_maps(lag, grid, sol.phi)
    assert rel(J.sum(axis=0), jnp.abs(J).sum(axis=0)) <= 1e-12   # local Noether (3.13)
    rng = np.random.default_rng(6)
    for _ in range(10):                                           # Theorem 4.2 on rectangles
        K, L = sorted(int(x) for x in rng.choice(grid.N, 2, replace=False))
        B, C = sorted(int(x) for x in rng.choice(grid.A, 2, replace=False))
        value, scale = rectangle_sum(J, TRIANGLE, grid, (K, L, B, C))
        assert rel(value, scale) <= 1e-11
    Jm, Jp, scale = time_momenta(J)                               # Theorem 3.13: J_L conserved
    assert rel(Jp - Jp[0], scale) <= 1e-11 and rel(Jp - Jm, scale) <= 1e-11
    Nm, Np, nscale = space_momenta(J)                             # and J_N obeys (3.31)
    change = Np[grid.A - 1] - Nm[0]
    assert rel(change - space_change(J, 0, grid.A - 1), nscale) <= 1e-11
    assert rel(change, nscale) >= 1e-4


@pytest.mark.parametrize("retraction", RETRACTIONS)
def test_space_stepping_rotor_chain_conserves_J_N(retraction):
    lag = rotor_chain(retraction=RETRACTIONS[retraction](so3))
    grid = Grid(N=20, A=30, dt=0.1, ds=0.04)
    t = grid.times
    G0 = so3.exp(jnp.asarray(np.stack([0.3 * t, 0 * t, 0.1 * t], -1)))
    G1 = jnp.matmul(G0, so3.exp(jnp.asarray(grid.ds * np.stack([0.1 + 0 * t, 0.2 * np.sin(t), 0 * t], -1))))
    sol = lie_space_stepping(lag, grid, G0, G1)
    r, sc = stationarity(lag, grid, sol.phi), stationarity_scale(lag, grid, sol.phi)
    assert rel(r[1:-1, 1:-1], sc) <= 1e-12 and rel(r[[0, -1], 1:-1], sc) <= 1e-12  # (4.7), (4.9)
    J = lie_momentum_maps(lag, grid, sol.phi)
    Nm, Np, nscale = space_momenta(J)
    assert rel(Np - Np[0], nscale) <= 1e-11
    Jm, Jp, scale = time_momenta(J)
    change = Jp[grid.N - 1] - Jm[0]
    assert rel(change - time_change(J, 0, grid.N - 1), scale) <= 1e-11
    assert rel(change, scale) >= 1e-4


def test_heavy_rod_with_clamped_end_solves_the_dcel_and_breaks_noether():
    """With a g-dependent potential and a prescribed (moving) end the DCEL still holds, and
    the momentum map is not conserved: the test can see a broken symmetry."""
    tau = Cayley(se3)
    lag = LieLagrangian(heavy_rod, tau)
    grid = Grid(N=30, A=8, dt=0.005, ds=0.05)
    s = grid.positions
    g0 = se3.from_rotation_translation(jnp.broadcast_to(jnp.eye(3), (grid.A + 1, 3, 3)),
                                       jnp.stack([0 * s, 0 * s, s], -1))
    g1 = jnp.matmul(g0, se3.cay(jnp.asarray(grid.dt * np.array([0.2, 0.0, 0.1, 0.0, 0.05, 0.0]))))
    clamp = lambda t: np.asarray(se3.cay(jnp.asarray([0.0, 0.0, 0.3 * t, 0.0, 0.0, 0.0])))  # noqa: E731
    g0 = g0.at[0].set(clamp(0.0))
    g1 = g1.at[0].set(clamp(grid.dt))
    sol = lie_time_stepping(lag, grid, g0, g1, left=clamp)
    np.testing.assert_allclose(sol.phi[5, 0], clamp(5 * grid.dt), atol=1e-15)
    r, sc = stationarity(lag, grid, sol.phi), stationarity_scale(lag, grid, sol.phi)
    assert rel(r[1:-1, 1:-1], sc) <= 1e-12 and rel(r[1:-1, -1], sc) <= 1e-12
    Jm, Jp, scale = time_momenta(lie_momentum_maps(lag, grid, sol.phi))
    assert rel(Jp - Jp[0], scale) >= 1e-6


def test_bad_input_and_failure():
    lag = rotor_chain()
    grid = Grid(N=10, A=5, dt=0.1, ds=0.1)
    with pytest.raises(ValueError, match=r"g0 must have shape \(6, 3, 3\)"):
        lie_time_stepping(lag, grid, np.zeros((5, 3, 3)), np.zeros((6, 3, 3)))
    with pytest.raises(ValueError, match="not split"):
        LieLagrangian(lambda g, x, e, dt, ds: jnp.sum(x * e), Cayley(so3))
    with pytest.raises(ValueError, match="must return a scalar"):
        LieLagrangian(lambda g, x, e, dt, ds: x, Cayley(so3))
    # space stepping far outside its stability range fails with the node and keeps the slices
    grid = Grid(N=20, A=30, dt=0.05, ds=0.05)
    t = grid.times
    G0 = so3.exp(jnp.asarray(np.stack([0.3 * t, 0 * t, 0.1 * t], -1)))
    G1 = jnp.matmul(G0, so3.exp(jnp.asarray(grid.ds * np.stack([0.1 + 0 * t, 0.2 * np.sin(t), 0 * t], -1))))
    with pytest.raises(NewtonError) as info:
        lie_space_stepping(lag, grid, G0, G1)
    j, a = info.value.node
    assert info.value.phi.shape == (grid.N + 1, a + 1, 3, 3)
    assert f"(j, a) = ({j}, {a})" in str(info.value)


def test_del_of_lie_evolution_lagrangians_are_the_rows_and_columns_of_4_6():
    """The DEL of L̄_d (N̄_d), through its untrivialized form L_d(g^j, g^{j+1}), are the rows
    (columns) of the stationarity array (4.6), on a random field."""
    from msvi.lie.evolution import lie_space_lagrangian, lie_time_lagrangian, trivialized_gradient

    tau = Cayley(se3)
    lag = LieLagrangian(heavy_rod, tau)
    grid = Grid(N=4, A=3, dt=0.1, ds=0.2)
    rng = np.random.default_rng(9)
    g = se3.exp(jnp.asarray(0.3 * rng.standard_normal((*grid.shape, 6))))
    r = np.asarray(stationarity(lag, grid, g))
    L, Nd = lie_time_lagrangian(lag, grid), lie_space_lagrangian(lag, grid)

    def xi_of(g0, g1, step):
        return tau.tau_inv(se3.compose(se3.inverse(g0), g1)) / step

    # each derivative compiled as one program (op by op, its many small operations would
    # each be compiled on their own)
    j = 2  # D_1 L_d(g^j, g^{j+1}) + D_2 L_d(g^{j-1}, g^j), trivialized at g^j
    row = jax.jit(lambda g: trivialized_gradient(
        lambda h: L(j, h, xi_of(h[:-1], g[j + 1, :-1], grid.dt))
        + L(j - 1, g[j - 1], xi_of(g[j - 1, :-1], h[:-1], grid.dt)), g[j], se3))(g)
    assert np.abs(np.asarray(row) - r[j]).max() <= 1e-12 * np.abs(r[j]).max()
    a = 1
    col = jax.jit(lambda g: trivialized_gradient(
        lambda h: Nd(a, h, xi_of(h[:-1], g[:-1, a + 1], grid.ds))
        + Nd(a - 1, g[:, a - 1], xi_of(g[:-1, a - 1], h[:-1], grid.ds)), g[:, a], se3))(g)
    assert np.abs(np.asarray(col) - r[:, a]).max() <= 1e-12 * np.abs(r[:, a]).max()
