"""Input checks shared by the solvers."""

from __future__ import annotations

import math

import numpy as np

from ..grid import Grid, check_finite
from ..lagrangian import DiscreteLagrangian


def check_problem(lagrangian: object, grid: object) -> None:
    if not isinstance(lagrangian, DiscreteLagrangian):
        raise TypeError(f"lagrangian must be a msvi.DiscreteLagrangian, got {lagrangian!r}")
    if not isinstance(grid, Grid):
        raise TypeError(f"grid must be a msvi.Grid, got {grid!r}")


def check_slice(values: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    check_finite(arr, name)
    return arr


def check_tolerances(rtol: object, max_iter: object) -> None:
    if not isinstance(rtol, (int, float)) or not math.isfinite(rtol) or not 0 < rtol < 1:
        raise ValueError(f"rtol must be a number in (0, 1), got rtol={rtol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got max_iter={max_iter!r}")
