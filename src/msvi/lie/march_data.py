"""The data of a march on a Lie group, checked on the host: the first two levels (slices)
and the prescribed side values (group elements, the retraction's domain)."""

from __future__ import annotations

import numpy as np

from ..grid import Grid
from ..solvers.boundary import Natural
from .lagrangian import LieLagrangian

__all__ = ["check_elements", "check_march_data", "check_retraction_domain", "side_values"]


def side_values(lag: LieLagrangian, grid: Grid, cond, side: str) -> np.ndarray:
    """The elements of side ``side`` at every level, ``(N+1, n, n)`` (identities on a natural
    side), checked: a constant element, an array over the marching index or a function of
    the marching coordinate."""
    n = lag.matrix_size
    if isinstance(cond, Natural):
        return np.broadcast_to(np.eye(n), (grid.N + 1, n, n)).copy()
    values = cond.values
    if callable(values):
        arr = np.stack([np.asarray(values(float(t)), dtype=np.float64) for t in grid.times])
    else:
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape == (n, n):  # one element for every level: checked once
            check_elements(lag, arr, f"prescribed values for side {side}")
            return np.ascontiguousarray(np.broadcast_to(arr, (grid.N + 1, n, n)))
    if arr.shape != (grid.N + 1, n, n):
        raise ValueError(f"prescribed values for side {side} must be a group element ({n}, {n}), "
                         f"an array ({grid.N + 1}, {n}, {n}) or a function of the marching "
                         f"coordinate; got shape {arr.shape}")
    check_elements(lag, arr, f"prescribed values for side {side}")
    return np.ascontiguousarray(arr)


def check_elements(lag: LieLagrangian, x, name: str) -> np.ndarray:
    """Validate group elements: SE(3) (last row, rotation block) or SO(3) matrices."""
    group = lag.group
    if lag.dim == 6:
        group.check(x, name=name)
    else:
        group.check_rotation(x, name=name)
    return np.asarray(x, dtype=np.float64)


def check_retraction_domain(lag: LieLagrangian, a, b, name: str) -> None:
    """``τ^{-1}(a^{-1} b)`` must exist: for the Cayley map the relative rotation angle must be
    below π (``1 + tr R > 0``)."""
    if type(lag.retraction).__name__ != "Cayley":
        return
    Ra = np.asarray(a)[..., :3, :3]
    Rb = np.asarray(b)[..., :3, :3]
    margin = 1.0 + np.einsum("...ij,...ij->...", Ra, Rb)  # 1 + tr(Ra^T Rb)
    if np.any(margin <= 1e-8):
        idx = tuple(int(i) for i in np.argwhere(margin <= 1e-8)[0])
        angle = float(np.degrees(np.arccos(np.clip((margin[idx] - 2.0) / 2.0, -1, 1))))
        raise ValueError(f"{name} at index {idx}: the relative rotation is {angle:.1f} degrees, "
                         f"outside the domain of the Cayley map (angles below 180 degrees)")


def check_march_data(lag, grid: Grid, g0, g1, level_name: str):
    """The two given levels as float64 arrays ``(A+1, n, n)``, checked: shapes, group
    elements, and both retraction domains (between the levels and between neighbours)."""
    n = lag.matrix_size
    for name, x in (("g0", g0), ("g1", g1)):
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (grid.A + 1, n, n):
            raise ValueError(f"{name} must have shape {(grid.A + 1, n, n)}, got {x.shape}")
        check_elements(lag, x, name)
    g0, g1 = np.asarray(g0, dtype=np.float64), np.asarray(g1, dtype=np.float64)
    check_retraction_domain(lag, g0, g1, f"g0 -> g1 ({level_name} step)")
    check_retraction_domain(lag, g0[:-1], g0[1:], "g0 (neighbouring nodes)")
    return g0, g1
