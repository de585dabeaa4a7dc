"""Time and space stepping on a Lie group: the march of the Lie group DCEL (4.7).

The step is :mod:`msvi.lie.triangle_step`'s (the generic local solve, or a density's
closed-form step); the loop (chunks, ``save_every``, progress, checkpoints and ``resume``,
failure reports) is the driver's, :mod:`msvi.solvers.driver`. Rectangle densities are marched
by :mod:`msvi.lie.rectangle_marching`.

Space stepping is the same march for the transposed density
(:meth:`~msvi.lie.lagrangian.LieLagrangian.transposed`) and the transposed field; its natural
side ``j = N`` is ``Ad*_{τ(Δt ξ_a^{N-1})} μ_a^{N-1} = 0`` (4.9), and ``j = 0`` drops the
``μ^{-1}`` term, as in the space-stepping algorithm of Sec. 5.2.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import NewtonError
from ..grid import Grid
from ..solvers import driver
from ..solvers._validate import check_group_march, check_max_halvings, check_save_every
from ..solvers.boundary import Natural, as_condition
from .march_state import MarchState
from ..solvers.solution import Solution
from .forcing import Forcing
from .lagrangian import LieLagrangian
from .march_data import check_march_data, side_values
from .rectangle import LieRectangleLagrangian
from .rectangle_marching import rectangle_space_stepping, rectangle_time_stepping
from .triangle_step import TrianglePlan, stepper_for

__all__ = ["MarchState", "evolve", "flow", "lie_space_stepping", "lie_time_stepping"]


def _march(lag: LieLagrangian, grid: Grid, g0, g1, left, right, rtol, max_iter, chunk,
           level_name: str, node_of=lambda j, a: (j, a), on_chunk=None,
           resume: MarchState | None = None, closed_form: bool = False,
           save_every: int = 1, forcing: Forcing | None = None) -> driver.History:
    """The checked data, the plan and the driver's march."""
    g0, g1 = check_march_data(lag, grid, g0, g1, level_name)
    plan = TrianglePlan(lag, grid, isinstance(left, Natural), isinstance(right, Natural),
                        float(rtol), int(max_iter), bool(closed_form), forcing)
    sides = (jnp.asarray(side_values(lag, grid, left, "first")),
             jnp.asarray(side_values(lag, grid, right, "last")))
    return driver.march(stepper_for(plan), plan, g0, g1, sides, chunk=chunk, node_of=node_of,
                        level_name=level_name, on_chunk=on_chunk, resume=resume,
                        save_every=save_every)


def lie_time_stepping(lagrangian: LieLagrangian, grid: Grid, g0, g1, *, left="natural",
                      right="natural", rtol: float = 1e-12, max_iter: int = 25,
                      chunk: int = 256, on_chunk=None,
                      resume: MarchState | None = None, closed_form: bool = False,
                      save_every: int = 1, forcing: Forcing | None = None,
                      max_halvings: int | None = None) -> Solution:
    """March (4.7) in time from the levels ``g^0, g^1`` (each ``(A+1, n, n)``).

    ``left``, ``right``: ``"natural"`` for (4.8) or prescribed group elements (constant,
    ``(N+1, n, n)`` over ``j``, or a function of ``t``); the levels ``g^0, g^1`` are taken as
    given, so a prescribed side's values are used from level 2 on (give ``g^0, g^1`` whose
    end nodes follow it). Returns a :class:`~msvi.Solution`
    whose ``phi`` is the group field ``(N+1, A+1, n, n)`` and ``info["xi"]`` the velocities
    ``ξ_a^j`` ``(N, A, dim)`` the march solved for (exactly those of ``g^{j+1} = g^j τ(Δt ξ)``;
    recomputing them from ``g`` loses ``ε/(Δt|ξ|)`` to rounding). Raises
    :class:`~msvi.NewtonError` naming the node and keeping the levels computed.

    The march runs ``chunk`` steps per compiled call. ``on_chunk(state)`` is called after each
    with a :class:`MarchState` (progress reports, checkpoints); ``resume=state`` continues a
    march from such a state (same lagrangian, grid, data and ``chunk``) instead of level 1.

    A :class:`~msvi.lie.rectangle.LieRectangleLagrangian` is marched by
    :func:`msvi.lie.rectangle_marching.rectangle_time_stepping` (one banded Newton solve per
    level; ``info["xi"]`` then has the velocities of all ``A+1`` time edges; ``on_chunk``
    receives its own march state, which ``resume`` takes back).

    ``save_every=s > 1``: keep only the levels ``j = 0, s, 2s, ..., N`` (``N`` always), the
    others never leave the compiled loop (a long march of a fine grid needs memory for the
    kept levels only, and storing every level is a sizeable part of the time of a small one:
    docs/performance.md). ``phi`` is then ``(M, A+1, n, n)``, ``info["levels"]`` the ``M``
    indices ``j`` kept, ``info["xi"]`` ``(M-1, A, dim)`` the velocities ``ξ^j`` at the kept
    ``j < N``; ``residual`` and ``iterations`` are still per step. The kept levels are those of
    the full history bit for bit, on every cell (on rectangles ``info["xi"]`` is
    ``(M-1, A+1, dim)``). Not with ``on_chunk``/``resume`` (a ``ValueError``); a failed
    step's :class:`~msvi.NewtonError` keeps the levels kept before it.

    ``closed_form=True``: use the density's ``closed_form_step``, the same equations with the
    local solve written out (its contract:
    :class:`~msvi.lie.triangle_step.ClosedFormTriangleStepper`) (e.g. the beam's
    :class:`~msvi.models.beam.cayley_step.CayleyBeamStep` on triangles and
    :class:`~msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep` on trapezoidal
    rectangles, several times faster; a ``ValueError`` for a density without one); the levels
    agree with the generic Newton solve to the solve's tolerance, and the momentum maps are
    conserved to a few ε per step, not quite as tightly as by the generic solve (see
    docs/performance.md). Default: the generic solve with automatic differentiation.

    ``forcing``: external and dissipative nodal forces (a :class:`~msvi.lie.forcing.Forcing`,
    e.g. a beam's :class:`~msvi.models.beam.loads.BeamLoads`), entered by the discrete
    Lagrange–d'Alembert principle (:mod:`msvi.lie.forcing`); on every cell.

    ``max_halvings``: on rectangles, how often a step whose level solve fails is halved
    before the march stops (:func:`~msvi.lie.rectangle_marching.rectangle_time_stepping`;
    by default 3 on the implicit midpoint cells); the triangle march takes ``None`` or ``0``
    only (its steps are not retaken in parts).
    """
    if forcing is not None and not isinstance(forcing, Forcing):
        raise ValueError(f"forcing must be a msvi.lie.forcing.Forcing or None, got "
                         f"{type(forcing).__name__}")
    # a rectangle march checks its own state (a ValueError naming what it got)
    states = () if isinstance(lagrangian, LieRectangleLagrangian) else (MarchState,)
    g0, g1 = check_group_march(lagrangian, (LieLagrangian, LieRectangleLagrangian), grid, g0,
                               g1, rtol=rtol, max_iter=max_iter, chunk=chunk,
                               on_chunk=on_chunk, resume=resume, states=states)
    if closed_form and getattr(lagrangian, "closed_form_step", None) is None:
        raise ValueError(f"closed_form=True: the density {lagrangian.name!r} has no "
                         f"closed_form_step (the beam's triangle and trapezoidal cells with the "
                         f"Cayley map have one); use closed_form=False")
    save_every = check_save_every(save_every, on_chunk, resume)
    if not isinstance(lagrangian, LieRectangleLagrangian) \
            and check_max_halvings(max_halvings, 0) > 0:
        raise ValueError(f"max_halvings={max_halvings}: the triangle march does not retake a "
                         f"failed step in parts (the rectangle marches do); use a smaller dt")
    if isinstance(lagrangian, LieRectangleLagrangian):
        extra = {} if resume is None else {"resume": resume}
        return rectangle_time_stepping(lagrangian, grid, g0, g1, left=left, right=right,
                                       rtol=rtol, max_iter=max_iter, chunk=chunk,
                                       on_chunk=on_chunk, closed_form=closed_form,
                                       forcing=forcing, save_every=save_every,
                                       max_halvings=max_halvings, **extra)
    if save_every > 1:
        out = _march(lagrangian, grid, g0, g1, as_condition(left, "a=0"),
                     as_condition(right, "a=A"), rtol, max_iter, chunk, "level",
                     closed_form=closed_form, save_every=save_every, forcing=forcing)
        return Solution(out.field, grid, "lie time stepping", out.residual, out.iterations,
                        info={**_rates_info(lagrangian, out.rates, 0, "xi"),
                              "levels": out.levels, "save_every": save_every})
    out = _march(lagrangian, grid, g0, g1, as_condition(left, "a=0"),
                 as_condition(right, "a=A"), rtol, max_iter, chunk, "level", on_chunk=on_chunk,
                 resume=resume, closed_form=closed_form, forcing=forcing)
    return Solution(out.field, grid, "lie time stepping", out.residual, out.iterations,
                    info=_rates_info(lagrangian, out.rates, 0, "xi"))


def lie_space_stepping(lagrangian: LieLagrangian, grid: Grid, g0, g1, *, initial="natural",
                       final="natural", rtol: float = 1e-12, max_iter: int = 25,
                       chunk: int = 256, on_chunk=None) -> Solution:
    """March (4.7) in space from the slices ``g_0 = g[:, 0]``, ``g_1 = g[:, 1]`` (each
    ``(N+1, n, n)``): the algorithm of Sec. 5.2. ``initial``, ``final``: ``"natural"`` for the
    zero-momentum conditions (4.9) or prescribed elements over ``a``. ``info["eta"]``: the
    strains ``η_a^j`` ``(N, A, dim)`` solved for; for a density with a strain origin ``η°``
    (the beam's ``E6``) also ``info["eta_deviation"]``, the deviations ``η - η°`` the march
    solved for, with all their digits (pass them to the momentum maps:
    :func:`msvi.lie.lie_momentum_maps` with ``deviations=True``). ``on_chunk(state)`` is
    called after each ``chunk`` of slices with the :class:`MarchState` of the transposed
    march (its ``level`` is the slice ``a`` reached). Rectangle densities go to
    :func:`msvi.lie.rectangle_marching.rectangle_space_stepping`."""
    g0, g1 = check_group_march(lagrangian, (LieLagrangian, LieRectangleLagrangian), grid, g0,
                               g1, rtol=rtol, max_iter=max_iter, chunk=chunk,
                               on_chunk=on_chunk)
    if isinstance(lagrangian, LieRectangleLagrangian):
        return rectangle_space_stepping(lagrangian, grid, g0, g1, initial=initial, final=final,
                                        rtol=rtol, max_iter=max_iter, chunk=chunk,
                                        on_chunk=on_chunk)
    try:
        out = _march(lagrangian.transposed(), grid.transposed(), g0, g1,
                     as_condition(initial, "j=0"), as_condition(final, "j=N"), rtol, max_iter,
                     chunk, "slice", node_of=lambda a, j: (j, a), on_chunk=on_chunk)
    except NewtonError as err:
        raise NewtonError(str(err), node=err.node, residual=err.residual,
                          iterations=err.iterations, phi=np.swapaxes(err.phi, 0, 1)) from None
    return Solution(np.swapaxes(out.field, 0, 1), grid, "lie space stepping", out.residual,
                    out.iterations,
                    info=_rates_info(lagrangian, np.swapaxes(out.rates, 0, 1), 1, "eta"))


def _rates_info(lag: LieLagrangian, deviations, k: int, name: str) -> dict:
    """The rates a march solved for (``k = 0``: velocities ``xi``; ``1``: strains ``eta``),
    from the deviations it carried; with an origin of that rate, also the deviations
    themselves as ``name + "_deviation"`` (all their digits: ``eta`` is ``η° + e`` rounded)."""
    if lag.origin is None or lag.origin[k] is None:
        return {name: deviations}
    return {name: np.asarray(lag.rate(jnp.asarray(deviations), k)),
            f"{name}_deviation": np.asarray(deviations)}


@jax.jit
def flow(plan: TrianglePlan, g0, g1, left_vals, right_vals):
    """The whole time march as one JAX program: ``(g^0, g^1) -> (g, ξ, converged, residual)``
    with ``g: (N+1, A+1, n, n)``, ``ξ: (N, A, dim)``; the steps of :func:`lie_time_stepping`
    (the last node of each level as its step corrects it), differentiable in every input and
    in the plan's data (the density's ``params``, the grid's steps; see :mod:`msvi.flows`)."""
    g, x, ok, rel = driver.flow(stepper_for(plan), plan, g0, g1, (left_vals, right_vals))
    return g, plan.lagrangian.rate(x, 0), ok, rel


def evolve(lagrangian, grid: Grid, g0, g1, left_vals, right_vals, *, left_natural: bool,
           right_natural: bool, rtol: float, max_iter: int, closed_form: bool = False,
           forcing: Forcing | None = None):
    """:func:`flow` of the plan of these data (compiled once per static plan), the entry
    point of :func:`msvi.flows.time_flow`. Levels ``(A+1, n, n)``, side values
    ``(N+1, n, n)``."""
    plan = TrianglePlan(lagrangian, grid, bool(left_natural), bool(right_natural),
                        float(rtol), int(max_iter), bool(closed_form), forcing)
    return flow(plan, g0, g1, left_vals, right_vals)
