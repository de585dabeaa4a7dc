"""The beam's time-midpoint cells with the Cayley map, in closed form, for the banded level
solve of the implicit rectangle march.

The time-midpoint density of the beam (:mod:`msvi.models.beam.density`) is

    l̄_d = Δt Δs [½(K(ξ_0) + K(ξ_1)) - Φ(η̄) - ¼ Σ_{p,q} Π(g_pq)],    η̄ = (η_0 + η_1)/2,

with ``K(ξ) = ½ <J ξ, ξ>``, ``Φ(η) = ½ <C (η - E6), η - E6>`` and ``Π(g) = -ρA <a_g, r>``. Its
partials (the notation of :mod:`msvi.lie.rectangle`) are, with no derivative to take,

    D_{ξ_q} l̄_d = (Δt Δs/2) J ξ_q,      D_{η_p} l̄_d = -(Δt Δs/2) C (η̄ - E6),
    d_pq = g_pq^{-1} D_{g_pq} l̄_d = (Δt Δs/4) (0, ρA R_pq^T a_g),

and the momenta of the edges ``μ_q = (dcay^{-1}_{Δt ξ_q})^T D_{ξ_q} l̄_d``, ``λ_p =
(dcay^{-1}_{Δs η_p})^T D_{η_p} l̄_d``. The partials of the four corners are then

    T^{00} = d_00 - μ_0/Δt - λ_0/Δs,              T^{10} = d_10 + Ad*_{cay(Δt ξ_0)} μ_0/Δt - λ_1/Δs,
    T^{01} = d_01 - μ_1/Δt + Ad*_{cay(Δs η_0)} λ_0/Δs,
    T^{11} = d_11 + Ad*_{cay(Δt ξ_1)} μ_1/Δt + Ad*_{cay(Δs η_1)} λ_1/Δs,

the new strain from relative elements, ``η_1 = cay^{-1}(cay(Δt ξ_0)^{-1} (g_00^{-1} g_01)
cay(Δt ξ_1))/Δs``, and ``g_1q = g_0q cay(Δt ξ_q)``. These are the rows that the generic cells
of the banded level solve (:mod:`msvi.lie.rectangle_step`) compute by automatic
differentiation of the density and by the group's matrices; written out with the node-wise
algebra of :mod:`msvi.models.beam.closed_form` (on one cell: vectors ``(3,)``, matrices
``(3, 3)``), they agree with them to rounding (``tests/lie_rectangle/test_midpoint_cells.py``)
at a fraction of the work: the rows are evaluated several times a step by the chord
iteration, and their Jacobian blocks are forward-mode products of the same functions.

The known level's constants (``g_a^{-1} g_{a+1}`` of its edges and ``η_0``) are computed once
per step, and the new level ``g^{j+1} = g^j cay(Δt ξ)`` once per step from the velocities
solved for, also in closed form. ``Ad*_{cay(Δs η_0)}`` is taken at ``g_a^{-1} g_{a+1}`` itself
(``cay(Δs η_0)`` is that element, to rounding). The forces of a forcing are the generic
ones.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from .closed_form import (
    cay,
    cay_inv,
    coad,
    dcay_inv_t,
    join,
    matmul,
    matvec,
    orthonormalize,
    rtmul,
    rtvec,
    split,
    store,
)

__all__ = ["CayleyTimeMidpointBeamCells"]


_E6 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def _split6(x):
    return x[:3], x[3:]


@dataclasses.dataclass(frozen=True)
class CayleyTimeMidpointBeamCells:
    """The cells of the beam's time-midpoint density (5.1) with the Cayley map, in closed
    form (module docstring): the density's ``closed_form_step`` on time-midpoint cells, used
    by the banded level solve with ``closed_form=True``.

    **The contract of closed-form banded cells.** A value (hashable, compared by ``==``)
    with three methods, called inside the compiled march of a
    :class:`~msvi.lie.rectangle_step.RectanglePlan` (its steps and the density's ``params``
    are traced) at the known level ``g = g^j`` ``(A+1, n, n)``, whose results must be those
    of the generic banded solve (:mod:`msvi.lie.rectangle_step`) to rounding:

    * :meth:`constants` ``(plan, g)``: a tuple of arrays over the ``A`` cells of strip
      ``j``, whose first four are ``g_00 = g_a``, ``g_01 = g_{a+1}``, ``r_0 = g_a^{-1}
      g_{a+1}`` ``(A, n, n)`` and ``η_0`` ``(A, dim)`` (the forces of a forcing read the last
      two);
    * :meth:`cells` ``(plan, g, constants) -> (lean_at, full, strain)``: the functions of
      one cell (the solve maps them over the cells), given its velocities ``ξ_0, ξ_1``
      ``(dim,)`` and its entries of ``constants``: ``strain(ξ_0, ξ_1, r_0) -> η_1``;
      ``lean_at(ξ_0, ξ_1, δ, *constants) -> ((T^{00}, T^{01}), (|T^{00}|, |T^{01}|))`` at the
      new strain ``η_1 + δ``; ``full(ξ_0, ξ_1, *constants) -> (T, |T|)`` ``(4, dim)``, in
      the vertex order ``00, 10, 01, 11`` (``|T|``: the sums of the magnitudes of the terms
      of each partial, the scale of its rounding);
    * :meth:`advance` ``(plan, g, ξ) -> g τ(Δt ξ)`` ``(A+1, n, n)``, the new level, its
      rotations returned to the group as the generic march does.

    The functions are pure JAX and differentiable (forward mode gives the Jacobian blocks;
    the march's derivatives are those of the implicit function of the rows)."""

    def constants(self, plan, g):
        """``(g_a, g_{a+1}, g_a^{-1} g_{a+1}, η_0)`` of the edges of the known level."""
        R, x = split(g)
        R0 = R[..., :-1]
        Rrel, prel = store((rtmul(R0, R[..., 1:]), rtvec(R0, x[:, 1:] - x[:, :-1])))
        w, u = cay_inv(Rrel, prel)
        eta0 = jnp.concatenate([w, u]).T / plan.grid.ds
        return g[:-1], g[1:], join(Rrel, prel), eta0

    def advance(self, plan, g, xi):
        """``g^{j+1} = g^j cay(Δt ξ)``, the rotations by one Newton-Schulz step."""
        R, x = split(g)
        w, u = (plan.grid.dt * xi).T[:3], (plan.grid.dt * xi).T[3:]
        Rc, pc = store(cay(w, u))
        return join(orthonormalize(store(matmul(R, Rc))), x + matvec(R, pc))

    def cells(self, plan, g, constants):
        """``(lean_at, full, strain)`` of one cell of strip ``j`` (the class docstring)."""
        lag, grid = plan.lagrangian, plan.grid
        dt, ds, p = grid.dt, grid.ds, lag.params
        invariant = lag.invariant

        # vectors (3,), (6,) and matrices (3, 3) of one cell

        def strain(x0, x1, Rr, pr):
            """``η_1 = cay^{-1}(cay(Δt ξ_0)^{-1} r_0 cay(Δt ξ_1))/Δs``, ``r_0 = (R_r, p_r)``."""
            R0, p0 = cay(*_split6(dt * x0))
            R1, p1 = cay(*_split6(dt * x1))
            M = rtmul(R0, Rr)                               # R_0^T R_r
            w, u = cay_inv(matmul(M, R1), matvec(M, p1) + rtvec(R0, pr - p0))
            return jnp.concatenate([w, u]) / ds

        def momentum(x):
            """``μ/Δt = (dcay^{-1}_{Δt ξ})^T (Δt Δs/2) J ξ/Δt``."""
            w, u = _split6(dt * x)
            h = 0.5 * ds
            return jnp.concatenate(dcay_inv_t(w, u, (h * p.inertia[:3]) * x[:3],
                                              (h * p.line_density) * x[3:]))

        def stress_momenta(e1, e0, Rr, pr):
            """``λ_0/Δs`` and ``Ad*_{cay(Δs η_0)} λ_0/Δs`` for ``D_{η_0} l̄_d = -(Δt Δs/2)
            C (η̄ - E6)`` (``Ad*`` at ``r_0 = cay(Δs η_0)``), and ``D_η l̄_d/Δs``."""
            dev = 0.5 * (e0 + e1) - _E6
            yw, yv = _split6((-0.5 * dt) * p.stiffness * dev)
            lam = dcay_inv_t(*_split6(ds * e0), yw, yv)
            return (jnp.concatenate(lam), jnp.concatenate(coad(Rr, pr, *lam)),
                    (yw, yv))

        def gravity(R):
            """``d = (Δt Δs/4) (0, ρA R^T a_g)``."""
            v = rtvec(R, (0.25 * dt * ds * p.line_density) * p.gravity)
            return jnp.concatenate([jnp.zeros(3), v])

        def lean_terms(m0, m1, e1, e0, Rr, pr, d00, d01):
            l0, al0, _ = stress_momenta(e1, e0, Rr, pr)
            a = jnp.abs
            if invariant:
                return (-m0 - l0, -m1 + al0), (a(m0) + a(l0), a(m1) + a(al0))
            return ((d00 - m0 - l0, d01 - m1 + al0),
                    (a(d00) + a(m0) + a(l0), a(d01) + a(m1) + a(al0)))

        def gravities(g00, g01):
            if invariant:
                return None, None
            return gravity(g00[:3, :3]), gravity(g01[:3, :3])

        def lean_at(x0, x1, shift, g00, g01, r0, e0):
            Rr, pr = r0[:3, :3], r0[:3, 3]
            e1 = strain(x0, x1, Rr, pr) + shift
            return lean_terms(momentum(x0), momentum(x1), e1, e0, Rr, pr,
                              *gravities(g00, g01))

        def full(x0, x1, g00, g01, r0, e0):
            Rr, pr = r0[:3, :3], r0[:3, 3]
            e1 = strain(x0, x1, Rr, pr)
            (R0, p0), (R1, p1) = cay(*_split6(dt * x0)), cay(*_split6(dt * x1))
            m0, m1 = momentum(x0), momentum(x1)
            am0 = jnp.concatenate(coad(R0, p0, *_split6(m0)))
            am1 = jnp.concatenate(coad(R1, p1, *_split6(m1)))
            l0, al0, y = stress_momenta(e1, e0, Rr, pr)
            lam1 = dcay_inv_t(*_split6(ds * e1), *y)
            Rs, ps = cay(*_split6(ds * e1))
            l1 = jnp.concatenate(lam1)
            al1 = jnp.concatenate(coad(Rs, ps, *lam1))
            if invariant:
                d = jnp.zeros((4, 6))
            else:
                d = jnp.stack([gravity(g00[:3, :3]), gravity(matmul(g00[:3, :3], R0)),
                               gravity(g01[:3, :3]), gravity(matmul(g01[:3, :3], R1))])
            T = jnp.stack([d[0] - m0 - l0, d[1] + am0 - l1, d[2] - m1 + al0,
                           d[3] + am1 + al1])
            a = jnp.abs
            S = jnp.stack([a(d[0]) + a(m0) + a(l0), a(d[1]) + a(am0) + a(l1),
                           a(d[2]) + a(m1) + a(al0), a(d[3]) + a(am1) + a(al1)])
            return T, S

        def strain_of(x0, x1, r0):
            return strain(x0, x1, r0[:3, :3], r0[:3, 3])

        return lean_at, full, strain_of
