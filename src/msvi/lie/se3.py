r"""The special Euclidean group SE(3) on homogeneous matrices.

Elements are ``g = [[R, p], [0, 1]]: (..., 4, 4)`` (rotation ``R``, translation ``p``); the Lie
algebra se(3) has coordinates ``xi = (w, v): (..., 6)``, **angular first** as in the paper
(``E6 = (0, 0, 0, 0, 0, 1)``), with ``hat(xi) = [[hat(w), v], [0, 0]]``. Every function is
functional, jit-able, differentiable and broadcasts over leading batch axes.

Conventions (DESIGN.md):

* ``Ad_g = [[R, 0], [hat(p) R, R]]``, ``ad_xi = [[hat(w), 0], [hat(v), hat(w)]]``,
  ``Ad*_g mu = Ad_g^T mu`` so that ``<Ad*_g mu, zeta> = <mu, Ad_g zeta>`` (4.3)-(4.16).
* Retractions ``tau`` (``exp``, ``cay``) with right-trivialized differentials (4.1),
  ``dtau_xi(eta) = (T_xi tau . eta) tau(xi)^{-1}``, returned as ``(..., 6, 6)`` matrices so that
  ``dtau(xi) @ eta`` applies them, and ``dtau_inv(xi) = dtau(xi)^{-1}``; the discrete
  velocities and strains (4.2) are ``tau_inv(g_a^j^{-1} g_a^{j+1})/dt`` etc.

All differentials are block lower triangular, ``[[A, 0], [B, A']]``, in these coordinates.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from msvi.lie import so3
from msvi.lie.so3 import (_coefficients, _compile_whole, _float, _hat_hat, _hat_sq,
                          _rt_matvec, _sq)

__all__ = [
    "dim",
    "hat",
    "vee",
    "identity",
    "from_rotation_translation",
    "rotation",
    "translation",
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
    "check",
]

dim = 6
"""Dimension of the Lie algebra se(3)."""


def _check_trailing(x, trailing: tuple[int, ...], name: str, fn: str):
    if x.ndim < len(trailing) or x.shape[x.ndim - len(trailing) :] != trailing:
        expected = ", ".join(["..."] + [str(n) for n in trailing])
        raise ValueError(f"se3.{fn}: {name} must have shape ({expected}), got {x.shape}")


def _split(xi, fn):
    xi = _float(xi)
    _check_trailing(xi, (6,), "xi", fn)
    return xi[..., :3], xi[..., 3:]


def _blocks(A, B, C, D):
    """``[[A, B], [C, D]]`` from ``(..., 3, 3)`` blocks (broadcast)."""
    A, B, C, D = jnp.broadcast_arrays(A, B, C, D)
    return jnp.concatenate(
        [jnp.concatenate([A, B], axis=-1), jnp.concatenate([C, D], axis=-1)], axis=-2
    )


def _lower(A, C, D):
    """Block lower triangular ``[[A, 0], [C, D]]``."""
    return _blocks(A, jnp.zeros_like(A), C, D)


def _homogeneous(R, p):
    batch = jnp.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    R = jnp.broadcast_to(R, (*batch, 3, 3))
    p = jnp.broadcast_to(p, (*batch, 3))
    top = jnp.concatenate([R, p[..., :, None]], axis=-1)
    bottom = jnp.broadcast_to(jnp.array([0.0, 0.0, 0.0, 1.0], dtype=R.dtype), (*batch, 1, 4))
    return jnp.concatenate([top, bottom], axis=-2)


def _Rp(g, fn, name="g"):
    g = _float(g)
    _check_trailing(g, (4, 4), name, fn)
    return g[..., :3, :3], g[..., :3, 3]


# ----------------------------------------------------------------------------------------
# algebra and group


def hat(xi):
    r"""Hat map ``R^6 -> se(3)``: ``hat((w, v)) = [[hat(w), v], [0, 0]]``.

    xi: (..., 6) -> (..., 4, 4)
    """
    w, v = _split(xi, "hat")
    top = jnp.concatenate([so3.hat(w), v[..., :, None]], axis=-1)
    return jnp.concatenate([top, jnp.zeros_like(top[..., :1, :])], axis=-2)


def vee(X):
    r"""Inverse of :func:`hat`: ``vee([[W, v], [0, 0]]) = (vee(W), v)``.

    X: (..., 4, 4) -> (..., 6)
    """
    X = _float(X)
    _check_trailing(X, (4, 4), "X", "vee")
    return jnp.concatenate([so3.vee(X[..., :3, :3]), X[..., :3, 3]], axis=-1)


def identity(batch_shape=(), dtype=None):
    r"""Identity elements, shape ``(*batch_shape, 4, 4)``."""
    dtype = jnp.zeros((), dtype=float).dtype if dtype is None else dtype
    return jnp.broadcast_to(jnp.eye(4, dtype=dtype), (*tuple(batch_shape), 4, 4))


def from_rotation_translation(R, p):
    r"""``g = [[R, p], [0, 1]]``. R: (..., 3, 3), p: (..., 3) -> broadcast (..., 4, 4)."""
    R, p = _float(R), _float(p)
    _check_trailing(R, (3, 3), "R", "from_rotation_translation")
    _check_trailing(p, (3,), "p", "from_rotation_translation")
    return _homogeneous(R, p)


def rotation(g):
    r"""Rotation block ``R`` of ``g``. g: (..., 4, 4) -> (..., 3, 3)"""
    return _Rp(g, "rotation")[0]


def translation(g):
    r"""Translation ``p`` of ``g``. g: (..., 4, 4) -> (..., 3)"""
    return _Rp(g, "translation")[1]


def compose(g, h):
    r"""Group product ``g h``. g: (..., 4, 4), h: (..., 4, 4) -> broadcast (..., 4, 4)."""
    g, h = _float(g), _float(h)
    _check_trailing(g, (4, 4), "g", "compose")
    _check_trailing(h, (4, 4), "h", "compose")
    return jnp.matmul(g, h)


def inverse(g):
    r"""Group inverse ``g^{-1} = [[R^T, -R^T p], [0, 1]]``. g: (..., 4, 4)."""
    R, p = _Rp(g, "inverse")
    Rt = jnp.swapaxes(R, -1, -2)
    return _homogeneous(Rt, -_rt_matvec(R, p))


def Ad(g):
    r"""Adjoint ``Ad_g xi = vee(g hat(xi) g^{-1})``: ``Ad_g = [[R, 0], [hat(p) R, R]]``.

    g: (..., 4, 4) -> (..., 6, 6)
    """
    R, p = _Rp(g, "Ad")
    p = jnp.broadcast_to(p[..., :, None], R.shape)
    return _lower(R, jnp.cross(p, R, axis=-2), R)  # hat(p) R, column by column


def ad(xi):
    r"""Adjoint of the algebra ``ad_xi eta = vee([hat(xi), hat(eta)])``:
    ``ad_xi = [[hat(w), 0], [hat(v), hat(w)]]``.

    xi: (..., 6) -> (..., 6, 6)
    """
    w, v = _split(xi, "ad")
    W = so3.hat(w)
    return _lower(W, so3.hat(v), W)


def coAd(g, mu):
    r"""Coadjoint ``Ad*_g mu = Ad_g^T mu = (R^T (mu_w + mu_v x p), R^T mu_v)`` (4.3), so that
    ``<Ad*_g mu, zeta> = <mu, Ad_g zeta>``.

    g: (..., 4, 4), mu: (..., 6) -> broadcast (..., 6)
    """
    R, p = _Rp(g, "coAd")
    mu = _float(mu)
    _check_trailing(mu, (6,), "mu", "coAd")
    mw, mv = mu[..., :3], mu[..., 3:]
    mv_b, p_b = jnp.broadcast_arrays(mv, p)
    return jnp.concatenate([_rt_matvec(R, mw + jnp.cross(mv_b, p_b)), _rt_matvec(R, mv)], axis=-1)


def coad(xi, mu):
    r"""Coadjoint of the algebra ``ad*_xi mu = ad_xi^T mu = (mu_w x w + mu_v x v, mu_v x w)``.

    xi: (..., 6), mu: (..., 6) -> broadcast (..., 6)
    """
    w, v = _split(xi, "coad")
    mu = _float(mu)
    _check_trailing(mu, (6,), "mu", "coad")
    w, v, mw, mv = jnp.broadcast_arrays(w, v, mu[..., :3], mu[..., 3:])
    return jnp.concatenate([jnp.cross(mw, w) + jnp.cross(mv, v), jnp.cross(mv, w)], axis=-1)


# ----------------------------------------------------------------------------------------
# exponential


def exp(xi):
    r"""Exponential map ``exp(xi) = [[exp(w), J(w) v], [0, 1]]``.

    ``J(w) = I + b W + c W^2 = so3.dexp(w)`` (the SO(3) left Jacobian), ``W = hat(w)``,
    ``b = (1 - cos th)/th^2``, ``c = (th - sin th)/th^3``, ``th = |w|``.
    xi: (..., 6) -> (..., 4, 4)
    """
    w, v = _split(xi, "exp")
    a, b, c = _coefficients(_sq(w), "a b c")
    R = (
        jnp.eye(3, dtype=w.dtype)
        + a[..., None, None] * so3.hat(w)
        + b[..., None, None] * _hat_sq(w)
    )
    wxv = jnp.cross(w, v)
    p = v + b[..., None] * wxv + c[..., None] * jnp.cross(w, wxv)
    return _homogeneous(R, p)


def log(g):
    r"""Logarithm, the inverse of :func:`exp` for rotation angles ``<= pi``:
    ``log(g) = (w, J(w)^{-1} p)``, ``w = so3.log(R)``, ``J(w)^{-1} = so3.dexp_inv(w)``.

    g: (..., 4, 4) -> (..., 6)
    """
    R, p = _Rp(g, "log")
    w = so3.log(R)
    b, f = _coefficients(_sq(w), "b f")
    d = f / (2.0 * b)
    wxp = jnp.cross(w, p)
    v = p - 0.5 * wxp + d[..., None] * jnp.cross(w, wxp)
    return jnp.concatenate([w, v], axis=-1)


def _Q(w, v):
    """Lower-left block of dexp (Barfoot's ``Q(v, w)``), shape ``(..., 3, 3)``."""
    c, c2, c3 = _coefficients(_sq(w), "c c2 c3")
    W, V = so3.hat(w), so3.hat(v)
    WV = jnp.matmul(W, V)
    VW = jnp.matmul(V, W)
    WVW = jnp.matmul(WV, W)
    WWV = jnp.matmul(W, WV)
    VWW = jnp.matmul(VW, W)
    WVWW = jnp.matmul(WVW, W)
    WWVW = jnp.matmul(W, WVW)
    k = lambda x: x[..., None, None]  # noqa: E731
    return (
        0.5 * V
        + k(c) * (WV + VW + WVW)
        + k(c2) * (WWV + VWW - 3.0 * WVW)
        + k(c3) * (WVWW + WWVW)
    )


def dexp(xi):
    r"""Right-trivialized differential of exp (4.1), ``dexp_xi = sum_k ad_xi^k/(k+1)!``:

    ``dexp_xi = [[J, 0], [Q, J]]``, ``J = so3.dexp(w)``, ``W = hat(w)``, ``V = hat(v)``,

        Q = V/2 + c (WV + VW + WVW) + c2 (W^2 V + V W^2 - 3 WVW) + c3 (WVW^2 + W^2VW),

    ``c = (th - sin th)/th^3``, ``c2 = (th^2 + 2cos th - 2)/(2th^4)``,
    ``c3 = (2th - 3 sin th + th cos th)/(2th^5)`` (all as series for ``th < 1``).
    xi: (..., 6) -> (..., 6, 6)
    """
    w, v = _split(xi, "dexp")
    J = so3.dexp(w)
    return _lower(J, _Q(w, v), J)


def dexp_inv(xi):
    r"""Inverse of :func:`dexp`: ``[[Ji, 0], [-Ji Q Ji, Ji]]``, ``Ji = so3.dexp_inv(w)``.

    Valid for ``|w| < 2 pi``. xi: (..., 6) -> (..., 6, 6)
    """
    w, v = _split(xi, "dexp_inv")
    Ji = so3.dexp_inv(w)
    return _lower(Ji, -jnp.matmul(Ji, jnp.matmul(_Q(w, v), Ji)), Ji)


# ----------------------------------------------------------------------------------------
# Cayley


def cay(xi):
    r"""Cayley map ``cay(xi) = (I - hat(xi)/2)^{-1} (I + hat(xi)/2)``, in closed form

    ``cay(w, v) = [[so3.cay(w), (I - W/2)^{-1} v], [0, 1]]``,
    ``(I - W/2)^{-1} = I + (2W + W^2)/(4 + |w|^2)``. xi: (..., 6) -> (..., 4, 4)
    """
    w, v = _split(xi, "cay")
    k = (1.0 / (4.0 + _sq(w)))[..., None]
    wxv = jnp.cross(w, v)
    p = v + k * (2.0 * wxv + jnp.cross(w, wxv))
    return _homogeneous(so3.cay(w), p)


def cay_inv(g):
    r"""Inverse Cayley map ``cay^{-1}(R, p) = (vee(2/(1 + tr R) (R - R^T)), 2 (I + R)^{-1} p)``.

    Evaluated as ``w = so3.cay_inv(R)``, ``v = (I - W/2) p`` (equal, since
    ``I + cay(w) = 2 (I - W/2)^{-1}``); needs rotation angle ``< pi``.
    g: (..., 4, 4) -> (..., 6)
    """
    R, p = _Rp(g, "cay_inv")
    w = so3.cay_inv(R)
    v = p - 0.5 * jnp.cross(w, p)
    return jnp.concatenate([w, v], axis=-1)


def dcay(xi):
    r"""Right-trivialized differential of cay (4.1), operator form
    ``eta -> (I - hat(xi)/2)^{-1} hat(eta) (I + hat(xi)/2)^{-1}``:

    ``dcay_xi = [[2/(4+|w|^2) (2I + W), 0], [V (2I + W)/(4+|w|^2), I + (2W + W^2)/(4+|w|^2)]]``.
    xi: (..., 6) -> (..., 6, 6)
    """
    w, v = _split(xi, "dcay")
    eye = jnp.eye(3, dtype=w.dtype)
    k = (1.0 / (4.0 + _sq(w)))[..., None, None]
    W, V = so3.hat(w), so3.hat(v)
    # V (2I + W) = 2V + hat(v) hat(w), written without a matrix product
    return _lower(
        k * (4.0 * eye + 2.0 * W), k * (2.0 * V + _hat_hat(v, w)), eye + k * (2.0 * W + _hat_sq(w))
    )


def dcay_inv(xi):
    r"""Inverse of :func:`dcay`, operator form ``eta -> (I - hat(xi)/2) hat(eta) (I + hat(xi)/2)``:

    ``dcay_xi^{-1} = [[I - W/2 + w w^T/4, 0], [-(1/2)(I - W/2) V, I - W/2]]``.
    xi: (..., 6) -> (..., 6, 6)
    """
    w, v = _split(xi, "dcay_inv")
    W, V = so3.hat(w), so3.hat(v)
    D = jnp.eye(3, dtype=w.dtype) - 0.5 * W
    # -(1/2)(I - W/2) V = -V/2 + hat(w) hat(v)/4, written without a matrix product
    return _lower(so3.dcay_inv(w), -0.5 * V + 0.25 * _hat_hat(w, v), D)


# ----------------------------------------------------------------------------------------
# validation


def check(g, name: str = "g", atol: float = 1e-10):
    r"""Check that ``g: (..., 4, 4)`` holds finite SE(3) elements and return it.

    Raises ``ValueError`` naming ``name`` if the shape is wrong, a value is not finite, the last
    row differs from ``(0, 0, 0, 1)`` by more than ``atol``, or the rotation block fails
    :func:`msvi.lie.so3.check_rotation`. Host-side: under JAX tracing it returns ``g`` unchecked.
    """
    if isinstance(g, jax.core.Tracer):
        return g
    arr = so3._as_numpy(g, name, "(..., 4, 4)", (4, 4))
    dev = np.abs(arr[..., 3, :] - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1)
    if np.any(dev > atol):
        idx = tuple(int(i) for i in np.argwhere(dev > atol)[0])
        where = f" at batch index {idx}" if idx else ""
        raise ValueError(
            f"{name} is not a homogeneous SE(3) matrix{where}: last row is "
            f"{arr[idx + (3,)].tolist()}, expected [0, 0, 0, 1] (atol = {atol:g})"
        )
    so3.check_rotation(arr[..., :3, :3], name=f"rotation block of {name}", atol=atol)
    return jnp.asarray(g)


_compile_whole(globals())   # one program per function and shape (so3._compile_whole)
