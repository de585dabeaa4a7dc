"""The unrolled elimination of many small systems agrees with LAPACK and meets its backward
error bound, including systems that need row swaps."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from msvi.solvers.small_solve import UNROLL_MAX, solve_small

#: the solve as the marches run it, one compiled program per shape (op by op, each of its
#: operations compiles a program of its own for every shape)
compiled_solve = jax.jit(solve_small)

EPS = np.finfo(np.float64).eps


@settings(max_examples=12, deadline=None)
@given(m=st.integers(1, UNROLL_MAX + 2), batch=st.integers(1, 5), seed=st.integers(0, 2**31))
def test_backward_error_is_that_of_gaussian_elimination(m, batch, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(batch, m, m))
    a[:, 0, 0] = 0.0 if m > 1 else a[:, 0, 0]       # the first pivot needs a row swap
    b = rng.normal(size=(batch, m))
    x = np.asarray(compiled_solve(jnp.asarray(a), jnp.asarray(b)))
    r = np.einsum("bij,bj->bi", a, x) - b
    # normwise backward error |r| / (|A| |x| + |b|), a small multiple of ε for a stable solver
    back = np.abs(r).max(axis=1) / (np.abs(a).sum(axis=2).max(axis=1) * np.abs(x).max(axis=1)
                                     + np.abs(b).max(axis=1))
    assert back.max() <= 16 * m * EPS
    ref = np.linalg.solve(a, b[..., None])[..., 0]
    cond = np.linalg.cond(a).max()
    assert np.abs(x - ref).max() <= 64 * m * EPS * cond * np.abs(ref).max()


def test_permutation_and_batch_shapes():
    p = np.eye(6)[[3, 0, 5, 1, 4, 2]]                  # zero on every diagonal entry
    b = np.arange(1.0, 7.0)
    x = np.asarray(solve_small(jnp.asarray(p), jnp.asarray(b)))
    np.testing.assert_array_equal(x, p.T @ b)
    a = np.broadcast_to(np.eye(3) * 2.0, (4, 5, 3, 3))
    assert solve_small(jnp.asarray(a), jnp.ones((4, 5, 3))).shape == (4, 5, 3)
    with pytest.raises(ValueError, match=r"a \(4, 3, 3\) and b \(4, 2\)"):
        solve_small(jnp.ones((4, 3, 3)), jnp.ones((4, 2)))


def test_singular_system_gives_non_finite_values():
    a = jnp.asarray([[[1.0, 2.0], [2.0, 4.0]]])
    assert not np.all(np.isfinite(np.asarray(solve_small(a, jnp.ones((1, 2))))))
