"""The banded level solve of the midpoint rectangle march: cyclic reduction, the chord
iteration, and the level of the free beam at 160 elements at rtol = 1e-12."""

import copy
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import msvi  # noqa: F401
from msvi import Grid, NewtonError
from msvi.lie import lie_time_stepping
from msvi.lie import rectangle_step as rm
from msvi.models.beam.scenarios import SPECS, build
from msvi.solvers import cyclic_reduction
from msvi.solvers.banded import block_tridiagonal_dense, chord_banded, newton_banded


@jax.jit
def _factor_and_solve(lower, diag, upper, rhs):
    """The factors and the solve in one compiled program (op by op, every reduction level
    of every size compiles programs of its own)."""
    return cyclic_reduction.solve(cyclic_reduction.factor(lower, diag, upper), rhs)


@pytest.mark.parametrize("n", [1, 2, 7, 33, 161])
@pytest.mark.parametrize("d", [1, 6])
def test_cyclic_reduction_solves_the_block_tridiagonal_system(n, d):
    rng = np.random.default_rng(100 * n + d)
    lower = rng.standard_normal((n, d, d))
    upper = rng.standard_normal((n, d, d))
    # diagonal blocks that need row exchanges inside the block: a zero leading entry
    diag = rng.standard_normal((n, d, d)) + 6 * np.eye(d)[::-1]
    if d > 1:
        diag[:, 0, 0] = 0.0
    rhs = rng.standard_normal((n, d))
    x = np.asarray(_factor_and_solve(lower, diag, upper, rhs))
    M = block_tridiagonal_dense(lower, diag, upper)                 # lower[0], upper[-1] ignored
    assert np.abs(M @ x.ravel() - rhs.ravel()).max() <= 1e-14 * np.abs(M).max() * np.abs(x).max()
    exact = np.linalg.solve(M, rhs.ravel())
    assert np.abs(x.ravel() - exact).max() <= 1e-12 * np.linalg.cond(M) * np.abs(exact).max()


@pytest.mark.parametrize("d", [1, 2])
def test_cyclic_reduction_of_a_singular_system_is_not_finite(d):
    n = 5
    lower = upper = jnp.zeros((n, d, d))
    diag = jnp.ones((n, d, d)) - (d == 1)         # singular blocks
    x = _factor_and_solve(lower, diag, upper, jnp.ones((n, d)))
    assert not np.all(np.isfinite(np.asarray(x)))


def nonlinear_system(n, d, k, seed):
    rng = np.random.default_rng(seed)
    lower = rng.standard_normal((n, d, d))
    diag = rng.standard_normal((n, d, d)) + 6 * np.eye(d)
    upper = rng.standard_normal((n, d, d))
    M = jnp.asarray(block_tridiagonal_dense(lower, diag, upper))
    r = jnp.asarray(rng.standard_normal((n, d)))

    def equation(z):
        e = (M @ z.ravel()).reshape(n, d) + k * jnp.sin(z) - r
        return e, jnp.max(jnp.abs(r), axis=1) + jnp.max(jnp.abs(z), axis=1)

    def blocks(z):
        c = k * jnp.cos(z)
        return (jnp.asarray(lower), jnp.asarray(diag) + jax.vmap(jnp.diag)(c),
                jnp.asarray(upper))

    return equation, blocks, M


@pytest.mark.parametrize("d", [1, 3])
def test_chord_iteration_returns_the_tested_solution(d):
    n = 17
    equation, blocks, M = nonlinear_system(n, d, 0.3, 20 + d)
    res = chord_banded(equation, blocks, jnp.zeros((n, d)), 1e-12, 25)
    ref = newton_banded(equation, jnp.zeros((n, d)), 1e-12, 25)
    assert bool(jnp.all(res.converged)) and float(jnp.max(res.residual)) <= 1e-12
    # the residuals reported are those of the iterate returned
    e, s = equation(res.z)
    assert float(jnp.max(jnp.max(jnp.abs(e), axis=1) / s)) <= 1e-12
    # Newton applies one more correction: both satisfy the test, the levels agree to rtol
    assert float(jnp.max(jnp.abs(res.z - ref.z))) <= 1e-11 * float(jnp.max(jnp.abs(ref.z)))
    # a chord iteration: more evaluations than Newton's, each without a Jacobian
    assert int(res.iterations) >= int(ref.iterations)


def test_chord_iteration_refreshes_a_jacobian_that_stops_contracting():
    """With a strong nonlinearity the Jacobian at the start contracts slowly; refreshing it
    when the residual falls by less than ``refresh`` per iteration converges in fewer
    evaluations than keeping it, and to the same solution."""
    n, d = 17, 3
    equation, blocks, _ = nonlinear_system(n, d, 4.0, 7)
    z0 = jnp.full((n, d), 1.5)
    kept = chord_banded(equation, blocks, z0, 1e-12, 60, refresh=np.inf)
    fresh = chord_banded(equation, blocks, z0, 1e-12, 60)
    assert bool(jnp.all(fresh.converged))
    assert int(fresh.iterations) < int(kept.iterations)
    if bool(jnp.all(kept.converged)):
        assert float(jnp.max(jnp.abs(kept.z - fresh.z))) <= 1e-12


def test_chord_iteration_reuses_a_given_jacobian():
    """A factored Jacobian of an earlier solve is used as given (``refactor=False``) while it
    contracts, and refreshed when it does not; ``refactor=True`` is the fresh solve."""
    n, d = 17, 3
    equation, blocks, _ = nonlinear_system(n, d, 0.3, 11)
    first = chord_banded(equation, blocks, jnp.zeros((n, d)), 1e-12, 25)
    start = first.z + 1e-3 * jnp.cos(jnp.arange(n * d).reshape(n, d))
    fresh = chord_banded(equation, blocks, start, 1e-12, 25)
    reused = chord_banded(equation, blocks, start, 1e-12, 25, jacobian=first.jacobian,
                          refactor=False)
    assert bool(jnp.all(reused.converged)) and float(jnp.max(reused.residual)) <= 1e-12
    assert float(jnp.max(jnp.abs(reused.z - fresh.z))) <= 1e-11 * float(jnp.max(jnp.abs(fresh.z)))
    same = jax.tree_util.tree_map(lambda x, y: bool(jnp.array_equal(x, y)), reused.jacobian,
                                  first.jacobian)
    assert all(jax.tree_util.tree_leaves(same))          # no factorization in this solve
    again = chord_banded(equation, blocks, start, 1e-12, 25, jacobian=first.jacobian,
                         refactor=True)
    assert bool(jnp.array_equal(again.z, fresh.z))
    # a Jacobian of another system (the nonlinearity 20 times stronger) is replaced
    other, other_blocks, _ = nonlinear_system(n, d, 6.0, 11)
    wrong = chord_banded(other, other_blocks, jnp.zeros((n, d)), 1e-12, 60).jacobian
    mended = chord_banded(equation, blocks, start, 1e-12, 25, jacobian=wrong, refactor=False)
    assert bool(jnp.all(mended.converged))
    assert not bool(jnp.array_equal(mended.jacobian.row_sums, wrong.row_sums))


@pytest.mark.parametrize("d", [1, 3])
def test_unrolled_chord_steps_and_their_newton_continuation(d):
    """``unrolled`` straight-line steps reach the solution of the loop; where they do not
    suffice (a strong nonlinearity) Newton steps follow to it; a start that passes is
    returned as it is; ``first`` (rows, scales and blocks given at the start) changes
    nothing."""
    n = 17
    equation, blocks, _ = nonlinear_system(n, d, 0.3, 30 + d)
    z0 = jnp.zeros((n, d))
    loop = chord_banded(equation, blocks, z0, 1e-12, 25)
    e0, s0 = equation(z0)
    for first in (None, (e0, s0, blocks(z0))):
        straight = chord_banded(equation, blocks, z0, 1e-12, 25, unrolled=2, first=first)
        assert bool(jnp.all(straight.converged)) and float(jnp.max(straight.residual)) <= 1e-12
        scale = float(jnp.max(jnp.abs(loop.z)))
        assert float(jnp.max(jnp.abs(straight.z - loop.z))) <= 1e-11 * scale
        assert int(straight.iterations) <= int(loop.iterations)
    # the unrolled steps are the loop's steps: with as many as the loop takes, the same level
    # (to the rounding of a differently compiled program) and the same count
    steps = int(loop.iterations) - 1
    same = chord_banded(equation, blocks, z0, 1e-12, 25, unrolled=steps)
    assert float(jnp.max(jnp.abs(same.z - loop.z))) <= 1e-14 * scale
    assert int(same.iterations) == steps + 1
    again = chord_banded(equation, blocks, loop.z, 1e-12, 25, unrolled=2)
    assert bool(jnp.array_equal(again.z, loop.z)) and int(again.iterations) == 1
    strong, strong_blocks, _ = nonlinear_system(n, d, 4.0, 7)
    start = jnp.full((n, d), 1.5)
    kept = chord_banded(strong, strong_blocks, start, 1e-12, 60, unrolled=2)
    fresh = chord_banded(strong, strong_blocks, start, 1e-12, 60)
    assert bool(jnp.all(kept.converged)) and int(kept.iterations) > 3
    assert float(jnp.max(jnp.abs(kept.z - fresh.z))) <= 1e-11 * float(jnp.max(jnp.abs(fresh.z)))


def free_beam(A, steps):
    spec = copy.deepcopy(SPECS["free-beam"])
    spec["quadrature"] = "midpoint"
    spec["initial"]["strain"] = [0.3, 0.0, 0.1, 0.0, 0.0, 1.0]
    scenario = build(spec)
    ds = 0.8 / A
    dt = min(1e-4, 0.5 * ds / scenario.beam.wave_speeds["axial"])
    return dataclasses.replace(scenario, grid=Grid(N=steps, A=A, dt=dt, ds=ds))


def absolute_element_step(plan, state, rtol):
    """One step of the march with the rows computed from the absolute elements ``g^{j+1} =
    g^j τ(Δt ξ)`` (strains ``τ^{-1}(g_10^{-1} g_11)/Δs``) and Newton's method with the colored
    forward-mode Jacobian: the previous form of the banded level solve (natural sides)."""
    lag, grid = plan.lagrangian, plan.grid
    g = state.g
    eta_low = rm.level_strains(lag, g, grid.ds)

    def equation(z):
        high = rm._advance(lag, g, z, grid.dt)
        rows, scale, _, _ = rm._strip(plan, g, high, z, eta_low)
        return rows + state.known, jnp.max(scale + state.known_scale, axis=1)

    res = newton_banded(equation, state.xi_prev, rtol, plan.max_iter)
    high = rm._advance(lag, g, res.z, grid.dt)
    _, _, up, up_scale = rm._strip(plan, g, high, res.z, eta_low)
    return rm.RectangleState(high, res.z, up, up_scale), res, equation


def test_free_beam_level_at_160_elements_converges_at_rtol_1e_12():
    """The free rubber beam of the benchmark at 160 elements: every level solve converges at
    the default rtol = 1e-12, and its levels are those of Newton's method on the rows from
    the absolute elements (whose residual stalls near 1.4e-12 of the terms, the rounding of
    the translations of g^{j+1}, so it is run at rtol = 1e-11) to 1e-12."""
    steps = 3
    case = free_beam(160, steps)
    lag, grid = case.beam.lagrangian, case.grid
    g0, g1 = case.data(grid)
    sol = lie_time_stepping(lag, grid, g0, g1)            # rtol = 1e-12
    assert float(np.max(sol.residual)) <= 1e-12

    plan = rm.RectanglePlan(lag, grid, True, True, 1e-11, 25)
    state = rm._initial_state(plan, jnp.asarray(g0), jnp.asarray(g1))
    step = jax.jit(lambda s: absolute_element_step(plan, s, 1e-11)[:2])
    for j in range(1, steps):
        state, res = step(state)
        assert bool(jnp.all(res.converged))
        assert np.abs(np.asarray(state.g) - sol.phi[j + 1]).max() <= 1e-12
    # the velocities agree to the resolution of the absolute elements, ε |p| / Δt
    xi = sol.info["xi"][-1]
    assert np.abs(xi - np.asarray(state.xi_prev)).max() <= 1e-9 * np.abs(xi).max()


def test_midpoint_failure_names_the_node_and_keeps_the_levels():
    case = free_beam(20, 6)
    lag, grid = case.beam.lagrangian, case.grid
    g0, g1 = case.data(grid)
    with pytest.raises(NewtonError) as info:
        lie_time_stepping(lag, grid, g0, g1, max_iter=2)
    j, a = info.value.node
    assert j == 1 and 0 <= a <= grid.A and info.value.residual > 1e-12
    assert info.value.phi.shape == (2, grid.A + 1, 4, 4)


def arctan_system(n):
    """``atan(z_a) + 0.05 (z_{a-1} + z_{a+1}) = r_a``: Newton's method from ``z = 3``
    overshoots and diverges (the classic failure of an undamped Newton step)."""
    r = 0.5 + 0.1 * jnp.sin(jnp.arange(n, dtype=jnp.float64))[:, None]

    def equation(z):
        side = jnp.pad(z[:-1], [(1, 0), (0, 0)]) + jnp.pad(z[1:], [(0, 1), (0, 0)])
        e = jnp.arctan(z) + 0.05 * side - r
        return e, jnp.max(jnp.abs(r), axis=1) + jnp.max(jnp.abs(jnp.arctan(z)), axis=1)

    def blocks(z):
        coupling = jnp.broadcast_to(0.05 * jnp.eye(1), (n, 1, 1))
        return coupling, (1.0 / (1.0 + z ** 2))[:, :, None], coupling

    return equation, blocks


def test_globalized_iteration_converges_where_newton_diverges():
    """The natural monotonicity test cuts the overshooting Newton steps back
    (``globalized=True``) and reaches the root that Newton finds from a near start; a
    Jacobian of another system given to it is discarded at its first failed step."""
    n = 9
    equation, blocks = arctan_system(n)
    far = jnp.full((n, 1), 3.0)
    ref = newton_banded(equation, jnp.full((n, 1), 0.5), 1e-12, 40)
    plain = chord_banded(equation, blocks, far, 1e-12, 40)
    assert float(jnp.max(jnp.abs(plain.z))) >= 1e3       # diverged (atan(z) is bounded)
    res = chord_banded(equation, blocks, far, 1e-12, 40, globalized=True)
    assert bool(jnp.all(res.converged)) and bool(jnp.all(ref.converged))
    assert float(jnp.max(res.residual)) <= 1e-12
    assert float(jnp.max(jnp.abs(res.z - ref.z))) <= 1e-11
    e, s = equation(res.z)
    assert float(jnp.max(jnp.max(jnp.abs(e), axis=1) / s)) <= 1e-12
    other, other_blocks = arctan_system(n)
    stale = chord_banded(other, other_blocks, -far, 1e-12, 40, globalized=True).jacobian
    mended = chord_banded(equation, blocks, far, 1e-12, 40, globalized=True, jacobian=stale,
                          refactor=False)
    assert bool(jnp.all(mended.converged))
    assert float(jnp.max(jnp.abs(mended.z - ref.z))) <= 1e-11


@pytest.mark.parametrize("k", [0.3, 4.0])
def test_globalized_iteration_where_the_chord_iteration_contracts(k):
    """Where the plain iteration converges, the globalized one reaches the same root to
    the tolerance, at about the same number of evaluations."""
    n, d = 17, 3
    equation, blocks, _ = nonlinear_system(n, d, k, 7)
    z0 = jnp.full((n, d), 1.5 if k > 1 else 0.0)
    plain = chord_banded(equation, blocks, z0, 1e-12, 60)
    res = chord_banded(equation, blocks, z0, 1e-12, 60, globalized=True)
    assert bool(jnp.all(plain.converged)) and bool(jnp.all(res.converged))
    assert float(jnp.max(jnp.abs(res.z - plain.z))) <= 1e-11 * float(jnp.max(jnp.abs(plain.z)))
    assert int(res.iterations) <= int(plain.iterations) + 3, (res.iterations, plain.iterations)
