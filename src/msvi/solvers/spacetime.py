"""The global spacetime solve: all unknown nodes at once, by Newton's method.

Given the prescribed nodes, the unknowns are the other nodes and the equations are the
coefficients of their variations in (3.2): the DCEL (3.4) at interior nodes and the natural
conditions (3.5)/(3.6) at free boundary nodes. The boundary-condition classes of Prop. 3.1:

* ``"A"``: the configuration prescribed on the whole boundary (``j = 0, N`` and ``a = 0, A``);
* ``"B"``: prescribed at ``j = 0, N``, zero traction (3.5) at ``a = 0, A``;
* ``"C"``: prescribed at ``a = 0, A``, zero momentum (3.6) at ``j = 0, N``;

or any boolean mask of prescribed nodes. The residual is the gradient of the action with
respect to the unknowns, so the Jacobian is the (symmetric, sparse) Hessian of ``S_d``. It is
assembled from ``9 m`` Hessian-vector products (forward over reverse autodiff), seeding the
nodes of one residue class ``(j mod 3, a mod 3)`` at a time: two nodes of a class are never
in cells that share a node, so each product recovers its columns exactly. Each Newton step
is a sparse LU solve (SuperLU), and the 1-norm condition number of the Jacobian is
estimated: a singular or ill-conditioned problem is reported, not solved. (For the wave
equation at ``c Δt = Δs`` with class A, the discrete problem has a kernel whenever
``gcd(N, A) > 1``.)
"""

from __future__ import annotations

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..equations import assemble, partials
from ..errors import NewtonError, SingularJacobianError
from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ._validate import check_problem, check_tolerances
from .solution import Solution

__all__ = ["solve_spacetime", "prescribed_mask"]

_EPS = float(np.finfo(np.float64).eps)


def prescribed_mask(grid: Grid, fixed) -> np.ndarray:
    """The boolean mask ``(N+1, A+1)`` of prescribed nodes for a class ``"A"``, ``"B"``,
    ``"C"`` of Prop. 3.1, or a mask given as is."""
    shape = grid.shape
    if isinstance(fixed, str):
        mask = np.zeros(shape, dtype=bool)
        key = fixed.upper()
        if key not in ("A", "B", "C"):
            raise ValueError(f"boundary class must be 'A', 'B', 'C' or a mask, got {fixed!r}")
        if key in ("A", "B"):
            mask[0, :] = mask[-1, :] = True
        if key in ("A", "C"):
            mask[:, 0] = mask[:, -1] = True
        return mask
    mask = np.asarray(fixed)
    if mask.shape != shape or mask.dtype != bool:
        raise ValueError(f"a mask of prescribed nodes must be a bool array of shape {shape}, "
                         f"got {mask.dtype} {mask.shape}")
    return mask


def _in_no_cell(lagrangian: DiscreteLagrangian, grid: Grid) -> np.ndarray:
    used = np.zeros(grid.shape, dtype=bool)
    for dj, da in lagrangian.cell.offsets:
        used[dj : dj + grid.N, da : da + grid.A] = True
    return ~used


def _neighbour_offsets(lagrangian: DiscreteLagrangian) -> list[tuple[int, int]]:
    offs = lagrangian.cell.offsets
    return sorted({(p[0] - q[0], p[1] - q[1]) for p in offs for q in offs})


def _flat_partials(lagrangian, grid, phi):
    """The partials on flattened fields: ``phi: (N+1, A+1, m)`` -> ``(N, A, m)`` each."""
    shaped = phi.reshape(*grid.shape, *lagrangian.fiber_shape)
    return [d.reshape(grid.N, grid.A, -1) for d in partials(lagrangian, grid, shaped)]


@jax.jit
def _residual(lagrangian, grid, phi):
    ds = _flat_partials(lagrangian, grid, phi)
    r = assemble(ds, lagrangian.cell, grid)
    s = assemble([jnp.abs(d) for d in ds], lagrangian.cell, grid)
    return r, s


@jax.jit
def _hvps(lagrangian, grid, phi, seeds):
    def r(p):
        return assemble(_flat_partials(lagrangian, grid, p), lagrangian.cell, grid)

    return jax.vmap(lambda v: jax.jvp(r, (phi,), (v,))[1])(seeds)


def _jacobian(lagrangian, grid, phi, free, index, m) -> sp.csc_matrix:
    """The sparse Jacobian ``∂R_free/∂φ_free``, from ``9 m`` colored Hessian-vector products."""
    n_rows, n_cols = grid.shape
    jj, aa = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    colors = list(itertools.product(range(3), range(3)))
    seeds = np.zeros((len(colors) * m, n_rows, n_cols, m))
    for c, (cj, ca) in enumerate(colors):
        sel = free & (jj % 3 == cj) & (aa % 3 == ca)
        for k in range(m):
            seeds[c * m + k, sel, k] = 1.0
    prods = np.asarray(_hvps(lagrangian, grid, jnp.asarray(phi), jnp.asarray(seeds)))
    rows, cols, vals = [], [], []
    for dj, da in _neighbour_offsets(lagrangian):
        cj, ca = jj + dj, aa + da
        ok = free & (cj >= 0) & (cj < n_rows) & (ca >= 0) & (ca < n_cols)
        r_j, r_a = jj[ok], aa[ok]
        c_j, c_a = cj[ok], ca[ok]
        ok2 = free[c_j, c_a]
        r_j, r_a, c_j, c_a = r_j[ok2], r_a[ok2], c_j[ok2], c_a[ok2]
        color = (c_j % 3) * 3 + (c_a % 3)
        for k in range(m):
            for l in range(m):
                rows.append(index[r_j, r_a] * m + l)
                cols.append(index[c_j, c_a] * m + k)
                vals.append(prods[color * m + k, r_j, r_a, l])
    size = int(free.sum()) * m
    jac = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(size, size))
    return jac.tocsc()


def _condition(jac: sp.csc_matrix, lu) -> float:
    """Estimated 1-norm condition number ``||J||_1 ||J^{-1}||_1``."""
    n = jac.shape[0]
    inv = spla.LinearOperator((n, n), matvec=lu.solve, rmatvec=lambda x: lu.solve(x, trans="T"),
                              dtype=np.float64)
    norm = spla.norm(jac, 1)
    return float(norm * spla.onenormest(inv)) if n > 1 else float(norm * abs(lu.solve(np.ones(1))[0]))


def solve_spacetime(lagrangian: DiscreteLagrangian, grid: Grid, phi, *, fixed="A",
                    rtol: float = 1e-12, max_iter: int = 20,
                    max_condition: float = 1e12) -> Solution:
    """Solve (3.2) for all unknown nodes at once.

    Args:
        lagrangian: the discrete density.
        grid: the spacetime grid.
        phi: ``(N+1, A+1, *F)``: the prescribed values at the prescribed nodes and the
            initial guess elsewhere.
        fixed: the boundary class ``"A"``, ``"B"``, ``"C"`` (Prop. 3.1) or a boolean mask
            ``(N+1, A+1)`` of prescribed nodes. Nodes in no cell (for the triangle,
            ``(N, A)``) enter no equation and are always kept as given.
        rtol: converged when every equation satisfies ``|R| <= rtol S + 4 ε |J| |φ|``, with
            ``S`` the sum of the magnitudes of its terms (see :mod:`msvi.solvers.newton`).
        max_iter: most Newton iterations.
        max_condition: the largest acceptable estimated condition number of the Jacobian.

    Returns:
        a :class:`Solution`; ``info`` holds ``condition`` (estimated, first iteration) and
        ``unknowns``.

    Raises:
        SingularJacobianError: the Jacobian is singular or its condition estimate exceeds
            ``max_condition``.
        NewtonError: no convergence; it names the node of largest residual and keeps the
            last iterate in ``.phi``.
    """
    check_problem(lagrangian, grid)
    check_tolerances(rtol, max_iter)
    F, m = lagrangian.fiber_shape, lagrangian.fiber_size
    phi = np.array(grid.check_field(phi, F), dtype=np.float64).reshape(*grid.shape, m)
    free = ~prescribed_mask(grid, fixed) & ~_in_no_cell(lagrangian, grid)
    if not free.any():
        raise ValueError("every node is prescribed: nothing to solve")
    index = np.full(grid.shape, -1)
    index[free] = np.arange(int(free.sum()))
    residuals, condition = [], None
    for it in range(max_iter + 1):
        r, s = (np.asarray(x) for x in _residual(lagrangian, grid, jnp.asarray(phi)))
        jac = _jacobian(lagrangian, grid, phi, free, index, m)
        row_norm = np.asarray(abs(jac).sum(axis=1)).ravel().reshape(-1, m).max(axis=1)
        e = np.abs(r[free]).max(axis=-1)
        scale = s[free].max(axis=-1)
        floor = 4 * _EPS * row_norm * np.abs(phi).max()
        denom = scale + floor / rtol
        rel = np.where(denom > 0, e / np.where(denom > 0, denom, 1.0), e)
        residuals.append(float(rel.max()))
        if np.all(e <= rtol * scale + floor):
            info = {"condition": condition, "unknowns": int(free.sum()) * m}
            return Solution(phi.reshape(*grid.shape, *F), grid, "spacetime",
                            np.array(residuals), np.array(it), info)
        if it == max_iter:
            break
        try:
            lu = spla.splu(jac)
        except RuntimeError as exc:
            raise SingularJacobianError(
                f"the spacetime Jacobian is singular ({exc}); the boundary-value problem has "
                f"no unique solution on this grid (N={grid.N}, A={grid.A})",
                condition=float("inf"), node=_worst(rel, free), residual=float(rel.max()),
                iterations=it, phi=phi.reshape(*grid.shape, *F)) from None
        if condition is None:
            condition = _condition(jac, lu)
            if not condition <= max_condition:
                raise SingularJacobianError(
                    f"the spacetime Jacobian is numerically singular: estimated condition "
                    f"number {condition:.3e} > max_condition = {max_condition:.1e} "
                    f"(N={grid.N}, A={grid.A}); the boundary-value problem is ill-posed on "
                    f"this grid",
                    condition=condition, node=_worst(rel, free), residual=float(rel.max()),
                    iterations=it, phi=phi.reshape(*grid.shape, *F))
        step = lu.solve(r[free].reshape(-1))
        phi[free] -= step.reshape(-1, m)
    node = _worst(rel, free)
    raise NewtonError(
        f"global Newton did not converge in {max_iter} iterations: largest relative residual "
        f"{residuals[-1]:.3e} at node (j, a) = {node}; the last iterate is kept in .phi",
        node=node, residual=residuals[-1], iterations=max_iter,
        phi=phi.reshape(*grid.shape, *F))


def _worst(rel: np.ndarray, free: np.ndarray) -> tuple[int, int]:
    nodes = np.argwhere(free)
    j, a = nodes[int(np.argmax(rel))]
    return int(j), int(a)
