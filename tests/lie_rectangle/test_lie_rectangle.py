"""Rectangle cells on a Lie group: the DCEL by autodiff against the closed forms (and against
(4.6)-(4.10) on triangles), the level march at round-off, the momentum maps of left
translations, local Noether and the multisymplectic form formula (3.10) on first variations."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from msvi import Grid, NewtonError
from msvi.grid import RECTANGLE, TRIANGLE
from msvi.lagrangian import DiscreteLagrangian
from msvi.lie import Cayley, Exponential, se3, so3
from msvi.lie.equations import stationarity, stationarity_scale
from msvi.lie.lagrangian import LieLagrangian
from msvi.lie.marching import lie_space_stepping, lie_time_stepping
from msvi.lie.rectangle import (
    QUADRATURES,
    LieRectangleLagrangian,
    generic_stationarity,
    rectangle_momentum_maps,
    rectangle_stationarity,
    rectangle_stationarity_scale,
    untrivialized_triangle,
)
from msvi.lie.rectangle_marching import rectangle_time_evolution
from msvi.structure.cartan import multisymplectic_form_formula
from msvi.structure.evolution import space_momenta, time_momenta

J6 = jnp.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
C6 = jnp.array([2.0, 3.0, 1.0, 5.0, 4.0, 7.0])
E6 = jnp.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
I3 = jnp.array([1.0, 2.0, 3.0])
K3 = jnp.array([1.0, 1.5, 2.0])


def heavy_rod(g, xi, eta):
    """A beam-like SE(3) Lagrangian with a g-dependent potential (not invariant)."""
    return (0.5 * jnp.sum(J6 * xi**2) - 0.5 * jnp.sum(C6 * (eta - E6) ** 2)
            - 0.3 * g[2, 3] - 0.1 * g[0, 2] * g[1, 2])


def rotor(R, xi, eta):
    """The rotor chain ``½<Iξ,ξ> - ½<Kη,η>`` on SO(3): invariant under left translations."""
    return 0.5 * jnp.sum(I3 * xi**2) - 0.5 * jnp.sum(K3 * eta**2)


def rel(x, scale):
    return float(jnp.max(jnp.abs(x)) / jnp.max(jnp.abs(scale)))


def random_field(module, grid, seed, size=0.4):
    rng = np.random.default_rng(seed)
    return module.exp(jnp.asarray(size * rng.standard_normal((*grid.shape, module.dim))))


@pytest.mark.parametrize("retraction", [Cayley, Exponential])
def test_generic_dcel_is_4_6_on_triangles(retraction):
    """The coefficient of ζ_a^j in the variation of the action along g -> g τ(ζ), by autodiff
    of the whole action, equals the assembled (4.6)-(4.10) of msvi.lie.stationarity at every
    node (interior, sides and corners) of a random field."""
    tau = retraction(se3)
    lag = LieLagrangian(lambda g, x, e, dt, ds: dt * ds * heavy_rod(g, x, e), tau)
    grid = Grid(N=4, A=3, dt=0.1, ds=0.2)
    g = random_field(se3, grid, 1)
    generic = generic_stationarity(untrivialized_triangle(lag), TRIANGLE, tau, grid, g)
    closed = stationarity(lag, grid, g)
    assert rel(generic - closed, stationarity_scale(lag, grid, g)) <= 1e-12


@pytest.mark.parametrize("quadrature, retraction", [("trapezoidal", Cayley), ("midpoint", Cayley),
                                                    ("midpoint", Exponential),
                                                    ("time-midpoint", Cayley)])
def test_rectangle_trivialized_partials_are_the_generic_dcel(quadrature, retraction):
    """The closed forms T^{pq} (μ_q, λ_p, d_pq) assembled over the four cells of each node
    equal the autodiff coefficient of ζ_a^j, on a random field and a non-invariant density."""
    tau = retraction(se3)
    lag = LieRectangleLagrangian(heavy_rod, tau, quadrature)
    grid = Grid(N=4, A=3, dt=0.1, ds=0.2)
    g = random_field(se3, grid, 2)
    generic = generic_stationarity(lag.untrivialized(), RECTANGLE, tau, grid, g)
    closed = rectangle_stationarity(lag, grid, g)
    assert rel(generic - closed, rectangle_stationarity_scale(lag, grid, g)) <= 1e-12


def test_rectangle_quadratures_on_an_invariant_density():
    """Midpoint: l at the averaged rates; trapezoidal: the corner average; time-midpoint:
    the average over the two time edges at the averaged strain; all of the same field are
    within O(Δ²) of each other, and equal for rates constant on the cell."""
    tau = Cayley(so3)
    trap = LieRectangleLagrangian(rotor, tau, "trapezoidal", invariant=True)
    mid = LieRectangleLagrangian(rotor, tau, "midpoint", invariant=True)
    x, e = jnp.array([0.3, -0.2, 0.5]), jnp.array([0.1, 0.4, -0.2])
    gs = jnp.broadcast_to(jnp.eye(3), (4, 3, 3))
    a = trap.density(gs, (x, x), (e, e), 0.1, 0.2)
    b = mid.density(gs, (x, x), (e, e), 0.1, 0.2)
    assert abs(float(a - b)) <= 1e-16 and abs(float(a - 0.02 * rotor(None, x, e))) <= 1e-16
    dx, de = jnp.array([0.05, 0.0, 0.1]), jnp.array([0.0, -0.1, 0.02])
    a = trap.density(gs, (x - dx, x + dx), (e - de, e + de), 0.1, 0.2)
    b = mid.density(gs, (x - dx, x + dx), (e - de, e + de), 0.1, 0.2)
    # the difference is the variance term ½<I dx, dx> - ½<K de, de>, times Δt Δs
    expected = 0.02 * (0.5 * jnp.sum(I3 * dx**2) - 0.5 * jnp.sum(K3 * de**2))
    assert abs(float(a - b - expected)) <= 1e-16
    # time-midpoint: the kinetic variance only (the strain averaged over the two levels)
    tm = LieRectangleLagrangian(rotor, tau, "time-midpoint", invariant=True)
    c = tm.density(gs, (x - dx, x + dx), (e - de, e + de), 0.1, 0.2)
    assert abs(float(c - b - 0.02 * 0.5 * jnp.sum(I3 * dx**2))) <= 1e-16
    assert abs(float(tm.density(gs, (x, x), (e, e), 0.1, 0.2) - 0.02 * rotor(None, x, e))) <= 1e-16
    # its transpose, the density of the space evolution, is the space-midpoint rule of the
    # swapped Lagrangian: the same value on the transposed cell
    tr = tm.transposed()
    assert tr.quadrature == "space-midpoint" and tr.transposed().quadrature == "time-midpoint"
    swapped = tr.density(gs, (e - de, e + de), (x - dx, x + dx), 0.2, 0.1)
    assert abs(float(swapped - c)) <= 1e-16


def chain_start(grid):
    s = grid.positions
    R0 = so3.exp(jnp.asarray(np.stack([0.3 * s, 0 * s, 0.1 * s], -1)))
    w = np.stack([0.5 * np.sin(s), 0.3 * np.cos(2 * s), 0.2 + 0 * s], -1)
    return R0, jnp.matmul(R0, so3.exp(jnp.asarray(grid.dt * w)))


def chart_lagrangian(lag, grid, g):
    """The density in the charts ``z -> g_a^j τ(z)`` about the solution: a vector-space
    density on the rectangle whose solution is ``z = 0``; the multisymplectic form formula is
    chart independent."""
    tau = lag.retraction
    L = lag.untrivialized()
    g = jnp.asarray(g)

    def density(z00, z10, z01, z11, dt, ds, j, a):
        return L(g[j, a] @ tau.tau(z00), g[j + 1, a] @ tau.tau(z10),
                 g[j, a + 1] @ tau.tau(z01), g[j + 1, a + 1] @ tau.tau(z11), dt, ds)

    return DiscreteLagrangian(density, (lag.dim,), cell=RECTANGLE, explicit=True,
                              name="chart")


def variations(lag, grid, g0, g1, seed, n=2):
    """The march, and ``n`` first variations ``V = (g^{-1} δg)^∨`` by forward mode."""
    evolve = jax.jit(rectangle_time_evolution(lag, grid))
    group = lag.group
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        v0 = group.hat(jnp.asarray(rng.standard_normal((grid.A + 1, lag.dim))))
        v1 = group.hat(jnp.asarray(rng.standard_normal((grid.A + 1, lag.dim))))
        (g, xi, ok), (dg, _, _) = jax.jvp(evolve, (g0, g1), (g0 @ v0, g1 @ v1))
        assert bool(ok)
        out.append(group.vee(group.compose(group.inverse(g), dg)))
    return g, xi, out


#: the cells marched by the tests (space-midpoint is time-midpoint's transpose, the density of
#: its space evolution: tested by the transposition identity below)
CELLS = tuple(q for q in QUADRATURES if q != "space-midpoint")


@pytest.fixture(scope="module", params=CELLS)
def chain(request):
    lag = LieRectangleLagrangian(rotor, Cayley(so3), request.param, invariant=True,
                                 name="rotor chain")
    grid = Grid(N=40, A=12, dt=0.01, ds=0.05)
    g0, g1 = chain_start(grid)
    g, xi, (V, W) = variations(lag, grid, g0, g1, seed=3)
    return lag, grid, g, xi, V, W


def test_chain_march_solves_the_rectangle_dcel(chain):
    """Interior rows and the natural (zero-traction) rows a = 0, A at round-off; the
    trapezoidal level of the split chain is solved node by node, the midpoint level as one
    banded system."""
    lag, grid, g, xi, _, _ = chain
    r = rectangle_stationarity(lag, grid, g, xi)
    sc = rectangle_stationarity_scale(lag, grid, g, xi)
    assert rel(r[1:-1, 1:-1], sc) <= 1e-12
    assert rel(r[1:-1, [0, -1]], sc) <= 1e-12
    assert lag.split


def test_chain_momentum_maps_and_local_noether(chain):
    """Left translations: Σ_k J^k(□) = 0 on every cell, J_L^+ (the momenta at level j+1 of
    strip j) constant in j and equal to J_L^- of the same strip, to 1e-12 relative."""
    lag, grid, g, xi, _, _ = chain
    J = rectangle_momentum_maps(lag, grid, g, xi=xi)
    assert J.shape == (4, grid.N, grid.A, 3)
    assert rel(J.sum(axis=0), jnp.abs(J).sum(axis=0)) <= 1e-13
    Jm, Jp, scale = time_momenta(J, RECTANGLE)
    assert rel(Jp - Jp[0], scale) <= 1e-12 and rel(Jp - Jm, scale) <= 1e-12
    assert rel(Jp[0], scale) >= 1e-3       # not trivially zero


def test_chain_multisymplectic_form_formula(chain):
    """(3.10) on the whole grid and on random rectangles of cells, to 1e-11 relative; a
    perturbed variation breaks it."""
    lag, grid, g, _, V, W = chain
    chart = chart_lagrangian(lag, grid, g)
    zero = jnp.zeros((*grid.shape, lag.dim))
    value, scale = multisymplectic_form_formula(chart, grid, zero, V, W)
    assert abs(float(value)) <= 1e-11 * float(scale)
    rng = np.random.default_rng(4)
    for _ in range(4):
        K, L = sorted(rng.choice(grid.N, 2, replace=False))
        B, C = sorted(rng.choice(grid.A, 2, replace=False))
        value, scale = multisymplectic_form_formula(chart, grid, zero, V, W, region=(K, L, B, C))
        assert abs(float(value)) <= 1e-11 * float(scale)
    noise = np.random.default_rng(5).standard_normal(np.shape(V))
    value, scale = multisymplectic_form_formula(chart, grid, zero, V + 1e-3 * noise, W)
    assert abs(float(value)) >= 1e-6 * float(scale)


def test_chain_space_stepping_conserves_J_N():
    """Space stepping of the transposed rectangle problem with zero momentum at j = 0, N:
    the rows at round-off and J_N^+ constant along a."""
    lag = LieRectangleLagrangian(rotor, Cayley(so3), "trapezoidal", invariant=True)
    grid = Grid(N=12, A=10, dt=0.1, ds=0.04)
    t = grid.times
    G0 = so3.exp(jnp.asarray(np.stack([0.3 * t, 0 * t, 0.1 * t], -1)))
    G1 = jnp.matmul(G0, so3.exp(jnp.asarray(
        grid.ds * np.stack([0.1 + 0 * t, 0.2 * np.sin(t), 0 * t], -1))))
    sol = lie_space_stepping(lag, grid, G0, G1)
    r = rectangle_stationarity(lag, grid, sol.phi)
    sc = rectangle_stationarity_scale(lag, grid, sol.phi)
    assert rel(r[:, 1:-1], sc) <= 1e-11          # interior and zero-momentum rows j = 0, N
    J = rectangle_momentum_maps(lag, grid, sol.phi)
    Nm, Np, scale = space_momenta(J, RECTANGLE)
    assert rel(Np - Np[0], scale) <= 1e-11 and rel(Np - Nm, scale) <= 1e-11


def test_bad_input_and_failure():
    with pytest.raises(ValueError, match="unknown rectangle quadrature 'simpson'"):
        LieRectangleLagrangian(rotor, Cayley(so3), "simpson")
    with pytest.raises(ValueError, match="must return a scalar"):
        LieRectangleLagrangian(lambda g, x, e: x, Cayley(so3))
    lag = LieRectangleLagrangian(rotor, Cayley(so3), "trapezoidal", invariant=True)
    grid = Grid(N=6, A=4, dt=0.1, ds=0.1)
    with pytest.raises(ValueError, match=r"g0 must have shape \(5, 3, 3\)"):
        lie_time_stepping(lag, grid, np.zeros((4, 3, 3)), np.zeros((5, 3, 3)))
    g0 = np.broadcast_to(np.eye(3), (5, 3, 3))
    with pytest.raises(ValueError, match="resume: got a value of type object; a trapezoidal "
                                         "rectangle march resumes from the RectangleMarchState"):
        lie_time_stepping(lag, grid, g0, g0, resume=object())
    # resume from the state after the first chunk: the same march, bit for bit
    g0, g1 = chain_start(Grid(N=6, A=4, dt=0.1, ds=0.1))
    states = []
    full = lie_time_stepping(lag, grid, g0, g1, chunk=2, on_chunk=states.append)
    assert [s.level for s in states] == [3, 5, 6]
    resumed = lie_time_stepping(lag, grid, g0, g1, chunk=2, resume=states[0])
    np.testing.assert_array_equal(resumed.phi, full.phi)
    np.testing.assert_array_equal(resumed.info["xi"], full.info["xi"])
    np.testing.assert_array_equal(resumed.residual, full.residual)
    # a level solve that cannot converge in one iteration names the node and keeps levels
    with pytest.raises(NewtonError) as info:
        lie_time_stepping(lag, grid, g0, g1, max_iter=1)
    j, a = info.value.node
    assert j == 1 and 0 <= a <= grid.A
    assert info.value.phi.shape == (2, grid.A + 1, 3, 3)
    assert f"(j, a) = ({j}, {a})" in str(info.value)


@pytest.mark.parametrize("quadrature", CELLS)
def test_heavy_rod_with_a_moving_clamp_solves_the_dcel(quadrature):
    """A g-dependent potential and a prescribed, moving end a = 0: the clamp is exact, the
    interior rows and the zero-traction row a = A hold at round-off, and the momentum map of
    the broken symmetry is not conserved."""
    tau = Cayley(se3)
    lag = LieRectangleLagrangian(heavy_rod, tau, quadrature)
    grid = Grid(N=20, A=6, dt=0.005, ds=0.05)
    s = grid.positions
    g0 = se3.from_rotation_translation(jnp.broadcast_to(jnp.eye(3), (grid.A + 1, 3, 3)),
                                       jnp.stack([0 * s, 0 * s, s], -1))
    g1 = jnp.matmul(g0, se3.cay(jnp.asarray(grid.dt * np.array([0.2, 0.0, 0.1, 0.0, 0.05, 0.0]))))
    clamp = lambda t: np.asarray(se3.cay(jnp.asarray([0.0, 0.0, 0.3 * t, 0.0, 0.0, 0.0])))
    g0, g1 = g0.at[0].set(clamp(0.0)), g1.at[0].set(clamp(grid.dt))
    sol = lie_time_stepping(lag, grid, g0, g1, left=clamp)
    np.testing.assert_array_equal(sol.phi[7, 0], clamp(7 * grid.dt))
    xi = sol.info["xi"]
    r = rectangle_stationarity(lag, grid, sol.phi, xi)
    sc = rectangle_stationarity_scale(lag, grid, sol.phi, xi)
    assert rel(r[1:-1, 1:], sc) <= 1e-12
    _, Jp, scale = time_momenta(rectangle_momentum_maps(lag, grid, sol.phi, xi=xi), RECTANGLE)
    assert rel(Jp - Jp[0], scale) >= 1e-6
