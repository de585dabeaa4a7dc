"""The triangle step of a group field: the Lie group DCEL (4.7) at the nodes of one level.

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

Two steppers: :class:`TriangleStepper`, the generic local solve (Newton with autodiff
Jacobians), and :class:`ClosedFormTriangleStepper`, a density's own step for the same
equations (the contract of a user-supplied closed-form step is that class's docstring).
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..pytree import register
from .march_state import MarchState, check_resume_arrays
from ..solvers.newton import newton_blocks
from ..solvers.stepper import Step, Stepper
from .equations import level_strains, relative_rates
from .forcing import Forcing, space_weights
from .lagrangian import LieLagrangian

__all__ = ["ClosedFormTriangleStepper", "TrianglePlan", "TriangleState", "TriangleStepper",
           "forced_step", "generic_step", "initial_state", "orthonormalize", "stepper_for"]


@dataclasses.dataclass(frozen=True)
class TrianglePlan:
    """One Lie triangle march: the density and the grid (data: their ``params`` and steps are
    traced values of the compiled step, so a new material or step size reuses the program)
    and the kinds of the sides ``a = 0, A``, the tolerance, the iteration limit and whether
    the density's closed-form step is used (static: the key of the program); ``forcing``: the
    nodal forces of :mod:`msvi.lie.forcing` (``None``: none); ``shared``: what the steps of
    a compiled march share, computed from the plan's data at the start of the program by the
    closed-form step's ``shared(plan)`` where it has one
    (:meth:`ClosedFormTriangleStepper.prepared`; ``None``: nothing)."""

    lagrangian: LieLagrangian
    grid: Grid
    left_natural: bool
    right_natural: bool
    rtol: float
    max_iter: int
    closed_form: bool = False
    forcing: Forcing | None = None
    shared: Any = None


register(TrianglePlan, data=("lagrangian", "grid", "forcing", "shared"),
         static=("left_natural", "right_natural", "rtol", "max_iter", "closed_form"))


class TriangleState(NamedTuple):
    """The state of the march at level ``j``."""

    g_prev: jax.Array  # (A+1, n, n): g^{j-1}
    g_cur: jax.Array   # (A+1, n, n): g^j (its last node as step j-1 left it)
    m_prev: jax.Array  # (A, dim): Ad*_{τ(Δt ξ^{j-1})} μ^{j-1}


def orthonormalize(g):
    """One Newton-Schulz step ``R <- R (3I - R^T R)/2`` on the rotation block: removes the
    O(ε) per step drift of ``R`` off SO(3) that products accumulate."""
    n = g.shape[-1]
    R = g[..., :3, :3]
    RtR = jnp.swapaxes(R, -1, -2) @ R
    R = 0.5 * R @ (3.0 * jnp.eye(3) - RtR)
    return g.at[..., :3, :3].set(R) if n == 4 else R


def _at_nodes(plan: TrianglePlan, j):
    """Vectorized ``(d_g, μ, λ)`` of the cells ``(j, a)``, ``a = 0..len-1``, at the
    deviations of the rates from the density's origin."""
    lag, grid = plan.lagrangian, plan.grid

    def one(g, x, e, a):
        return lag.momenta_of_deviations(g, x, e, grid.dt, grid.ds, j, a)

    return jax.vmap(one)


def initial_state(plan: TrianglePlan, g0, g1):
    """``(state at level 1, ξ^0)`` from the levels ``g^0, g^1``."""
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    A = grid.A
    x = lag.deviation(relative_rates(lag, g0[:-1], g1[:-1], grid.dt), 0)
    e = lag.deviation(level_strains(lag, g0, grid.ds), 1)
    _, mu, _ = _at_nodes(plan, 0)(g0[:-1], x, e, jnp.arange(A))
    return TriangleState(g0, g1, group.coAd(tau.tau(grid.dt * lag.rate(x, 0)), mu)), x


def generic_step(plan: TrianglePlan, state: TriangleState, j, left_vals, right_vals) -> Step:
    """Step ``j`` with the generic local solve (module docstring): ``converged`` and
    ``residual`` of the ``A`` nodes, and of the end's Legendre solve after them when the side
    ``a = A`` is natural. The unknowns are the deviations ``x = ξ - ξ°`` of the velocities
    from the density's origin (the velocities themselves without one), and so is the
    step's ``rate``."""
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    dt, ds, A, d = grid.dt, grid.ds, grid.A, lag.dim
    rtol, max_iter = plan.rtol, plan.max_iter
    g = state.g_cur
    a_idx = jnp.arange(A)
    at_rest = lag.deviation(jnp.zeros(d), 0)        # ξ = 0 (λ does not depend on ξ)

    if plan.right_natural:
        # (4.8): λ_{A-1}^j = 0 fixes the strain of the last segment, hence g_A^j.
        last = g[A - 1]
        e0 = lag.deviation(relative_rates(lag, last, g[A], ds), 1)
        e_zero = lag.deviation(jnp.zeros(d), 1)     # the scale: λ at η = 0

        def end_equation(e):
            _, _, lam = lag.momenta_of_deviations(last, at_rest, e[0], dt, ds, j, A - 1)
            _, _, lam_ref = lag.momenta_of_deviations(last, at_rest, e_zero, dt, ds, j, A - 1)
            return lam[None], jnp.max(jnp.abs(lam) + jnp.abs(lam_ref))[None]

        end = newton_blocks(end_equation, e0[None], rtol, max_iter)
        g = g.at[A].set(orthonormalize(group.compose(last, tau.tau(ds * lag.rate(end.z[0], 1)))))

    e = lag.deviation(level_strains(lag, g, ds), 1)
    eta = lag.rate(e, 1)
    _, _, lam = _at_nodes(plan, j)(g[:-1], jnp.broadcast_to(at_rest, (A, d)), e, a_idx)
    t3 = group.coAd(tau.tau(ds * eta), lam)                       # Ad*_{τ(Δs η_a)} λ_a
    t3_before = jnp.concatenate([jnp.zeros((1, d)), t3[:-1]])     # the a-1 term
    known = -state.m_prev / dt + (lam - t3_before) / ds
    known_scale = (jnp.abs(state.m_prev) / dt + (jnp.abs(lam) + jnp.abs(t3_before)) / ds)

    def equation(x):
        d_g, mu, _ = _at_nodes(plan, j)(g[:-1], x, e, a_idx)
        r = mu / dt + known - d_g
        return r, jnp.max(jnp.abs(mu) / dt + known_scale + jnp.abs(d_g), axis=1)

    x_guess = lag.deviation(relative_rates(lag, state.g_prev[:-1], g[:-1], dt), 0)
    if not plan.left_natural:
        x_left = lag.deviation(relative_rates(lag, g[0], left_vals[j + 1], dt), 0)
        x_guess = x_guess.at[0].set(x_left)
    res = newton_blocks(equation, x_guess, rtol, max_iter)
    x, ok, rel, its = res.z, res.converged, res.residual, res.iterations
    if not plan.left_natural:
        x = x.at[0].set(x_left)
        ok, rel = ok.at[0].set(True), rel.at[0].set(0.0)
    _, mu, _ = _at_nodes(plan, j)(g[:-1], x, e, a_idx)
    step = tau.tau(dt * lag.rate(x, 0))
    g_next_bulk = orthonormalize(group.compose(g[:-1], step))
    if plan.right_natural:
        g_next_end = orthonormalize(group.compose(g_next_bulk[-1], tau.tau(ds * eta[-1])))
        ok = jnp.concatenate([ok, end.converged])
        rel = jnp.concatenate([rel, end.residual])
        its = jnp.maximum(its, end.iterations)
    else:
        g_next_end = right_vals[j + 1]
    g_next = jnp.concatenate([g_next_bulk, g_next_end[None]])
    return Step(TriangleState(g, g_next, group.coAd(step, mu)), ok, rel, its, end=g[A],
                rate=x)


def forced_step(plan: TrianglePlan, state: TriangleState, j, left_vals, right_vals,
                inner) -> Step:
    """Step ``j`` under the nodal forces ``f^j`` of ``plan.forcing`` (:mod:`msvi.lie.forcing`),
    with the unforced step ``inner`` (:func:`generic_step` or a closed-form step, which need
    not know about forces):

    * a natural side ``a = A`` is fixed first by the forced (4.8),
      ``Ad*_{τ(Δs η_{A-1}^j)} λ_{A-1}^j / Δs + Δt f_A^j = 0``, a Newton solve for
      ``η_{A-1}^j`` with ``f_A`` evaluated at the level it gives (a dead load turns with the
      end, a viscous stress sees its strain rate);
    * the forces of the nodes ``a < A`` enter (4.7) as ``Δt f_a^j``; the step carries them in
      the known momentum, ``Ad*_{τ(Δt ξ^{j-1})} μ^{j-1} + Δt² f^j`` (the term ``/Δt`` of
      (4.7)), so that ``inner`` solves the forced equations as they are;
    * ``inner`` then steps with the end as fixed (a prescribed side to it), and the next
      level's end is the guess the unforced step makes (the last segment's relative element
      carried over).

    ``converged``, ``residual``: those of ``inner`` and, for a natural side, of the end's
    solve after them."""
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    dt, ds, A, d = grid.dt, grid.ds, grid.A, lag.dim
    t = grid.t0 + j * dt
    weights = space_weights("triangle", A)
    g = state.g_cur

    def forces(level):
        return plan.forcing.nodal(lag, grid, state.g_prev, level, t, weights)

    if plan.right_natural:
        last = g[A - 1]
        at_rest = lag.deviation(jnp.zeros(d), 0)
        e_zero = lag.deviation(jnp.zeros(d), 1)

        def end_level(e):
            return g.at[A].set(orthonormalize(
                group.compose(last, tau.tau(ds * lag.rate(e, 1)))))

        _, _, lam_ref = lag.momenta_of_deviations(last, at_rest, e_zero, dt, ds, j, A - 1)

        def end_equation(e):
            e = e[0]
            _, _, lam = lag.momenta_of_deviations(last, at_rest, e, dt, ds, j, A - 1)
            stress = group.coAd(tau.tau(ds * lag.rate(e, 1)), lam)
            f_end = forces(end_level(e))[A] if plan.forcing.acts_at_free_end else jnp.zeros(d)
            r = stress / ds + dt * f_end
            scale = jnp.max(jnp.abs(stress) / ds + jnp.abs(lam_ref) / ds + dt * jnp.abs(f_end))
            return r[None], scale[None]

        e0 = lag.deviation(relative_rates(lag, last, g[A], ds), 1)
        end = newton_blocks(end_equation, e0[None], plan.rtol, plan.max_iter)
        g = end_level(end.z[0])
        right_vals = right_vals.at[j + 1].set(g[A])      # replaced below
    f = forces(g)
    kicked = state._replace(g_cur=g, m_prev=state.m_prev + dt**2 * f[:A])
    inner_plan = dataclasses.replace(plan, right_natural=False) if plan.right_natural else plan
    out = inner(inner_plan, kicked, j, left_vals, right_vals)
    if not plan.right_natural:
        return out
    g_next = out.state.g_cur
    segment = group.compose(group.inverse(g[A - 1]), g[A])
    g_next = g_next.at[A].set(orthonormalize(group.compose(g_next[A - 1], segment)))
    return out._replace(state=out.state._replace(g_cur=g_next),
                        converged=jnp.concatenate([out.converged, end.converged]),
                        residual=jnp.concatenate([out.residual, end.residual]),
                        iterations=jnp.maximum(out.iterations, end.iterations), end=g[A])


@dataclasses.dataclass(frozen=True)
class TriangleStepper(Stepper):
    """The Lie triangle march with the generic local solve (module docstring). State:
    :class:`TriangleState`; rates: the velocities ``ξ^j`` ``(A, dim)``; ``end``: ``g_A^j``
    as the step fixes it. Checkpoints: :class:`~msvi.lie.march_state.MarchState`."""

    def init(self, plan, first, second):
        return initial_state(plan, first, second)

    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        if plan.forcing is not None:
            return forced_step(plan, state, j, *sides, generic_step)
        return generic_step(plan, state, j, *sides)

    def level(self, state):
        return state.g_cur

    def checkpoint(self, plan, level, field, rates, residual, iterations, state,
                   substeps=None):
        """A :class:`~msvi.lie.march_state.MarchState`: the levels, the velocities, the
        per-step tests and the state (as the chunk left it)."""
        return MarchState(level, field, rates, residual, iterations,
                          tuple(np.asarray(x) for x in state))

    def check_resume(self, plan, resume, first, second) -> None:
        grid, lag = plan.grid, plan.lagrangian
        A, n, dim = grid.A, lag.matrix_size, lag.dim
        check_resume_arrays(resume, grid, n, (A, dim), {
            "g_prev": (A + 1, n, n), "g_cur": (A + 1, n, n), "m_prev": (A, dim)})
        # (the last node of g^1 may have been corrected by a natural side a = A)
        if not (np.array_equal(resume.g[0, :-1], first[:-1])
                and np.array_equal(resume.g[1, :-1], second[:-1])):
            raise ValueError("resume: the state's first two levels differ from g0, g1")

    def restored(self, carried):
        return TriangleState(*(jnp.asarray(x, dtype=jnp.float64) for x in carried))


@dataclasses.dataclass(frozen=True)
class ClosedFormTriangleStepper(TriangleStepper):
    """The Lie triangle march with the density's own step, ``plan.lagrangian.closed_form_step``
    (``closed_form=True``): the same equations (4.7), (4.8) with the local solve written out.

    **The contract of a closed-form triangle step.** A value (hashable, compared by ``==``;
    e.g. a frozen dataclass: equal steps share compiled programs) called as
    ``step(plan, state, j, left_vals, right_vals) -> Step`` inside the compiled march, with

    * ``plan``: the :class:`TrianglePlan` (``plan.lagrangian`` the density, whose ``params``
      are traced; ``plan.grid`` with traced ``dt``, ``ds``; the static ``left_natural``,
      ``right_natural``, ``rtol``, ``max_iter``);
    * ``state``: the :class:`TriangleState` at level ``j`` (``g^{j-1}``, ``g^j`` with its last
      node as step ``j-1`` left it, and ``Ad*_{τ(Δt ξ^{j-1})} μ^{j-1}``);
    * ``j``: the step (a traced integer); ``left_vals``, ``right_vals``: the prescribed
      elements at ``a = 0, A`` of every level, ``(N+1, n, n)`` (identities on natural sides;
      a prescribed node of level ``j+1`` is ``left_vals[j + 1]``);

    returning a :class:`~msvi.solvers.stepper.Step` with ``state`` the
    :class:`TriangleState` at level ``j+1`` (``g^j`` with its end as the step fixed it,
    ``g^{j+1}``, ``Ad*_{τ(Δt ξ^j)} μ^j``), ``converged``, ``residual`` one entry per node
    ``a = 0..A-1`` (a prescribed node: ``True``, ``0``), ``iterations``, ``end = g_A^j`` and
    ``rate = ξ^j`` ``(A, dim)``. It must solve the equations of :class:`TriangleStepper` to
    the tolerance ``plan.rtol``, keep the telescoping structure (update
    ``g^{j+1} = g^j τ(Δt ξ)`` by the group product, carry the ``μ`` it used), be pure JAX
    (no host callbacks) and differentiable as the implicit function of its equations
    (e.g. a ``custom_jvp`` at the root). Optionally, a method ``shared(plan)`` returning a
    pytree of arrays computed from the plan's data once per compiled march, which the step
    then finds as ``plan.shared`` (``None`` where the plan was not prepared by this stepper:
    the step must then compute it itself).
    :class:`msvi.models.beam.cayley_step.CayleyBeamStep` is one."""

    def prepared(self, plan):
        """The plan with the closed-form step's ``shared(plan)`` (its constants at the nodes,
        computed once per compiled march), where the step has that method."""
        shared = getattr(plan.lagrangian.closed_form_step, "shared", None)
        return plan if shared is None else dataclasses.replace(plan, shared=shared(plan))

    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        if plan.forcing is not None:
            return forced_step(plan, state, j, *sides, plan.lagrangian.closed_form_step)
        return plan.lagrangian.closed_form_step(plan, state, j, *sides)


def stepper_for(plan: TrianglePlan) -> TriangleStepper:
    """The stepper of a plan: the density's closed-form step or the generic one."""
    return ClosedFormTriangleStepper() if plan.closed_form else TriangleStepper()
