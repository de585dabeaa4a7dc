"""The rounding floor of the midpoint level solve from the strain of the new level.

The beam's rows contain the stress ``C (η̄ - E6)`` of the averaged strain, and the new strain
``η_1 = τ^{-1}(τ(Δtξ_0)^{-1} (g_00^{-1} g_01) τ(Δtξ_1))/Δs`` has the axial component
``≈ 1``, rounded to ``ε``: the axial rows are a staircase in ``ξ`` with steps of order
``ε |∂R/∂η_1|``, and no correction resolves them below that. For the midpoint cell
``l̄_d = Δt Δs l(ξ̄, η̄)``, so ``∂(λ_0/Δs)/∂η_1 = -Δt C/4`` and an interior row (two cells)
has ``Σ |∂R/∂η_1| |η_1| = Δt EA/2`` in its axial component: the floor
``4 ε Σ |∂R/∂η_1| |η_1| = 2 ε Δt EA``, which the stopping test of
:func:`msvi.solvers.banded.chord_banded` adds component by component (``noise=``).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import msvi  # noqa: F401
from msvi import Grid
from msvi.lie import lie_time_stepping
from msvi.lie import rectangle_step as rm
from msvi.models.beam import Beam, CrossSection, Material, advance, straight
from msvi.models.beam.vibration import default_time_step
from msvi.solvers.banded import block_row_sums, block_tridiagonal_dense, chord_banded, row_test

EPS = float(np.finfo(np.float64).eps)


def cantilever(A, factor, N=3):
    """The steel cantilever of docs/beam_vibration.md (clamped at s = 0, natural at s = L),
    midpoint cells, a small bending velocity growing along the beam."""
    steel = Material.steel()
    beam = Beam(steel, CrossSection.square(0.01, nu=steel.nu), quadrature="midpoint")
    ds = 0.8 / A
    dt = factor * default_time_step(beam, ds)
    grid = Grid(N=N, A=A, dt=dt, ds=ds)
    g0 = straight(grid)
    shape = np.linspace(0, 1, A + 1)[:, None]
    g1 = np.array(advance(g0, np.array([1e-3, 0, 0, 0, 1e-3, 0]) * shape, dt))
    g1[0] = g0[0]
    return beam, grid, g0, g1


def first_level(beam, grid, g0, g1, rtol=1e-12):
    lag = beam.lagrangian
    plan = rm.RectanglePlan(lag, grid, False, True, rtol, 25)
    state = rm._initial_state(plan, jnp.asarray(g0), jnp.asarray(g1))
    g, group, tau = state.g, lag.group, lag.retraction
    target_xi = tau.tau_inv(group.compose(group.inverse(g), g.at[0].set(g0[0]))) / grid.dt
    equation, blocks, _, noise = rm._banded_functions(plan, g, state.known, state.known_scale,
                                                      target_xi, state.xi_prev, grid.t0)
    guess = state.xi_prev.at[0].set(target_xi[0])
    return jax.jit(equation), jax.jit(blocks), jax.jit(noise), guess


def test_row_test_with_noise_is_component_wise():
    rng = np.random.default_rng(3)
    n, d, rtol = 7, 6, 1e-12
    e = jnp.asarray(rng.standard_normal((n, d)) * 1e-14)
    s = jnp.full(n, 1.0)
    sums = jnp.asarray(rng.uniform(1, 2, n))
    z = jnp.asarray(rng.standard_normal((n, d)))
    plain = row_test(e, s, sums, z, rtol)
    same = row_test(e, s, sums, z, rtol, jnp.zeros((n, d)))
    assert np.array_equal(np.asarray(plain[0]), np.asarray(same[0]))
    np.testing.assert_allclose(np.asarray(same[1]), np.asarray(plain[1]), rtol=1e-15)
    # a floor on component 5 only: rows whose other components pass, pass
    big = jnp.zeros((n, d)).at[:, 5].set(1.0)
    e2 = e.at[:, 5].set(0.5)
    done, rel = row_test(e2, s, sums, z, rtol, big)
    size = np.max(np.abs(np.asarray(z)), axis=1)
    near = np.maximum.reduce([size, np.r_[0, size[:-1]], np.r_[size[1:], 0]])
    floor = 4 * EPS * np.asarray(sums) * near
    others = np.max(np.abs(np.asarray(e2[:, :5])), axis=1)
    assert np.array_equal(np.asarray(done), others <= rtol + floor)
    comp = np.abs(np.asarray(e2)) / (1 + (floor[:, None] + np.asarray(big)) / rtol)
    np.testing.assert_allclose(np.asarray(rel), comp.max(axis=1), rtol=1e-15)


@pytest.mark.parametrize("factor", [1.0, 64.0])
def test_the_floor_is_the_rounding_of_the_axial_strain(factor):
    beam, grid, g0, g1 = cantilever(20, factor)
    equation, blocks, noise_of, guess = first_level(beam, grid, g0, g1)
    res = chord_banded(equation, blocks, guess, 1e-12, 25, noise=noise_of(guess))
    assert bool(np.all(res.converged))
    # without the floor the same iteration stalls on the axial staircase
    assert not bool(np.all(chord_banded(equation, blocks, guess, 1e-12, 25).converged))
    z = res.z
    e, s = (np.asarray(x) for x in equation(z))
    L, D, U = blocks(z)
    noise = np.asarray(noise_of(z))
    EA = float(beam.stiffness[5])
    # the floor of the interior axial rows is 4 ε Δt EA/2 |η_1z|, |η_1z| = 1 to 1e-8
    np.testing.assert_allclose(noise[1:-1, 5], 2 * EPS * grid.dt * EA, rtol=1e-3)
    # the other components (stresses of strains near zero) keep the strict test
    assert np.all(noise[:, :5] <= 1e-6 * noise[1:-1, 5].min())
    free = np.arange(grid.A + 1) > 0
    sums = np.asarray(block_row_sums(L, D, U))
    zmax = np.abs(np.asarray(z)).max()
    strict = 1e-12 * s + 4 * EPS * sums * zmax
    assert np.all(np.abs(e[free, :5]) <= strict[free, None])
    assert np.all(np.abs(e[free, 5]) <= strict[free] + noise[free, 5])
    # the floor bounds the roughness of the rows: below the resolution ε Δs / Δt of ξ the
    # rows deviate from their linearization by rounding only, and by less than the floor
    J = block_tridiagonal_dense(L, D, U)
    rng = np.random.default_rng(0)
    for _ in range(20):
        delta = rng.standard_normal(z.shape) * 1e-12 * (np.abs(np.asarray(z)) + 1e-12)
        delta[0] = 0.0
        e2 = np.asarray(equation(z + delta)[0])
        dev = np.abs(e2 - e - (J @ delta.ravel()).reshape(e.shape))
        assert np.all(dev[free] <= (4 * EPS * sums * zmax)[free, None] + noise[free])


def test_midpoint_cantilever_marches_at_the_explicit_step():
    """At the explicit schemes' step Δt ≈ 1e-6 s (without the floor: stops at node (1, 4),
    relative residual 1.6e-10 > rtol = 1e-12)."""
    beam, grid, g0, g1 = cantilever(20, 1.0, N=6)
    sol = lie_time_stepping(beam.lagrangian, grid, g0, g1, left=g0[0], rtol=1e-12)
    assert np.all(np.isfinite(sol.phi))
    np.testing.assert_array_equal(sol.phi[:, 0], np.broadcast_to(g0[0], sol.phi[:, 0].shape))
