"""Space stepping: march the DCEL (3.4) in ``a`` from the first two space slices (Sec. 3.2.2)."""

from __future__ import annotations

import numpy as np

from ..errors import NewtonError
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ._validate import check_march_options, check_problem, check_slice
from .boundary import as_condition
from .marching import march
from .solution import Solution

__all__ = ["space_stepping"]


def space_stepping(lagrangian: DiscreteLagrangian, grid: Grid, phi0, phi1, *,
                   initial="natural", final="natural", rtol: float = 1e-12,
                   max_iter: int = 25, chunk: int = 256, on_chunk=None) -> Solution:
    """Solve the DCEL (3.4) slice by slice from the space slices ``φ_0, φ_1``.

    The mirror image of :func:`~msvi.solvers.time_stepping.time_stepping`: it is that march
    for the transposed density (exchange ``t`` and ``s``; see
    :meth:`~msvi.lagrangian.DiscreteLagrangian.transposed`). With natural conditions at
    ``j = 0, N`` it is the DEL flow of ``N_d`` (3.24), symplectic by Prop. 3.9.

    Args:
        lagrangian: the discrete density (triangle or rectangle cells).
        grid: the spacetime grid; ``grid.A`` space steps are taken.
        phi0, phi1: the slices ``φ_0 = phi[:, 0]`` and ``φ_1 = phi[:, 1]``, each
            ``(N+1, *F)``.
        initial, final: the condition at ``j = 0`` and ``j = N``: ``"natural"`` for the
            zero-momentum condition (3.6), or prescribed values (constant, an array
            ``(A+1, *F)`` over ``a``, or a function of ``s``). On triangles, with a natural
            final condition, ``φ_a^N`` is determined by ``D_2 L_a^{N-1} = 0`` at slice ``a``:
            the given ``phi1[N]`` is only a first guess and ``φ_A^N`` (in no triangle) is
            extrapolated. On rectangles the zero-momentum rows
            ``D_2 L_a^{N-1} + D_4 L_{a-1}^{N-1} = 0`` are equations for slice ``a+1``.
        rtol, max_iter, chunk, on_chunk: as for time stepping (``on_chunk`` sees the
            slices reached).

    Raises:
        NewtonError: names the node ``(j, a)`` and keeps the slices ``phi[:, :a+1]``.
    """
    check_problem(lagrangian, grid)
    check_march_options(rtol=rtol, max_iter=max_iter, chunk=chunk,
                        on_chunk=on_chunk)
    F, m = lagrangian.fiber_shape, lagrangian.fiber_size
    shape = (grid.N + 1, *F)
    phi0 = check_slice(phi0, shape, "phi0").reshape(grid.N + 1, m)
    phi1 = check_slice(phi1, shape, "phi1").reshape(grid.N + 1, m)
    try:
        result = march(lagrangian.transposed(), grid.transposed(), phi0, phi1,
                       as_condition(initial, "j=0"), as_condition(final, "j=N"), rtol=rtol,
                       max_iter=max_iter, chunk=chunk, node_of=lambda a, j: (j, a),
                       level_name="slice", on_chunk=on_chunk)
    except NewtonError as err:
        kept = np.swapaxes(err.phi, 0, 1).reshape(grid.N + 1, -1, *F)
        raise NewtonError(str(err), node=err.node, residual=err.residual,
                          iterations=err.iterations, phi=kept) from None
    phi = np.swapaxes(result.phi, 0, 1).reshape(*grid.shape, *F)
    return Solution(phi, grid, "space stepping", result.residual, result.iterations)
