"""Where a march of a group field stands after a chunk of steps: what its progress reports
and checkpoints hold, and what resumes it exactly (:class:`MarchState`, the triangle march's;
the rectangle's extends it, :mod:`msvi.lie.rectangle_march_state`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..grid import Grid

__all__ = ["MarchState", "check_resume_arrays"]


@dataclasses.dataclass(frozen=True, eq=False)
class MarchState:
    """Where a time march stands after a chunk of steps: all it needs to go on exactly.

    ``level``: the levels ``g^0..g^level`` are computed (the last node of ``g^level`` is still
    to be corrected by the next step when the side ``a = A`` is natural, (4.8)); ``g``:
    ``(level+1, A+1, n, n)``; ``xi``: ``(level, A, dim)`` the velocities solved for;
    ``residual``, ``iterations``: ``(level-1,)`` per step; ``carried``: the march's own state
    ``(g^{level-1}, g^level, Ad*_{τ(Δt ξ^{level-1})} μ^{level-1})``. Passing it as ``resume``
    continues the march with the very operations an uninterrupted run performs, so a resumed
    run ends bit for bit where the uninterrupted one does.
    """

    level: int
    g: np.ndarray
    xi: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    carried: tuple[np.ndarray, np.ndarray, np.ndarray]

    def arrays(self) -> dict[str, np.ndarray]:
        """The state as named arrays (e.g. for ``numpy.savez``); inverse of :meth:`from_arrays`."""
        return {"level": np.asarray(self.level), "g": self.g, "xi": self.xi,
                "residual": self.residual, "iterations": self.iterations,
                "g_prev": self.carried[0], "g_cur": self.carried[1], "m_prev": self.carried[2]}

    @classmethod
    def from_arrays(cls, arrays) -> MarchState:
        try:
            level = int(arrays["level"])
            return cls(level, np.asarray(arrays["g"]), np.asarray(arrays["xi"]),
                       np.asarray(arrays["residual"]), np.asarray(arrays["iterations"]),
                       tuple(np.asarray(arrays[k]) for k in ("g_prev", "g_cur", "m_prev")))
        except KeyError as exc:
            raise ValueError(f"not a march state: the array {exc.args[0]!r} is missing") from None


def check_resume_arrays(state: MarchState, grid: Grid, n: int, xi_shape: tuple,
                        carried: dict[str, tuple]) -> None:
    """The arrays of a march state to resume on ``grid``: a level in ``1..N-1``; ``g``,
    ``residual``, ``iterations`` of that level, ``xi`` ``(level, *xi_shape)``, the ``carried``
    arrays of the given names and shapes; all finite. Raises ``ValueError`` naming the first
    array that is not (used by the triangle and the rectangle marches)."""
    A, N, level = grid.A, grid.N, state.level
    if not 1 <= level < N:
        raise ValueError(f"resume: the state is at level {level}, outside 1..N-1 = 1..{N - 1}")
    want = {"g": (level + 1, A + 1, n, n), "xi": (level, *xi_shape), "residual": (level - 1,),
            "iterations": (level - 1,)}
    for key, shape in want.items():
        if getattr(state, key).shape != shape:
            raise ValueError(f"resume: {key} has shape {getattr(state, key).shape}, expected "
                             f"{shape} for level {level} on this grid")
    if len(state.carried) != len(carried):
        raise ValueError(f"resume: carried has {len(state.carried)} arrays, expected "
                         f"{len(carried)} {tuple(carried)}")
    for (name, shape), x in zip(carried.items(), state.carried, strict=True):
        if np.shape(x) != shape:
            raise ValueError(f"resume: {name} has shape {np.shape(x)}, expected {shape}")
    for name, x in (("g", state.g), ("xi", state.xi), *zip(carried, state.carried)):
        if not np.isfinite(x).all():
            index = tuple(int(i) for i in np.argwhere(~np.isfinite(x))[0])
            raise ValueError(f"resume: {name} has a non-finite value at index {index}")
