"""The beam's closed-form local solve with the Cayley map, and the node-wise algebra it is
written in (shared by the triangle and the trapezoidal closed-form steps,
:mod:`msvi.models.beam.cayley_step`, :mod:`msvi.models.beam.trapezoidal_step`).

The equations and the iteration are those of :mod:`msvi.models.beam.cayley_step` (its module
docstring). Vectors and matrices over the nodes are arrays ``(3, n)`` and ``(3, 3, n)``, so
that the compiler fuses a step into few short loops over the nodes (docs/performance.md).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.ad_checkpoint import checkpoint_name

from ...solvers.stepper import SAVED_ROOT

__all__ = ["cay", "cay_inv", "coad", "dcay_inv_t", "join", "local_solve", "matmul", "matvec",
           "orthonormalize", "rows", "rtmul", "rtvec", "shift", "split", "store", "stress_momenta",
           "vmax"]

_EPS = float(np.finfo(np.float64).eps)


# -- 3-vectors and 3x3 matrices over the nodes ---------------------------------------------
# A vector field is an array (3, n) and a matrix field an array (3, 3, n): the components lead,
# the nodes run along the last axis. Every operation is then an element-wise one on rows of
# node values (slices and products; a cross product is written component by component, as
# rolls of the component axis are not fused into their consumers), which the compiler fuses
# into few loops, one per materialized array; a tuple of node arrays per component costs one
# loop per component, and the launch of a loop is a large part of the work at these sizes
# (docs/performance.md). The components are read through `rows` (and `entries`), whose
# transpose in reverse mode is one stack per array rather than a pad per use (docs/design.md,
# "Measured cost"); the helpers take an array or its components.

def rows(a, axis=0):
    """The three components of ``a`` along ``axis`` (a vector's rows, a matrix's rows or, for
    ``axis = 1``, its columns), taken at once, so that reverse mode gathers their cotangents
    by one ``stack`` (an ``unstack`` of the tangent, whose transpose that is): an index per use
    transposes into a pad of each cotangent to the whole array, and the pads and their sums
    were more than half of a gradient step's time. The values are plain indexing (the
    forward program is the one the indices give). A tuple of components is returned as it
    is, so that a helper may be given the components of an array used several times."""
    return a if isinstance(a, tuple) else _components(a, axis)


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def _components(a, axis):
    return (a[0], a[1], a[2]) if axis == 0 else (a[:, 0], a[:, 1], a[:, 2])


@_components.defjvp
def _components_jvp(axis, primals, tangents):
    return _components(*primals, axis), tuple(jnp.unstack(tangents[0], axis=axis))


@jax.custom_jvp
def entries(M):
    """The nine entries ``M[r][i]`` of a matrix field ``(3, 3, n)``, as nested tuples (as
    :func:`rows`: indices in value, one ``unstack`` of the nine rows in the tangent)."""
    return tuple(tuple(M[r, i] for i in range(3)) for r in range(3))


@entries.defjvp
def _entries_jvp(primals, tangents):
    (M,), (dM,) = primals, tangents
    e = jnp.unstack(dM.reshape((9,) + dM.shape[2:]))
    return entries(M), (e[0:3], e[3:6], e[6:9])


def _dot(a, b):
    a0, a1, a2 = rows(a)
    b0, b1, b2 = rows(b)
    return a0 * b0 + a1 * b1 + a2 * b2


def _cross(a, b):
    a0, a1, a2 = rows(a)
    b0, b1, b2 = rows(b)
    return jnp.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def matvec(M, x):
    """``M x``."""
    m0, m1, m2 = rows(M, axis=1)
    x0, x1, x2 = rows(x)
    return m0 * x0 + m1 * x1 + m2 * x2


def rtvec(M, x):
    """``M^T x``."""
    m0, m1, m2 = rows(M)
    x0, x1, x2 = rows(x)
    return x0 * m0 + x1 * m1 + x2 * m2


def matmul(A, B):
    """``A B``."""
    a0, a1, a2 = rows(A, axis=1)
    b0, b1, b2 = rows(B)
    return a0[:, None] * b0[None] + a1[:, None] * b1[None] + a2[:, None] * b2[None]


def rtmul(A, B):
    """``A^T B``."""
    a0, a1, a2 = rows(A)
    b0, b1, b2 = rows(B)
    return a0[:, None] * b0[None] + a1[:, None] * b1[None] + a2[:, None] * b2[None]


def _mat(rows):
    """A nested tuple of 3 x 3 node arrays as ``(3, 3, n)``: the matrices below are written
    entry by entry, without arithmetic on the zeros and ones of ``I`` and of cross-product
    matrices."""
    return jnp.stack([jnp.stack(list(r)) for r in rows])


def _solve3(M, r):
    """``M^{-1} r`` by the adjugate (Cramer's rule)."""
    M0, M1, M2 = rows(M)
    c0, c1, c2 = _cross(M1, M2), _cross(M2, M0), _cross(M0, M1)
    inv_det = 1.0 / _dot(M0, c0)
    r0, r1, r2 = rows(r)
    return inv_det * (r0 * c0 + r1 * c1 + r2 * c2)


def orthonormalize(R):
    """One Newton-Schulz step ``R (3I - R^T R)/2`` (as :func:`msvi.lie.triangle_step.orthonormalize`)."""
    R = entries(R)
    S = {}
    for k in range(3):
        for i in range(k, 3):
            S[k, i] = S[i, k] = R[0][k] * R[0][i] + R[1][k] * R[1][i] + R[2][k] * R[2][i]
    T = tuple(tuple(1.5 - 0.5 * S[k, i] if k == i else -0.5 * S[k, i] for i in range(3))
              for k in range(3))
    return _mat(tuple(tuple(R[k][0] * T[0][i] + R[k][1] * T[1][i] + R[k][2] * T[2][i]
                            for i in range(3)) for k in range(3)))


def cay(w, u):
    """``cay(w, u) = (R, p)``: ``R = I + 4/(4+|w|²)(W + W²/2)``, ``p = (I - W/2)^{-1} u``
    (se3.cay), with ``W² = w w^T - |w|² I``."""
    wr = rows(w)
    ww = _dot(wr, wr)
    k = 1.0 / (4.0 + ww)
    a = 1.0 - 2.0 * k * ww
    h = tuple((4.0 * k) * x for x in wr)
    t = tuple((2.0 * k) * x for x in wr)
    W = ((None, -h[2], h[1]), (h[2], None, -h[0]), (-h[1], h[0], None))
    R = _mat(tuple(tuple(a + t[r] * wr[r] if r == i else W[r][i] + t[r] * wr[i]
                         for i in range(3)) for r in range(3)))
    wxu = _cross(wr, u)
    return R, u + k * (2.0 * wxu + _cross(wr, wxu))


def cay_inv(R, p):
    """``cay^{-1}(R, p) = (vee(2 (R - R^T)/(1 + tr R)), p - ½ w × p)`` (se3.cay_inv)."""
    R = entries(R)
    k = 2.0 / (1.0 + R[0][0] + R[1][1] + R[2][2])
    w = k * jnp.stack([R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]])
    return w, p - 0.5 * _cross(w, p)


def dcay_inv_t(w, u, yw, yv):
    """``(dcay^{-1}_{(w,u)})^T (y_w, y_v)`` (the transpose of se3.dcay_inv), as the products
    of its blocks ``P = I - W/2 + w w^T/4``, ``Q = -U/2 + (u w^T - (w·u) I)/4``,
    ``D = I - W/2`` with the vectors, in the order of the matrix form: the momentum maps of
    the diagnostics evaluate the same form, and a march whose local equation rounds like them
    conserves what they measure to rounding without a drift. The entries are written out with
    the structural zeros and ones of ``I`` and ``W`` left out (``0 - x = -x``, ``1 x = x``:
    the same values; about 7% of the step's time was the arithmetic on them)."""
    w0, w1, w2 = rows(w)
    u0, u1, u2 = rows(u)
    h0, h1, h2 = 0.5 * w0, 0.5 * w1, 0.5 * w2
    q01, q02, q12 = 0.25 * w0 * w1, 0.25 * w0 * w2, 0.25 * w1 * w2
    P = ((1.0 + 0.25 * w0 * w0, h2 + q01, -h1 + q02),
         (-h2 + q01, 1.0 + 0.25 * w1 * w1, h0 + q12),
         (h1 + q02, -h0 + q12, 1.0 + 0.25 * w2 * w2))
    wu = w0 * u0 + w1 * u1 + w2 * u2
    g0, g1, g2 = 0.5 * u0, 0.5 * u1, 0.5 * u2
    Q = ((0.25 * (u0 * w0 - wu), g2 + 0.25 * (u0 * w1), -g1 + 0.25 * (u0 * w2)),
         (-g2 + 0.25 * (u1 * w0), 0.25 * (u1 * w1 - wu), g0 + 0.25 * (u1 * w2)),
         (g1 + 0.25 * (u2 * w0), -g0 + 0.25 * (u2 * w1), 0.25 * (u2 * w2 - wu)))
    a0, a1, a2 = rows(yw)
    b0, b1, b2 = rows(yv)
    out_w = jnp.stack([a0 * P[0][i] + a1 * P[1][i] + a2 * P[2][i]
                       + (b0 * Q[0][i] + b1 * Q[1][i] + b2 * Q[2][i]) for i in range(3)])
    out_v = jnp.stack([b0 + b1 * (-h2) + b2 * h1,
                       b0 * h2 + b1 + b2 * (-h0),
                       b0 * (-h1) + b1 * h0 + b2])
    return out_w, out_v


def coad(R, p, mw, mv):
    """``Ad*_{(R,p)} μ = (R^T (μ_w + μ_v × p), R^T μ_v)`` (se3.coAd)."""
    R, mvr = rows(R), rows(mv)
    return rtvec(R, mw + _cross(mvr, p)), rtvec(R, mvr)


def store(x):
    """``x``, computed once and stored: each array as the sum of ``[x, 0]`` over a new leading
    axis (exactly ``x``; ``-0`` becomes ``+0``). XLA's CPU fusion copies a cheap elementwise
    producer into every consumer loop, so without this each component that uses a shared
    intermediate recomputes it inside its own loop (several times the work); a reduction is not
    duplicated, and it costs one addition per element. (The first version divided by a traced
    ``1``, also not duplicated but a division per element, about six times an addition here:
    the step was 4% slower.)"""
    return jax.tree_util.tree_map(lambda y: jnp.sum(jnp.stack([y, jnp.zeros_like(y)]), axis=0), x)


def split(g):
    """``g: (n, 4, 4)`` -> ``(R, r)``, ``(3, 3, n)`` and ``(3, n)``."""
    return jnp.transpose(g[:, :3, :3], (1, 2, 0)), g[:, :3, 3].T


def join(R, r):
    """``(R, r)`` -> ``g: (n, 4, 4)``."""
    bottom = jnp.zeros((1, 4, r.shape[-1]), dtype=r.dtype).at[0, 3].set(1.0)
    return jnp.transpose(jnp.concatenate([jnp.concatenate([R, r[:, None]], axis=1), bottom]),
                         (2, 0, 1))


def shift(v):
    """``v_{a-1}`` with zero at ``a = 0``."""
    return jnp.concatenate([jnp.zeros_like(v[..., :1]), v[..., :-1]], axis=-1)


def vmax(*vs):
    """The largest component magnitude of the vectors, per node."""
    out = None
    for v in vs:
        for x in v:
            out = jnp.abs(x) if out is None else jnp.maximum(out, jnp.abs(x))
    return out


def stress_momenta(R, x, Cw, Cv, dt, ds, weight):
    """The relative elements ``(R_rel, p_rel) = g_a^{-1} g_{a+1}`` of a level ``(R, x)``
    (``(3, 3, n)``, ``(3, n)``), the stress momenta ``λ_a = (dcay^{-1}_{Δs η_a})^T D_η l̄`` of
    its edges for the strain term ``weight Δt Δs Φ(η)`` (1 for the triangle, 1/2 for an edge
    of a trapezoidal cell) and ``Ad*_{τ(Δs η_a)} λ_a``, on the edges ``a = 0..n-2``:
    ``(R_rel, p_rel, (λ_w, λ_v), (t_w, t_v))``. ``C = diag(Cw, Cv)``: ``Cw``, ``Cv``
    ``(3, 1)``, or ``(3, n-1)`` and ``dt``, ``ds`` ``(n-1,)``, the constants at the edges
    (:class:`~msvi.models.beam.cayley_step.NodeConstants`)."""
    e3 = jnp.asarray([0.0, 0.0, 1.0])[:, None]
    R0, R1, x0, x1 = R[..., :-1], R[..., 1:], x[:, :-1], x[:, 1:]
    R0r = rows(R0)
    Rrel = rtmul(R0r, R1)
    prel = rtvec(R0r, x1 - x0)
    ws, us = cay_inv(Rrel, prel)
    Rrel, prel, ws, us = store((Rrel, prel, ws, us))
    yw = (-weight * dt) * Cw * ws
    yv = (-weight * dt * ds) * Cv * (us / ds - e3)
    lw, lv = store(dcay_inv_t(ws, us, yw, yv))
    return Rrel, prel, (lw, lv), store(coad(Rrel, prel, lw, lv))


def _momentum(w, bv):
    """``p(w)`` from the translational equation ``(I + W/2) p = b_v``."""
    # b_v - q, q = (½ w × b_v - ¼ (w·b_v) w + ¼ |w|² b_v)/(1 + |w|²/4): the rounding
    # of the denominator then touches only the small q (written as the quotient of the
    # whole, it biases p by a relative ε that is nearly the same every step, and the
    # momentum drifts linearly)
    wr, br = rows(w), rows(bv)
    ww = 0.25 * _dot(wr, wr)
    q = 0.5 * _cross(wr, br) + (-0.25 * _dot(wr, br)) * w + ww * bv
    return store(bv - (1.0 / (1.0 + ww)) * q)


def _rows(dt, ds, Jw, m, kw, kv, dgv, bv, omega):
    """``(w, u, p, μ, E_w, E_v)`` at ``ξ = (ω, p(Δt ω)/m)``: ``Δt ξ = (w, u)``, the momenta
    ``μ(ξ) = (dcay^{-1}_{Δt ξ})^T Δt Δs J ξ`` and the rotational and translational rows of
    ``E = μ(ξ)/Δt + k - d``, each ``(3, n)``."""
    w = dt * omega
    p = _momentum(w, bv)
    u = (dt / m) * p
    dts = dt * ds
    mu = store(dcay_inv_t(rows(w), u, dts * Jw * omega, dts * p))
    ew = mu[0] / dt + kw
    ev = mu[1] / dt + kv - dgv
    return w, u, p, mu, ew, ev


def local_solve(plan, dt, ds, Jw, m, kw, kv, dgv, scale_k, scale_kw, solved, newton_steps):
    """Solve the local equations ``E = μ(ξ)/Δt + k - d = 0`` of the nodes at once (the module
    docstring): ``k = (kw, kv)``, the translational ``d = dgv`` (``g^{-1} D_g`` of the density,
    whose rotational part is zero for the beam), all ``(3, n)``; ``scale_k``, ``scale_kw``:
    ``(n,)``, the scales of ``k`` (with and without its translational rows); ``solved``: the
    nodes whose iterates the test waits for. ``μ(ξ) = (dcay^{-1}_{Δt ξ})^T Δt Δs J ξ`` with
    ``J = diag(Jw, m I)``: ``dt``, ``ds``, ``m`` numbers and ``Jw: (3, 1)``, or the constants
    at the nodes, ``(n,)`` and ``(3, n)`` (:class:`~msvi.models.beam.cayley_step.NodeConstants`);
    ``plan`` gives the tolerance and the iteration limit.

    Returns ``(w, u, μ_w, μ_v, ok, rel, iterations)``: ``Δt ξ = (w, u)`` and ``μ(ξ)``, each
    ``(3, n)``, the test passed and the relative residual per node, and the iterations.

    Derivatives (forward and reverse mode) are those of the implicit function at the root,
    ``δω = -(∂E_w/∂ω)^{-1} δE_w`` node by node (a ``custom_jvp``; the translational rows hold
    by the construction of ``p``), not those of the iteration; the values are the
    iteration's."""
    return _solve_nodes(newton_steps, plan, dt, ds, Jw, m, kw, kv, dgv, scale_k, scale_kw,
                        solved)[1:]


def _rotational_jacobian(dt, Jw, m, omega, p, exact):
    """``dF/dω`` of ``F(ω) = J_ω ω + (Δt/2) ω × J_ω ω + (Δt²/4)(ω·J_ω ω) ω
    + (Δt²/4m)(|p|² ω - (p·ω) p) - b_w`` (the rotational rows ``E_w = Δs F``, module docstring
    of :mod:`msvi.models.beam.cayley_step`), ``(3, 3, n)``: with ``p`` held fixed, or
    (``exact``) with its dependence on ``ω`` too,
    ``dp/dω = (Δt/2) (I + W/2)^{-1} P̂ = (Δt/2) (I - W/2 + w w^T/4) P̂/(1 + |w|²/4)``
    (from ``(I + W/2) p = b_v``; ``P̂ x = p × x``). The exact one is the derivative of the
    rows that the tangent rule of the solve inverts (:func:`_solve_nodes_jvp`)."""
    c = dt * dt / (4.0 * m)
    pi = Jw * omega
    diag = 0.25 * dt * dt * _dot(omega, pi) + c * _dot(p, p)
    o, q = omega, pi
    Wo = ((None, -o[2], o[1]), (o[2], None, -o[0]), (-o[1], o[0], None))
    Wq = ((None, -q[2], q[1]), (q[2], None, -q[0]), (-q[1], q[0], None))
    hw = 0.5 * dt * dt * omega
    cp = c * p
    DF = _mat(tuple(tuple(
        (Jw[r] + diag) + hw[r] * q[r] - cp[r] * p[r] if r == i else
        0.5 * dt * (Wo[r][i] * Jw[i] - Wq[r][i]) + hw[r] * q[i] - cp[r] * p[i]
        for i in range(3)) for r in range(3)))
    if exact:
        w = dt * omega
        h = 0.5 * w
        Wh = ((None, -h[2], h[1]), (h[2], None, -h[0]), (-h[1], h[0], None))
        P = tuple(tuple(1.0 + 0.25 * w[r] * w[r] if r == i else
                        -Wh[r][i] + 0.25 * w[r] * w[i] for i in range(3))
                  for r in range(3))
        Ph = ((None, -p[2], p[1]), (p[2], None, -p[0]), (-p[1], p[0], None))
        sc = (0.5 * dt) / (1.0 + 0.25 * _dot(w, w))
        dp = _mat(tuple(tuple(sc * sum(P[r][l] * Ph[l][i] for l in range(3) if l != i)
                              for i in range(3)) for r in range(3)))
        dp = store(dp)
        po = _dot(p, omega)
        Gp = tuple(tuple(c * (2.0 * omega[r] * p[i] - po - p[r] * omega[i]) if r == i
                         else c * (2.0 * omega[r] * p[i] - p[r] * omega[i])
                         for i in range(3)) for r in range(3))
        DF = DF + _mat(tuple(tuple(Gp[r][0] * dp[0, i] + Gp[r][1] * dp[1, i]
                                   + Gp[r][2] * dp[2, i] for i in range(3))
                             for r in range(3)))
    return DF


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _solve_nodes(newton_steps, plan, dt, ds, Jw, m, kw, kv, dgv, scale_k, scale_kw, solved):
    """:func:`local_solve` with the root ``ω`` first: ``(ω, w, u, μ_w, μ_v, ok, rel, its)``."""
    # the iteration takes constants given at the nodes (all equal) as numbers, those of node
    # 0: its loop is then the same program as for numbers (a node array is one more load in
    # each of its loops: the forward march was 10% slower); the tangent rule takes them as
    # they are given
    if jnp.ndim(dt) == 1:
        dt, ds, Jw, m = dt[0], ds[0], Jw[:, :1], m[0]
    dts = dt * ds
    bw = (-1.0 / ds) * kw
    bv = (1.0 / ds) * (dgv - kv)
    kw, kv, dgv, scale_k, scale_kw, bw, bv = store(
        (kw, kv, dgv, scale_k, scale_kw, bw, bv))
    scale_k = scale_k + vmax(dgv)

    c = dt * dt / (4.0 * m)

    def evaluate(omega):
        """At ``ξ = (ω, p(Δt ω)/m)``: the rotational rows ``E_w`` of the six-component
        equation of the generic march, ``E = μ(ξ)/Δt + k - g^{-1}D_g l̄``, with ``μ(ξ)``
        computed from ``ξ`` (the translational rows hold by the construction of ``p``, to
        rounding); per node, the two residuals of the test (module docstring), ``max|E|``
        and ``max|E_w|``, with their scales; ``(w, u, μ)``; and ``p``. Newton's method drives
        this ``E`` itself to zero, so the momenta carried to the next step are those of the
        velocities returned and the momentum balance telescopes to rounding."""
        w, u, p, mu, ew, ev = _rows(dt, ds, Jw, m, kw, kv, dgv, bv, omega)
        err_w = vmax(ew)
        err = jnp.stack([jnp.maximum(err_w, vmax(ev)), err_w])
        # (the rotational rows hold (dcay^{-1})^T's coupling ½ u × y_v + ¼ (...) of the
        # translational momentum y_v = Δt Δs p, zero in exact arithmetic for u ∥ p but not in
        # rounding: its terms are of the size |u| |y_v|)
        coupling = vmax(u) * (dts * vmax(p))
        scale = jnp.stack([vmax(*mu) / dt + scale_k,
                           (vmax(mu[0]) + coupling) / dt + scale_kw])
        return ew, err, scale, (w, u, mu), p

    def newton(omega, ew, p, exact=False):
        """A Newton step for ``E_w(ω) = Δs F(ω)`` with the ``3 x 3`` Jacobian ``Δs dF/dω``
        (:func:`_rotational_jacobian`: with ``p`` held fixed, or, ``exact``, with its
        dependence on ``ω`` too)."""
        DF = _rotational_jacobian(dt, Jw, m, omega, p, exact)
        return store(omega - _solve3(store(DF), (1.0 / ds) * ew))

    def bound(scale):
        """The residuals allowed, ``(rtol + 8ε)`` times each scale (``8ε``: the rounding of
        the largest terms of the rows)."""
        return (plan.rtol + 8.0 * _EPS) * scale

    def converged(err, scale):
        return jnp.logical_or(jnp.all(err <= bound(scale), axis=0), ~solved)

    # the first iterate: F without its O(Δt ω) terms and with p = b_v, a linear system
    # (J_ω + (Δt²/4m)(|b_v|² I - b_v b_v^T)) ω = b_w; the p-terms are not small, they are
    # of relative size Δt² m |v|²/(4 |J_ω|): 2e-3 at 1 m/s, 0.1 at the 7 m/s of the whip
    # of benchmarks/pyelastica_cantilever.py
    bb = c * _dot(bv, bv)
    cb = c * bv
    M0 = _mat(tuple(tuple((Jw[r] + bb) - cb[r] * bv[r] if r == i else -(cb[r] * bv[i])
                          for i in range(3)) for r in range(3)))
    omega = store(_solve3(store(M0), bw))
    state0 = evaluate(omega)
    for _ in range(newton_steps):
        omega = newton(omega, state0[0], state0[4])
        state0 = evaluate(omega)

    def cond(carry):
        _, it, (_, err, scale, _, _) = carry
        return jnp.logical_and(~jnp.all(converged(err, scale)), it < plan.max_iter)

    def body(carry):
        omega, it, (ew, _, _, _, p) = carry
        omega = newton(omega, ew, p, exact=True)
        return omega, it + 1, evaluate(omega)

    omega, its, (_, err, scale, (w, u, (muw, muv)), _) = jax.lax.while_loop(
        cond, body, (omega, jnp.asarray(newton_steps + 1), state0))
    ok = converged(err, scale)
    rel = jnp.max(jnp.where(err > 0, plan.rtol * err / bound(scale), 0.0), axis=0)
    return omega, w, u, muw, muv, ok, rel, its


@_solve_nodes.defjvp
def _solve_nodes_jvp(newton_steps, primals, tangents):
    """The implicit function at the root: ``∂E_w/∂ω δω = -δE_w`` at each node, with the
    ``3 x 3`` Jacobian ``∂E_w/∂ω = Δs dF/dω`` in closed form (:func:`_rotational_jacobian`,
    exact: the forward-mode columns agree with it to 3e-16 relative) and solved by the
    adjugate; then the outputs' tangents, the sum of their parts from the data (computed with
    ``δE_w``) and from ``δω``."""
    out = _solve_nodes(newton_steps, *primals)
    # the root and the values from it: stored by reverse mode, so that the step it recomputes
    # has no Newton loop (msvi.solvers.stepper.SAVED_ROOT)
    out = checkpoint_name(out[:5], SAVED_ROOT) + out[5:]
    omega = out[0]
    data, d_data = primals[1:8], tangents[1:8]   # dt, ds, Jw, m, kw, kv, dgv
    dt, ds, Jw, m = data[:4]

    def outputs(omega, dt, ds, Jw, m, kw, kv, dgv):
        w, u, p, mu, ew, _ = _rows(dt, ds, Jw, m, kw, kv, dgv, (1.0 / ds) * (dgv - kv), omega)
        return (ew, (w, u, mu[0], mu[1])), p

    (_, p), ((d_rows, d_from_data), _) = jax.jvp(lambda *d: outputs(omega, *d), data, d_data)
    jacobian = ds * _rotational_jacobian(dt, Jw, m, omega, p, True)
    d_omega = -_solve3(jacobian, d_rows)
    _, ((_, d_from_omega), _) = jax.jvp(lambda o: outputs(o, *data), (omega,), (d_omega,))
    d_out = jax.tree_util.tree_map(jnp.add, d_from_data, d_from_omega)
    ok, rel, its = out[5:]
    flat = np.zeros(ok.shape, dtype=jax.dtypes.float0)
    return out, (d_omega, *d_out, flat, jnp.zeros_like(rel),
                 np.zeros(np.shape(its), dtype=jax.dtypes.float0))
