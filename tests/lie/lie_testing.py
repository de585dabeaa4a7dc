"""Shared strategies, random elements and error checks for the tests of msvi.lie.

Errors are measured relative to the size of the quantities: for an identity ``a = b`` on one
batch element, ``max|a - b| <= tol * scale`` with ``scale`` the size of the quantity (for a
product, the bound ``||A||_inf ||B||_max`` on its entries). ``tol`` is 1e-13, and 1e-14 for
elements with ``|omega| <= 1e-8``. The worst ratio ``max|a - b| / scale`` seen per property is
kept in ``RECORD`` (see ``report_errors.py``).
"""

from __future__ import annotations

import math

import hypothesis.strategies as st
import numpy as np

import msvi  # noqa: F401  (float64)
from msvi.lie import Cayley, Exponential, se3, so3

TOL = 1e-13
TOL_TINY = 1e-14
TINY = 1e-8

CAYLEY_WMAX = 10.0
RETRACTIONS = [Cayley(so3), Cayley(se3), Exponential(so3), Exponential(se3)]
RETRACTION_IDS = [repr(r) for r in RETRACTIONS]
GROUPS = [so3, se3]
GROUP_IDS = ["so3", "se3"]

RECORD: dict[str, float] = {}

# -------------------------------------------------------------------------------------------
# strategies: a batch shape, a regime for |omega| and a seed for numpy

# Every distinct batch shape costs one XLA compilation of each jitted test function, so the
# shapes are drawn from a few of different ranks (with sizes that catch transposed axes).
BATCH_SHAPES = [(), (7,), (2, 3)]
batch_shapes = st.sampled_from(BATCH_SHAPES)
seeds = st.integers(0, 2**32 - 1)
W_REGIMES = ["zero", "tiny", "small", "unit", "large", "nearpi", "mixed"]
w_regimes = st.sampled_from(W_REGIMES)


def _magnitudes(rng, shape, regime, wmax):
    if regime == "mixed":
        picks = rng.integers(0, len(W_REGIMES) - 1, size=shape)
        out = np.empty(shape)
        for i, r in enumerate(W_REGIMES[:-1]):
            out[...] = np.where(picks == i, _magnitudes(rng, shape, r, wmax), out)
        return out
    if regime == "zero":
        return np.zeros(shape)
    if regime == "tiny":
        return 10.0 ** rng.uniform(-16, math.log10(TINY), size=shape)
    if regime == "small":
        return 10.0 ** rng.uniform(-8, 0, size=shape)
    if regime == "unit":  # around the series/closed-form switch at |omega| = 1
        return rng.uniform(0.5, 2.0, size=shape)
    if regime == "large":
        return rng.uniform(2.0, wmax, size=shape)
    if regime == "nearpi":
        return np.minimum(np.pi - 10.0 ** rng.uniform(-6, -1, size=shape), wmax)
    raise ValueError(regime)


def directions(rng, shape):
    """Unit vectors, a quarter of them signed coordinate axes."""
    n = rng.normal(size=(*shape, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    axes = np.eye(3)[rng.integers(0, 3, size=shape)] * rng.choice([-1.0, 1.0], size=(*shape, 1))
    return np.where(rng.random(size=(*shape, 1)) < 0.25, axes, n)


def random_w(rng, shape, regime, wmax):
    """``omega: (*shape, 3)`` with ``|omega|`` in the regime, ``|omega| <= wmax``."""
    return directions(rng, shape) * _magnitudes(rng, shape, regime, wmax)[..., None]


def random_v(rng, shape):
    """Translational parts, size log-uniform in [1e-3, 10], sometimes exactly 0."""
    v = rng.normal(size=(*shape, 3)) * 10.0 ** rng.uniform(-3, 1, size=(*shape, 1))
    return np.where(rng.random(size=(*shape, 1)) < 0.1, 0.0, v)


def random_xi(rng, shape, regime, dim, wmax):
    w = random_w(rng, shape, regime, wmax)
    return w if dim == 3 else np.concatenate([w, random_v(rng, shape)], axis=-1)


def wmax_of(retraction):
    """Inside the retraction's domain: rotation angle < pi."""
    return CAYLEY_WMAX if isinstance(retraction, Cayley) else np.pi - 1e-6


def rodrigues(n, theta):
    """Rotation by ``theta`` about the unit axis ``n`` (numpy, independent of msvi)."""
    K = np.zeros((*n.shape[:-1], 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -n[..., 2], n[..., 1], -n[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    c, s = np.cos(theta)[..., None, None], np.sin(theta)[..., None, None]
    return c * np.eye(3) + s * K + (1 - c) * n[..., :, None] * n[..., None, :]


def random_rotation(rng, shape, regime="mixed", angle_max=np.pi):
    """Rotation matrices with rotation angle in the regime (numpy Rodrigues)."""
    theta = _magnitudes(rng, shape, regime, angle_max)
    return rodrigues(directions(rng, shape), theta), theta


def homogeneous(R, p):
    g = np.zeros((*R.shape[:-2], 4, 4))
    g[..., :3, :3], g[..., :3, 3], g[..., 3, 3] = R, p, 1.0
    return g


def random_element(rng, group, shape, regime="mixed", angle_max=np.pi):
    """``(g, angle)``: random group elements and their rotation angles."""
    R, theta = random_rotation(rng, shape, regime, angle_max)
    if group is so3:
        return R, theta
    return homogeneous(R, random_v(rng, shape)), theta


# -------------------------------------------------------------------------------------------
# error measures


def maxabs(x, core_ndim):
    x = np.abs(np.asarray(x, dtype=float))
    return x.max(axis=tuple(range(-core_ndim, 0))) if core_ndim else x


def norm_inf(A):
    """Max row sum of ``A: (..., n, m)``."""
    return np.abs(np.asarray(A)).sum(axis=-1).max(axis=-1)


def wnorm(xi):
    """``|omega|`` of algebra elements ``(..., 3)`` or ``(..., 6)``."""
    return np.linalg.norm(np.asarray(xi)[..., :3], axis=-1)


def rotation_angle(g):
    """Rotation angle of the rotation block of ``g: (..., 3, 3)`` or ``(..., 4, 4)`` (numpy)."""
    R = np.asarray(g)[..., :3, :3]
    c = (np.trace(R, axis1=-2, axis2=-1) - 1) / 2
    u = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    return np.arctan2(np.linalg.norm(u, axis=-1) / 2, c)


def at(tree, idx):
    """Index every array of a dict of outputs at batch index ``idx``."""
    return {k: np.asarray(v)[idx] for k, v in tree.items()}


def assert_batched_equals_elementwise(batched, single, idx, name):
    """Outputs of a batched call, at ``idx``, equal those of the call on the element ``idx``."""
    for key, b in at(batched, idx).items():
        s = np.asarray(single[key])
        assert b.shape == s.shape, (name, key, b.shape, s.shape)
        atol = 2e-15 * (1 + np.abs(s).max())
        np.testing.assert_allclose(b, s, rtol=0, atol=atol, err_msg=f"{name}: {key}")


def check(tag, name, actual, expected, scale, wnorm, core_ndim):
    """Assert ``max|actual - expected| <= tol * scale`` per batch element.

    ``tag`` (a group module or a retraction) prefixes ``name`` in messages and in RECORD;
    ``wnorm`` (batch shaped) selects the tolerance: 1e-14 where ``|omega| <= 1e-8``, else 1e-13.
    """
    prefix = tag.__name__.rsplit(".", 1)[-1] if hasattr(tag, "__name__") else repr(tag)
    name = f"{prefix}: {name}"
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, (name, actual.shape, expected.shape)
    assert np.all(np.isfinite(actual)), f"{name}: non-finite values"
    err = maxabs(actual - expected, core_ndim)
    scale = np.broadcast_to(np.asarray(scale, dtype=float), err.shape)
    wnorm = np.broadcast_to(np.asarray(wnorm, dtype=float), err.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(err == 0.0, 0.0, err / scale)
    tiny = wnorm <= TINY
    for key, mask in ((name, ~tiny), (name + " [|w|<=1e-8]", tiny)):
        if np.any(mask):
            RECORD[key] = max(RECORD.get(key, 0.0), float(ratio[mask].max()))
    tol = np.where(tiny, TOL_TINY, TOL)
    bad = ~(ratio <= tol)
    if np.any(bad):
        i = tuple(np.argwhere(bad)[0])
        raise AssertionError(
            f"{name}: relative error {ratio[i]:.3e} > {tol[i]:.0e} at batch index {i} "
            f"(|omega| = {wnorm[i]:.3e}, scale = {scale[i]:.3e})"
        )
