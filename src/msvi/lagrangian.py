"""Discrete Lagrangian densities on vector-space fibers ``M = R^F`` (Sec. 3.1.1).

A density is one JAX function of the values at the vertices of a cell, e.g. the triangle
``Δ_a^j = ((j,a), (j+1,a), (j,a+1))``:

    L_d(y0, y1, y2, dt, ds)              autonomous density
    L_d(y0, y1, y2, dt, ds, j, a)        explicit dependence on the cell (explicit=True)

with ``y0 = φ_a^j``, ``y1 = φ_a^{j+1}``, ``y2 = φ_{a+1}^j``, each of the fiber shape ``F``; on
the rectangle (:data:`msvi.grid.RECTANGLE`) a fourth value ``y3 = φ_{a+1}^{j+1}`` follows
(:mod:`msvi.quadrature` builds both kinds from a continuous Lagrangian). The
value approximates ``∫_{□_a^j} L(φ, ∂_t φ, ∂_s φ) dt ds``, so a density usually carries the factor
``dt*ds``. Its partial derivatives ``D_1, D_2, D_3`` in (3.2) come from automatic
differentiation, vectorized over all cells of a grid.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .grid import TRIANGLE, Cell, Grid
from .pytree import register

__all__ = ["DiscreteLagrangian"]

Density = Callable[..., Any]


def _as_fiber_shape(fiber_shape: object) -> tuple[int, ...]:
    if isinstance(fiber_shape, (int, np.integer)):
        fiber_shape = (int(fiber_shape),)
    try:
        shape = tuple(int(n) for n in fiber_shape)  # type: ignore[union-attr]
    except TypeError:
        raise TypeError(f"fiber_shape must be a tuple of ints, got {fiber_shape!r}") from None
    if any(n < 1 for n in shape):
        raise ValueError(f"fiber_shape must have positive sizes, got {shape}")
    return shape


@dataclasses.dataclass(frozen=True, eq=False)
class DiscreteLagrangian:
    """A discrete Lagrangian density ``L_d`` on the cells of a spacetime grid.

    Args:
        density: ``density(y0, y1, y2, dt, ds)`` returning a scalar, or with
            ``explicit=True`` ``density(y0, y1, y2, dt, ds, j, a)``; one argument per vertex of
            ``cell``.
        fiber_shape: shape ``F`` of the field values; ``()`` for a scalar field.
        cell: the cell the density lives on (default: the paper's triangle).
        explicit: whether the density depends on the cell indices ``(j, a)``.
        split: whether the density is a sum ``K(y0, y1) + P(y0, y2)`` of a part on the time
            edge and a part on the space edge, i.e. ``∂²L_d/∂y1∂y2 = 0``. Then each time
            (space) step decouples into independent local solves, one per node, done in one
            vectorized Newton iteration. ``None`` detects it from the exact autodiff mixed
            derivative at random points.
        name: a label for reports.
        params: the model's parameters, any pytree of arrays (e.g. ``{"c": 1.0, "m": 0.5}``),
            or ``None``. With parameters the density takes them as its last argument,
            ``density(y0, y1, y2, dt, ds, params)`` (``..., j, a, params)`` when explicit).

    Instances compare by identity and are hashable, so they can be static ``jit`` arguments.
    A density is also a pytree (:mod:`msvi.pytree`): its leaves are ``params``, its static
    data the function, fiber shape, cell and flags. The marches take it as data, so a march
    compiled for one density runs every density of the same function and new ``params``
    without compiling again, and derivatives with respect to ``params`` flow through them.
    """

    density: Density
    fiber_shape: tuple[int, ...] = ()
    cell: Cell = TRIANGLE
    explicit: bool = False
    split: bool | None = None
    name: str = "density"
    params: Any = None

    def __post_init__(self) -> None:
        if not callable(self.density):
            raise TypeError(f"density must be callable, got {self.density!r}")
        object.__setattr__(self, "fiber_shape", _as_fiber_shape(self.fiber_shape))
        if not isinstance(self.cell, Cell):
            raise TypeError(f"cell must be a msvi.grid.Cell, got {self.cell!r}")
        self._check_scalar()
        if self.split is None:
            with jax.ensure_compile_time_eval():   # concrete, even inside a jit trace
                object.__setattr__(self, "split", self._detect_split())

    # -- evaluation -------------------------------------------------------------------------

    @property
    def fiber_size(self) -> int:
        """``m = prod(F)``, the number of real components of a field value."""
        return math.prod(self.fiber_shape)

    def __call__(self, *values, dt, ds, j=0, a=0):
        """``L_d`` at one cell: ``values`` are the vertex values, each of shape ``F``."""
        if len(values) != self.cell.n_vertices:
            raise TypeError(
                f"{self.name} on a {self.cell.name} takes {self.cell.n_vertices} vertex values, "
                f"got {len(values)}"
            )
        if self.explicit:
            return self.density(*values, dt, ds, j, a, *self.extra)
        return self.density(*values, dt, ds, *self.extra)

    @property
    def extra(self) -> tuple:
        """The trailing arguments of the density: ``(params,)``, or ``()`` without them."""
        return () if self.params is None else (self.params,)

    def with_params(self, params) -> DiscreteLagrangian:
        """The same density with other parameters (not checked again: the structure is the
        same; ``params`` may be traced values)."""
        return with_params(self, params)

    def flat(self) -> Callable[..., jax.Array]:
        """``L_d(y_0, ..., y_{n-1}, dt, ds, j, a)`` on flattened values ``y_k: (m,)``."""
        shape = self.fiber_shape
        density, explicit, extra = self.density, self.explicit, self.extra

        def f(*args):
            *ys, dt, ds, j, a = args
            ys = [jnp.reshape(y, shape) for y in ys]
            out = (density(*ys, dt, ds, j, a, *extra) if explicit
                   else density(*ys, dt, ds, *extra))
            return jnp.asarray(out, dtype=jnp.float64).reshape(())

        return f

    def transposed(self) -> DiscreteLagrangian:
        """(Cached: the same object on every call, so compiled solvers are reused.)"""
        return cached_transpose(self)

    def _make_transposed(self) -> DiscreteLagrangian:
        """The density seen by the space evolution: time and space exchanged (Sec. 3.2.2).

        With ``(j', a') = (a, j)`` the vertex at offset ``(dj, da)`` sits at ``(da, dj)``. For
        a cell whose set of offsets is symmetric (the triangle and the rectangle) the
        transposed density lives on the same cell, with the vertices permuted:
        ``L'_d(y'_0..y'_{n-1}; dt', ds', j', a') = L_d(y'_{π(0)}..y'_{π(n-1)}; ds', dt', a', j')``
        where ``π(k)`` is the vertex of the cell at the offset ``(da_k, dj_k)``.

        * triangle ``((0,0),(1,0),(0,1))``: ``π = (0, 2, 1)``, vertices 2 and 3 exchanged,
          ``L'_d(y0, y1, y2) = L_d(y0, y2, y1)``;
        * rectangle ``((0,0),(1,0),(0,1),(1,1))``: ``π = (0, 2, 1, 3)``,
          ``L'_d(y0, y1, y2, y3) = L_d(y0, y2, y1, y3)``.
        """
        offsets = self.cell.offsets
        swapped_offsets = [(da, dj) for dj, da in offsets]
        if sorted(swapped_offsets) != sorted(offsets):
            raise NotImplementedError(
                f"transposition of {self.cell.name} densities: the cell {offsets} is not "
                f"symmetric under (dj, da) -> (da, dj)")
        perm = tuple(offsets.index(o) for o in swapped_offsets)
        return replaced(self, density=Transposed(self.density, perm, self.explicit),
                        name=f"{self.name} (transposed)")

    # -- checks -----------------------------------------------------------------------------

    def _probe_args(self, values):
        return (*values, 0.37, 0.61, 0, 0)

    def _check_scalar(self) -> None:
        y = jax.ShapeDtypeStruct((self.fiber_size,), jnp.float64)
        shape = self.fiber_shape
        density, explicit, extra = self.density, self.explicit, self.extra

        def raw(*args):
            *ys, dt, ds, j, a = args
            ys = [jnp.reshape(v, shape) for v in ys]
            return (density(*ys, dt, ds, j, a, *extra) if explicit
                    else density(*ys, dt, ds, *extra))

        try:
            out = jax.eval_shape(raw, *self._probe_args([y] * self.cell.n_vertices))
        except Exception as exc:  # the user's function failed to trace
            raise ValueError(
                f"density {self.name!r} failed to evaluate on values of fiber shape "
                f"{self.fiber_shape}: {type(exc).__name__}: {exc}"
            ) from exc
        if not hasattr(out, "shape") or tuple(out.shape) != ():
            got = getattr(out, "shape", type(out).__name__)
            raise ValueError(f"density {self.name!r} must return a scalar, got shape {got}")
        if not jnp.issubdtype(out.dtype, jnp.floating):
            raise ValueError(f"density {self.name!r} must return a real float, got {out.dtype}")

    def _detect_split(self) -> bool:
        """Whether ``∂²L_d/∂y1∂y2`` vanishes identically (triangle cells only).

        Autodiff of a sum ``K(y0,y1) + P(y0,y2)`` gives an exact zero mixed derivative, so the
        test is exact for split densities; a non-split density would need its mixed derivative
        to vanish at three random points to be misclassified.
        """
        if self.cell is not TRIANGLE:
            return False
        f = self.flat()
        mixed = jax.jacfwd(jax.grad(f, argnums=1), argnums=2)
        rng = np.random.default_rng(20161)
        for _ in range(3):
            ys = [jnp.asarray(rng.standard_normal(self.fiber_size)) for _ in range(3)]
            block = np.asarray(mixed(*self._probe_args(ys)))
            if not np.all(block == 0.0):
                return False
        return True


register(DiscreteLagrangian, data=("params",),
         static=("density", "fiber_shape", "cell", "explicit", "split"), labels=("name",))


@dataclasses.dataclass(frozen=True)
class Transposed:
    """The density of the transposed problem: ``L'_d(y'; dt', ds', j', a', ...) =
    L_d(y'_{π(0)}, ..., y'_{π(n-1)}; ds', dt', a', j', ...)`` (``perm = π``; the trailing
    arguments, e.g. ``params``, passed on). A value: two transpositions of the same function
    are equal, so they share compiled programs."""

    density: Callable
    perm: tuple[int, ...]
    explicit: bool

    def __call__(self, *args):
        n = len(self.perm)
        ys, rest = args[:n], args[n:]
        values = tuple(ys[p] for p in self.perm)
        if self.explicit:
            dt, ds, j, a, *extra = rest
            return self.density(*values, ds, dt, a, j, *extra)
        dt, ds, *extra = rest
        return self.density(*values, ds, dt, *extra)


def replaced(obj, **fields):
    """A copy of the frozen density ``obj`` with ``fields`` replaced, without its constructor's
    checks (for values that keep what was checked: new ``params``, possibly traced, or the
    transposition of a checked density) and without the cached transposition."""
    new = copy.copy(obj)
    new.__dict__.pop("_transposed", None)
    for name, value in fields.items():
        object.__setattr__(new, name, value)
    return new


def with_params(density, params):
    """``density`` with other ``params`` (:func:`replaced`)."""
    return replaced(density, params=params)


def cached_transpose(density):
    """``density._make_transposed()``, made once and kept on the (frozen) instance: compiled
    solvers are keyed by the density's identity, so a new object would recompile them."""
    cached = density.__dict__.get("_transposed")
    if cached is None:
        cached = density._make_transposed()
        object.__setattr__(density, "_transposed", cached)
    return cached


def cell_values(phi: jax.Array, cell: Cell, grid: Grid) -> list[jax.Array]:
    """Vertex values of every cell: ``[phi[dj:dj+N, da:da+A] for (dj, da) in cell]``."""
    N, A = grid.N, grid.A
    return [phi[dj : dj + N, da : da + A] for dj, da in cell.offsets]


def cell_indices(grid: Grid) -> tuple[jax.Array, jax.Array]:
    """Origin indices ``(j, a)`` of every cell, each of shape ``(N, A)``."""
    j, a = jnp.meshgrid(jnp.arange(grid.N), jnp.arange(grid.A), indexing="ij")
    return j, a
