"""What the progress callback of a march receives after a chunk of steps, for every stepper
that does not report more (:class:`Progress`; the marches of group fields report their whole
state, :class:`msvi.lie.march_state.MarchState`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Progress"]


class Progress(NamedTuple):
    """What ``on_chunk`` of a vector-space march receives after each chunk: the levels
    ``0..level`` are computed (march frame); ``residual``, ``iterations``: those of the steps
    ``1..level-1``; ``field``: the levels ``0..level`` themselves, ``(level+1, A+1, *F)`` in
    the march frame (a view of the march's own array: copy what is kept beyond the call)."""

    level: int
    residual: np.ndarray
    iterations: np.ndarray
    field: np.ndarray | None = None
