"""The spacetime grid of Sec. 3.1.1 and the cells its discrete Lagrangian lives on.

Nodes are ``(j, a)`` with time index ``j = 0..N`` and space index ``a = 0..A``; the node
``(j, a)`` sits at ``t = t0 + j*dt``, ``s = s0 + a*ds``. A discrete field ``phi`` on a fiber of
shape ``F`` is an array of shape ``(N+1, A+1, *F)`` indexed ``phi[j, a]``; its time slice
``phi[j]`` is the paper's ``φ^j ∈ M^{A+1}`` and its space slice ``phi[:, a]`` is ``φ_a ∈ M^{N+1}``.

A :class:`Cell` is the stencil one value of the discrete density is evaluated on. The paper's
triangle ``Δ_a^j = ((j,a), (j+1,a), (j,a+1))`` is :data:`TRIANGLE`; cells have their lower-left
(origin) vertex at ``(j, a)`` for ``j = 0..N-1``, ``a = 0..A-1``, so a grid has ``N*A`` cells of
any kind. Rectangle cells ``((j,a),(j+1,a),(j,a+1),(j+1,a+1))`` use :data:`RECTANGLE`.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np

from .pytree import register

__all__ = ["Cell", "TRIANGLE", "RECTANGLE", "Grid", "time_slice", "space_slice"]


@dataclasses.dataclass(frozen=True)
class Cell:
    """A cell of the spacetime grid, given by the offsets ``(dj, da)`` of its vertices.

    The vertex order fixes the meaning of the partial derivatives ``D_k`` of the density:
    ``D_k`` differentiates with respect to the value at ``(j + dj_k, a + da_k)``.
    """

    name: str
    offsets: tuple[tuple[int, int], ...]

    @property
    def n_vertices(self) -> int:
        return len(self.offsets)

    def transposed(self) -> Cell:
        """The same cell with the roles of time and space exchanged, ``(dj, da) -> (da, dj)``."""
        return Cell(self.name, tuple((da, dj) for dj, da in self.offsets))


TRIANGLE = Cell("triangle", ((0, 0), (1, 0), (0, 1)))
"""The paper's triangle ``Δ_a^j = ((j,a), (j+1,a), (j,a+1))`` (Sec. 3.1.1)."""

RECTANGLE = Cell("rectangle", ((0, 0), (1, 0), (0, 1), (1, 1)))
"""The rectangle ``□_a^j = ((j,a), (j+1,a), (j,a+1), (j+1,a+1))``."""


def _traced(value: object) -> bool:
    return isinstance(value, jax.core.Tracer)


def _real(value: object, name: str) -> float:
    """A concrete real number: strings, bools and complex numbers are refused, not
    converted."""
    if isinstance(value, (str, bytes, bool, complex, np.bool_)) or np.iscomplexobj(value):
        raise TypeError(f"{name} must be a real number, got {name}={value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {name}={value!r}") from None


def _positive_step(value: object, name: str) -> float:
    if _traced(value):      # a step being differentiated: checked where it is concrete
        return value  # type: ignore[return-value]
    step = _real(value, name)
    if not math.isfinite(step) or step <= 0.0:
        raise ValueError(f"{name} must be a positive finite step, got {name}={value!r}")
    return step


def _count(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {name}={value!r}")
    if value < 2:
        raise ValueError(f"{name} must be at least 2, got {name}={value}")
    return int(value)


@dataclasses.dataclass(frozen=True)
class Grid:
    """Uniform spacetime grid ``[t0, t0 + N dt] x [s0, s0 + A ds]`` (Sec. 3.1.1).

    Args:
        N: number of time steps (``N >= 2``); there are ``N + 1`` time levels.
        A: number of space steps (``A >= 2``); there are ``A + 1`` nodes per time level.
        dt: time step ``Δt > 0``.
        ds: space step ``Δs > 0``.
        t0, s0: coordinates of the node ``(0, 0)``.

    The grid is hashable, so it can be a static argument of ``jax.jit``. It is also a pytree
    whose leaves are ``dt, ds, t0, s0`` and whose static data are ``N, A``: a march compiled
    for one grid runs any other grid of the same ``N, A`` (the steps are traced values).
    Only concrete numbers are validated: a traced ``dt`` (a step being differentiated) is
    taken as it is.
    """

    N: int
    A: int
    dt: float
    ds: float
    t0: float = 0.0
    s0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "N", _count(self.N, "N"))
        object.__setattr__(self, "A", _count(self.A, "A"))
        object.__setattr__(self, "dt", _positive_step(self.dt, "dt"))
        object.__setattr__(self, "ds", _positive_step(self.ds, "ds"))
        for name in ("t0", "s0"):
            if _traced(getattr(self, name)):
                continue
            value = _real(getattr(self, name), name)
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {name}={value!r}")
            object.__setattr__(self, name, value)
        for origin, step, count, coord in (("t0", "dt", "N", "times"),
                                           ("s0", "ds", "A", "positions")):
            x0, h, n = getattr(self, origin), getattr(self, step), getattr(self, count)
            if _traced(x0) or _traced(h):
                continue
            if not math.isfinite(abs(x0) + n * h):
                raise ValueError(f"the {coord} {origin} + {count} {step} overflow: {origin}="
                                 f"{x0!r}, {count}={n}, {step}={h!r}")

    @property
    def T(self) -> float:
        """Duration ``N dt``."""
        return self.N * self.dt

    @property
    def L(self) -> float:
        """Length ``A ds``."""
        return self.A * self.ds

    @property
    def shape(self) -> tuple[int, int]:
        """Node shape ``(N + 1, A + 1)``."""
        return (self.N + 1, self.A + 1)

    @property
    def times(self) -> np.ndarray:
        """``t_j = t0 + j dt`` for ``j = 0..N``, shape ``(N + 1,)``."""
        return self.t0 + self.dt * np.arange(self.N + 1)

    @property
    def positions(self) -> np.ndarray:
        """``s_a = s0 + a ds`` for ``a = 0..A``, shape ``(A + 1,)``."""
        return self.s0 + self.ds * np.arange(self.A + 1)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, s)`` node coordinates, each of shape ``(N + 1, A + 1)``."""
        return np.meshgrid(self.times, self.positions, indexing="ij")

    def transposed(self) -> Grid:
        """The grid with time and space exchanged: the space-evolution view of Sec. 3.2.2."""
        return Grid(N=self.A, A=self.N, dt=self.ds, ds=self.dt, t0=self.s0, s0=self.t0)

    def with_steps(self, N: int) -> Grid:
        """The same grid with ``N`` time steps."""
        return dataclasses.replace(self, N=N)

    def check_field(self, phi: object, fiber_shape: tuple[int, ...], name: str = "phi") -> np.ndarray:
        """Validate a discrete field: shape ``(N+1, A+1, *fiber_shape)`` and finite values."""
        if isinstance(phi, (str, bytes)) or np.iscomplexobj(phi):
            raise TypeError(f"{name} must be an array of real numbers, got "
                            f"{'a complex array' if np.iscomplexobj(phi) else repr(phi)}")
        arr = np.asarray(phi)
        expected = (*self.shape, *fiber_shape)
        if arr.shape != expected:
            raise ValueError(
                f"{name} must have shape (N+1, A+1, *fiber_shape) = {expected}, got {arr.shape}"
            )
        check_finite(arr, name)
        return arr


register(Grid, data=("dt", "ds", "t0", "s0"), static=("N", "A"))


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise ``ValueError`` naming ``name`` and the first non-finite entry of ``arr``."""
    if not np.issubdtype(arr.dtype, np.number):
        raise TypeError(f"{name} must be numeric, got dtype {arr.dtype}")
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name} has a non-finite value {float(arr[index])} at index {index}")


def time_slice(phi, j: int):
    """The time slice ``φ^j = phi[j]``, shape ``(A + 1, *F)``."""
    return phi[j]


def space_slice(phi, a: int):
    """The space slice ``φ_a = phi[:, a]``, shape ``(N + 1, *F)``."""
    return phi[:, a]
