"""The result of a solver."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..grid import Grid

__all__ = ["Solution"]


@dataclasses.dataclass(frozen=True)
class Solution:
    """A discrete field on a grid and how it was obtained.

    Attributes:
        phi: the field, shape ``(N+1, A+1, *F)``, indexed ``phi[j, a]``.
        grid: the spacetime grid.
        method: ``"time stepping"``, ``"space stepping"`` or ``"spacetime"``.
        residual: largest relative residual of the equations solved, per step of a march
            (shape ``(N-1,)`` or ``(A-1,)``) or per Newton iteration of a global solve.
        iterations: Newton iterations, per step of a march or in total for a global solve.
        info: further figures of the solve (e.g. the condition estimate of a global solve).
    """

    phi: np.ndarray
    grid: Grid
    method: str
    residual: np.ndarray
    iterations: np.ndarray
    info: dict = dataclasses.field(default_factory=dict)
