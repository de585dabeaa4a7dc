"""Prescribed motions of the end ``s = 0`` of a beam: ``t ↦ g_0(t) ∈ SE(3)``.

The seed's Sec. 5 drives the end with the constant body twist
``ξ_0 = (0, -0.85, 0; 0, -0.1, 0)`` (angular velocity ``ω`` [1/s], linear velocity ``v``
[m/s], in the body frame), i.e. ``g_0(t) = g_0(0) exp(t ξ_0)``. A motion that starts and
ends at rest, as the seed's zero-momentum conditions at ``t = 0, T`` require, multiplies the
twist by a window ``w(t)``. For a twist of fixed direction the body equation
``g_0^{-1} ġ_0 = w(t) ξ_0`` integrates exactly:

    g_0(t) = g_0(0) exp(θ(t) ξ_0),     θ(t) = ∫_0^t w,

and for ``w = sin²(π t / T)``, ``θ(t) = t/2 - T sin(2π t/T) / (4π)``; for
``w = sin⁴(π t / T)``, ``θ(t) = 3t/8 - T sin(2π t/T)/(4π) + T sin(4π t/T)/(32π)``.

The window ``sin⁴`` vanishes to fourth order at ``t = 0, T``: the mean velocity of the end over
the first and last steps ``Δt`` of a grid is ``O((πΔt/T)⁴)`` of the twist, against
``O((πΔt/T)²)`` for ``sin²``, and the beam is left with less vibration at ``T``; so the
discrete zero-momentum conditions (4.9) of space stepping at ``j = 0, N`` hold the better.

A table of poses ``(t_k, g_k)`` (a file of measured end motion) is interpolated along the
one-parameter subgroup between consecutive poses, ``g(t) = g_k exp(α log(g_k^{-1} g_{k+1}))``,
``α = (t - t_k)/(t_{k+1} - t_k)``: exact for a motion of constant twist between samples.

A table of body twists ``(t_k, ξ_k)``, samples of ``ξ(t) = g^{-1} ġ`` (a gyroscope and a
velocity sensor on the end), is integrated from a start pose by the second-order Magnus
(trapezoidal) rule

    g_{k+1} = g_k exp(h_k (ξ_k + ξ_{k+1}) / 2),     h_k = t_{k+1} - t_k,

and then interpolated as a pose table. It is exact for a constant twist; for a smooth twist
each step is off by ``O(h³)`` (the trapezoidal rule's error and the first commutator term of
the Magnus series, ``∝ h³ [ξ, ξ']``), so the poses over a fixed interval by ``O(h²)``.

Every motion is a value (a frozen dataclass) whose ``poses(t)`` is vectorized over an array of
times and returns ``(len(t), 4, 4)``.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from ...lie import se3

__all__ = ["EndMotion", "WindowedTwist", "PoseTable", "TwistTable", "WINDOWS"]

#: the windows ``w(t)`` on ``[0, T]`` and their integrals ``θ(t) = ∫_0^t w``
WINDOWS = ("sin2", "sin4", "none")

_exp = jax.jit(jax.vmap(se3.exp))
_log = jax.jit(jax.vmap(se3.log))


class EndMotion:
    """A prescribed motion of the end ``s = 0``: ``poses(t)`` is ``(len(t), 4, 4)``."""

    def poses(self, t) -> np.ndarray:
        raise NotImplementedError

    @property
    def duration(self) -> float:
        """The end of the time interval on which the motion is defined [s]."""
        raise NotImplementedError


@dataclasses.dataclass(frozen=True)
class WindowedTwist(EndMotion):
    """``g_0(t) = start · exp(θ(t) ξ)`` with ``θ' = w``: the constant body ``twist`` ``ξ``
    (``(ω1, ω2, ω3, v1, v2, v3)``, [1/s] and [m/s]) multiplied by the window ``w`` on
    ``[0, T]``: ``"sin2"``, ``w = sin²(πt/T)`` (the end starts and ends at rest, its
    acceleration is continuous), ``"sin4"``, ``w = sin⁴(πt/T)`` (at rest to fourth order), or
    ``"none"``, ``w = 1`` (the seed's constant twist)."""

    twist: tuple
    T: float
    window: str = "sin2"
    start: tuple | None = None

    def __post_init__(self) -> None:
        xi = tuple(float(x) for x in np.asarray(self.twist, float).ravel())
        if len(xi) != 6 or not all(math.isfinite(x) for x in xi):
            raise ValueError(f"twist must be six finite numbers (omega [1/s], v [m/s]), got "
                             f"{self.twist!r}")
        object.__setattr__(self, "twist", xi)
        T = float(self.T)
        if not (math.isfinite(T) and T > 0):
            raise ValueError(f"T must be positive and finite, got T={self.T!r}")
        object.__setattr__(self, "T", T)
        if self.window not in WINDOWS:
            raise ValueError(f"window must be one of {', '.join(WINDOWS)}, got {self.window!r}")
        if self.start is not None:
            g = np.asarray(self.start, float)
            if g.shape != (4, 4):
                raise ValueError(f"start must be a 4 x 4 pose, got shape {g.shape}")
            object.__setattr__(self, "start", tuple(map(tuple, g)))

    @property
    def duration(self) -> float:
        return self.T

    def angle(self, t) -> np.ndarray:
        """``θ(t) = ∫_0^t w``: ``t/2 - T sin(2πt/T)/(4π)`` for ``sin2``, ``t`` for ``none``."""
        t = np.asarray(t, float)
        if self.window == "none":
            return t
        x, T = np.pi * t / self.T, self.T
        if self.window == "sin4":
            return 3 * t / 8 - T * np.sin(2 * x) / (4 * np.pi) + T * np.sin(4 * x) / (32 * np.pi)
        return t / 2 - T * np.sin(2 * x) / (4 * np.pi)

    def rate(self, t) -> np.ndarray:
        """``w(t)``."""
        t = np.asarray(t, float)
        if self.window == "none":
            return np.ones_like(t)
        return np.sin(np.pi * t / self.T) ** (4 if self.window == "sin4" else 2)

    def poses(self, t) -> np.ndarray:
        theta = self.angle(np.atleast_1d(t))
        g = np.asarray(_exp(jnp.asarray(theta[:, None] * np.asarray(self.twist))))
        if self.start is not None:
            g = np.asarray(self.start) @ g
        return g


@dataclasses.dataclass(frozen=True, eq=False)
class PoseTable(EndMotion):
    """Poses ``g_k`` at increasing times ``t_k`` (``(K,)`` and ``(K, 4, 4)``), interpolated
    along the one-parameter subgroups between neighbours; defined on ``[t_0, t_{K-1}]``."""

    times: np.ndarray
    g: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.times, float)
        g = np.asarray(self.g, float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"times must be a 1-D array of at least 2 times, got shape {t.shape}")
        if g.shape != (t.size, 4, 4):
            raise ValueError(f"g must have shape ({t.size}, 4, 4), got {g.shape}")
        bad = np.flatnonzero(~(np.diff(t) > 0))
        if bad.size:
            k = int(bad[0]) + 1
            raise ValueError(f"times must increase: row {k} has t = {float(t[k])!r} after "
                             f"{float(t[k - 1])!r}")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "g", g)
        rel = np.einsum("kji,kjl->kil", g[:-1, :3, :3], g[1:, :3, :3])   # R_k^T R_{k+1}
        rel_g = np.linalg.inv(g[:-1]) @ g[1:]
        angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
        if (angle >= 0.9 * np.pi).any():
            k = int(np.flatnonzero(angle >= 0.9 * np.pi)[0])
            raise ValueError(f"the rotation between rows {k} and {k + 1} is {angle[k]:.3f} rad: "
                             f"sample the motion more finely (below 0.9 pi per row)")
        object.__setattr__(self, "_increments", np.asarray(_log(jnp.asarray(rel_g))))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def poses(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        lo, hi = self.times[0], self.times[-1]
        tol = 1e-9 * max(abs(lo), abs(hi), hi - lo)
        outside = (t < lo - tol) | (t > hi + tol)
        if outside.any():
            raise ValueError(f"time {float(t[outside][0])!r} outside the table's interval "
                             f"[{float(lo)!r}, {float(hi)!r}]")
        k = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        alpha = (t - self.times[k]) / (self.times[k + 1] - self.times[k])
        steps = np.asarray(_exp(jnp.asarray(alpha[:, None] * self._increments[k])))
        return self.g[k] @ steps


@dataclasses.dataclass(frozen=True, eq=False)
class TwistTable(EndMotion):
    """Samples ``ξ_k`` ``(K, 6)`` (``ω`` [1/s], ``v`` [m/s], body frame) of the body twist
    ``g^{-1} ġ`` of an end at increasing times ``t_k`` ``(K,)``, integrated from the pose
    ``start`` (default the identity) at ``t_0`` by the second-order Magnus rule
    ``g_{k+1} = g_k exp(h_k (ξ_k + ξ_{k+1})/2)`` (module docstring); between samples, the
    one-parameter subgroup through ``g_k`` and ``g_{k+1}`` (:class:`PoseTable`). Defined on
    ``[t_0, t_{K-1}]``."""

    times: np.ndarray
    twists: np.ndarray
    start: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.times, float)
        xi = np.asarray(self.twists, float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"times must be a 1-D array of at least 2 times, got shape {t.shape}")
        if xi.shape != (t.size, 6):
            raise ValueError(f"twists must have shape ({t.size}, 6), got {xi.shape}")
        bad = np.flatnonzero(~np.isfinite(xi).all(axis=1))
        if bad.size:
            raise ValueError(f"twists: row {int(bad[0])} is not finite: {xi[bad[0]].tolist()}")
        start = np.eye(4) if self.start is None else np.asarray(self.start, float)
        if start.shape != (4, 4):
            raise ValueError(f"start must be a 4 x 4 pose, got shape {start.shape}")
        steps = np.diff(t)
        bad = np.flatnonzero(~(steps > 0))
        if bad.size:
            k = int(bad[0]) + 1
            raise ValueError(f"times must increase: row {k} has t = {float(t[k])!r} after "
                             f"{float(t[k - 1])!r}")
        increments = np.asarray(_exp(jnp.asarray(steps[:, None] * (xi[:-1] + xi[1:]) / 2)))
        g = np.empty((t.size, 4, 4))
        g[0] = start
        for k, step in enumerate(increments):
            g[k + 1] = g[k] @ step
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "twists", xi)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "_table", PoseTable(t, g))

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def g(self) -> np.ndarray:
        """The poses ``g_k`` ``(K, 4, 4)`` at the sample times."""
        return self._table.g

    def poses(self, t) -> np.ndarray:
        return self._table.poses(t)
