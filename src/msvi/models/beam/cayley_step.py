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

solved by Newton's method with the ``3 x 3`` Jacobian (``p`` held fixed: its dependence on
``ω`` enters at relative order ``Δt³|p|²/(m |J_ω|)``, so the iteration is quadratic for all
practical purposes) and the ``3 x 3`` solve by the adjugate, starting from ``ω = J_ω^{-1} b_w``.
Every operation is written component by component over the nodes, so that the compiler fuses
the step into short loops over the nodes (docs/performance.md).

The free end (4.8): ``λ_{A-1}^j = 0`` is ``C(η_{A-1}^j - E6) = 0`` for the beam, so
``η_{A-1}^j = E6`` and ``g_A^j = g_{A-1}^j cay(Δs E6) = (R_{A-1}, r_{A-1} + Δs R_{A-1} e_3)``
without a solve.

The convergence test and the reported residual are those of the generic march, the relative
residual of the six-component equation ``max|E|`` per node, with the scale
``max|μ|/Δt + max|m^{j-1}|/Δt + (max|λ_a| + max|Ad* λ_{a-1}|)/Δs + max|D_g l̄|`` (at least
the generic march's component-wise one). Newton's method drives this residual itself to zero.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["CayleyBeamStep"]

_EPS = float(np.finfo(np.float64).eps)


# -- 3-vectors and 3x3 matrices over the nodes ---------------------------------------------
# A vector is a tuple of three arrays (one per component, each over the nodes), a matrix a
# tuple of three rows. Written this way every operation is an element-wise one on the node
# arrays, which the compiler fuses into few loops; an array layout (..., 3) with slices and
# stacks is several times slower on CPU at these sizes.

def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(*vs):
    return tuple(sum(c) for c in zip(*vs))


def _sub(a, b):
    return tuple(x - y for x, y in zip(a, b))


def _scale(k, a):
    return tuple(k * x for x in a)


def _matvec(M, x):
    """``M x``."""
    return tuple(_dot(row, x) for row in M)


def _rtvec(M, x):
    """``M^T x``."""
    return _add(_scale(x[0], M[0]), _scale(x[1], M[1]), _scale(x[2], M[2]))


def _matmul(A, B):
    """``A B``."""
    cols = tuple(zip(*B))
    return tuple(tuple(_dot(row, col) for col in cols) for row in A)


def _rtmul(A, B):
    """``A^T B``."""
    colsA, colsB = tuple(zip(*A)), tuple(zip(*B))
    return tuple(tuple(_dot(ca, cb) for cb in colsB) for ca in colsA)


def _solve3(M, r):
    """``M^{-1} r`` by the adjugate (Cramer's rule)."""
    c0, c1, c2 = _cross(M[1], M[2]), _cross(M[2], M[0]), _cross(M[0], M[1])
    inv_det = 1.0 / _dot(M[0], c0)
    return _scale(inv_det, _add(_scale(r[0], c0), _scale(r[1], c1), _scale(r[2], c2)))


def _orthonormalize(R, one):
    """One Newton-Schulz step ``R (3I - R^T R)/2`` (as :func:`msvi.lie.marching._orthonormalize`)."""
    R = _barrier(R, one)
    RtR = _barrier(_rtmul(R, R), one)
    S = tuple(tuple((1.5 if i == k else 0.0) - 0.5 * RtR[i][k] for k in range(3))
              for i in range(3))
    return _matmul(R, S)


def _cay(w, u):
    """``cay(w, u) = (R, p)``: ``R = I + 4/(4+|w|²)(W + W²/2)``, ``p = (I - W/2)^{-1} u``
    (se3.cay), with ``W² = w w^T - |w|² I``."""
    ww = _dot(w, w)
    k = 1.0 / (4.0 + ww)
    W = ((0.0, -w[2], w[1]), (w[2], 0.0, -w[0]), (-w[1], w[0], 0.0))
    R = tuple(tuple((1.0 - 2.0 * k * ww if i == c else 0.0) + 4.0 * k * W[i][c]
                    + 2.0 * k * w[i] * w[c] for c in range(3)) for i in range(3))
    wxu = _cross(w, u)
    return R, _add(u, _scale(k, _add(_scale(2.0, wxu), _cross(w, wxu))))


def _cay_inv(R, p):
    """``cay^{-1}(R, p) = (vee(2 (R - R^T)/(1 + tr R)), p - ½ w × p)`` (se3.cay_inv)."""
    k = 2.0 / (1.0 + R[0][0] + R[1][1] + R[2][2])
    w = (k * (R[2][1] - R[1][2]), k * (R[0][2] - R[2][0]), k * (R[1][0] - R[0][1]))
    return w, _sub(p, _scale(0.5, _cross(w, p)))


def _dcay_inv_t(w, u, yw, yv):
    """``(dcay^{-1}_{(w,u)})^T (y_w, y_v)`` (the transpose of se3.dcay_inv), as the products
    of its blocks ``P = I - W/2 + w w^T/4``, ``Q = -U/2 + (u w^T - (w·u) I)/4``,
    ``D = I - W/2`` with the vectors, in the order of the matrix form: the momentum maps of
    the diagnostics evaluate the same form, and a march whose local equation rounds like them
    conserves what they measure to rounding without a drift."""
    W = ((0.0, -w[2], w[1]), (w[2], 0.0, -w[0]), (-w[1], w[0], 0.0))
    U = ((0.0, -u[2], u[1]), (u[2], 0.0, -u[0]), (-u[1], u[0], 0.0))
    wu = _dot(w, u)
    P = tuple(tuple((1.0 if i == k else 0.0) - 0.5 * W[i][k] + 0.25 * w[i] * w[k]
                    for k in range(3)) for i in range(3))
    Q = tuple(tuple(-0.5 * U[i][k] + 0.25 * (u[i] * w[k] - (wu if i == k else 0.0))
                    for k in range(3)) for i in range(3))
    D = tuple(tuple((1.0 if i == k else 0.0) - 0.5 * W[i][k] for k in range(3))
              for i in range(3))
    top = tuple(sum(P[i][k] * yw[i] for i in range(3)) + sum(Q[i][k] * yv[i] for i in range(3))
                for k in range(3))
    return top, tuple(sum(D[i][k] * yv[i] for i in range(3)) for k in range(3))


def _coad(R, p, mw, mv):
    """``Ad*_{(R,p)} μ = (R^T (μ_w + μ_v × p), R^T μ_v)`` (se3.coAd)."""
    return _rtvec(R, _add(mw, _cross(mv, p))), _rtvec(R, mv)


def _barrier(x, one):
    """``x`` divided by the traced ``one = 1``: a division is an operation the compiler does
    not duplicate, so ``x`` is computed once here and stored. Without it every component that
    uses a shared intermediate recomputes it inside its own loop (several times the work)."""
    return jax.tree_util.tree_map(lambda y: y / one, x)


def _split(g):
    """``g: (n, 4, 4)`` -> ``(R, r)`` as tuples of node arrays."""
    return (tuple(tuple(g[:, i, k] for k in range(3)) for i in range(3)),
            tuple(g[:, i, 3] for i in range(3)))


def _join(R, r):
    """``(R, r)`` -> ``g: (n, 4, 4)``."""
    z, o = jnp.zeros_like(r[0]), jnp.ones_like(r[0])
    rows = [jnp.stack([*R[i], r[i]], axis=-1) for i in range(3)]
    rows.append(jnp.stack([z, z, z, o], axis=-1))
    return jnp.stack(rows, axis=-2)


def _take(v, sl):
    """The nodes ``sl`` of a vector or matrix."""
    if isinstance(v[0], tuple):
        return tuple(_take(row, sl) for row in v)
    return tuple(x[sl] for x in v)


def _put(v, index, value):
    """``v`` with node ``index`` set to the (vector or matrix) ``value``."""
    if isinstance(v[0], tuple):
        return tuple(_put(row, index, val) for row, val in zip(v, value))
    return tuple(x.at[index].set(y) for x, y in zip(v, value))


def _shift(v):
    """``v_{a-1}`` with zero at ``a = 0``."""
    return tuple(jnp.concatenate([jnp.zeros(1), x[:-1]]) for x in v)


def _vmax(*vs):
    """The largest component magnitude of the vectors, per node."""
    out = None
    for v in vs:
        for x in v:
            out = jnp.abs(x) if out is None else jnp.maximum(out, jnp.abs(x))
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class CayleyBeamStep:
    """The time step of the triangle march (4.7) for the beam density (5.1) with the Cayley
    map, with the local solve in closed form (see the module docstring).

    ``inertia``, ``stiffness``: the diagonals of ``J`` and ``C`` (the translational part of
    ``J`` must be ``ρA (1, 1, 1)``); ``gravity``: the gravitational acceleration;
    ``line_density``: ``ρA``. Called by :func:`msvi.lie.marching.lie_time_stepping` in place of
    its generic step when the density carries it (``LieLagrangian.closed_form_step``).
    """

    inertia: tuple[float, ...]
    stiffness: tuple[float, ...]
    gravity: tuple[float, float, float]
    line_density: float
    newton_steps: int = 2

    def __post_init__(self) -> None:
        mass = self.inertia[3:]
        if not (mass[0] == mass[1] == mass[2] == self.line_density):
            raise ValueError(f"the closed-form beam step needs J = diag(J_w, rho A I); got the "
                             f"translational inertia {mass} and rho A = {self.line_density}")

    def __call__(self, plan, state, j, left_vals, right_vals):
        """One step of the march: the same contract as ``msvi.lie.marching._step``."""
        from ...lie.marching import _State  # the march's own state (lower layer)

        grid = plan.grid
        dt, ds, A = grid.dt, grid.ds, grid.A
        dts = dt * ds
        Jw = self.inertia[:3]
        m = self.line_density
        Cw, Cv = self.stiffness[:3], self.stiffness[3:]

        one = 1.0 + 0.0 * state.m_prev[0, 0]   # 1, but not a constant of the compiler
        R, x = _split(state.g_cur)
        if plan.right_natural:
            # (4.8) for the beam: η_{A-1} = E6, so g_A = g_{A-1} cay(Δs E6)
            last = _take(R, A - 1)
            R = _put(R, A, _orthonormalize(last, one))
            x = _put(x, A, _add(_take(x, A - 1), _scale(ds, tuple(row[2] for row in last))))
        R0, R1 = _take(R, slice(None, -1)), _take(R, slice(1, None))
        x0, x1 = _take(x, slice(None, -1)), _take(x, slice(1, None))

        # strains of the level and the stress momenta λ = (dcay^{-1}_{Δs η})^T D_η l̄
        Rrel = _rtmul(R0, R1)
        prel = _rtvec(R0, _sub(x1, x0))
        ws, us = _cay_inv(Rrel, prel)
        Rrel, prel, ws, us = _barrier((Rrel, prel, ws, us), one)
        yw = tuple(-dt * c * w for c, w in zip(Cw, ws))
        yv = tuple(-dts * c * (u / ds - e) for c, u, e in zip(Cv, us, (0.0, 0.0, 1.0)))
        lw, lv = _barrier(_dcay_inv_t(ws, us, yw, yv), one)
        tw, tv = _barrier(_coad(Rrel, prel, lw, lv), one)       # Ad*_{τ(Δs η_a)} λ_a
        tw_b, tv_b = _shift(tw), _shift(tv)                # the a-1 term
        mw_prev = tuple(state.m_prev[:, i] for i in range(3))
        mv_prev = tuple(state.m_prev[:, i] for i in range(3, 6))
        kw = tuple(-a / dt + (b - c) / ds for a, b, c in zip(mw_prev, lw, tw_b))
        kv = tuple(-a / dt + (b - c) / ds for a, b, c in zip(mv_prev, lv, tv_b))
        # the scale of k: max |m_prev|/Δt + (max |λ| + max |Ad* λ_{a-1}|)/Δs (at least the
        # generic march's component-wise sum)
        scale_k = _vmax(mw_prev, mv_prev) / dt + (_vmax(lw, lv) + _vmax(tw_b, tv_b)) / ds
        if any(self.gravity):
            dgv = _scale(dts * m, _rtvec(R0, self.gravity))
        else:
            dgv = (jnp.zeros(A),) * 3
        bw = _scale(-1.0 / ds, kw)
        bv = _scale(1.0 / ds, _sub(dgv, kv))
        kw, kv, dgv, scale_k, bw, bv = _barrier((kw, kv, dgv, scale_k, bw, bv), one)

        def momentum(w):
            """``p(w)`` from the translational equation."""
            # b_v - q, q = (½ w × b_v - ¼ (w·b_v) w + ¼ |w|² b_v)/(1 + |w|²/4): the rounding
            # of the denominator then touches only the small q (written as the quotient of the
            # whole, it biases p by a relative ε that is nearly the same every step, and the
            # momentum drifts linearly)
            ww = 0.25 * _dot(w, w)
            q = _add(_scale(0.5, _cross(w, bv)), _scale(-0.25 * _dot(w, bv), w), _scale(ww, bv))
            return _barrier(_sub(bv, _scale(1.0 / (1.0 + ww), q)), one)

        c = dt * dt / (4.0 * m)

        def evaluate(omega):
            """At ``ξ = (ω, p(Δt ω)/m)``: the rotational rows ``E_w`` of the six-component
            equation of the generic march, ``E = μ(ξ)/Δt + k - g^{-1}D_g l̄``, with ``μ(ξ)``
            computed from ``ξ`` (the translational rows hold by the construction of ``p``, to
            rounding); the largest ``|E|`` and its scale ``max(|μ|/Δt) + scale(k) + max|D_g l̄|``
            per node; and ``(w, u, μ)``. Newton's method drives this ``E`` itself to zero, so
            the momenta carried to the next step are those of the velocities returned and the
            momentum balance telescopes to rounding."""
            w = _scale(dt, omega)
            p = momentum(w)
            u = _scale(dt / m, p)
            mu = _dcay_inv_t(w, u, tuple(dts * J * o for J, o in zip(Jw, omega)),
                             _scale(dts, p))
            ew = tuple(a / dt + b for a, b in zip(mu[0], kw))
            ev = tuple(a / dt + b - c for a, b, c in zip(mu[1], kv, dgv))
            err = jnp.maximum(_vmax(ew), _vmax(ev))
            scale = _vmax(*mu) / dt + scale_k + _vmax(dgv)
            return ew, err, scale, (w, u, mu), p

        def newton(omega, ew, p):
            """A Newton step for ``E_w(ω) = Δs F(ω)``, with the ``3 x 3`` Jacobian ``Δs dF/dω``
            (``p`` held fixed), ``F(ω) = J_ω ω + (Δt/2) ω × J_ω ω + (Δt²/4)(ω·J_ω ω) ω
            + (Δt²/4m)(|p|² ω - (p·ω) p) - b_w``."""
            pi = tuple(J * o for J, o in zip(Jw, omega))
            pp, op = _dot(p, p), _dot(omega, pi)
            Wo = ((0.0, -omega[2], omega[1]), (omega[2], 0.0, -omega[0]),
                  (-omega[1], omega[0], 0.0))
            Wp = ((0.0, -pi[2], pi[1]), (pi[2], 0.0, -pi[0]), (-pi[1], pi[0], 0.0))
            diag = 0.25 * dt * dt * op + c * pp
            DF = tuple(tuple((Jw[i] + diag if i == k else 0.0)
                             + 0.5 * dt * (Wo[i][k] * Jw[k] - Wp[i][k])
                             + 0.5 * dt * dt * omega[i] * pi[k] - c * p[i] * p[k]
                             for k in range(3)) for i in range(3))
            return _barrier(_sub(omega, _solve3(DF, _scale(1.0 / ds, ew))), one)

        def converged(err, scale):
            return err <= plan.rtol * scale + 8.0 * _EPS * scale

        omega = tuple(b / J for b, J in zip(bw, Jw))     # the solution without the O(Δt) terms
        state0 = evaluate(omega)
        for _ in range(self.newton_steps):
            omega = newton(omega, state0[0], state0[4])
            state0 = evaluate(omega)

        def cond(carry):
            _, it, (_, err, scale, _, _) = carry
            return jnp.logical_and(~jnp.all(converged(err, scale)), it < plan.max_iter)

        def body(carry):
            omega, it, (ew, _, _, _, p) = carry
            omega = newton(omega, ew, p)
            return omega, it + 1, evaluate(omega)

        omega, its, (_, err, scale, (w, u, (muw, muv)), _) = jax.lax.while_loop(
            cond, body, (omega, jnp.asarray(self.newton_steps + 1), state0))
        ok = converged(err, scale)
        rel = err / (scale * (1.0 + 8.0 * _EPS / plan.rtol))
        if not plan.left_natural:
            # the prescribed node 0: ξ_0 from the given g_0^{j+1}, μ_0 computed from it
            Rl, xl = _split(left_vals[j + 1][None])
            Ra, xa = _take(R, slice(0, 1)), _take(x, slice(0, 1))
            w0, u0 = _cay_inv(_rtmul(Ra, Rl), _rtvec(Ra, _sub(xl, xa)))
            mw0, mv0 = _dcay_inv_t(w0, u0, tuple(ds * J * o for J, o in zip(Jw, w0)),
                                   _scale(ds * m, u0))

            def first(a, b):
                return tuple(jnp.concatenate([x0, y[1:]]) for x0, y in zip(a, b))

            w, u, muw, muv = first(w0, w), first(u0, u), first(mw0, muw), first(mv0, muv)
            ok, rel = ok.at[0].set(True), rel.at[0].set(0.0)
        Rc, pc = _barrier(_cay(w, u), one)
        mw_new, mv_new = _coad(Rc, pc, muw, muv)
        R_next = _orthonormalize(_matmul(R0, Rc), one)
        x_next = _add(x0, _matvec(R0, pc))
        g_bulk = _join(R_next, x_next)
        if plan.right_natural:
            Rn, xn = _take(R_next, slice(A - 1, A)), _take(x_next, slice(A - 1, A))
            Re, pe = _take(Rrel, slice(A - 1, A)), _take(prel, slice(A - 1, A))
            g_end = _join(_orthonormalize(_matmul(Rn, Re), one), _add(xn, _matvec(Rn, pe)))
        else:
            g_end = right_vals[j + 1][None]
        g_cur = _join(R, x)
        xi = jnp.stack([*_scale(1.0 / dt, w), *_scale(1.0 / dt, u)], axis=1)
        m_new = jnp.stack([*mw_new, *mv_new], axis=1)
        return (_State(g_cur, jnp.concatenate([g_bulk, g_end]), m_new), g_cur[A], jnp.all(ok),
                jnp.max(rel), its, ok, rel, xi)
