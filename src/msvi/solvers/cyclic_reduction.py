"""Block cyclic reduction: a factorization of a block-tridiagonal matrix that is solved fast.

For ``L_a x_{a-1} + D_a x_a + U_a x_{a+1} = r_a``, ``a = 0..n-1`` (blocks ``d x d``), one step of
odd-even reduction eliminates the odd unknowns, ``x_{2i+1} = D_{2i+1}^{-1}(r_{2i+1} - L_{2i+1}
x_{2i} - U_{2i+1} x_{2i+2})``, from the even rows. With ``α_i = L_{2i} D_{2i-1}^{-1}`` and
``γ_i = U_{2i} D_{2i+1}^{-1}`` the even unknowns satisfy the block-tridiagonal system

    L'_i = -α_i L_{2i-1},   D'_i = D_{2i} - α_i U_{2i-1} - γ_i L_{2i+1},   U'_i = -γ_i U_{2i+1},
    r'_i = r_{2i} - α_i r_{2i-1} - γ_i r_{2i+1},

half the size (an odd ``n`` is padded with one decoupled identity row). After
``ceil(log2 n)`` reductions one block remains; back substitution recovers the odd unknowns
level by level. :func:`factor` stores ``D_{2i+1}^{-1}``, ``α``, ``γ`` and the odd rows' blocks
of every level (``O(n d^3)``, the inverses by LAPACK, with partial pivoting inside each
block); :func:`solve` then costs ``O(n d^2)`` in ``2 ceil(log2 n)`` vectorized stages instead
of the ``2n`` sequential stages of the block Thomas algorithm, which makes it the solver for
many right-hand sides with one matrix (a chord iteration). For ``d = 1`` the same reduction is
done on ``(n,)`` arrays (:class:`ScalarCyclicReduction`). The reduction is the Gaussian
elimination of the matrix permuted odd-first, so, like the block Thomas algorithm, it needs
non-singular reduced diagonal blocks (true for the block diagonally dominant and the
definite matrices of the marches); a singular one gives non-finite entries.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

__all__ = ["CyclicReduction", "ScalarCyclicReduction", "factor", "solve"]


class CyclicReduction(NamedTuple):
    levels: tuple        # per reduction: (D_odd^{-1}, α, γ, L_odd, U_odd), each (n_k/2, d, d)
    last: jax.Array      # (d, d) the inverse of the last reduced block


class ScalarCyclicReduction(NamedTuple):
    """:class:`CyclicReduction` for ``d = 1``: the five quantities of a reduction stacked."""
    levels: tuple        # per reduction: (5, n_k/2) rows D_odd^{-1}, α, γ, L_odd, U_odd
    last: jax.Array      # () the inverse of the last reduced value


def _mv(a, x):
    return jnp.sum(a * x[..., None, :], axis=-1)


def _mm(a, b):
    return jnp.sum(a[..., :, :, None] * b[..., None, :, :], axis=-2)


def _shift_right(x):
    """``y_i = x_{i-1}``, ``y_0 = 0``."""
    return jnp.concatenate([jnp.zeros_like(x[:1]), x[:-1]])


def factor(lower: jax.Array, diag: jax.Array,
           upper: jax.Array) -> CyclicReduction | ScalarCyclicReduction:
    """The cyclic reduction of ``tridiag(L, D, U)``, blocks ``(n, d, d)`` each (``lower[0]``
    and ``upper[n-1]`` are ignored)."""
    n, d, _ = diag.shape
    if d == 1:
        return _scalar_factor(lower[:, 0, 0], diag[:, 0, 0], upper[:, 0, 0])
    lower = lower.at[0].set(0.0)
    upper = upper.at[-1].set(0.0)
    levels = []
    while n > 1:
        if n % 2:
            pad = jnp.zeros((1, d, d), diag.dtype)
            lower = jnp.concatenate([lower, pad])
            upper = jnp.concatenate([upper, pad])
            diag = jnp.concatenate([diag, jnp.eye(d, dtype=diag.dtype)[None]])
        m = lower.shape[0] // 2
        low, dia, up = (x.reshape(m, 2, d, d) for x in (lower, diag, upper))
        inv_odd = jnp.linalg.inv(dia[:, 1])                     # D_{2i+1}^{-1}
        alpha = _mm(low[:, 0], _shift_right(inv_odd))           # L_{2i} D_{2i-1}^{-1}
        gamma = _mm(up[:, 0], inv_odd)                          # U_{2i} D_{2i+1}^{-1}
        diag = (dia[:, 0] - _mm(alpha, _shift_right(up[:, 1]))
                - _mm(gamma, low[:, 1]))
        lower = -_mm(alpha, _shift_right(low[:, 1]))
        upper = -_mm(gamma, up[:, 1])
        levels.append((inv_odd, alpha, gamma, low[:, 1], up[:, 1]))
        n = m
    return CyclicReduction(tuple(levels), jnp.linalg.inv(diag[0]))


def solve(factors: CyclicReduction | ScalarCyclicReduction, rhs: jax.Array) -> jax.Array:
    """``x: (n, d)`` with ``tridiag(L, D, U) x = rhs`` from :func:`factor`'s result."""
    if isinstance(factors, ScalarCyclicReduction):
        return _scalar_solve(factors, rhs[:, 0])[:, None]
    d = rhs.shape[1]
    odd_rhs = []
    r = rhs
    for _, alpha, gamma, _, _ in factors.levels:
        n = r.shape[0]
        if n % 2:
            r = jnp.concatenate([r, jnp.zeros((1, d), r.dtype)])
        pair = r.reshape(-1, 2, d)
        r_odd = pair[:, 1]
        odd_rhs.append((n, r_odd))
        r = pair[:, 0] - _mv(alpha, _shift_right(r_odd)) - _mv(gamma, r_odd)
    x = _mv(factors.last, r[0])[None]
    for (inv_odd, _, _, low, up), (n, r_odd) in zip(reversed(factors.levels),
                                                    reversed(odd_rhs), strict=True):
        x_next = jnp.concatenate([x[1:], jnp.zeros((1, d), x.dtype)])
        x_odd = _mv(inv_odd, r_odd - _mv(low, x) - _mv(up, x_next))
        x = jnp.stack([x, x_odd], axis=1).reshape(-1, d)[:n]
    return x


def _scalar_factor(lower, diag, upper) -> ScalarCyclicReduction:
    """:func:`factor` for ``d = 1``, on ``(n,)`` arrays: divisions in place of the batched
    ``1 x 1`` LAPACK inverses of the block form, and the diagonals of a level and the
    quantities stored per reduction each stacked in one array, which compiles to about half
    as many kernels. (Measured at ``n = 161``, one core: the block form's factorization and
    solve 35 µs, this one 2.7 µs, LAPACK's ``gtsv``, which does not store its factors, 3.8 µs.)"""
    M = jnp.stack([lower.at[0].set(0.0), diag, upper.at[-1].set(0.0)])
    levels = []
    while M.shape[1] > 1:
        if M.shape[1] % 2:
            M = jnp.concatenate([M, jnp.array([[0.0], [1.0], [0.0]], M.dtype)], axis=1)
        even, odd = (M.reshape(3, -1, 2)[..., k] for k in (0, 1))
        inv_odd = 1.0 / odd[1]
        alpha = even[0] * _shift_right(inv_odd)
        gamma = even[2] * inv_odd
        levels.append(jnp.stack([inv_odd, alpha, gamma, odd[0], odd[2]]))
        M = jnp.stack([-alpha * _shift_right(odd[0]),
                       even[1] - alpha * _shift_right(odd[2]) - gamma * odd[0],
                       -gamma * odd[2]])
    return ScalarCyclicReduction(tuple(levels), 1.0 / M[1, 0])


def _scalar_solve(factors: ScalarCyclicReduction, r):
    """:func:`solve` for ``d = 1``: ``x: (n,)``."""
    sizes, odd_rhs = [], []
    for level in factors.levels:
        sizes.append(r.shape[0])
        if r.shape[0] % 2:
            r = jnp.concatenate([r, jnp.zeros(1, r.dtype)])
        pair = r.reshape(-1, 2)
        odd_rhs.append(pair[:, 1])
        r = pair[:, 0] - level[1] * _shift_right(pair[:, 1]) - level[2] * pair[:, 1]
    x = r * factors.last
    for level, n, r_odd in zip(reversed(factors.levels), reversed(sizes), reversed(odd_rhs),
                               strict=True):
        x_next = jnp.concatenate([x[1:], jnp.zeros(1, x.dtype)])
        x_odd = level[0] * (r_odd - level[3] * x - level[4] * x_next)
        x = jnp.stack([x, x_odd], axis=1).reshape(-1)[:n]
    return x
