"""Where a rectangle march stands after a chunk of steps (progress reports, checkpoints,
resumption)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..grid import Grid
from .march_state import MarchState, check_resume_arrays
from .rectangle import LieRectangleLagrangian

__all__ = ["RectangleMarchState", "check_rectangle_resume"]

_CARRIED = ("g_cur", "xi_prev", "known", "known_scale")   # the fields of the state, saved as


@dataclasses.dataclass(frozen=True, eq=False)
class RectangleMarchState(MarchState):
    """Where a rectangle march stands after a chunk of steps: a
    :class:`~msvi.lie.march_state.MarchState` (``level``, ``g``, ``residual``, ``iterations``,
    ``arrays()`` / ``from_arrays()``, as for the triangle) with the rectangle's own data.

    ``xi``: ``(level, A+1, dim)``, the velocities of every time edge solved for; ``carried``:
    ``(g^level, ξ^{level-1}, K, |K|)`` with ``K_a = T^{10}(□_a^{level-1}) +
    T^{11}(□_{a-1}^{level-1})`` the partials of the last strip that enter the rows of level
    ``level`` (computed once, at the velocities solved for: that is what makes the momentum
    balance telescope) and ``|K|`` the magnitudes of their terms; ``quadrature``:
    ``"trapezoidal"``, ``"midpoint"``, ``"time-midpoint"`` or ``"space-midpoint"``;
    ``direction``: ``"time"`` or ``"space"`` (a space march's state is that of the
    transposed march: ``level`` is the slice ``a`` reached, ``g`` is indexed ``[a, j]``).
    ``resume=state`` continues the march with the very operations an uninterrupted run
    performs, so it ends bit for bit where that run ends. ``substeps``: ``(level,)``, the
    parts each step was taken in (``1``, or more where a failed level solve was retaken in
    parts: the march's ``max_halvings``); ``None`` for a march without that fallback.
    """

    quadrature: str = "trapezoidal"
    direction: str = "time"
    substeps: np.ndarray | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """Named arrays (``numpy.savez``), with ``cell = "rectangle"``; inverse of
        :meth:`from_arrays`."""
        return {"level": np.asarray(self.level), "g": self.g, "xi": self.xi,
                "residual": self.residual, "iterations": self.iterations,
                "cell": np.asarray("rectangle"), "quadrature": np.asarray(self.quadrature),
                "direction": np.asarray(self.direction),
                **({} if self.substeps is None else {"substeps": self.substeps}),
                **{k: v for k, v in zip(_CARRIED, self.carried, strict=True)}}

    @classmethod
    def from_arrays(cls, arrays) -> RectangleMarchState:
        try:
            if str(arrays["cell"]) != "rectangle":
                raise ValueError(f"not a rectangle march state: cell = {str(arrays['cell'])!r}")
            return cls(int(arrays["level"]), np.asarray(arrays["g"]), np.asarray(arrays["xi"]),
                       np.asarray(arrays["residual"]), np.asarray(arrays["iterations"]),
                       tuple(np.asarray(arrays[k]) for k in _CARRIED),
                       str(arrays["quadrature"]), str(arrays["direction"]),
                       np.asarray(arrays["substeps"]) if "substeps" in arrays else None)
        except KeyError as exc:
            raise ValueError(f"not a rectangle march state: the array {exc.args[0]!r} is "
                             f"missing") from None


def check_rectangle_resume(state, lag: LieRectangleLagrangian, grid: Grid, direction: str, g0, g1):
    """``state`` must be a :class:`RectangleMarchState` of this march: same quadrature and
    direction, shapes of this grid, a level in ``1..N-1`` and the given first two levels."""
    quadrature = lag.quadrature
    if not isinstance(state, RectangleMarchState):
        what = ("the state of a triangle march" if isinstance(state, MarchState)
                else f"a value of type {type(state).__name__}")
        raise ValueError(f"resume: got {what}; a {quadrature} rectangle march resumes from the "
                         f"RectangleMarchState its on_chunk received")
    if state.quadrature != quadrature:
        raise ValueError(f"resume: the state is of a {state.quadrature!r} rectangle march, "
                         f"this march uses quadrature {quadrature!r}")
    if state.direction != direction:
        raise ValueError(f"resume: the state is of a {state.direction} march, this is a "
                         f"{direction} march")
    A, n, d = grid.A, lag.matrix_size, lag.dim
    check_resume_arrays(state, grid, n, (A + 1, d),
                        dict(zip(_CARRIED, [(A + 1, n, n), (A + 1, d), (A + 1, d), (A + 1, d)],
                                 strict=True)))
    if state.substeps is not None:
        parts = np.asarray(state.substeps)
        if parts.shape != (state.level,) or not np.all(parts >= 1):
            raise ValueError(f"resume: substeps must be {state.level} counts >= 1 (one per "
                             f"step), got shape {parts.shape}")
    if not (np.array_equal(state.g[0], g0) and np.array_equal(state.g[1], g1)):
        raise ValueError("resume: the state's first two levels differ from g0, g1")
