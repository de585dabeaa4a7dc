r"""The beam's time step on trapezoidal rectangles, with the Cayley map, in closed form.

The rectangle march of :mod:`msvi.lie.rectangle_marching` solves the rows of a level of the
trapezoidal cells node by node for a split density (``∂²l/∂ξ∂η = 0``) by Newton's method with
automatic differentiation. For the beam (5.1) these rows are the triangle's local equation with
other weights, and this module solves them with the closed-form local solve of
:mod:`msvi.models.beam.cayley_step` (*the same equations*; ``tests/beam/test_trapezoidal_step.py``
checks both solves against each other).

**The rows.** In a trapezoidal cell ``□_a^j`` each edge carries half of the cell's measure: the
time edge at ``s_a`` enters the corners ``(0,0), (1,0)``, so its kinetic term is
``(Δt Δs/2) K(ξ_a^j)``, and the space edge of level ``j`` the corners ``(0,0), (0,1)``, so its
strain term is ``(Δt Δs/2) Φ(η_a^j)``; every corner has ``(Δt Δs/4) Π(g)``. With ``n_a`` the
number of cells at node ``a`` on the strip ``j`` (2 inside, 1 at ``a = 0, A``) and
``c_a = n_a/2``, the row of level ``j`` (:mod:`msvi.lie.rectangle`) is

    R_a^j = K_a + L_a + c_a ((Δt Δs/2) g^{-1}D_g(-Π) - μ(ξ_a^j)/Δt),

``μ(ξ) = (dcay^{-1}_{Δt ξ})^T Δt Δs J ξ`` (the triangle's Legendre transform), ``K_a`` the
partials ``T^{10}(□_a^{j-1}) + T^{11}(□_{a-1}^{j-1})`` carried from the previous strip and
``L_a = ([a > 0] Ad*_{τ(Δs η_{a-1})} λ_{a-1} - [a < A] λ_a)/Δs`` with the stress momenta
``λ_a = (dcay^{-1}_{Δs η_a})^T (Δt Δs/2) D_η(-Φ)`` of the level's strains. ``-R_a/c_a = 0`` is
the triangle's local equation ``μ(ξ)/Δt + k - d = 0`` with ``k = -(K_a + L_a)/c_a`` and the
gravity term ``d = (Δt Δs/2) ρA R^T a_g``: every node of the level, the free end included, is
solved for by the same closed-form iteration (:func:`~msvi.models.beam.cayley_step._local_solve`),
and a prescribed node takes ``ξ_a = τ^{-1}(g_a^{-1} b_a^{j+1})/Δt`` and ``g_a^{j+1} = b_a^{j+1}``,
as in the generic march.

**The partials carried** to the next step are those of the new strip's upper corners,

    K_a^{j+1} = c_a (Ad*_{τ(Δt ξ_a)} μ(ξ_a)/Δt + (Δt Δs/2) g^{-1}D_g(-Π)(g_a^{j+1}))
                + ([a > 0] Ad*_{τ(Δs η'_{a-1})} λ'_{a-1} - [a < A] λ'_a)/Δs,

with ``λ'`` the stress momenta of the new level's strains ``η'``, and their magnitudes term by
term (the ``|T|`` of :meth:`~msvi.lie.rectangle.LieRectangleLagrangian.cell_terms`), which scale
the next test. The test is the closed-form one (both the six-component and the rotational
residuals, see :mod:`~msvi.models.beam.cayley_step`), with the scale of ``k`` the sum of the
largest magnitudes of its terms over ``c_a`` (at least the generic march's component-wise
one).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from ...lie.rectangle_step import RectangleState
from ...solvers.stepper import Step
from .cayley_step import BeamStep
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
    rtmul,
    rtvec,
    split,
    store,
    stress_momenta,
    vmax,
)

__all__ = ["CayleyTrapezoidalBeamStep"]


def _before(v):
    """``v_{a-1}`` at the nodes ``a = 0..A`` (zero at ``a = 0``) from the edges ``a = 0..A-1``."""
    return jnp.concatenate([jnp.zeros_like(v[..., :1]), v], axis=-1)


def _after(v):
    """``v_a`` at the nodes ``a = 0..A`` (zero at ``a = A``) from the edges ``a = 0..A-1``."""
    return jnp.concatenate([v, jnp.zeros_like(v[..., :1])], axis=-1)


@dataclasses.dataclass(frozen=True)
class CayleyTrapezoidalBeamStep(BeamStep):
    """The time step of the trapezoidal rectangle march for the beam density (5.1) with the
    Cayley map, with the local solve in closed form (see the module docstring); the beam's
    constants are the density's ``params`` (see
    :class:`~msvi.models.beam.cayley_step.BeamStep`). Called by
    :func:`msvi.lie.rectangle_marching.rectangle_time_stepping` with ``closed_form=True`` in
    place of its generic step (the beam's trapezoidal density carries it as
    ``LieRectangleLagrangian.closed_form_step``).
    """

    def _gravity(self, plan, R):
        """``(Δt Δs/2) g^{-1} D_g(-Π)``, translational part, at the nodes of ``R``."""
        grid, p = plan.grid, plan.lagrangian.params
        if plan.lagrangian.invariant:
            return jnp.zeros(R.shape[1:])
        scale = 0.5 * grid.dt * grid.ds * p.line_density
        return scale * rtvec(R, p.gravity)

    def __call__(self, plan, state, j, left_vals, right_vals):
        """Step ``j`` of the trapezoidal march: the contract of a closed-form rectangle step,
        :class:`msvi.lie.rectangle_step.ClosedFormRectangleStepper`."""
        grid = plan.grid
        dt, ds, A = grid.dt, grid.ds, grid.A
        p = plan.lagrangian.params
        m = p.line_density
        Jw = p.inertia[:3, None]

        nodes = jnp.arange(A + 1)
        c = jnp.where((nodes == 0) | (nodes == A), 0.5, 1.0)     # c_a = n_a/2
        inv_c = 1.0 / c
        R, x = split(state.g)

        # the rows' known part K_a + L_a, and the scales of its terms
        Cw, Cv = p.stiffness[:3, None], p.stiffness[3:, None]
        _, _, (lw, lv), (tw, tv) = stress_momenta(R, x, Cw, Cv, dt, ds, 0.5)
        known = state.known.T
        known_scale = state.known_scale.T
        level_w = (_before(tw) - _after(lw)) / ds
        level_v = (_before(tv) - _after(lv)) / ds
        kw = -(known[:3] + level_w) * inv_c
        kv = -(known[3:] + level_v) * inv_c
        stress_w = (_before(vmax(tw)) + _after(vmax(lw))) / ds
        stress = (_before(vmax(tw, tv)) + _after(vmax(lw, lv))) / ds
        scale_k = (vmax(known_scale[:3], known_scale[3:]) + stress) * inv_c
        scale_kw = (vmax(known_scale[:3]) + stress_w) * inv_c
        dgv = self._gravity(plan, R)

        fixed = ((nodes == 0) & (not plan.left_natural)) | ((nodes == A)
                                                            & (not plan.right_natural))
        w, u, muw, muv, ok, rel, its = local_solve(plan, dt, ds, Jw, m, kw, kv, dgv, scale_k,
                                                    scale_kw, ~fixed, self.newton_steps)

        prescribed = not (plan.left_natural and plan.right_natural)
        if prescribed:
            # prescribed nodes: ξ from the given element, which the new level takes exactly
            Rb, xb = split(jnp.stack([left_vals[j + 1], right_vals[j + 1]]))
            Rb = jnp.where((nodes == 0)[None, None], Rb[..., :1], Rb[..., 1:])
            xb = jnp.where((nodes == 0)[None], xb[:, :1], xb[:, 1:])
            wb, ub = cay_inv(rtmul(R, Rb), rtvec(R, xb - x))
            mwb, mvb = dcay_inv_t(wb, ub, ds * Jw * wb, (ds * m) * ub)
            fix = fixed[None]
            w, u = jnp.where(fix, wb, w), jnp.where(fix, ub, u)
            muw, muv = jnp.where(fix, mwb, muw), jnp.where(fix, mvb, muv)
            ok, rel = ok | fixed, jnp.where(fixed, 0.0, rel)

        Rc, pc = store(cay(w, u))
        R_next = orthonormalize(store(matmul(R, Rc)))
        x_next = x + matvec(R, pc)
        if prescribed:
            R_next = jnp.where(fix[None], Rb, R_next)
            x_next = jnp.where(fix, xb, x_next)
        R_next, x_next = store((R_next, x_next))

        # the partials of the new strip's upper corners, carried to the next step
        amw, amv = coad(Rc, pc, muw, muv)
        dup = self._gravity(plan, R_next)
        _, _, (lw1, lv1), (tw1, tv1) = stress_momenta(R_next, x_next, Cw, Cv, dt, ds, 0.5)
        up_w = c * (amw / dt) + (_before(tw1) - _after(lw1)) / ds
        up_v = c * (amv / dt + dup) + (_before(tv1) - _after(lv1)) / ds
        up_sw = c * (jnp.abs(amw) / dt) + (_before(jnp.abs(tw1)) + _after(jnp.abs(lw1))) / ds
        up_sv = (c * (jnp.abs(amv) / dt + jnp.abs(dup))
                 + (_before(jnp.abs(tv1)) + _after(jnp.abs(lv1))) / ds)
        xi = jnp.concatenate([w, u]).T / dt
        new = RectangleState(join(R_next, x_next), xi, jnp.concatenate([up_w, up_v]).T,
                             jnp.concatenate([up_sw, up_sv]).T)
        return Step(new, ok, rel, its, rate=xi)
