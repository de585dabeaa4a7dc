"""Many small dense linear systems at once: Gaussian elimination unrolled over the size.

The local Newton solves of the marches need ``A`` independent ``m x m`` systems per iteration
(``m = 1`` for a scalar field, ``6`` for SE(3)). A batched LAPACK call runs them one after
the other; for ``m <= 8`` it is cheaper to write the elimination as ``m`` steps of array
operations over the whole batch, which the compiler fuses. The algorithm is the usual one:
Gaussian elimination with partial pivoting (row swaps by the largest remaining entry of the
column), then back substitution, so its backward error is that of LAPACK's ``getrf/getrs``
(``|δA| <= c_m ε |L||U|``). A singular system gives non-finite entries, as LAPACK does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["solve_small", "UNROLL_MAX"]

UNROLL_MAX = 8
"""Largest size solved by the unrolled elimination; larger systems go to LAPACK."""


def solve_small(a: jax.Array, b: jax.Array) -> jax.Array:
    """Solve ``a x = b`` for every leading index: ``a: (..., m, m)``, ``b: (..., m)``."""
    m = a.shape[-1]
    if a.shape[-2] != m or b.shape[-1] != m or a.shape[:-2] != b.shape[:-1]:
        raise ValueError(f"solve_small takes a (..., m, m) and b (..., m) with the same batch, "
                         f"got a {a.shape} and b {b.shape}")
    if m == 1:
        return b / a[..., 0]
    if m > UNROLL_MAX:
        return jnp.linalg.solve(a, b[..., None])[..., 0]
    aug = jnp.concatenate([a, b[..., None]], axis=-1)          # (..., m, m+1)
    rows = jnp.arange(m)
    for k in range(m - 1):
        p = k + jnp.argmax(jnp.abs(aug[..., k:, k]), axis=-1)   # pivot row, (...)
        is_p = (rows == p[..., None])[..., None]                # (..., m, 1)
        row_k = aug[..., k : k + 1, :]                          # (..., 1, m+1)
        row_p = jnp.sum(jnp.where(is_p, aug, 0.0), axis=-2, keepdims=True)
        aug = jnp.where(is_p, row_k, aug)                       # row p <- row k
        aug = jnp.where((rows == k)[:, None], row_p, aug)       # row k <- row p
        factor = jnp.where((rows > k)[:, None], aug[..., :, k : k + 1] / row_p[..., :, k : k + 1],
                           0.0)
        aug = aug - factor * row_p
    x = [None] * m
    for i in range(m - 1, -1, -1):
        acc = aug[..., i, m]
        for j in range(i + 1, m):
            acc = acc - aug[..., i, j] * x[j]
        x[i] = acc / aug[..., i, i]
    return jnp.stack(x, axis=-1)
