"""Time and space stepping of the rectangle cells on a Lie group: one level per step.

The step is :mod:`msvi.lie.rectangle_step`'s (the trapezoidal and midpoint cells, one
banded or node-by-node solve per level, or a density's closed-form step); the loop (chunks,
progress, checkpoints and ``resume``, failure reports) is the driver's,
:mod:`msvi.solvers.driver`.

Space stepping is the same march for the transposed density and field (``t <-> s``,
``ξ <-> η``, :meth:`~msvi.lie.rectangle.LieRectangleLagrangian.transposed`); its natural
sides ``j = 0, N`` are the zero-momentum rows of the rectangle.

A failed level solve raises :class:`~msvi.NewtonError` naming the node ``(j, a)`` of the row
with the largest residual and keeping the levels (slices) computed before the failed step.
"""

from __future__ import annotations

import warnings

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import NewtonError, SubstepWarning
from ..grid import Grid
from ..solvers import driver
from ..solvers._validate import check_group_march, check_max_halvings, check_save_every
from ..solvers.boundary import Natural, as_condition
from ..solvers.solution import Solution
from .march_data import check_march_data, side_values
from .rectangle import LieRectangleLagrangian
from .rectangle_march_state import RectangleMarchState
from .rectangle_step import RectanglePlan, stepper_for

__all__ = ["IMPLICIT_HALVINGS", "RectangleMarchState", "evolve", "flow",
           "rectangle_space_stepping", "rectangle_time_evolution", "rectangle_time_stepping"]

#: the default ``max_halvings`` of a time march of the implicit cells (``"midpoint"``,
#: ``"time-midpoint"``): a failed level solve is retaken in up to 8 parts
IMPLICIT_HALVINGS = 3


def default_halvings(lag: LieRectangleLagrangian) -> int:
    """``IMPLICIT_HALVINGS`` for the implicit cells, ``0`` for the trapezoidal (explicit in
    the stiffness: its failures are those of a step above the CFL bound, which a smaller step
    for the whole march cures, not one step taken in parts)."""
    return IMPLICIT_HALVINGS if lag.quadrature in ("midpoint", "time-midpoint") else 0


def _march(lag: LieRectangleLagrangian, grid: Grid, g0, g1, left, right, rtol, max_iter, chunk,
           level_name: str, node_of=lambda j, a: (j, a), on_chunk=None,
           resume: RectangleMarchState | None = None, direction: str = "time",
           closed_form: bool = False, forcing=None, save_every: int = 1,
           max_halvings: int = 0) -> driver.History:
    """The checked data, the plan and the driver's march."""
    g0, g1 = check_march_data(lag, grid, g0, g1, level_name)
    plan = RectanglePlan(lag, grid, isinstance(left, Natural), isinstance(right, Natural),
                         float(rtol), int(max_iter), bool(closed_form), forcing)
    sides = (jnp.asarray(side_values(lag, grid, left, "first")),
             jnp.asarray(side_values(lag, grid, right, "last")))
    return driver.march(stepper_for(plan, direction), plan, g0, g1, sides, chunk=chunk,
                        node_of=node_of, level_name=level_name, on_chunk=on_chunk,
                        resume=resume, save_every=save_every, max_halvings=max_halvings)


def rectangle_time_stepping(lagrangian: LieRectangleLagrangian, grid: Grid, g0, g1, *,
                            left="natural", right="natural", rtol: float = 1e-12,
                            max_iter: int = 25, chunk: int = 256, on_chunk=None,
                            resume: RectangleMarchState | None = None,
                            closed_form: bool = False, forcing=None,
                            save_every: int = 1, max_halvings: int | None = None) -> Solution:
    """March the rectangle DCEL in time from the levels ``g^0, g^1`` (each ``(A+1, n, n)``).

    ``left``, ``right``: ``"natural"`` (zero traction of the rectangle) or prescribed group
    elements (constant, ``(N+1, n, n)``, or a function of ``t``). ``info["xi"]``: the
    velocities ``(N, A+1, dim)`` on every time edge, exactly those of
    ``g^{j+1} = g^j τ(Δt ξ^j)`` (pass them to the diagnostics). ``on_chunk(state)`` is
    called after every ``chunk`` steps with a :class:`RectangleMarchState` (progress reports,
    checkpoints); ``resume=state`` continues the march from such a state (same lagrangian,
    grid, data, sides and ``chunk``) and ends bit for bit where the uninterrupted march ends.
    A state of another quadrature, direction or grid, or with other first levels, is refused
    with a ``ValueError``.

    ``closed_form=True``: use the density's ``closed_form_step`` (its contract:
    :class:`~msvi.lie.rectangle_step.ClosedFormRectangleStepper`), the same rows with the
    local solve written out (the beam's trapezoidal cells with the Cayley map:
    :class:`~msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep`); the levels agree
    with the generic solve to its tolerance. A ``ValueError`` for a density without one.

    ``forcing``: nodal forces (:mod:`msvi.lie.forcing`), in the known part of each level's
    rows (:func:`msvi.lie.rectangle_step.forced_state`).

    ``save_every=s > 1``: keep only the levels ``j = 0, s, 2s, ..., N`` (``N`` always), bit
    for bit those of the full history (the driver's :func:`~msvi.solvers.driver.march`):
    ``info["levels"]`` the indices kept, ``info["xi"]`` the velocities ``(M-1, A+1, dim)``
    of the kept ``j < N``; not with ``on_chunk`` or ``resume``.

    ``max_halvings=m``: a step whose level solve fails is retaken in ``2, 4, ..., 2^m`` equal
    parts (:meth:`RectangleStepper.refined_step
    <msvi.lie.rectangle_step.RectangleStepper.refined_step>`; prescribed sides between two
    levels from :func:`~msvi.lie.rectangle_step.refined_part`), and only a step that fails in
    ``2^m`` parts raises the :class:`~msvi.NewtonError` (which says so). Default
    (``None``): :data:`IMPLICIT_HALVINGS` on the midpoint and time-midpoint cells, ``0`` on
    the trapezoidal cells. With ``m > 0``, ``info["substeps"]`` ``(N,)`` holds the parts of
    every step (``1`` where none was split) and a :class:`~msvi.errors.SubstepWarning` names
    the steps split; at a split step ``j``, ``info["xi"][j]`` is the velocity of the whole
    step (``g^{j+1} = g^j τ(Δt ξ^j)``, as elsewhere), and a diagnostic that evaluates the
    cells of strip ``j`` at the step ``Δt`` (``J_L^+``, the energy of that strip) describes a
    strip the march did not take: read it at the levels whose strip was not split."""
    g0, g1 = check_group_march(lagrangian, (LieRectangleLagrangian,), grid, g0, g1, rtol=rtol,
                               max_iter=max_iter, chunk=chunk, on_chunk=on_chunk)
    save_every = check_save_every(save_every, on_chunk, resume)
    max_halvings = check_max_halvings(max_halvings, default_halvings(lagrangian))
    if closed_form and getattr(lagrangian, "closed_form_step", None) is None:
        raise ValueError(f"closed_form=True: the density {lagrangian.name!r} has no "
                         f"closed_form_step (the beam's trapezoidal rectangles with the Cayley "
                         f"map have one); use closed_form=False")
    out = _march(lagrangian, grid, g0, g1, as_condition(left, "a=0"), as_condition(right, "a=A"),
                 rtol, max_iter, chunk, "level", on_chunk=on_chunk, resume=resume,
                 direction="time", closed_form=closed_form, forcing=forcing,
                 save_every=save_every, max_halvings=max_halvings)
    info = {"xi": out.rates}
    if save_every > 1:
        info.update(levels=out.levels, save_every=save_every)
    if out.substeps is not None:
        info["substeps"] = out.substeps
        warn_substeps(out.substeps, grid)
    return Solution(out.field, grid, f"lie time stepping ({lagrangian.quadrature} rectangles)",
                    out.residual, out.iterations, info=info)


def warn_substeps(substeps, grid: Grid) -> None:
    """A :class:`~msvi.errors.SubstepWarning` naming the steps taken in parts, if any."""
    split = np.flatnonzero(np.asarray(substeps) > 1)
    if split.size == 0:
        return
    shown = ", ".join(f"{int(j)} ({int(substeps[j])} parts)" for j in split[:5])
    more = f" and {split.size - 5} more" if split.size > 5 else ""
    warnings.warn(SubstepWarning(
        f"the level solve failed at {split.size} of {grid.N - 1} steps, which were retaken in "
        f"parts of the step dt = {float(grid.dt):g} and then converged: steps {shown}{more} "
        f"(info['substeps'])"), stacklevel=3)


def rectangle_space_stepping(lagrangian: LieRectangleLagrangian, grid: Grid, g0, g1, *,
                             initial="natural", final="natural", rtol: float = 1e-12,
                             max_iter: int = 25, chunk: int = 256, on_chunk=None,
                             resume: RectangleMarchState | None = None) -> Solution:
    """March the rectangle DCEL in space from the slices ``g[:, 0], g[:, 1]`` (each
    ``(N+1, n, n)``); ``initial``, ``final``: ``"natural"`` (zero momentum at ``j = 0, N``) or
    prescribed elements over ``a``. ``info["eta"]``: the strains ``(N+1, A, dim)`` on every
    space edge. ``on_chunk``, ``resume``: as for :func:`rectangle_time_stepping`, with the
    :class:`RectangleMarchState` of the transposed march (``direction = "space"``, ``level``
    the slice reached)."""
    g0, g1 = check_group_march(lagrangian, (LieRectangleLagrangian,), grid, g0, g1, rtol=rtol,
                               max_iter=max_iter, chunk=chunk, on_chunk=on_chunk)
    try:
        out = _march(lagrangian.transposed(), grid.transposed(), g0, g1,
                     as_condition(initial, "j=0"), as_condition(final, "j=N"), rtol, max_iter,
                     chunk, "slice", node_of=lambda a, j: (j, a), on_chunk=on_chunk,
                     resume=resume, direction="space")
    except NewtonError as err:
        raise NewtonError(str(err), node=err.node, residual=err.residual,
                          iterations=err.iterations, phi=np.swapaxes(err.phi, 0, 1)) from None
    return Solution(np.swapaxes(out.field, 0, 1), grid,
                    f"lie space stepping ({lagrangian.quadrature} rectangles)", out.residual,
                    out.iterations, info={"eta": np.swapaxes(out.rates, 0, 1)})


def rectangle_time_evolution(lagrangian: LieRectangleLagrangian, grid: Grid, *, left="natural",
                             right="natural", rtol: float = 1e-13, max_iter: int = 25):
    """The time march as one JAX function ``(g0, g1) -> (g, xi, ok)`` (no validation, no
    chunks): :func:`flow` with validated side data, for first variations by ``jax.jvp``
    (the derivative of the implicit solution, see :mod:`msvi.lie.rectangle_step`)."""
    check_group_march(lagrangian, (LieRectangleLagrangian,), grid, (), (), rtol=rtol,
                      max_iter=max_iter)
    left, right = as_condition(left, "a=0"), as_condition(right, "a=A")
    plan = RectanglePlan(lagrangian, grid, isinstance(left, Natural),
                         isinstance(right, Natural), float(rtol), int(max_iter))
    lv = jnp.asarray(side_values(lagrangian, grid, left, "first"))
    rv = jnp.asarray(side_values(lagrangian, grid, right, "last"))

    def evolve(g0, g1):
        g, xi, ok, _ = flow(plan, g0, g1, lv, rv)
        return g, xi, ok

    return evolve


@jax.jit
def flow(plan: RectanglePlan, g0, g1, left_vals, right_vals):
    """The whole time march as one JAX program: ``(g^0, g^1) -> (g, ξ, converged, residual)``
    with ``g: (N+1, A+1, n, n)``, ``ξ: (N, A+1, dim)`` (every time edge); the steps of
    :func:`rectangle_time_stepping` with the Jacobian factored at every step (no chord Jacobian carried),
    differentiable in every input and in the plan's data (:mod:`msvi.flows`)."""
    return driver.flow(stepper_for(plan), plan, g0, g1, (left_vals, right_vals))


def evolve(lagrangian, grid: Grid, g0, g1, left_vals, right_vals, *, left_natural: bool,
           right_natural: bool, rtol: float, max_iter: int, closed_form: bool = False,
           forcing=None):
    """:func:`flow` of the plan of these data (compiled once per static plan), the entry
    point of :func:`msvi.flows.time_flow`. Levels ``(A+1, n, n)``, side values
    ``(N+1, n, n)``."""
    plan = RectanglePlan(lagrangian, grid, bool(left_natural), bool(right_natural),
                         float(rtol), int(max_iter), bool(closed_form), forcing)
    return flow(plan, g0, g1, left_vals, right_vals)
