"""Time and space stepping on a Lie group: the march of the Lie group DCEL (4.7).

At step ``j`` the levels ``g^{j-1}, g^j`` are known, with the velocities ``ξ^{j-1}`` and
momenta ``μ^{j-1}`` that produced ``g^j`` (carried, not recomputed, so that the same ``μ``
appears in both equations it enters and the momentum balance telescopes). For every node
``a`` the local equation (4.7) is solved for ``ξ_a^j``:

    (μ(ξ_a^j) - Ad*_{τ(Δt ξ_a^{j-1})} μ_a^{j-1}) / Δt
        + (λ_a^j - Ad*_{τ(Δs η_{a-1}^j)} λ_{a-1}^j) / Δs - g^{-1} D_g l̄_a^j = 0,

``μ(ξ) = (dτ^{-1}_{Δt ξ})^T D_ξ l̄(g_a^j, ξ, η_a^j)`` (the discrete Legendre transform, a
``dim x dim`` Newton solve per node, all nodes at once), then ``g_a^{j+1} = g_a^j τ(Δt ξ_a^j)``,
its rotation block returned to SO(3) by one Newton-Schulz step ``R (3I - R^T R)/2``: without
it, the products drift off the group by a few ε per step, which biases every ``Ad*_{g^{-1}}``
and makes the momentum maps drift linearly (1e-11 after 10^4 steps of a beam instead of
3e-13).

Sides ``a = 0, A``: prescribed group elements, or natural. Natural at ``a = 0`` drops the
``λ_{a-1}`` term (4.8); natural at ``a = A`` is ``Ad*_{τ(Δs η_{A-1}^j)} λ_{A-1}^j = 0`` (4.8),
i.e. ``λ_{A-1}^j = 0``: a Legendre solve for ``η_{A-1}^j`` that fixes
``g_A^j = g_{A-1}^j τ(Δs η_{A-1}^j)`` before the step (the supplied ``g_A^1`` is a first
guess; ``g_A^N`` keeps the strain of the last segment of level ``N-1``).

Space stepping is the same march for the transposed density
(:meth:`~msvi.lie.lagrangian.LieLagrangian.transposed`) and the transposed field; its natural
side ``j = N`` is ``Ad*_{τ(Δt ξ_a^{N-1})} μ_a^{N-1} = 0`` (4.9), and ``j = 0`` drops the
``μ^{-1}`` term, as in the space-stepping algorithm of Sec. 5.2.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import NewtonError, march_failure
from ..grid import Grid
from ..pytree import register
from ..solvers._validate import check_group_march
from ..solvers.boundary import Natural, as_condition
from ..solvers.newton import newton_blocks
from ..solvers.solution import Solution
from .lagrangian import LieLagrangian

__all__ = ["MarchState", "evolve", "flow", "lie_space_stepping", "lie_time_stepping"]


@dataclasses.dataclass(frozen=True)
class _Plan:
    lagrangian: LieLagrangian
    grid: Grid
    left_natural: bool
    right_natural: bool
    rtol: float
    max_iter: int
    closed_form: bool = False


# the density and the grid are data of the compiled steps (their params and steps are traced:
# a new material or step size reuses the program); the rest is its key
register(_Plan, data=("lagrangian", "grid"),
         static=("left_natural", "right_natural", "rtol", "max_iter", "closed_form"))


class _State(NamedTuple):
    g_prev: jax.Array  # (A+1, n, n)
    g_cur: jax.Array   # (A+1, n, n)
    m_prev: jax.Array  # (A, dim): Ad*_{τ(Δt ξ^{j-1})} μ^{j-1}


@dataclasses.dataclass(frozen=True, eq=False)
class MarchState:
    """Where a time march stands after a chunk of steps: all it needs to go on exactly.

    ``level``: the levels ``g^0..g^level`` are computed (the last node of ``g^level`` is still
    to be corrected by the next step when the side ``a = A`` is natural, (4.8)); ``g``:
    ``(level+1, A+1, n, n)``; ``xi``: ``(level, A, dim)`` the velocities solved for;
    ``residual``, ``iterations``: ``(level-1,)`` per step; ``carried``: the march's own state
    ``(g^{level-1}, g^level, Ad*_{τ(Δt ξ^{level-1})} μ^{level-1})``. Passing it as ``resume``
    continues the march with the very operations an uninterrupted run performs, so a resumed
    run ends bit for bit where the uninterrupted one does.
    """

    level: int
    g: np.ndarray
    xi: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    carried: tuple[np.ndarray, np.ndarray, np.ndarray]

    def arrays(self) -> dict[str, np.ndarray]:
        """The state as named arrays (e.g. for ``numpy.savez``); inverse of :meth:`from_arrays`."""
        return {"level": np.asarray(self.level), "g": self.g, "xi": self.xi,
                "residual": self.residual, "iterations": self.iterations,
                "g_prev": self.carried[0], "g_cur": self.carried[1], "m_prev": self.carried[2]}

    @classmethod
    def from_arrays(cls, arrays) -> MarchState:
        try:
            level = int(arrays["level"])
            return cls(level, np.asarray(arrays["g"]), np.asarray(arrays["xi"]),
                       np.asarray(arrays["residual"]), np.asarray(arrays["iterations"]),
                       tuple(np.asarray(arrays[k]) for k in ("g_prev", "g_cur", "m_prev")))
        except KeyError as exc:
            raise ValueError(f"not a march state: the array {exc.args[0]!r} is missing") from None


def check_resume_arrays(state: MarchState, grid: Grid, n: int, xi_shape: tuple,
                        carried: dict[str, tuple]) -> None:
    """The arrays of a march state to resume on ``grid``: a level in ``1..N-1``; ``g``,
    ``residual``, ``iterations`` of that level, ``xi`` ``(level, *xi_shape)``, the ``carried``
    arrays of the given names and shapes; all finite. Raises ``ValueError`` naming the first
    array that is not (used by the triangle and the rectangle marches)."""
    A, N, level = grid.A, grid.N, state.level
    if not 1 <= level < N:
        raise ValueError(f"resume: the state is at level {level}, outside 1..N-1 = 1..{N - 1}")
    want = {"g": (level + 1, A + 1, n, n), "xi": (level, *xi_shape), "residual": (level - 1,),
            "iterations": (level - 1,)}
    for key, shape in want.items():
        if getattr(state, key).shape != shape:
            raise ValueError(f"resume: {key} has shape {getattr(state, key).shape}, expected "
                             f"{shape} for level {level} on this grid")
    if len(state.carried) != len(carried):
        raise ValueError(f"resume: carried has {len(state.carried)} arrays, expected "
                         f"{len(carried)} {tuple(carried)}")
    for (name, shape), x in zip(carried.items(), state.carried, strict=True):
        if np.shape(x) != shape:
            raise ValueError(f"resume: {name} has shape {np.shape(x)}, expected {shape}")
    for name, x in (("g", state.g), ("xi", state.xi), *zip(carried, state.carried)):
        if not np.isfinite(x).all():
            index = tuple(int(i) for i in np.argwhere(~np.isfinite(x))[0])
            raise ValueError(f"resume: {name} has a non-finite value at index {index}")


def _check_resume(state: MarchState, grid: Grid, n: int, dim: int) -> None:
    A = grid.A
    check_resume_arrays(state, grid, n, (A, dim), {"g_prev": (A + 1, n, n),
                                                   "g_cur": (A + 1, n, n), "m_prev": (A, dim)})


def _at_nodes(plan: _Plan, j):
    """Vectorized ``(d_g, μ, λ)`` of the cells ``(j, a)``, ``a = 0..len-1``."""
    lag, grid = plan.lagrangian, plan.grid

    def one(g, xi, eta, a):
        return lag.momenta(g, xi, eta, grid.dt, grid.ds, j, a)

    return jax.vmap(one)


@jax.jit
def _initial_state(plan: _Plan, g0, g1) -> _State:
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    A = grid.A
    xi = tau.tau_inv(group.compose(group.inverse(g0[:-1]), g1[:-1])) / grid.dt
    eta = tau.tau_inv(group.compose(group.inverse(g0[:-1]), g0[1:])) / grid.ds
    _, mu, _ = _at_nodes(plan, 0)(g0[:-1], xi, eta, jnp.arange(A))
    return _State(g0, g1, group.coAd(tau.tau(grid.dt * xi), mu)), xi


def _orthonormalize(g):
    """One Newton-Schulz step ``R <- R (3I - R^T R)/2`` on the rotation block: removes the
    O(ε) per step drift of ``R`` off SO(3) that products accumulate."""
    n = g.shape[-1]
    R = g[..., :3, :3]
    RtR = jnp.swapaxes(R, -1, -2) @ R
    R = 0.5 * R @ (3.0 * jnp.eye(3) - RtR)
    return g.at[..., :3, :3].set(R) if n == 4 else R


def _step(plan: _Plan, state: _State, j, left_vals, right_vals):
    if plan.closed_form:
        return plan.lagrangian.closed_form_step(plan, state, j, left_vals, right_vals)
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    dt, ds, A, d = grid.dt, grid.ds, grid.A, lag.dim
    rtol, max_iter = plan.rtol, plan.max_iter
    g = state.g_cur
    a_idx = jnp.arange(A)

    ok_end, rel_end, it_end = jnp.asarray(True), jnp.asarray(0.0), jnp.asarray(0)
    if plan.right_natural:
        # (4.8): λ_{A-1}^j = 0 fixes the strain of the last segment, hence g_A^j.
        last = g[A - 1]
        eta0 = tau.tau_inv(group.compose(group.inverse(last), g[A])) / ds

        def end_equation(eta):
            _, _, lam = lag.momenta(last, jnp.zeros(d), eta[0], dt, ds, j, A - 1)
            _, _, lam_ref = lag.momenta(last, jnp.zeros(d), jnp.zeros(d), dt, ds, j, A - 1)
            return lam[None], jnp.max(jnp.abs(lam) + jnp.abs(lam_ref))[None]

        res = newton_blocks(end_equation, eta0[None], rtol, max_iter)
        g = g.at[A].set(_orthonormalize(group.compose(last, tau.tau(ds * res.z[0]))))
        ok_end, rel_end, it_end = res.converged[0], res.residual[0], res.iterations

    eta = tau.tau_inv(group.compose(group.inverse(g[:-1]), g[1:])) / ds
    _, _, lam = _at_nodes(plan, j)(g[:-1], jnp.zeros((A, d)), eta, a_idx)
    t3 = group.coAd(tau.tau(ds * eta), lam)                       # Ad*_{τ(Δs η_a)} λ_a
    t3_before = jnp.concatenate([jnp.zeros((1, d)), t3[:-1]])     # the a-1 term
    known = -state.m_prev / dt + (lam - t3_before) / ds
    known_scale = (jnp.abs(state.m_prev) / dt + (jnp.abs(lam) + jnp.abs(t3_before)) / ds)

    def equation(xi):
        d_g, mu, _ = _at_nodes(plan, j)(g[:-1], xi, eta, a_idx)
        e = mu / dt + known - d_g
        return e, jnp.max(jnp.abs(mu) / dt + known_scale + jnp.abs(d_g), axis=1)

    xi_guess = tau.tau_inv(group.compose(group.inverse(state.g_prev[:-1]), g[:-1])) / dt
    if not plan.left_natural:
        xi_left = tau.tau_inv(group.compose(group.inverse(g[0]), left_vals[j + 1])) / dt
        xi_guess = xi_guess.at[0].set(xi_left)
    res = newton_blocks(equation, xi_guess, rtol, max_iter)
    xi, ok, rel = res.z, res.converged, res.residual
    if not plan.left_natural:
        xi = xi.at[0].set(xi_left)
        ok, rel = ok.at[0].set(True), rel.at[0].set(0.0)
    _, mu, _ = _at_nodes(plan, j)(g[:-1], xi, eta, a_idx)
    step = tau.tau(dt * xi)
    g_next_bulk = _orthonormalize(group.compose(g[:-1], step))
    if plan.right_natural:
        g_next_end = _orthonormalize(group.compose(g_next_bulk[-1], tau.tau(ds * eta[-1])))
    else:
        g_next_end = right_vals[j + 1]
    g_next = jnp.concatenate([g_next_bulk, g_next_end[None]])
    new_state = _State(g, g_next, group.coAd(step, mu))
    ok_all = jnp.logical_and(jnp.all(ok), ok_end)
    rel_max = jnp.maximum(jnp.max(rel), rel_end)
    return (new_state, g[A], ok_all, rel_max, jnp.maximum(res.iterations, it_end), ok, rel,
            xi)


@jax.jit
def _run_chunk(plan: _Plan, state: _State, js, left_vals, right_vals):
    def body(state, j):
        new, corrected, ok, rel, its, _, _, xi = _step(plan, state, j, left_vals, right_vals)
        return new, (corrected, new.g_cur, ok, rel, its, xi)

    return jax.lax.scan(body, state, js)


@functools.partial(jax.jit, static_argnums=1)
def _run_chunk_saving(plan: _Plan, slots: int, state: _State, js, slot, left_vals,
                      right_vals):
    """The steps ``js`` of a chunk keeping only the levels of the steps with ``slot >= 0``:
    ``(state, g, g_A, ξ, g_A^N, (ok, rel, iterations))``. Step ``j`` writes its level ``g^j``,
    the last node of ``g^j`` as it corrects it (the full history stores that one) and ``ξ^j``
    to row ``slot`` of buffers of ``slots + 1`` rows, or to the last row, never read, when
    ``slot < 0`` (a write to one row that stays in cache, not to the history in memory);
    ``g_A^N`` is the last node of level ``N`` as step ``N - 1`` returns it (the value the full
    history stores; no step corrects it). The test and iterations of every step are returned
    as by :func:`_run_chunk`."""
    A = plan.grid.A
    n, d = state.g_cur.shape[-1], state.m_prev.shape[-1]

    def body(carry, inputs):
        state, kept_g, kept_end, kept_xi, last = carry
        j, k = inputs
        new, corrected, ok, rel, its, _, _, xi = _step(plan, state, j, left_vals, right_vals)
        # a level not kept goes to the last row, which is never read
        row = jnp.where(k >= 0, k, slots)
        kept_g = jax.lax.dynamic_update_index_in_dim(kept_g, state.g_cur, row, 0)
        kept_end = jax.lax.dynamic_update_index_in_dim(kept_end, corrected, row, 0)
        kept_xi = jax.lax.dynamic_update_index_in_dim(kept_xi, xi, row, 0)
        # the last node of level N as step N - 1 returns it (no step corrects it)
        last = jnp.where(j == plan.grid.N - 1, new.g_cur[A], last)
        return (new, kept_g, kept_end, kept_xi, last), (ok, rel, its)

    init = (state, jnp.zeros((slots + 1, A + 1, n, n)), jnp.zeros((slots + 1, n, n)),
            jnp.zeros((slots + 1, A, d)), jnp.zeros((n, n)))
    (state, kept_g, kept_end, kept_xi, last), out = jax.lax.scan(body, init, (js, slot))
    return state, kept_g, kept_end, kept_xi, last, out


def _setup(lag: LieLagrangian, grid: Grid, g0, g1, left, right, rtol, max_iter,
           closed_form: bool, level_name: str):
    """The checked first levels, the plan and the side values of a march."""
    g0, g1 = check_march_data(lag, grid, g0, g1, level_name)
    plan = _Plan(lag, grid, isinstance(left, Natural), isinstance(right, Natural), float(rtol),
                 int(max_iter), bool(closed_form))
    lv = jnp.asarray(_side_values(lag, grid, left, "first"))
    rv = jnp.asarray(_side_values(lag, grid, right, "last"))
    return g0, g1, plan, lv, rv


def _failure_node(plan: _Plan, begin: _State, start: int, j: int, left_vals, right_vals) -> int:
    """The node ``a`` of the worst equation of the failed step ``j`` of a chunk that began at
    step ``start`` in the state ``begin`` (the state of step ``j`` rebuilt, on failure only)."""
    failing = begin if j == start else _advance(plan, begin, jnp.arange(start, j), left_vals,
                                                right_vals)
    return int(_failed_node(plan, failing, j, left_vals, right_vals))


def _march_saving(lag: LieLagrangian, grid: Grid, g0, g1, left, right, rtol, max_iter, chunk,
                  save_every: int, closed_form: bool = False):
    """The time march keeping the levels ``j = 0, s, 2s, ..., N`` only (``s = save_every``),
    with ``ξ^j`` at each kept ``j < N``: ``(levels, g, residual, iterations, xi)``. The steps
    are those of :func:`_march` (the same operations: the kept levels are the full march's,
    bit for bit); the other levels stay in the compiled loop."""
    n, A, N, s = lag.matrix_size, grid.A, grid.N, save_every
    g0, g1, plan, lv, rv = _setup(lag, grid, g0, g1, left, right, rtol, max_iter, closed_form,
                                  "level")
    levels = np.unique(np.append(np.arange(0, N + 1, s), N))
    g = np.empty((levels.size, A + 1, n, n))
    rates = np.empty((levels.size - 1, A, lag.dim))
    residual, iterations = np.zeros(N - 1), np.zeros(N - 1, dtype=np.int64)
    state, rates[0] = _initial_state(plan, jnp.asarray(g0, dtype=jnp.float64),
                                     jnp.asarray(g1, dtype=jnp.float64))
    g[0] = g0
    chunk = max(1, min(int(chunk), N - 1))
    slots = -(-chunk // s) + 1
    for start in range(1, N, chunk):
        js = np.arange(start, start + chunk)
        # level j < N is kept by step j (with its last node corrected by that step, as the
        # full history has it); level N by the step N of a last chunk that runs past N
        keep = ((js % s == 0) & (js < N)) | (js == N)
        slot = np.where(keep, np.cumsum(keep) - 1, -1)
        begin = state
        state, kept_g, kept_end, kept_xi, last, out = _run_chunk_saving(
            plan, slots, state, js, slot, lv, rv)
        count = min(chunk, N - start)
        ok, rel, its = (np.asarray(x)[:count] for x in out)
        failed = np.flatnonzero(~ok)
        good = count if failed.size == 0 else int(failed[0])
        residual[start - 1 : start - 1 + good] = rel[:good]
        iterations[start - 1 : start - 1 + good] = its[:good]
        # the levels j of the steps that passed, and level N after the last of them
        done = keep & (js <= start + good) & ((js < start + good) | (js == N))
        if done.any():
            rows = np.searchsorted(levels, js[done])
            g[rows] = np.asarray(kept_g)[slot[done]]
            below = js[done] < N
            g[rows[below], -1] = np.asarray(kept_end)[slot[done][below]]
            rates[rows[below]] = np.asarray(kept_xi)[slot[done][below]]
        if start + count == N and failed.size == 0:
            g[-1, -1] = np.asarray(last)
        if failed.size:
            j = start + good
            a = _failure_node(plan, begin, start, j, lv, rv)
            kept = levels[levels < j]
            raise march_failure((j, a), float(rel[good]), int(its[good]), rtol, "level",
                                g[: kept.size].copy(),
                                kept=f"the levels {_kept_levels(kept)} (save_every = {s})")
        if count < chunk:
            break
    if (N - 1) % chunk == 0:
        # the last chunk ended with step N - 1: level N is the state's
        g[-1, :-1] = np.asarray(state.g_cur)[:-1]
    return levels, g, residual, iterations, rates


def _kept_levels(levels) -> str:
    if levels.size <= 4:
        return ", ".join(str(int(j)) for j in levels)
    return f"{int(levels[0])}, {int(levels[1])}, ..., {int(levels[-1])}"


@jax.jit
def _advance(plan: _Plan, state: _State, js, left_vals, right_vals) -> _State:
    """The state after the steps ``js`` (to rebuild the state of a failed step)."""
    return jax.lax.scan(lambda s, j: (_step(plan, s, j, left_vals, right_vals)[0], None),
                        state, js)[0]


@jax.jit
def _failed_node(plan: _Plan, state: _State, j, left_vals, right_vals):
    *_, ok, rel, _ = _step(plan, state, j, left_vals, right_vals)
    return jnp.argmax(jnp.where(ok, -1.0, jnp.where(jnp.isfinite(rel), rel, jnp.inf)))


def _side_values(lag: LieLagrangian, grid: Grid, cond, side: str) -> np.ndarray:
    n = lag.matrix_size
    if isinstance(cond, Natural):
        return np.broadcast_to(np.eye(n), (grid.N + 1, n, n)).copy()
    values = cond.values
    if callable(values):
        arr = np.stack([np.asarray(values(float(t)), dtype=np.float64) for t in grid.times])
    else:
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape == (n, n):  # one element for every level: checked once
            check_elements(lag, arr, f"prescribed values for side {side}")
            return np.ascontiguousarray(np.broadcast_to(arr, (grid.N + 1, n, n)))
    if arr.shape != (grid.N + 1, n, n):
        raise ValueError(f"prescribed values for side {side} must be a group element ({n}, {n}), "
                         f"an array ({grid.N + 1}, {n}, {n}) or a function of the marching "
                         f"coordinate; got shape {arr.shape}")
    check_elements(lag, arr, f"prescribed values for side {side}")
    return np.ascontiguousarray(arr)


def check_elements(lag: LieLagrangian, x, name: str) -> np.ndarray:
    """Validate group elements: SE(3) (last row, rotation block) or SO(3) matrices."""
    group = lag.group
    if lag.dim == 6:
        group.check(x, name=name)
    else:
        group.check_rotation(x, name=name)
    return np.asarray(x, dtype=np.float64)


def check_retraction_domain(lag: LieLagrangian, a, b, name: str) -> None:
    """``τ^{-1}(a^{-1} b)`` must exist: for the Cayley map the relative rotation angle must be
    below π (``1 + tr R > 0``)."""
    if type(lag.retraction).__name__ != "Cayley":
        return
    Ra = np.asarray(a)[..., :3, :3]
    Rb = np.asarray(b)[..., :3, :3]
    margin = 1.0 + np.einsum("...ij,...ij->...", Ra, Rb)  # 1 + tr(Ra^T Rb)
    if np.any(margin <= 1e-8):
        idx = tuple(int(i) for i in np.argwhere(margin <= 1e-8)[0])
        angle = float(np.degrees(np.arccos(np.clip((margin[idx] - 2.0) / 2.0, -1, 1))))
        raise ValueError(f"{name} at index {idx}: the relative rotation is {angle:.1f} degrees, "
                         f"outside the domain of the Cayley map (angles below 180 degrees)")


def check_march_data(lag, grid: Grid, g0, g1, level_name: str):
    """The two given levels as float64 arrays ``(A+1, n, n)``, checked: shapes, group
    elements, and both retraction domains (between the levels and between neighbours)."""
    n = lag.matrix_size
    for name, x in (("g0", g0), ("g1", g1)):
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (grid.A + 1, n, n):
            raise ValueError(f"{name} must have shape {(grid.A + 1, n, n)}, got {x.shape}")
        check_elements(lag, x, name)
    g0, g1 = np.asarray(g0, dtype=np.float64), np.asarray(g1, dtype=np.float64)
    check_retraction_domain(lag, g0, g1, f"g0 -> g1 ({level_name} step)")
    check_retraction_domain(lag, g0[:-1], g0[1:], "g0 (neighbouring nodes)")
    return g0, g1


def _march(lag: LieLagrangian, grid: Grid, g0, g1, left, right, rtol, max_iter, chunk,
           node_of, level_name, on_chunk=None, resume: MarchState | None = None,
           closed_form: bool = False):
    n = lag.matrix_size
    g0, g1, plan, lv, rv = _setup(lag, grid, g0, g1, left, right, rtol, max_iter, closed_form,
                                  level_name)
    N = grid.N
    g = np.empty((N + 1, grid.A + 1, n, n))
    g[0], g[1] = g0, g1
    residual, iterations = np.zeros(N - 1), np.zeros(N - 1, dtype=np.int64)
    rates = np.empty((N, grid.A, lag.dim))
    state, rates[0] = _initial_state(plan, jnp.asarray(g0, dtype=jnp.float64),
                                     jnp.asarray(g1, dtype=jnp.float64))
    chunk = max(1, min(int(chunk), N - 1))
    first = 1
    if resume is not None:
        _check_resume(resume, grid, n, lag.dim)
        level = resume.level
        # (the last node of g^1 may have been corrected by a natural side a = A)
        if not (np.array_equal(resume.g[0, :-1], g0[:-1])
                and np.array_equal(resume.g[1, :-1], g1[:-1])):
            raise ValueError("resume: the state's first two levels differ from g0, g1")
        g[: level + 1], rates[:level] = resume.g, resume.xi
        residual[: level - 1], iterations[: level - 1] = resume.residual, resume.iterations
        state = _State(*(jnp.asarray(x, dtype=jnp.float64) for x in resume.carried))
        first = level
    for start in range(first, N, chunk):
        begin = state
        state, out = _run_chunk(plan, state, np.arange(start, start + chunk), lv, rv)
        count = min(chunk, N - start)
        corrected, nxt, ok, rel, its, xi = (np.asarray(x)[:count] for x in out)
        failed = np.flatnonzero(~ok)
        good = count if failed.size == 0 else int(failed[0])
        g[start + 1 : start + 1 + good] = nxt[:good]
        g[start : start + good, -1] = corrected[:good]
        rates[start : start + good] = xi[:good]
        residual[start - 1 : start - 1 + good] = rel[:good]
        iterations[start - 1 : start - 1 + good] = its[:good]
        if failed.size:
            j = start + good
            node = node_of(j, _failure_node(plan, begin, start, j, lv, rv))
            raise march_failure(node, float(rel[good]), int(its[good]), rtol, level_name,
                                g[: j + 1].copy())
        level = start + count
        if on_chunk is not None:
            on_chunk(MarchState(level, g[: level + 1], rates[:level], residual[: level - 1],
                                iterations[: level - 1], tuple(np.asarray(x) for x in state)))
        if count < chunk:
            break
    return g, residual, iterations, rates


def _is_rectangle(lagrangian) -> bool:
    from .rectangle import LieRectangleLagrangian
    return isinstance(lagrangian, LieRectangleLagrangian)


def lie_time_stepping(lagrangian: LieLagrangian, grid: Grid, g0, g1, *, left="natural",
                      right="natural", rtol: float = 1e-12, max_iter: int = 25,
                      chunk: int = 256, on_chunk=None,
                      resume: MarchState | None = None, closed_form: bool = False,
                      save_every: int = 1) -> Solution:
    """March (4.7) in time from the levels ``g^0, g^1`` (each ``(A+1, n, n)``).

    ``left``, ``right``: ``"natural"`` for (4.8) or prescribed group elements (constant,
    ``(N+1, n, n)`` over ``j``, or a function of ``t``). Returns a :class:`~msvi.Solution`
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
    the full history bit for bit. Not with ``on_chunk``/``resume`` or rectangle cells (a
    ``ValueError``); a failed step's :class:`~msvi.NewtonError` keeps the levels kept before it.

    ``closed_form=True``: use the density's ``closed_form_step``, the same equations with the
    local solve written out (e.g. the beam's
    :class:`~msvi.models.beam.cayley_step.CayleyBeamStep` on triangles and
    :class:`~msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep` on trapezoidal
    rectangles, several times faster; a ``ValueError`` for a density without one); the levels
    agree with the generic Newton solve to the solve's tolerance, and the momentum maps are
    conserved to a few ε per step, not quite as tightly as by the generic solve (see
    docs/performance.md). Default: the generic solve with automatic differentiation.
    """
    from .rectangle import LieRectangleLagrangian
    # a rectangle march checks its own state (a ValueError naming what it got)
    states = () if isinstance(lagrangian, LieRectangleLagrangian) else (MarchState,)
    g0, g1 = check_group_march(lagrangian, (LieLagrangian, LieRectangleLagrangian), grid, g0,
                               g1, rtol=rtol, max_iter=max_iter, chunk=chunk,
                               on_chunk=on_chunk, resume=resume, states=states)
    if closed_form and getattr(lagrangian, "closed_form_step", None) is None:
        raise ValueError(f"closed_form=True: the density {lagrangian.name!r} has no "
                         f"closed_form_step (the beam's triangle and trapezoidal cells with the "
                         f"Cayley map have one); use closed_form=False")
    if isinstance(save_every, bool) or not isinstance(save_every, (int, np.integer)) \
            or save_every < 1:
        raise ValueError(f"save_every must be a positive integer, got {save_every!r}")
    if save_every > 1:
        if _is_rectangle(lagrangian):
            raise ValueError(f"save_every={save_every}: the rectangle cells' march keeps every "
                             f"level; use save_every=1")
        if on_chunk is not None or resume is not None:
            raise ValueError(f"save_every={save_every}: on_chunk and resume need every level "
                             f"(their states hold the whole history); use save_every=1")
        levels, g, res, its, xi = _march_saving(
            lagrangian, grid, g0, g1, as_condition(left, "a=0"), as_condition(right, "a=A"),
            rtol, max_iter, chunk, int(save_every), closed_form=closed_form)
        return Solution(g, grid, "lie time stepping", res, its,
                        info={"xi": xi, "levels": levels, "save_every": int(save_every)})
    if _is_rectangle(lagrangian):
        from .rectangle_marching import rectangle_time_stepping
        extra = {} if resume is None else {"resume": resume}
        return rectangle_time_stepping(lagrangian, grid, g0, g1, left=left, right=right,
                                       rtol=rtol, max_iter=max_iter, chunk=chunk,
                                       on_chunk=on_chunk, closed_form=closed_form, **extra)
    g, res, its, xi = _march(lagrangian, grid, g0, g1, as_condition(left, "a=0"),
                             as_condition(right, "a=A"), rtol, max_iter, chunk,
                             node_of=lambda j, a: (j, a), level_name="level",
                             on_chunk=on_chunk, resume=resume, closed_form=closed_form)
    return Solution(g, grid, "lie time stepping", res, its, info={"xi": xi})


def lie_space_stepping(lagrangian: LieLagrangian, grid: Grid, g0, g1, *, initial="natural",
                       final="natural", rtol: float = 1e-12, max_iter: int = 25,
                       chunk: int = 256, on_chunk=None) -> Solution:
    """March (4.7) in space from the slices ``g_0 = g[:, 0]``, ``g_1 = g[:, 1]`` (each
    ``(N+1, n, n)``): the algorithm of Sec. 5.2. ``initial``, ``final``: ``"natural"`` for the
    zero-momentum conditions (4.9) or prescribed elements over ``a``. ``info["eta"]``: the
    strains ``η_a^j`` ``(N, A, dim)`` solved for. ``on_chunk(state)`` is called after each
    ``chunk`` of slices with the :class:`MarchState` of the transposed march (its ``level``
    is the slice ``a`` reached). Rectangle densities go to
    :func:`msvi.lie.rectangle_marching.rectangle_space_stepping`."""
    from .rectangle import LieRectangleLagrangian
    g0, g1 = check_group_march(lagrangian, (LieLagrangian, LieRectangleLagrangian), grid, g0,
                               g1, rtol=rtol, max_iter=max_iter, chunk=chunk,
                               on_chunk=on_chunk)
    if _is_rectangle(lagrangian):
        from .rectangle_marching import rectangle_space_stepping
        return rectangle_space_stepping(lagrangian, grid, g0, g1, initial=initial, final=final,
                                        rtol=rtol, max_iter=max_iter, chunk=chunk,
                                        on_chunk=on_chunk)
    try:
        g, res, its, eta = _march(lagrangian.transposed(), grid.transposed(), g0, g1,
                             as_condition(initial, "j=0"), as_condition(final, "j=N"), rtol,
                             max_iter, chunk, node_of=lambda a, j: (j, a), level_name="slice",
                             on_chunk=on_chunk)
    except NewtonError as err:
        raise NewtonError(str(err), node=err.node, residual=err.residual,
                          iterations=err.iterations, phi=np.swapaxes(err.phi, 0, 1)) from None
    return Solution(np.swapaxes(g, 0, 1), grid, "lie space stepping", res, its,
                    info={"eta": np.swapaxes(eta, 0, 1)})


@jax.jit
def flow(plan: _Plan, g0, g1, left_vals, right_vals):
    """The whole time march as one JAX program: ``(g^0, g^1) -> (g, ξ, converged, residual)``
    with ``g: (N+1, A+1, n, n)``, ``ξ: (N, A, dim)``; the steps of :func:`_march` (the last
    node of each level as its step corrects it), differentiable in every input and in the
    plan's data (the density's ``params``, the grid's steps; see :mod:`msvi.flows`)."""
    N = plan.grid.N
    state, xi0 = _initial_state(plan, g0, g1)

    @jax.checkpoint     # reverse mode recomputes a step instead of storing its intermediates
    def body(state, j):
        new, corrected, ok, rel, _, _, _, xi = _step(plan, state, j, left_vals, right_vals)
        return new, (corrected, new.g_cur, ok, rel, xi)

    _, (corrected, nxt, ok, rel, xi) = jax.lax.scan(body, state, jnp.arange(1, N))
    g = jnp.concatenate([g0[None], g1[None], nxt], axis=0).at[1:N, -1].set(corrected)
    return g, jnp.concatenate([xi0[None], xi], axis=0), jnp.all(ok), jnp.max(rel)


def evolution(plan_type, flow):
    """``evolve(lagrangian, grid, g0, g1, left_vals, right_vals, *, left_natural,
    right_natural, rtol, max_iter, closed_form=False)``: ``flow`` of the plan of these data, of
    a march module's ``plan_type`` (compiled once per static plan), the entry point of
    :func:`msvi.flows.time_flow`. Levels ``(A+1, n, n)``, side values ``(N+1, n, n)``."""
    def evolve(lagrangian, grid: Grid, g0, g1, left_vals, right_vals, *, left_natural: bool,
               right_natural: bool, rtol: float, max_iter: int, closed_form: bool = False):
        plan = plan_type(lagrangian, grid, bool(left_natural), bool(right_natural),
                         float(rtol), int(max_iter), bool(closed_form))
        return flow(plan, g0, g1, left_vals, right_vals)

    return evolve


evolve = evolution(_Plan, flow)
