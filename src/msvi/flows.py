"""The marches as differentiable JAX functions: one entry point per direction, for every field
and cell.

:func:`time_flow` and :func:`space_flow` take the density, the grid, the two first levels
(slices) and the side data, and return an :class:`Evolution`. They are pure JAX functions of
all of them: ``jax.grad``, ``jax.vjp``, ``jax.jvp`` and ``jax.vmap`` work through them with
respect to the initial data, prescribed side values, the grid's steps ``dt, ds`` and the
density's ``params`` (for the beam, :class:`~msvi.models.beam.params.BeamParams`: the
material and section constants and gravity). They are the same steps as
:func:`~msvi.time_stepping`, :func:`~msvi.lie.lie_time_stepping` and their space versions,
in one ``lax.scan`` (no chunks, no host checks, no failure report: test ``converged``), and
each program is compiled once for all values of the traced data.

The local solves are differentiated by the implicit function theorem at their roots
(:mod:`msvi.solvers.newton`, :mod:`msvi.models.beam.cayley_step`), never through their
iterations, so reverse mode costs about one linearized step per step: each step is
recomputed from its state, not stored (``jax.checkpoint``), but for the roots of its local
solves (:data:`msvi.solvers.stepper.SAVED_ROOT`). Compile a derivative program with
``compiler_options=FAST_COMPILE`` (below).

Every cell is differentiable with respect to ``params`` and the steps: the triangle cells
(vector-space and Lie fields, generic and closed-form local solves) and the rectangle cells
(vector-space fields, whose constant level blocks are computed and factored from the traced
steps and parameters in the program, :func:`msvi.solvers.level_step.level_constants`, and Lie
fields).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .grid import Grid
from .lagrangian import DiscreteLagrangian
from .lie import marching as lie_marching
from .lie import rectangle_marching
from .lie.lagrangian import LieLagrangian
from .lie.rectangle import LieRectangleLagrangian
from .solvers import marching
from .solvers._validate import check_grid, check_real, check_tolerances
from .solvers.boundary import Natural, Prescribed, as_condition

__all__ = ["FAST_COMPILE", "Evolution", "space_flow", "time_flow"]

#: Compiler options for the derivative programs of a flow: XLA's classic CPU emitters in place
#: of its fusion emitters (an option of XLA's CPU compiler; the operations and their values are
#: the same, possibly rounded in another order), for ``jax.jit(f, compiler_options=...)``. A
#: program that differentiates a flow compiles faster with them, and its reverse mode runs
#: faster too: on one core, ``jax.grad`` of the 2 s, 40-element cantilever of
#: ``benchmarks/gradients.py`` (20 000 closed-form steps) compiles in 13.6 to 16.3 s against
#: 26.3 to 26.7 s and runs in 1.35 to 1.38 s against 1.54 to 1.56 s (with the roots of its
#: local solves stored, :data:`~msvi.solvers.stepper.SAVED_ROOT`), while the forward flow is
#: fastest at XLA's defaults (docs/design.md, "Measured cost").
#: :func:`msvi.inverse.least_squares` compiles its forward-mode Jacobian with them by default
#: (the 20-element, 1000-step fit of that script: 6.5 to 7.0 s against 10.4 to 11.6 s,
#: docs/inverse.md).
FAST_COMPILE = {"xla_cpu_use_fusion_emitters": False}


class Evolution(NamedTuple):
    """What a flow returns.

    ``field``: ``(N+1, A+1, *F)`` (vector-space fields) or ``(N+1, A+1, n, n)`` (group
    fields), indexed ``[j, a]`` in both directions; ``rates``: the velocities ``ξ`` of a Lie
    time flow (``(N, A, dim)`` on triangles, ``(N, A+1, dim)`` on rectangles), the strains
    ``η`` of a Lie space flow (``(N, A, dim)``, ``(N+1, A, dim)``), ``None`` for vector-space
    fields; ``converged``: every local solve passed its test; ``residual``: the largest
    relative residual of the steps."""

    field: jax.Array
    rates: jax.Array | None
    converged: jax.Array
    residual: jax.Array


def _traced(x) -> bool:
    return isinstance(x, jax.core.Tracer)


def _side(cond, n_levels: int, shape: tuple[int, ...], grid: Grid, natural, side: str):
    """The values of a side at every level, ``(n_levels, *shape)``: ``natural`` for a natural
    side, a constant broadcast, an array over the marching index, or a function of the
    marching coordinate (evaluated on the host: the grid must be concrete)."""
    if isinstance(cond, Natural):
        return natural
    values = cond.values if isinstance(cond, Prescribed) else cond
    if callable(values):
        if _traced(grid.dt) or _traced(grid.t0):
            raise TypeError(f"side {side}: a function of the marching coordinate needs a grid "
                            f"of concrete steps; give the values as an array to differentiate "
                            f"with respect to the steps")
        values = np.stack([np.asarray(values(float(t)), dtype=np.float64)
                           for t in np.asarray(grid.times)])
    arr = jnp.asarray(values, dtype=jnp.float64)
    if arr.shape == shape:
        return jnp.broadcast_to(arr, (n_levels, *shape))
    if arr.shape != (n_levels, *shape):
        raise ValueError(f"side {side}: values must have shape {shape} (constant) or "
                         f"{(n_levels, *shape)} (one per level), got {arr.shape}")
    return arr


def _vector_flow(lag: DiscreteLagrangian, grid: Grid, first, second, low, high, rtol,
                 max_iter):
    F, m = lag.fiber_shape, lag.fiber_size
    n = grid.N + 1
    zeros = jnp.zeros((n, m))
    lv = _side(low, n, F, grid, zeros, "a=0").reshape(n, m)
    rv = _side(high, n, F, grid, zeros, "a=A").reshape(n, m)
    phi, ok, rel = marching.evolve(
        lag, grid, jnp.reshape(jnp.asarray(first, jnp.float64), (-1, m)),
        jnp.reshape(jnp.asarray(second, jnp.float64), (-1, m)), lv, rv,
        left_natural=isinstance(low, Natural), right_natural=isinstance(high, Natural),
        rtol=rtol, max_iter=max_iter)
    return Evolution(phi.reshape(*grid.shape, *F), None, ok, rel)


def _lie_flow(lag, grid: Grid, first, second, low, high, rtol, max_iter, closed_form,
              forcing=None):
    n, N = lag.matrix_size, grid.N
    eye = jnp.broadcast_to(jnp.eye(n), (N + 1, n, n))
    lv = _side(low, N + 1, (n, n), grid, eye, "first")
    rv = _side(high, N + 1, (n, n), grid, eye, "last")
    rectangle = isinstance(lag, LieRectangleLagrangian)
    module = rectangle_marching if rectangle else lie_marching
    if closed_form and getattr(lag, "closed_form_step", None) is None:
        raise ValueError(f"closed_form=True: the density {lag.name!r} has no closed_form_step")
    g, rates, ok, rel = module.evolve(
        lag, grid, jnp.asarray(first, jnp.float64), jnp.asarray(second, jnp.float64), lv, rv,
        left_natural=isinstance(low, Natural), right_natural=isinstance(high, Natural),
        rtol=rtol, max_iter=max_iter, closed_form=closed_form, forcing=forcing)
    return Evolution(g, rates, ok, rel)


def _check(lagrangian, grid, first, second, rtol, max_iter) -> None:
    """The concrete arguments of a flow (a traced level passes, its dtype checked)."""
    if not isinstance(lagrangian, (DiscreteLagrangian, LieLagrangian, LieRectangleLagrangian)):
        raise TypeError(f"a flow takes a DiscreteLagrangian, LieLagrangian or "
                        f"LieRectangleLagrangian, got {type(lagrangian).__name__}")
    check_grid(grid)
    check_tolerances(rtol, max_iter)
    check_real(first, "first")
    check_real(second, "second")


def _flow(lagrangian, grid, first, second, low, high, rtol, max_iter, closed_form,
          forcing=None):
    if isinstance(lagrangian, DiscreteLagrangian):
        if closed_form:
            raise ValueError("closed_form=True: vector-space densities have no closed-form "
                             "step")
        if forcing is not None:
            raise ValueError("forcing: the nodal forces of msvi.lie.forcing act on group "
                             "fields (LieLagrangian, LieRectangleLagrangian)")
        return _vector_flow(lagrangian, grid, first, second, low, high, rtol, max_iter)
    if isinstance(lagrangian, (LieLagrangian, LieRectangleLagrangian)):
        return _lie_flow(lagrangian, grid, first, second, low, high, rtol, max_iter,
                         closed_form, forcing)
    raise TypeError(f"a flow takes a DiscreteLagrangian, LieLagrangian or "
                    f"LieRectangleLagrangian, got {type(lagrangian).__name__}")


def time_flow(lagrangian, grid: Grid, first, second, *, left="natural", right="natural",
              rtol: float = 1e-12, max_iter: int = 25, closed_form: bool = False,
              forcing=None) -> Evolution:
    """The time march from the levels ``φ^0 = first``, ``φ^1 = second`` (``(A+1, *F)`` or
    ``(A+1, n, n)``) as a JAX function (module docstring). ``left``, ``right``: ``"natural"``
    or prescribed values at ``a = 0, A`` (a constant, an array ``(N+1, ...)`` over ``j``, or a
    function of ``t`` for a concrete grid). ``closed_form``: the density's closed-form step
    (the beam with the Cayley map). ``forcing``: nodal forces on a group field
    (:mod:`msvi.lie.forcing`; their data traced, so derivatives with respect to load
    magnitudes and damping coefficients flow)."""
    _check(lagrangian, grid, first, second, rtol, max_iter)
    return _flow(lagrangian, grid, first, second, as_condition(left, "a=0"),
                 as_condition(right, "a=A"), rtol, max_iter, closed_form, forcing)


def space_flow(lagrangian, grid: Grid, first, second, *, initial="natural", final="natural",
               rtol: float = 1e-12, max_iter: int = 25) -> Evolution:
    """The space march from the slices ``φ_0 = first``, ``φ_1 = second`` (``(N+1, *F)`` or
    ``(N+1, n, n)``): the time flow of the transposed problem, returned in the grid's
    ``[j, a]`` order (``rates``: the strains ``η``). ``initial``, ``final``: the sides
    ``j = 0, N``, natural (zero momentum) or prescribed over ``a``."""
    _check(lagrangian, grid, first, second, rtol, max_iter)
    out = _flow(lagrangian.transposed(), grid.transposed(), first, second,
                as_condition(initial, "j=0"), as_condition(final, "j=N"), rtol, max_iter,
                False)
    rates = None if out.rates is None else jnp.swapaxes(out.rates, 0, 1)
    return Evolution(jnp.swapaxes(out.field, 0, 1), rates, out.converged, out.residual)
