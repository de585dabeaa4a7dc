"""The block-tridiagonal solver and the banded Newton method of msvi.solvers.banded."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import msvi  # noqa: F401
from msvi.solvers.banded import (banded_jacobian, block_tridiagonal_dense, block_tridiagonal_solve,
                                 newton_banded)


def random_blocks(n, d, rng):
    lower = rng.standard_normal((n, d, d))
    diag = rng.standard_normal((n, d, d)) + 6 * np.eye(d)
    upper = rng.standard_normal((n, d, d))
    return lower, diag, upper


@pytest.mark.parametrize("d", [1, 2, 6])
def test_block_tridiagonal_solve_matches_the_dense_system(d):
    rng = np.random.default_rng(d)
    n = 13
    lower, diag, upper = random_blocks(n, d, rng)
    lower[0], upper[-1] = rng.standard_normal((2, d, d))  # ignored entries
    rhs = rng.standard_normal((n, d))
    x = np.asarray(block_tridiagonal_solve(*(jnp.asarray(b) for b in (lower, diag, upper)),
                                           jnp.asarray(rhs)))
    M = block_tridiagonal_dense(lower, diag, upper)
    assert np.abs(M @ x.ravel() - rhs.ravel()).max() <= 1e-14 * np.abs(M).max() * np.abs(x).max()
    # forward-mode derivative = the solve of the differentiated system
    dD = rng.standard_normal(diag.shape)
    dx = jax.jvp(lambda D: block_tridiagonal_solve(jnp.asarray(lower), D, jnp.asarray(upper),
                                                   jnp.asarray(rhs)),
                 (jnp.asarray(diag),), (jnp.asarray(dD),))[1]
    dM = block_tridiagonal_dense(np.zeros_like(lower), dD, np.zeros_like(upper))
    expected = -np.linalg.solve(M, dM @ x.ravel())
    assert np.abs(np.asarray(dx).ravel() - expected).max() <= 1e-12 * np.abs(expected).max()


@pytest.mark.parametrize("d", [1, 3])
def test_three_colored_products_recover_every_block(d):
    rng = np.random.default_rng(10 + d)
    n = 11
    lower, diag, upper = random_blocks(n, d, rng)
    M = jnp.asarray(block_tridiagonal_dense(lower, diag, upper))
    L2, D2, U2 = (np.asarray(b) for b in banded_jacobian(lambda v: (M @ v.ravel()).reshape(n, d),
                                                          n, d))
    np.testing.assert_array_equal(D2, diag)
    np.testing.assert_array_equal(L2[1:], lower[1:])
    np.testing.assert_array_equal(U2[:-1], upper[:-1])


@pytest.mark.parametrize("d", [1, 3])
def test_newton_banded_solves_a_nonlinear_tridiagonal_system(d):
    rng = np.random.default_rng(20 + d)
    n = 17
    M = jnp.asarray(block_tridiagonal_dense(*random_blocks(n, d, rng)))
    r = jnp.asarray(rng.standard_normal((n, d)))

    def equation(z):
        e = (M @ z.ravel()).reshape(n, d) + 0.3 * jnp.sin(z) - r
        return e, jnp.max(jnp.abs(r), axis=1) + jnp.max(jnp.abs(z), axis=1)

    res = newton_banded(equation, jnp.zeros((n, d)), 1e-12, 20)
    assert bool(jnp.all(res.converged)) and 3 <= int(res.iterations) <= 8
    assert float(jnp.max(res.residual)) <= 1e-12
    assert float(jnp.max(jnp.abs(equation(res.z)[0]))) <= 1e-14 * float(jnp.max(jnp.abs(M)))


def test_newton_banded_reports_rows_that_fail():
    n = 5

    def equation(z):  # row 2 has no real solution: z² + 1 = 0 (Newton wanders, finite)
        e = z - 1.0
        e = e.at[2].set(z[2] ** 2 + 1.0)
        return e, jnp.ones(n)

    res = newton_banded(equation, jnp.full((n, 1), 0.5), 1e-12, 6)
    assert int(res.iterations) == 6
    assert not bool(res.converged[2]) and bool(jnp.all(res.converged[jnp.array([0, 1, 3, 4])]))
