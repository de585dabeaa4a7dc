"""Conditions on the sides of the grid that an evolution solver does not march across.

Time stepping marches in ``j`` and needs a condition at ``a = 0`` and ``a = A``; space stepping
marches in ``a`` and needs one at ``j = 0`` and ``j = N``. Each side is either

* :class:`Prescribed` values: a constant value, an array over the marching index, or a
  function of the marching coordinate (``t`` for time stepping, ``s`` for space stepping);
* :class:`Natural`: the condition the variational principle gives when the side is free, the
  zero-traction condition (3.5) at ``a = 0, A`` or the zero-momentum condition (3.6) at
  ``j = 0, N``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from ..grid import check_finite

__all__ = ["Prescribed", "Natural", "NATURAL", "as_condition", "prescribed_values"]


@dataclasses.dataclass(frozen=True, eq=False)
class Prescribed:
    """Dirichlet data on one side: ``values`` is a constant of the fiber shape, an array of
    shape ``(n + 1, *F)`` over the marching index, or a callable of the marching coordinate
    returning a value of the fiber shape."""

    values: Any


@dataclasses.dataclass(frozen=True)
class Natural:
    """The natural (free) condition of the variational principle on one side."""


NATURAL = Natural()


def as_condition(spec: object, side: str) -> Prescribed | Natural:
    """Accept a condition object, ``"natural"``, or raw data (taken as :class:`Prescribed`)."""
    if isinstance(spec, (Prescribed, Natural)):
        return spec
    if isinstance(spec, str):
        if spec.lower() == "natural":
            return NATURAL
        raise ValueError(f"unknown condition {spec!r} for side {side}; use 'natural' or values")
    if spec is None:
        raise ValueError(f"no condition given for side {side}")
    return Prescribed(spec)


def prescribed_values(cond: Prescribed, coords: np.ndarray, fiber_shape: tuple[int, ...],
                      side: str) -> np.ndarray:
    """The prescribed values at every level of the march, shape ``(len(coords), *F)``."""
    n = len(coords)
    values: Callable[[float], Any] | Any = cond.values
    if callable(values):
        try:
            arr = np.stack([np.asarray(values(float(c)), dtype=np.float64) for c in coords])
        except Exception as exc:
            raise ValueError(
                f"prescribed function for side {side} failed: {type(exc).__name__}: {exc}"
            ) from exc
        if arr.shape[1:] != fiber_shape:
            raise ValueError(
                f"prescribed function for side {side} must return shape {fiber_shape}, "
                f"got {arr.shape[1:]}"
            )
    else:
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape == fiber_shape:
            arr = np.broadcast_to(arr, (n, *fiber_shape))
        elif arr.shape != (n, *fiber_shape):
            raise ValueError(
                f"prescribed values for side {side} must have shape {fiber_shape} (constant) "
                f"or {(n, *fiber_shape)} (one per level), got {arr.shape}"
            )
    check_finite(arr, f"prescribed values for side {side}")
    return np.ascontiguousarray(arr)
