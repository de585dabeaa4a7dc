"""Time stepping: march the DCEL (3.4) in ``j`` from the first two time levels (Sec. 3.2.1)."""

from __future__ import annotations

from ..errors import NewtonError
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ._validate import check_march_options, check_problem, check_slice
from .boundary import as_condition
from .marching import march
from .solution import Solution

__all__ = ["time_stepping"]


def time_stepping(lagrangian: DiscreteLagrangian, grid: Grid, phi0, phi1, *,
                  left="natural", right="natural", rtol: float = 1e-12, max_iter: int = 25,
                  chunk: int = 256, on_chunk=None) -> Solution:
    """Solve the DCEL (3.4) level by level from the initial levels ``φ^0, φ^1``.

    On triangles each step solves, node by node, the discrete Legendre-type local equation
    for ``φ_a^{j+1}`` (see :mod:`msvi.solvers.marching`), by Newton's method with an autodiff
    Jacobian. On rectangles each step solves the rows (3.2) of level ``j`` for the whole level
    ``φ^{j+1}`` at once, a block-tridiagonal system (see :mod:`msvi.solvers.level_step`). With natural conditions on both sides this is the DEL flow of ``L_d`` (3.17),
    symplectic by Prop. 3.5; with values prescribed on both sides, Props. 3.6 and 3.7.

    Args:
        lagrangian: the discrete density (triangle or rectangle cells).
        grid: the spacetime grid; ``grid.N`` steps are taken.
        phi0, phi1: the levels ``φ^0`` and ``φ^1``, each of shape ``(A+1, *F)``.
        left, right: the condition at ``a = 0`` and ``a = A``: ``"natural"`` for the
            zero-traction condition (3.5), or prescribed values (a constant of shape ``F``, an
            array ``(N+1, *F)`` over ``j``, a function of ``t``, or a
            :class:`~msvi.solvers.boundary.Prescribed`). Prescribed values are used from
            ``j = 2`` on; the initial levels are taken as given. On triangles, with a natural
            right side, ``φ_A^j`` is determined by (3.5) at level ``j``: the given ``phi1[A]``
            is only a first guess, and ``φ_A^N`` (in no triangle) is extrapolated. On
            rectangles the natural rows are equations for level ``j+1``: nothing is
            corrected or extrapolated.
        rtol: relative tolerance of the local Newton solves.
        max_iter: most Newton iterations per node and step.
        chunk: steps compiled into one scan; failures are detected at chunk ends.
        on_chunk: called after every chunk with a :class:`msvi.solvers.progress.Progress`
            (the level reached and the residuals so far), e.g. for a progress bar.

    Returns:
        a :class:`Solution` with ``phi`` of shape ``(N+1, A+1, *F)``.

    Raises:
        NewtonError: a local solve failed; it names the node ``(j, a)`` and the residual and
            carries the levels ``phi[:j+1]`` computed before it.
    """
    check_problem(lagrangian, grid)
    check_march_options(rtol=rtol, max_iter=max_iter, chunk=chunk,
                        on_chunk=on_chunk)
    F, m = lagrangian.fiber_shape, lagrangian.fiber_size
    shape = (grid.A + 1, *F)
    phi0 = check_slice(phi0, shape, "phi0").reshape(grid.A + 1, m)
    phi1 = check_slice(phi1, shape, "phi1").reshape(grid.A + 1, m)
    try:
        result = march(lagrangian, grid, phi0, phi1, as_condition(left, "a=0"),
                       as_condition(right, "a=A"), rtol=rtol, max_iter=max_iter, chunk=chunk,
                       on_chunk=on_chunk)
    except NewtonError as err:
        kept = err.phi.reshape(-1, grid.A + 1, *F)
        raise NewtonError(str(err), node=err.node, residual=err.residual,
                          iterations=err.iterations, phi=kept) from None
    return Solution(result.phi.reshape(*grid.shape, *F), grid, "time stepping",
                    result.residual, result.iterations)
