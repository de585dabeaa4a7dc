r"""The rotation group SO(3) on rotation matrices.

Elements are rotation matrices ``R: (..., 3, 3)``; the Lie algebra so(3) is identified with
R^3 by the hat map, ``hat(w) x = w x x`` (cross product). Every function is functional,
jit-able, differentiable and broadcasts over leading batch axes.

Conventions shared with :mod:`msvi.lie.se3` (DESIGN.md):

* ``Ad_R = R``, ``ad_w = hat(w)``, ``Ad*_R mu = R^T mu`` (the coadjoint used in (4.3)-(4.16),
  ``<Ad*_R mu, z> = <mu, Ad_R z>``).
* Retractions ``tau`` (``exp`` and ``cay``) with right-trivialized differentials (4.1),
  ``dtau_w(eta) = (T_w tau . eta) tau(w)^{-1}``, returned as matrices ``(..., 3, 3)`` so that
  ``dtau(w) @ eta`` applies them; ``dtau_inv(w) = dtau(w)^{-1}``.

Write ``theta = |w|``, ``W = hat(w)`` (so ``W^2 = w w^T - theta^2 I``) and

    a = sin(theta)/theta,  b = (1 - cos(theta))/theta^2,  c = (theta - sin(theta))/theta^3.

Then ``exp(w) = I + a W + b W^2`` (Rodrigues), ``dexp_w = I + b W + c W^2`` and
``dexp_w^{-1} = I - W/2 + d W^2`` with ``d = (1 - (theta/2) cot(theta/2))/theta^2``. The
coefficients are evaluated as power series in ``theta^2`` for ``theta < 1`` (truncation error
far below float64 round-off) and by the closed forms otherwise; both branches of every
``jnp.where`` see a safe argument, so values and derivatives of all orders are finite and
correct at ``w = 0``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "dim",
    "hat",
    "vee",
    "identity",
    "compose",
    "inverse",
    "Ad",
    "ad",
    "coAd",
    "coad",
    "exp",
    "log",
    "cay",
    "cay_inv",
    "dexp",
    "dexp_inv",
    "dcay",
    "dcay_inv",
    "check_rotation",
]

dim = 3
"""Dimension of the Lie algebra so(3) ~ R^3."""

# ----------------------------------------------------------------------------------------
# helpers


def _float(x):
    x = jnp.asarray(x)
    if not jnp.issubdtype(x.dtype, jnp.inexact):
        x = x.astype(float)
    return x


def _check_trailing(x, trailing: tuple[int, ...], name: str, fn: str):
    if x.ndim < len(trailing) or x.shape[x.ndim - len(trailing) :] != trailing:
        expected = ", ".join(["..."] + [str(n) for n in trailing])
        raise ValueError(f"so3.{fn}: {name} must have shape ({expected}), got {x.shape}")


def _eye(batch_shape, dtype):
    return jnp.broadcast_to(jnp.eye(3, dtype=dtype), (*batch_shape, 3, 3))


def _outer(u, v):
    return u[..., :, None] * v[..., None, :]


def _sq(w):
    """``|w|^2``, shape ``(...)``."""
    return jnp.sum(w * w, axis=-1)


def _hat_hat(a, b):
    """``hat(a) hat(b) = b a^T - (a . b) I``, without a matrix product (fuses under jit)."""
    return _outer(b, a) - jnp.sum(a * b, axis=-1)[..., None, None] * jnp.eye(3, dtype=a.dtype)


def _rt_matvec(R, x):
    """``R^T x`` as an elementwise product and sum (fuses under jit)."""
    return jnp.sum(R * x[..., :, None], axis=-2)


def _hat_sq(w):
    """``hat(w)^2 = w w^T - |w|^2 I``, without a matrix product."""
    return _outer(w, w) - _sq(w)[..., None, None] * jnp.eye(3, dtype=w.dtype)


# Power series in t = theta^2, used for t < _T_SERIES; each is truncated where the first
# omitted term is below 1e-18 of the leading one at t = 1 (the closed forms are well
# conditioned for t >= 1: cancellation costs at most a few ulps there).
_T_SERIES = 1.0


def _series(n: int, weight=lambda m: 1):
    """Coefficients of ``sum_m (-1)^m weight(m) t^m / (2m+n)!``, truncated for ``t < 1``."""
    coeffs = []
    for m in range(40):
        c = (-1) ** m * weight(m) / math.factorial(2 * m + n)
        if coeffs and abs(c) < 1e-18 * abs(coeffs[0]):
            break
        coeffs.append(c)
    return tuple(coeffs)


def _horner(t, coeffs):
    out = jnp.full_like(t, coeffs[-1])
    for c in reversed(coeffs[:-1]):
        out = out * t + c
    return out


# name: (series coefficients, closed form on the safe branch as a function of (t, th, cache))
def _a(t, th, k):
    return jnp.sin(th) / th


def _b(t, th, k):
    h = 0.5 * th
    return 0.5 * (jnp.sin(h) / h) ** 2


def _c(t, th, k):
    return (1.0 - k("a")) / t


def _c2(t, th, k):
    return (0.5 - k("b")) / t


def _c3(t, th, k):
    return (3.0 * k("c") - k("b")) / (2.0 * t)


def _f(t, th, k):
    return (2.0 * k("b") - k("a")) / t


_COEFFICIENTS = {
    "a": (_series(1), _a),  # sin(th)/th
    "b": (_series(2), _b),  # (1 - cos th)/th^2
    "c": (_series(3), _c),  # (th - sin th)/th^3
    "c2": (_series(4), _c2),  # (th^2 + 2 cos th - 2)/(2 th^4) = (1/2 - b)/th^2
    # (2th - 3 sin th + th cos th)/(2 th^5) = (3c - b)/(2 th^2)
    "c3": (_series(5, lambda m: m + 1), _c3),
    "f": (_series(4, lambda m: 2 * (m + 1)), _f),  # (2b - a)/th^2
}


def _coefficients(t, names: str):
    r"""Coefficient functions of ``t = theta^2`` (each of shape ``(...)``), by space-separated
    ``names`` among

    ``a = sin th/th``, ``b = (1 - cos th)/th^2``, ``c = (th - sin th)/th^3``,
    ``c2 = (th^2 + 2 cos th - 2)/(2 th^4)``, ``c3 = (2 th - 3 sin th + th cos th)/(2 th^5)``,
    ``f = (2b - a)/th^2`` (so that ``d = f/(2b) = (1 - (th/2)cot(th/2))/th^2``).

    Power series for ``t < 1``, closed forms otherwise; the closed forms are evaluated at a safe
    argument (``t = 2`` where the series is selected), the "double where" that keeps
    derivatives finite at ``t = 0``.
    """
    small = t < _T_SERIES
    t_safe = jnp.where(small, 2.0 * _T_SERIES, t)
    th = jnp.sqrt(t_safe)
    cache: dict = {}

    def closed(name):
        if name not in cache:
            cache[name] = _COEFFICIENTS[name][1](t_safe, th, closed)
        return cache[name]

    return tuple(
        jnp.where(small, _horner(t, _COEFFICIENTS[n][0]), closed(n)) for n in names.split()
    )


# ----------------------------------------------------------------------------------------
# algebra and group


def hat(w):
    r"""Hat map ``R^3 -> so(3)``: ``hat(w) x = w x x``.

    w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "hat")
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    o = jnp.zeros_like(x)
    return jnp.stack(
        [
            jnp.stack([o, -z, y], axis=-1),
            jnp.stack([z, o, -x], axis=-1),
            jnp.stack([-y, x, o], axis=-1),
        ],
        axis=-2,
    )


def vee(W):
    r"""Inverse of :func:`hat`: ``vee(W) = (W[2,1], W[0,2], W[1,0])``.

    W: (..., 3, 3) -> (..., 3). Reads the three entries; ``W`` is assumed skew (no projection).
    """
    W = _float(W)
    _check_trailing(W, (3, 3), "W", "vee")
    return jnp.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)


def identity(batch_shape=(), dtype=None):
    r"""Identity rotations, shape ``(*batch_shape, 3, 3)``."""
    dtype = jnp.zeros((), dtype=float).dtype if dtype is None else dtype
    return _eye(tuple(batch_shape), dtype)


def compose(R1, R2):
    r"""Group product ``R1 R2``. R1: (..., 3, 3), R2: (..., 3, 3) -> broadcast (..., 3, 3)."""
    R1, R2 = _float(R1), _float(R2)
    _check_trailing(R1, (3, 3), "R1", "compose")
    _check_trailing(R2, (3, 3), "R2", "compose")
    return jnp.matmul(R1, R2)


def inverse(R):
    r"""Group inverse ``R^{-1} = R^T`` (exact for rotation matrices). R: (..., 3, 3)."""
    R = _float(R)
    _check_trailing(R, (3, 3), "R", "inverse")
    return jnp.swapaxes(R, -1, -2)


def Ad(R):
    r"""Adjoint action ``Ad_R w = R w`` as a matrix: ``Ad_R = R``. R: (..., 3, 3)."""
    R = _float(R)
    _check_trailing(R, (3, 3), "R", "Ad")
    return R


def ad(w):
    r"""Adjoint of the algebra ``ad_w eta = [w, eta] = w x eta``: ``ad_w = hat(w)``.

    w: (..., 3) -> (..., 3, 3)
    """
    return hat(w)


def coAd(R, mu):
    r"""Coadjoint action ``Ad*_R mu = Ad_R^T mu = R^T mu`` (4.3), so that
    ``<Ad*_R mu, z> = <mu, Ad_R z>``.

    R: (..., 3, 3), mu: (..., 3) -> broadcast (..., 3)
    """
    R, mu = _float(R), _float(mu)
    _check_trailing(R, (3, 3), "R", "coAd")
    _check_trailing(mu, (3,), "mu", "coAd")
    return _rt_matvec(R, mu)


def coad(w, mu):
    r"""Coadjoint of the algebra ``ad*_w mu = ad_w^T mu = mu x w``.

    w: (..., 3), mu: (..., 3) -> broadcast (..., 3)
    """
    w, mu = _float(w), _float(mu)
    _check_trailing(w, (3,), "w", "coad")
    _check_trailing(mu, (3,), "mu", "coad")
    w, mu = jnp.broadcast_arrays(w, mu)
    return jnp.cross(mu, w)


# ----------------------------------------------------------------------------------------
# exponential


def exp(w):
    r"""Exponential map (Rodrigues): ``exp(w) = I + a W + b W^2``.

    ``a = sin(th)/th``, ``b = (1 - cos th)/th^2``, ``th = |w|``, ``W = hat(w)``.
    w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "exp")
    a, b = _coefficients(_sq(w), "a b")
    return (
        _eye(w.shape[:-1], w.dtype)
        + a[..., None, None] * hat(w)
        + b[..., None, None] * _hat_sq(w)
    )


# asin(s)/s = sum_n (2n)! / (4^n (n!)^2 (2n+1)) s^(2n); used for s^2 < 0.01 (10 terms: 1e-20).
_ASIN = tuple(
    math.factorial(2 * n) / (4**n * math.factorial(n) ** 2 * (2 * n + 1)) for n in range(10)
)
_S2_SMALL = 1e-2  # sin^2(theta) below which (with cos(theta) > 0) the series branch is used
_COS_PI = -0.5  # cos(theta) below which the near-pi branch is used


def log(R):
    r"""Logarithm ``SO(3) -> {w : |w| <= pi}``, the inverse of :func:`exp`.

    With ``u = vee(R - R^T)/2 = sin(th) n`` and ``cos(th) = (tr R - 1)/2``:

    * small angles (``sin^2 th < 1e-2``, ``cos th > 0``): ``w = u asin(|u|)/|u|``, the factor
      as a power series in ``|u|^2`` (no square root: finite derivatives at ``R = I``);
    * intermediate angles: ``th = atan2(|u|, cos th)``, ``w = th u/|u|``;
    * near ``th = pi`` (``cos th < -1/2``), where ``u`` loses the axis: from the symmetric part,
      ``n n^T = ((R + R^T)/2 - cos(th) I)/(1 - cos th)``; ``+-n`` is read off the column with
      the largest diagonal entry and ``w = atan2(<n, u>, cos th) n`` (the sign of ``<n, u>`` fixes
      the orientation).

    R: (..., 3, 3) -> w: (..., 3). At exactly ``th = pi`` either of ``+-pi n`` is returned.
    """
    R = _float(R)
    _check_trailing(R, (3, 3), "R", "log")
    eye = jnp.eye(3, dtype=R.dtype)
    u = 0.5 * vee(R - jnp.swapaxes(R, -1, -2))
    cos = 0.5 * (jnp.trace(R, axis1=-2, axis2=-1) - 1.0)
    s2 = _sq(u)
    use_small = (s2 < _S2_SMALL) & (cos > 0.0)
    use_pi = cos < _COS_PI
    use_mid = ~(use_small | use_pi)

    # small angles: series, valid everywhere (a polynomial), selected only where accurate
    w_small = u * _horner(s2, _ASIN)[..., None]

    # intermediate angles, on a safe argument (s2 = 1, cos = 0 where not selected)
    s2_mid = jnp.where(use_mid, s2, 1.0)
    cos_mid = jnp.where(use_mid, cos, 0.0)
    s_mid = jnp.sqrt(s2_mid)
    w_mid = u * (jnp.arctan2(s_mid, cos_mid) / s_mid)[..., None]

    # near pi, on a safe argument (a rotation by pi about e1 where not selected)
    R_pi = jnp.where(use_pi[..., None, None], R, jnp.diag(jnp.array([1.0, -1.0, -1.0])))
    u_pi = 0.5 * vee(R_pi - jnp.swapaxes(R_pi, -1, -2))
    cos_pi = 0.5 * (jnp.trace(R_pi, axis1=-2, axis2=-1) - 1.0)
    M = (0.5 * (R_pi + jnp.swapaxes(R_pi, -1, -2)) - cos_pi[..., None, None] * eye) / (
        1.0 - cos_pi
    )[..., None, None]
    # n = M[:, k]/sqrt(M_kk) for the largest diagonal entry M_kk (>= 1/3, clamped only where
    # not selected); selected by comparisons rather than a gather
    d0, d1, d2 = (jnp.maximum(M[..., i, i], 0.25)[..., None] for i in range(3))
    n0, n1, n2 = (M[..., :, i] / jnp.sqrt(d) for i, d in enumerate((d0, d1, d2)))
    n = jnp.where((d0 >= d1) & (d0 >= d2), n0, jnp.where(d1 >= d2, n1, n2))
    # the sign of n is arbitrary; atan2(<n, u>, cos th) = +-th carries it: w = th_signed n
    w_pi = n * jnp.arctan2(jnp.sum(n * u_pi, axis=-1), cos_pi)[..., None]

    return jnp.where(
        use_small[..., None], w_small, jnp.where(use_pi[..., None], w_pi, w_mid)
    )


def dexp(w):
    r"""Right-trivialized differential of exp (4.1): ``dexp_w = I + b W + c W^2``.

    Equivalently ``sum_k ad_w^k/(k+1)!``; ``dexp_w(eta) = (T_w exp . eta) exp(w)^{-1}``.
    ``b = (1 - cos th)/th^2``, ``c = (th - sin th)/th^3``. w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "dexp")
    b, c = _coefficients(_sq(w), "b c")
    return (
        _eye(w.shape[:-1], w.dtype)
        + b[..., None, None] * hat(w)
        + c[..., None, None] * _hat_sq(w)
    )


def dexp_inv(w):
    r"""Inverse of :func:`dexp`: ``dexp_w^{-1} = I - W/2 + d W^2``,
    ``d = (1 - (th/2) cot(th/2))/th^2 = (2b - a)/(2b th^2)`` (valid for ``|w| < 2 pi``).

    w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "dexp_inv")
    b, f = _coefficients(_sq(w), "b f")
    d = f / (2.0 * b)
    return _eye(w.shape[:-1], w.dtype) - 0.5 * hat(w) + d[..., None, None] * _hat_sq(w)


# ----------------------------------------------------------------------------------------
# Cayley


def cay(w):
    r"""Cayley map ``cay(w) = (I - W/2)^{-1} (I + W/2) = I + 4/(4 + |w|^2) (W + W^2/2)``.

    Rotation angle ``2 atan(|w|/2) < pi``. w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "cay")
    k = (4.0 / (4.0 + _sq(w)))[..., None, None]
    return _eye(w.shape[:-1], w.dtype) + k * (hat(w) + 0.5 * _hat_sq(w))


def cay_inv(R):
    r"""Inverse Cayley map ``cay^{-1}(R) = vee(2/(1 + tr R) (R - R^T))``.

    Defined for rotation angles ``< pi`` (``1 + tr R > 0``). R: (..., 3, 3) -> (..., 3)
    """
    R = _float(R)
    _check_trailing(R, (3, 3), "R", "cay_inv")
    k = 2.0 / (1.0 + jnp.trace(R, axis1=-2, axis2=-1))
    return k[..., None] * vee(R - jnp.swapaxes(R, -1, -2))


def dcay(w):
    r"""Right-trivialized differential of cay (4.1): ``dcay_w = 2/(4 + |w|^2) (2I + W)``.

    (As an operator on matrices, ``dcay_w(eta) = (I - W/2)^{-1} eta (I + W/2)^{-1}``.)
    w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "dcay")
    k = (2.0 / (4.0 + _sq(w)))[..., None, None]
    return k * (2.0 * _eye(w.shape[:-1], w.dtype) + hat(w))


def dcay_inv(w):
    r"""Inverse of :func:`dcay`: ``dcay_w^{-1} = I - W/2 + w w^T/4``.

    (As an operator, ``eta -> (I - W/2) eta (I + W/2)``.) w: (..., 3) -> (..., 3, 3)
    """
    w = _float(w)
    _check_trailing(w, (3,), "w", "dcay_inv")
    return _eye(w.shape[:-1], w.dtype) - 0.5 * hat(w) + 0.25 * _outer(w, w)


# ----------------------------------------------------------------------------------------
# validation


def _as_numpy(x, name: str, shape_desc: str, trailing: tuple[int, ...]):
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be a real array of shape {shape_desc}: {err}") from None
    if arr.ndim < len(trailing) or arr.shape[arr.ndim - len(trailing) :] != trailing:
        raise ValueError(f"{name} must have shape {shape_desc}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name} contains non-finite values (NaN or inf), first at index {bad}")
    return arr


def check_rotation(R, name: str = "R", atol: float = 1e-10):
    r"""Check that ``R: (..., 3, 3)`` holds finite rotation matrices and return it.

    Raises ``ValueError`` naming ``name`` if the shape is wrong, a value is not finite, or for
    some batch element ``max |R^T R - I| > atol`` or ``|det R - 1| > atol``. This is a host-side
    check of concrete values: under JAX tracing (inside ``jit``/``grad``) it returns ``R``
    unchecked.
    """
    if isinstance(R, jax.core.Tracer):
        return R
    arr = _as_numpy(R, name, "(..., 3, 3)", (3, 3))
    orth = np.abs(np.swapaxes(arr, -1, -2) @ arr - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(arr) if arr.size else np.ones(arr.shape[:-2])
    bad = (orth > atol) | (np.abs(det - 1.0) > atol)
    if np.any(bad):
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        where = f" at batch index {idx}" if idx else ""
        raise ValueError(
            f"{name} is not a rotation matrix{where}: max |R^T R - I| = {orth[idx]:.3e}, "
            f"det R = {det[idx]:.15g} (atol = {atol:g})"
        )
    return jnp.asarray(R)


#: the functions of a group module compiled whole (:func:`_compile_whole`)
_COMPILED = ("hat", "vee", "compose", "inverse", "Ad", "ad", "coAd", "coad", "exp", "log",
             "dexp", "dexp_inv", "cay", "cay_inv", "dcay", "dcay_inv")


def _compile_whole(namespace: dict) -> None:
    """Replace the functions :data:`_COMPILED` of a group module's ``namespace`` by their
    ``jax.jit``: on concrete arrays (the set-up of initial data, checks, the diagnostics) each
    runs as one XLA program instead of operation by operation, which costs a compilation of
    every operation on its first call; inside a trace it is inlined."""
    for name in _COMPILED:
        namespace[name] = jax.jit(namespace[name])


_compile_whole(globals())
