"""The beam's time step on the triangle, with the Cayley map, in closed form.

The time march of :mod:`msvi.lie.marching` solves the Lie group DCEL (4.7) at every node by
Newton's method on the six components of ``ξ_a^j``, with Jacobians from automatic
differentiation. For the beam density (5.1) with the Cayley map the local equation has a
structure that makes most of that work unnecessary; this module solves *the same equations*
with it, for the march to use in place of the generic local solve (same levels to the
tolerance of the solve; ``tests/beam/test_beam.py`` and ``tests/beam/test_cayley_step.py``
check both against each other).

**The local equation.** At node ``a`` the step solves ``μ(ξ)/Δt + k_a - g^{-1}D_g l̄ = 0`` with
the known ``k_a = -Ad*_{τ(Δt ξ_a^{j-1})} μ_a^{j-1}/Δt + (λ_a^j - Ad*_{τ(Δs η_{a-1}^j)} λ_{a-1}^j)/Δs``
and ``μ(ξ) = (dcay^{-1}_{Δt ξ})^T Δt Δs J ξ``. With ``x = Δt ξ = (w, u)``, ``J = diag(J_ω, m I)``
(``m = ρA``) and ``dcay^{-1}_x = [[I - W/2 + w w^T/4, 0], [-U/2 + W U/4, I - W/2]]`` (se3.py),
the equation ``(dcay^{-1}_x)^T J ξ = b``, ``b = (g^{-1}D_g l̄ - k_a)/Δs``, reads, for
``π = J_ω ω`` and ``p = m v``,

    p + ½ w × p = b_v,
    π + ½ w × π + ¼ (w·π) w + ½ u × p + ¼ u × (w × p) = b_w.

Since ``u = Δt p/m`` is parallel to ``p``, ``u × p = 0`` and ``u × (w × p) = (Δt/m)(|p|² w - (p·w) p)``.
The first equation gives ``p`` in closed form for a given ``w``,
``p = (b_v - ½ w × b_v + ¼ (w·b_v) w)/(1 + |w|²/4)`` (the inverse of ``I + W/2``), and the
second is three equations in ``ω``,

    F(ω) = J_ω ω + (Δt/2) ω × J_ω ω + (Δt²/4)(ω·J_ω ω) ω + (Δt²/4m)(|p|² ω - (p·ω) p) - b_w = 0,

solved by Newton's method with the ``3 x 3`` Jacobian and the ``3 x 3`` solve by the
adjugate. The first iterate solves ``F`` without its ``O(Δt ω)`` terms and with ``p = b_v``,
the linear system ``(J_ω + (Δt²/4m)(|b_v|² I - b_v b_v^T)) ω = b_w``: the ``p``-terms are not
small for a slender beam, whose ``|J_ω|`` is tiny beside ``m Δt² |v|²``. One correction is
always made, with the Jacobian for ``p`` held fixed (enough for most steps); any further one,
in a loop until the test below holds, with the whole Jacobian (``p`` depends on ``ω`` through
``w``), so that the iteration stays quadratic when the beam whips: at ``Δt |ω| ~ 0.1`` the
fixed-``p`` Jacobian is off by a relative 5e-4 and the iteration only converges linearly.
Vectors and matrices over the nodes are arrays ``(3, n)`` and ``(3, 3, n)``, so that the
compiler fuses the step into few short loops over the nodes (docs/performance.md).

The free end (4.8): ``λ_{A-1}^j = 0`` is ``C(η_{A-1}^j - E6) = 0`` for the beam, so
``η_{A-1}^j = E6`` and ``g_A^j = g_{A-1}^j cay(Δs E6) = (R_{A-1}, r_{A-1} + Δs R_{A-1} e_3)``
without a solve.

**Convergence.** Per node, two relative residuals must be below ``rtol`` (plus ``8ε``):

* the generic march's, ``max|E|`` over the six components with the scale
  ``max|μ|/Δt + max|m^{j-1}|/Δt + (max|λ_a| + max|Ad* λ_{a-1}|)/Δs + max|D_g l̄|`` (at least
  the generic march's component-wise one);
* the rotational rows' own, ``max|E_w|`` with the scale of their terms,
  ``(max|μ_w| + |u| |y_v|)/Δt + max|m_w^{j-1}|/Δt + (max|λ_w| + max|(Ad* λ_{a-1})_w|)/Δs``
  (``|u| |y_v|``: the size of the translational coupling terms of ``(dcay^{-1})^T``, zero in
  exact arithmetic but not in rounding). For a slender beam the rotational rows are orders of
  magnitude smaller than the translational ones, and the first test alone would leave ``ω``
  with a relative error far above ``rtol`` (seen as levels 3e-10 apart from the generic
  solve's over 10^4 steps of the free beam, against 1e-12 with this test and rtol 1e-14).

The reported residual is the larger of the two. Node 0 of a prescribed side is not solved
for (its velocity comes from the given ``g_0^{j+1}``) and is left out of the test.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from ...lie.triangle_step import TriangleState
from ...solvers.stepper import Step
from .closed_form import (
    cay,
    cay_inv,
    coad,
    dcay_inv_t,
    join,
    local_solve,
    matmul,
    matvec,
    orthonormalize,
    rows,
    rtmul,
    rtvec,
    shift,
    split,
    store,
    stress_momenta,
    vmax,
)

__all__ = ["BeamStep", "CayleyBeamStep", "NodeConstants", "stress_momenta"]


class NodeConstants(NamedTuple):
    """The beam's constants at the nodes ``a = 0..A-1`` that a triangle step solves for (and
    at the edges ``a = 0..A-1`` of its level): ``dt``, ``ds``, ``m = ρA`` ``(A,)``; the
    rotational inertia ``Jw``, the stiffnesses ``Cw`` (bending, torsion), ``Cv`` (shear,
    axial) and the gravitational acceleration ``gravity`` ``(3, A)``.

    Computed once per compiled march (:meth:`CayleyBeamStep.shared`, the plan's ``shared``),
    so that every product of a constant with a node array is one of two node arrays. The
    values are those of the numbers; what changes is reverse mode. The cotangent of a
    constant broadcast inside the step is summed over the nodes at every step, once per use
    (about 20 sums a step: 11% of a gradient, 2% with this layout; docs/design.md, "Measured
    cost"). The cotangent of a node array is carried node by node through the backward
    march and summed once, by the transpose of the broadcast before the loop."""

    dt: jax.Array
    ds: jax.Array
    m: jax.Array
    Jw: jax.Array
    Cw: jax.Array
    Cv: jax.Array
    gravity: jax.Array


@dataclasses.dataclass(frozen=True)
class BeamStep:
    """What a closed-form beam step keeps of its own: ``newton_steps``, the corrections always
    made before the convergence test. The constants of the beam are the density's
    ``params`` (:class:`~msvi.models.beam.params.BeamParams`, traced values of the compiled
    march); a step is a value (equal steps share compiled marches), and whether gravity acts
    is the density's static ``invariant`` flag."""

    newton_steps: int = 1


@dataclasses.dataclass(frozen=True)
class CayleyBeamStep(BeamStep):
    """The time step of the triangle march (4.7) for the beam density (5.1) with the Cayley
    map, with the local solve in closed form (see the module docstring). Called by
    :func:`msvi.lie.marching.lie_time_stepping` with ``closed_form=True`` in place of its
    generic step (the beam's density carries it as ``LieLagrangian.closed_form_step``).
    """

    def shared(self, plan) -> NodeConstants:
        """The constants of the step at its ``A`` nodes (:class:`NodeConstants`), from the
        plan's grid and the density's ``params``: what the steps of a compiled march share,
        stored as the plan's ``shared`` by
        :meth:`~msvi.lie.triangle_step.ClosedFormTriangleStepper.prepared`."""
        A, p = plan.grid.A, plan.lagrangian.params

        def nodes(x):
            x = jnp.asarray(x, dtype=jnp.float64)
            return jnp.broadcast_to(x[..., None], x.shape + (A,))

        return NodeConstants(nodes(plan.grid.dt), nodes(plan.grid.ds), nodes(p.line_density),
                             nodes(p.inertia[:3]), nodes(p.stiffness[:3]),
                             nodes(p.stiffness[3:]), nodes(p.gravity))

    def __call__(self, plan, state, j, left_vals, right_vals):
        """Step ``j`` of the triangle march: the contract of a closed-form triangle step,
        :class:`msvi.lie.triangle_step.ClosedFormTriangleStepper`. The constants are the
        plan's ``shared`` :class:`NodeConstants`, or computed here from the plan where it has
        none (a plan not prepared by the march's stepper)."""
        A, ds = plan.grid.A, plan.grid.ds
        c = plan.shared if plan.shared is not None else self.shared(plan)
        dt_n, ds_n, m, Jw = c.dt, c.ds, c.m, c.Jw
        dts = dt_n * ds_n

        R, x = split(state.g_cur)
        if plan.right_natural:
            # (4.8) for the beam: η_{A-1} = E6, so g_A = g_{A-1} cay(Δs E6); only the last
            # segment sees the new end (the other nodes are read from the level as given)
            last = R[..., A - 1 : A]
            R_end, x_end = store((orthonormalize(store(last)),
                                   x[:, A - 1 : A] + ds * last[:, 2]))
            R = jnp.concatenate([R[..., :A], R_end], axis=-1)
            x = jnp.concatenate([x[:, :A], x_end], axis=-1)
        R0, x0 = R[..., :-1], x[:, :-1]

        # strains of the level and the stress momenta λ = (dcay^{-1}_{Δs η})^T D_η l̄
        Rrel, prel, (lw, lv), (tw, tv) = stress_momenta(R, x, c.Cw, c.Cv, dt_n, ds_n, 1.0)
        tw_b, tv_b = shift(tw), shift(tv)                # the a-1 term
        m_prev = state.m_prev.T
        mw_prev, mv_prev = m_prev[:3], m_prev[3:]
        kw = -mw_prev / dt_n + (lw - tw_b) / ds_n
        kv = -mv_prev / dt_n + (lv - tv_b) / ds_n
        # the scale of k: max |m_prev|/Δt + (max |λ| + max |Ad* λ_{a-1}|)/Δs (at least the
        # generic march's component-wise sum)
        scale_k = vmax(mw_prev, mv_prev) / dt_n + (vmax(lw, lv) + vmax(tw_b, tv_b)) / ds_n
        # and of its rotational rows alone, which are far smaller than the translational ones
        # for a slender beam (|J_ω| << m Δs²): a relative residual of the whole equation
        # would let ω carry a relative error |E|/|E_w| times larger
        scale_kw = vmax(mw_prev) / dt_n + (vmax(lw) + vmax(tw_b)) / ds_n
        if not plan.lagrangian.invariant:
            dgv = (dts * m) * rtvec(R0, c.gravity)
        else:
            dgv = jnp.zeros((3, A))
        # node 0 of a prescribed side is not solved for (its velocity comes from the given
        # g_0^{j+1} below): its iterate must not hold the iteration up
        solved = jnp.arange(A) >= (0 if plan.left_natural else 1)
        w, u, muw, muv, ok, rel, its = local_solve(plan, dt_n, ds_n, Jw, m, kw, kv, dgv,
                                                    scale_k, scale_kw, solved,
                                                    self.newton_steps)
        if not plan.left_natural:
            # the prescribed node 0: ξ_0 from the given g_0^{j+1}, μ_0 computed from it
            Rl, xl = split(left_vals[j + 1][None])
            Ra, xa = R[..., :1], x[:, :1]
            w0, u0 = cay_inv(rtmul(Ra, Rl), rtvec(Ra, xl - xa))
            mw0, mv0 = dcay_inv_t(w0, u0, (ds_n * Jw)[:, :1] * w0, (ds_n * m)[:1] * u0)

            def first(a, b):
                return jnp.concatenate([a, b[:, 1:]], axis=-1)

            w, u, muw, muv = first(w0, w), first(u0, u), first(mw0, muw), first(mv0, muv)
            ok, rel = ok.at[0].set(True), rel.at[0].set(0.0)
        Rc, pc = store(cay(w, u))
        mw_new, mv_new = coad(Rc, pc, muw, muv)
        R0c = rows(R0, axis=1)
        R_next, x_next = store((orthonormalize(store(matmul(R0c, Rc))),
                                   x0 + matvec(R0c, pc)))
        if plan.right_natural:
            Rn, xn = R_next[..., A - 1 :], x_next[:, A - 1 :]
            Re, pe = Rrel[..., A - 1 :], prel[:, A - 1 :]
            g_next = join(jnp.concatenate([R_next, orthonormalize(matmul(Rn, Re))], axis=-1),
                           jnp.concatenate([x_next, xn + matvec(Rn, pe)], axis=-1))
        else:
            g_next = jnp.concatenate([join(R_next, x_next), right_vals[j + 1][None]])
        g_cur = join(R, x)
        xi = (jnp.concatenate([w, u]) / dt_n).T
        m_new = jnp.concatenate([mw_new, mv_new]).T
        return Step(TriangleState(g_cur, g_next, m_new), ok, rel, its, end=g_cur[A], rate=xi)
