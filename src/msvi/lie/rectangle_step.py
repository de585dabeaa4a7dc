r"""The rectangle step of a group field: one level per step, for the trapezoidal and the
midpoint cells.

At step ``j`` the level ``g^j`` is known, with the partials ``T^{10}, T^{11}`` of the cells of
strip ``j-1`` (carried from the previous step, computed once at the velocities it solved for,
so that the same values enter both rows they belong to and the momentum balance telescopes).
The unknowns are the velocities of the whole next strip, ``ξ_a = ξ_a^j``, ``a = 0..A``, with

    g_a^{j+1} = g_a^j τ(Δt ξ_a)      (rotation block returned to SO(3) by one Newton-Schulz
                                      step R (3I - RᵀR)/2, as in the triangle march),

and the equations are the rows of level ``j`` (:mod:`msvi.lie.rectangle`)

    R_a^j = T^{00}(□_a^j) + T^{01}(□_{a-1}^j) + [T^{10}(□_a^{j-1}) + T^{11}(□_{a-1}^{j-1})] = 0,

natural at ``a = 0`` (no ``□_{-1}``) and ``a = A`` (no ``□_A``): the zero-traction conditions of
the rectangle, which involve the unknowns of the new level (unlike the triangle's (4.8), no
correction of ``g^j`` is needed). On a prescribed side the row is replaced by
``ξ_a = τ^{-1}((g_a^j)^{-1} b_a^{j+1})/Δt`` and ``g_a^{j+1} = b_a^{j+1}`` exactly. ``T^{00}(□_a^j)``
depends on ``ξ_a, ξ_{a+1}`` (through ``ξ_0, ξ_1`` and the strain ``η_1`` of the new level), so
``R_a^j`` involves ``ξ_{a-1}, ξ_a, ξ_{a+1}``: a block-tridiagonal nonlinear system (``dim x dim``
blocks), solved by the chord iteration :func:`msvi.solvers.banded.chord_banded` (the blocks
from forward-mode derivatives of each cell, factored by cyclic reduction at the first step of
each chunk and carried from step to step, refreshed when the contraction slows; the new
strains from relative elements, see :func:`_banded_cells`; the test's floor includes the
rounding of the new strain, see :func:`_banded_functions`). The first guess is the previous
strip's velocity.

For the trapezoidal cells of a *split* density (``∂²l/∂ξ∂η = 0``, every model here) the system
is block diagonal: ``T^{00}(□_a^j)`` contains ``ξ_a`` only through ``μ_0`` (the corners
``(0,0), (1,0)`` of the edge ``ξ_0``), ``λ_0`` is that of the known level, and likewise for
``T^{01}(□_{a-1}^j)``; the strain of the new level enters only the rows of level ``j+1``. The
trapezoidal rule is then explicit in the stiffness (Störmer-Verlet in time, with the CFL
condition of the triangle) and the level is solved node by node by
:func:`msvi.solvers.newton.newton_blocks`, as the triangle march does (or, with
``closed_form=True``, by the density's own ``closed_form_step``: for the beam with the Cayley
map, :class:`~msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep`). The midpoint
rule averages the velocities of neighbouring nodes and the strains of the two levels: a
genuinely banded, implicit step.

Space stepping is the same march for the transposed density and field (``t <-> s``,
``ξ <-> η``, :meth:`LieRectangleLagrangian.transposed`); its natural sides ``j = 0, N`` are
the zero-momentum rows of the rectangle.

The loop is the driver's (:mod:`msvi.solvers.driver`); the marches are
:mod:`msvi.lie.rectangle_marching`'s.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..pytree import register
from ..solvers.banded import (
    ChordJacobian,
    banded_jacobian,
    block_tridiagonal_solve,
    chord_banded,
    chord_jacobian_shape,
)
from ..solvers.newton import newton_blocks
from ..solvers.stepper import Step, Stepper
from .equations import level_strains, relative_rates
from .forcing import Forcing, centred_rates, space_weights
from .rectangle import LieRectangleLagrangian
from .rectangle_march_state import RectangleMarchState, check_rectangle_resume
from .triangle_step import orthonormalize

__all__ = ["ClosedFormRectangleStepper", "RectanglePlan", "RectangleState", "RectangleStepper",
           "forced_state", "generic_step", "refined_part", "stepper_for"]

_EPS = float(np.finfo(np.float64).eps)


@dataclasses.dataclass(frozen=True)
class RectanglePlan:
    """One Lie rectangle march: the density and the grid (data: traced ``params`` and steps)
    and the kinds of the sides, the tolerance, the iteration limit and whether the density's
    closed-form step is used (static: the key of the program); ``forcing``: the nodal forces of
    :mod:`msvi.lie.forcing` (``None``: none)."""

    lagrangian: LieRectangleLagrangian
    grid: Grid
    left_natural: bool
    right_natural: bool
    rtol: float
    max_iter: int
    closed_form: bool = False
    forcing: Forcing | None = None

    def __post_init__(self):
        if self.lagrangian.quadrature == "space-midpoint":
            raise ValueError(
                "the space-midpoint cell is not marched (the time march of a space-midpoint "
                "density, or the space march of a time-midpoint one): its rows see the "
                "marched rates only through their averages over neighbouring nodes, which "
                "vanish for the checkerboard (-1)^a, so the level solve is nearly singular "
                "with natural sides and amplifies the checkerboard with a prescribed one "
                "(docs/rectangle_lie.md); march time-midpoint cells in time, and trapezoidal "
                "or midpoint cells in space")

    @property
    def local(self) -> bool:
        """Trapezoidal cells of a split density: every row of a level involves its own node's
        velocity only, so the level is solved node by node (block-diagonal Newton)."""
        return not centred_rates(self.lagrangian)

    @property
    def implicit_forcing(self) -> bool:
        """The forces are part of the banded level solve, at the rates centred on the level
        (:mod:`msvi.lie.forcing`, "Rates of the implicit marches"): a forcing that
        :attr:`~msvi.lie.forcing.Forcing.takes_rates`, on a banded level."""
        return self.forcing is not None and self.forcing.takes_rates and not self.local


register(RectanglePlan, data=("lagrangian", "grid", "forcing"),
         static=("left_natural", "right_natural", "rtol", "max_iter", "closed_form"))


class RectangleState(NamedTuple):
    """The state of the rectangle march at level ``j`` (saved in a checkpoint as
    ``g_cur, xi_prev, known, known_scale``)."""

    g: jax.Array            # (A+1, n, n)  level j
    xi_prev: jax.Array      # (A+1, dim)   ξ^{j-1}
    known: jax.Array        # (A+1, dim)   T^{10}(□_a^{j-1}) + T^{11}(□_{a-1}^{j-1})
    known_scale: jax.Array  # (A+1, dim)   the magnitudes of those terms


def _place(left, right):
    """``left`` at the rows ``a = 0..A-1`` plus ``right`` at ``a = 1..A``: ``(A+1, dim)``."""
    pad = [(0, 1), (0, 0)]
    return jnp.pad(left, pad) + jnp.pad(right, [(1, 0), (0, 0)])


def _strip(plan: RectanglePlan, low, high, xi, eta_low):
    """The rows of the strip's cells on its lower and upper levels, with their scales."""
    lag, grid = plan.lagrangian, plan.grid
    eta_high = level_strains(lag, high, grid.ds)

    def one(g00, g10, g01, g11, x0, x1, e0, e1):
        return lag.cell_terms((g00, g10, g01, g11), (x0, x1), (e0, e1), grid.dt, grid.ds)[:2]

    T, S = jax.vmap(one)(low[:-1], high[:-1], low[1:], high[1:], xi[:-1], xi[1:], eta_low,
                         eta_high)
    return (_place(T[:, 0], T[:, 2]), _place(S[:, 0], S[:, 2]),
            _place(T[:, 1], T[:, 3]), _place(S[:, 1], S[:, 3]))


def _advance(lag, g, xi, dt):
    return orthonormalize(lag.group.compose(g, lag.retraction.tau(dt * xi)))


@jax.jit
def _initial_state(plan: RectanglePlan, g0, g1) -> RectangleState:
    lag, grid = plan.lagrangian, plan.grid
    xi = relative_rates(lag, g0, g1, grid.dt)
    _, _, up, up_scale = _strip(plan, g0, g1, xi, level_strains(lag, g0, grid.ds))
    return RectangleState(g1, xi, up, up_scale)


def _local_equation(plan: RectanglePlan, g, eta_low, state: RectangleState, fixed, target_xi):
    """The rows of level ``j`` of the trapezoidal cells of a split density, node by node.

    Row ``a`` is ``known_a + Σ_{c ∈ {□_a, □_{a-1}}} [d(g_a, ξ_a, η_0(c)) - μ_c(ξ_a)/Δt]
    - λ_0(□_a)/Δs + Ad*_{τ(Δs η_0)} λ_0(□_{a-1})/Δs`` with ``μ_c(ξ) = (dτ^{-1}_{Δtξ})^T
    (Δt Δs/4)[D_ξ l(g_a, ξ, η_0(c)) + D_ξ l(g_a τ(Δtξ), ξ, η_0(c))]`` (the corners of the time
    edge at ``s_a``; for a split ``l`` the strain argument of ``D_ξ l`` is immaterial) and
    ``λ_0(c)``, of the known level, computed once: the same rows as the full cell assembly,
    without evaluating the new level's strains inside the Newton iteration."""
    lag, grid = plan.lagrangian, plan.grid
    group, tau, l = lag.group, lag.retraction, lag.continuous
    dt, ds, A, d = grid.dt, grid.ds, grid.A, lag.dim
    w = 0.25 * dt * ds
    n = g.shape[-1]
    zero = jnp.zeros(d)

    def lam0(g0, g1, e):
        grad = jax.grad(lambda x: l(g0, zero, x) + l(g1, zero, x))(e)
        return tau.dtau_inv(ds * e).T @ (w * grad)

    lam = jax.vmap(lam0)(g[:-1], g[1:], eta_low)                  # λ_0 of each cell
    alam = group.coAd(tau.tau(ds * eta_low), lam)
    level = _place(-lam / ds, alam / ds)
    level_scale = _place(jnp.abs(lam) / ds, jnp.abs(alam) / ds)
    a = jnp.arange(A + 1)
    e_right = jnp.concatenate([eta_low, eta_low[-1:]])
    e_left = jnp.concatenate([eta_low[:1], eta_low])
    w_right = (a < A).astype(jnp.float64)
    w_left = (a > 0).astype(jnp.float64)

    def node(gn, x, er, el, wr, wl):
        g1 = group.compose(gn, tau.tau(dt * x))
        dtinv = tau.dtau_inv(dt * x).T

        def part(e):
            grad = jax.grad(lambda y: l(gn, y, e) + l(g1, y, e))(x)
            mu = dtinv @ (w * grad) / dt
            if lag.invariant:
                return -mu, jnp.abs(mu)
            dg = jax.grad(lambda z: l(group.compose(gn, jnp.eye(n) + group.hat(z)), x, e))(zero)
            return w * dg - mu, w * jnp.abs(dg) + jnp.abs(mu)

        vr, sr = part(er)
        vl, sl = part(el)
        return wr * vr + wl * vl, wr * sr + wl * sl

    cells = jax.vmap(node)
    fixed_col = fixed[:, None]

    def equation(z):
        x = jnp.where(fixed_col, target_xi, z)
        value, size = cells(g, x, e_right, e_left, w_right, w_left)
        rows = jnp.where(fixed_col, z - target_xi, value + level + state.known)
        scale = jnp.where(fixed, 0.0, jnp.max(size + level_scale + state.known_scale, axis=1))
        return rows, scale

    return equation


def _banded_cells(plan: RectanglePlan, g):
    """The cells of strip ``j`` as functions of the velocities ``ξ_0, ξ_1`` of their two time
    edges, for the banded level solve: ``(lean, full, lean_at, strain, constants)``; with
    ``plan.closed_form``, the density's (its ``closed_form_step``, the contract of
    :class:`~msvi.models.beam.midpoint_cells.CayleyTimeMidpointBeamCells`).

    The strain of the new level is computed from relative elements only,
    ``η_1 = τ^{-1}(τ(Δtξ_0)^{-1} (g_00^{-1} g_01) τ(Δtξ_1))/Δs`` (equal to
    ``τ^{-1}(g_10^{-1} g_11)/Δs`` with ``g_1q = g_0q τ(Δtξ_q)``), so that the rows are smooth
    functions of ``ξ`` to round-off. From the absolute elements ``g_1q``, whose translations
    are rounded to ``ε |p|``, the rows would be a staircase of steps ``ε |p|/Δs`` in the strain
    (the Newton correction that should follow moves ``g_1q`` by less than one unit in the last
    place): at 160 elements of the free beam the residual then stalls near ``1.4e-12`` of its
    terms, against ``2e-14`` from the relative elements.

    ``lean(ξ_0, ξ_1, *constants) -> ((T^{00}, T^{01}), (|T^{00}|, |T^{01}|))``: the partials of
    the cell's level-``j`` vertices, those the rows of level ``j`` need (``λ_0``, ``dτ^{-1}_{Δs
    η_0}`` and ``Ad*_{τ(Δsη_0)}`` of the known level computed once per step);
    ``full(ξ_0, ξ_1, *constants) -> (T, |T|)`` all four, for the partials carried to the next
    step; ``strain(ξ_0, ξ_1, g_00^{-1} g_01) -> η_1``; ``lean_at(ξ_0, ξ_1, δ, *constants)``
    the lean terms at the strain ``η_1 + δ`` (its derivative in ``δ`` at ``0`` is
    ``∂T/∂η_1``, the sensitivity of the rows to the rounding of ``η_1``)."""
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    dt, ds = grid.dt, grid.ds
    if plan.closed_form:
        # the density's cells written out (the contract of closed-form banded cells:
        # msvi.models.beam.midpoint_cells.CayleyTimeMidpointBeamCells)
        closed = lag.closed_form_step
        constants = closed.constants(plan, g)
        lean_at, full, strain = closed.cells(plan, g, constants)

        def lean(x0, x1, *c):
            return lean_at(x0, x1, jnp.zeros(lag.dim), *c)

        return lean, full, lean_at, strain, constants
    rel0 = group.compose(group.inverse(g[:-1]), g[1:])
    eta0 = tau.tau_inv(rel0) / ds
    dti0 = tau.dtau_inv(ds * eta0)
    coad0 = jnp.swapaxes(group.Ad(tau.tau(ds * eta0)), -1, -2)     # Ad*_{τ(Δsη_0)}
    constants = (g[:-1], g[1:], rel0, eta0, dti0, coad0)

    def strain(x0, x1, r0):
        t0, t1 = tau.tau(dt * x0), tau.tau(dt * x1)
        return tau.tau_inv(group.compose(group.compose(group.inverse(t0), r0), t1)) / ds

    def corners(x0, x1, g00, g01, r0):
        eta1 = strain(x0, x1, r0)
        if lag.invariant:
            return (g00, g00, g01, g01), eta1
        t0, t1 = tau.tau(dt * x0), tau.tau(dt * x1)
        return (g00, group.compose(g00, t0), g01, group.compose(g01, t1)), eta1

    def lean_at(x0, x1, shift, g00, g01, r0, e0, dti, coad):
        """The lean terms with the new strain ``η_1 + shift`` (``shift = 0``: :func:`lean`)."""
        gs, e1 = corners(x0, x1, g00, g01, r0)
        e1 = e1 + shift
        d_g, d_xi, d_eta = lag.partials(gs, (x0, x1), (e0, e1), dt, ds)
        m0 = tau.dtau_inv(dt * x0).T @ d_xi[0] / dt
        m1 = tau.dtau_inv(dt * x1).T @ d_xi[1] / dt
        l0 = dti.T @ d_eta[0] / ds
        al0 = coad @ l0
        a = jnp.abs
        return ((d_g[0] - m0 - l0, d_g[2] - m1 + al0),
                (a(d_g[0]) + a(m0) + a(l0), a(d_g[2]) + a(m1) + a(al0)))

    def full(x0, x1, g00, g01, r0, e0, dti, coad):
        gs, e1 = corners(x0, x1, g00, g01, r0)
        T, S, _, _ = lag.cell_terms(gs, (x0, x1), (e0, e1), dt, ds)
        return T, S

    def lean(x0, x1, *c):
        return lean_at(x0, x1, jnp.zeros(lag.dim), *c)

    return lean, full, lean_at, strain, constants


def _centred_forces(plan: RectanglePlan, g, xi_prev, t, strain, constants):
    """``(force, sensitivity)`` of the rate part of the forcing at the rates centred on level
    ``j`` (:func:`_banded_functions`): ``force(ξ) -> Δt f^j`` ``(A+1, dim)`` for the velocities
    ``ξ = ξ^j`` of the level solve, and ``sensitivity(ξ) -> Σ |∂(Δt f_a^j)/∂η^{j+1}| |η^{j+1}|``,
    the magnitude of their dependence on the new strains (the rounding floor)."""
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    dt, ds = grid.dt, grid.ds
    rel0, eta0 = constants[2], constants[3]
    weights = space_weights("rectangle", grid.A)
    rates = plan.forcing.split()[1]

    def before(x0, x1, r0):          # η^{j-1} of the levels g^{j-1} = g^j τ(Δt ξ^{j-1})^{-1}
        t0, t1 = tau.tau(dt * x0), tau.tau(dt * x1)
        return tau.tau_inv(group.compose(group.compose(t0, r0), group.inverse(t1))) / ds

    eta_before = jax.vmap(before)(xi_prev[:-1], xi_prev[1:], rel0)

    def at(x, eta_next):
        rate = (eta_next - eta_before) / (2.0 * dt)
        return dt * rates.at_rates(lag, grid, g, t, weights, 0.5 * (xi_prev + x), eta0, rate)

    def next_strains(x):
        return jax.vmap(strain)(x[:-1], x[1:], rel0)

    def force(x):
        return at(x, next_strains(x))

    def sensitivity(x):
        eta_next = next_strains(x)
        jac = jax.jacfwd(lambda e: at(x, e))(eta_next)            # (A+1, dim, A, dim)
        return jnp.einsum("aisk,sk->ai", jnp.abs(jac), jnp.abs(eta_next))

    return force, sensitivity


def _banded_functions(plan: RectanglePlan, g, known, known_scale, target_xi, xi_prev, t):
    """``(equation, blocks, carry, noise)`` of the banded level solve at the level ``g = g^j``:
    ``equation(z) -> (R, S)`` the rows of level ``j`` and their scales, ``blocks(z) -> (L, D,
    U)`` their Jacobian blocks ``∂R_a/∂ξ_{a'}`` (``2 dim`` forward-mode products per cell,
    ``T^{00}`` of cell ``a`` in row ``a``, ``T^{01}`` in row ``a + 1``), ``carry(z)`` the
    partials ``T^{1q}`` of the strip and their magnitudes, carried to the next step.

    With :attr:`RectanglePlan.implicit_forcing`, the rows are those of the discrete
    Lagrange–d'Alembert principle with the forces at the centred rates, ``R_a^j + Δt f_a^j``,
    the forcing's rate-free part in ``known`` (:func:`forced_state`) and its rate part
    ``f^j = at_rates(g^j, t_j, (ξ^{j-1} + ξ^j)/2, η^j, (η^{j+1} - η^{j-1})/(2Δt))`` (``xi_prev =
    ξ^{j-1}``, ``t = t_j``; the strains of the levels ``j ± 1`` from relative elements, as
    ``η^{j+1}`` of the cells), and their blocks include those of ``Δt f^j`` (``3 dim`` colored
    forward-mode products), their floor the rounding of ``η^{j+1}`` in the forces.

    ``noise(z)``: the rounding floor ``4 ε Σ |∂R_a/∂η_1| |η_1|`` of each component of the
    rows (summed over the two cells of row ``a``), which the chord iteration adds to its test.
    The new strain ``η_1`` is rounded to ``ε |η_1|`` however it is computed, and for a beam
    ``|η_1| ≈ |E6| = 1``: the axial rows contain ``Δt EA (η̄_z - 1)/2`` per cell and are a
    staircase in ``ξ`` with steps near ``ε Δt EA/4``, independent of the motion. For the
    steel cantilever of docs/beam_vibration.md (``A = 20``, ``Δt ≈ 1e-6 s``) the rows then
    stall at ``|R_a| ≈ 2e-15`` in the axial component, ``1.6e-10`` of the row's scale
    ``S_a`` (the magnitudes of the bending terms of a small motion, ``1.3e-5``), and the
    floor, ``2 ε Δt EA = 9.1e-15`` at an interior row, is what lets that level pass; the
    other components are still tested against ``rtol S_a``."""
    d, A = plan.lagrangian.dim, plan.grid.A
    fixed = np.array([not plan.left_natural] + [False] * (A - 1) + [not plan.right_natural])
    fixed_col = fixed[:, None]
    free = ~fixed
    keep_lower = free & np.roll(free, 1)
    keep_upper = free & np.roll(free, -1)
    lean, full, lean_at, strain, constants = _banded_cells(plan, g)
    cells = jax.vmap(lean)
    cell_jac = jax.vmap(jax.jacfwd(lambda x0, x1, *c: lean(x0, x1, *c)[0], argnums=(0, 1)))
    cell_sens = jax.vmap(jax.jacfwd(lambda sh, x0, x1, *c: lean_at(x0, x1, sh, *c)[0]))
    forced = plan.implicit_forcing
    if forced:
        force, force_sens = _centred_forces(plan, g, xi_prev, t, strain, constants)

    def free_values(z):
        return jnp.where(fixed_col, target_xi, z)

    def equation(z):
        x = free_values(z)
        (t0, t2), (s0, s2) = cells(x[:-1], x[1:], *constants)
        value, size = _place(t0, t2) + known, _place(s0, s2) + known_scale
        if forced:
            f = force(x)
            value, size = value + f, size + jnp.abs(f)
        rows = jnp.where(fixed_col, z - target_xi, value)
        scale = jnp.where(fixed, 0.0, jnp.max(size, axis=1))
        return rows, scale

    def blocks(z):
        x = free_values(z)
        (j00, j01), (j20, j21) = cell_jac(x[:-1], x[1:], *constants)
        zero = jnp.zeros((1, d, d))
        lower = jnp.concatenate([zero, j20])
        diag = jnp.concatenate([j00, zero]) + jnp.concatenate([zero, j21])
        upper = jnp.concatenate([j01, zero])
        if forced:
            fl, fd, fu = banded_jacobian(lambda v: jax.jvp(force, (x,), (v,))[1], A + 1, d)
            lower, diag, upper = lower + fl, diag + fd, upper + fu
        return (jnp.where(keep_lower[:, None, None], lower, 0.0),
                jnp.where(free[:, None, None], diag, jnp.eye(d)),
                jnp.where(keep_upper[:, None, None], upper, 0.0))

    def noise(z):
        # the rounding floor of the rows from that of the new strain η_1 (near E6 for a beam:
        # ε |η_1| in its axial component), 4 ε |∂R/∂η_1| |η_1|
        x = free_values(z)
        k0, k2 = cell_sens(jnp.zeros((A, d)), x[:-1], x[1:], *constants)
        size = jnp.abs(jax.vmap(strain)(x[:-1], x[1:], constants[2]))[:, None, :]
        floor = 4.0 * _EPS * _place(jnp.sum(jnp.abs(k0) * size, axis=2),
                                    jnp.sum(jnp.abs(k2) * size, axis=2))
        if forced:
            floor = floor + 4.0 * _EPS * force_sens(x)
        return jnp.where(fixed_col, 0.0, floor)

    def carry(z):
        x = jnp.where(fixed_col, target_xi, z)
        T, S = jax.vmap(full)(x[:-1], x[1:], *constants)
        return _place(T[:, 1], T[:, 3]), _place(S[:, 1], S[:, 3])

    return equation, blocks, carry, noise


@jax.custom_jvp
def _banded_solve(plan, g, known, known_scale, target_xi, xi_prev, t, guess, jacobian,
                  refactor):
    """The banded level solve ``(plan, g^j, known, |known|, ξ_target, ξ^{j-1}, t_j, guess,
    jacobian, refactor) -> (ξ, T^{1q}, |T^{1q}|, converged, rel, iterations, jacobian)`` by
    :func:`msvi.solvers.banded.chord_banded` (``jacobian``: the factored Jacobian of an
    earlier step, used unless ``refactor``; the result's is the last one factored), with the
    blocks ``∂R_a/∂ξ_{a'}`` from forward-mode derivatives of each cell (``2 dim`` products per cell,
    ``T^{00}`` of cell ``a`` in row ``a``, ``T^{01}`` in row ``a + 1``). Derivatives, forward
    and reverse, are those of the implicit function (``δξ = -J^{-1} ∂R/∂p δp`` at the
    solution, a ``custom_jvp`` whose tangent solve is linear in ``δp``), as the iteration stops
    at the tested iterate. The plan is an argument, not a closure: its steps and ``params``
    may be traced, and are differentiated."""
    equation, blocks, carry, noise = _banded_functions(plan, g, known, known_scale, target_xi,
                                                       xi_prev, t)
    res = chord_banded(equation, blocks, guess, plan.rtol, plan.max_iter, globalized=True,
                       noise=noise(guess), jacobian=jacobian, refactor=refactor)
    up, up_scale = carry(res.z)
    return (res.z, up, up_scale, res.converged.astype(jnp.float64), res.residual,
            res.iterations.astype(jnp.float64), res.jacobian)


@_banded_solve.defjvp
def _banded_solve_jvp(primals, tangents):
    plan, g, known, known_scale, target_xi, xi_prev, t, *_ = primals
    dplan, dg, dknown, dscale, dtarget, dxi_prev, dt_j, *_ = tangents
    out = _banded_solve(*primals)
    z = out[0]

    def rows(plan, g, known, target_xi, xi_prev, t):
        return _banded_functions(plan, g, known, known_scale, target_xi, xi_prev, t)[0](z)[0]

    _, d_rows = jax.jvp(rows, (plan, g, known, target_xi, xi_prev, t),
                        (dplan, dg, dknown, dtarget, dxi_prev, dt_j))
    blocks = _banded_functions(plan, g, known, known_scale, target_xi, xi_prev, t)[1]
    dz = -block_tridiagonal_solve(*blocks(z), d_rows)

    def up(plan, z, g, known_scale, target_xi):
        return _banded_functions(plan, g, known, known_scale, target_xi, xi_prev, t)[2](z)

    _, (d_up, d_up_scale) = jax.jvp(up, (plan, z, g, known_scale, target_xi),
                                    (dplan, dz, dg, dscale, dtarget))
    # the solution does not depend on the Jacobian the iteration used
    rest = jax.tree_util.tree_map(jnp.zeros_like, out[3:])
    return out, (dz, d_up, d_up_scale, *rest)


def forced_state(plan: RectanglePlan, state: RectangleState, j) -> RectangleState:
    """The state of level ``j`` with the nodal forces ``f^j`` of ``plan.forcing``
    (:mod:`msvi.lie.forcing`) in its known part: the rows of level ``j`` become
    ``R_a^j + Δt f_a^j = 0`` (the discrete Lagrange–d'Alembert principle), with ``f^j`` at the
    known level ``g^j`` after ``g^{j-1} = g^j τ(Δt ξ^{j-1})^{-1}``, loads per unit length
    weighed by the rectangle's ``½, 1, ..., 1, ½``. Every solve of the level (node by node,
    banded, closed form) takes its rows' known part from the state, so they all solve the
    forced rows unchanged; with :attr:`RectanglePlan.implicit_forcing`, the known part takes
    the forcing's rate-free part only (:meth:`~msvi.lie.forcing.Forcing.split`), the level
    solve its rate part. Without forcing: ``state`` itself."""
    forcing = plan.forcing
    if forcing is not None and plan.implicit_forcing:
        forcing = forcing.split()[0]
    if forcing is None:
        return state
    lag, grid = plan.lagrangian, plan.grid
    group, tau = lag.group, lag.retraction
    g_prev = group.compose(state.g, group.inverse(tau.tau(grid.dt * state.xi_prev)))
    f = forcing.nodal(lag, grid, g_prev, state.g, grid.t0 + j * grid.dt,
                      space_weights("rectangle", grid.A))
    return state._replace(known=state.known + grid.dt * f,
                          known_scale=state.known_scale + grid.dt * jnp.abs(f))


def _jacobian_placeholder(plan: RectanglePlan, state: RectangleState) -> ChordJacobian | None:
    """What a chunk of the banded march carries before its first factored Jacobian: zeros of
    its shapes (``None`` for the node-by-node solves)."""
    if plan.local:
        return None
    blocks = _banded_functions(plan, state.g, state.known, state.known_scale,
                               state.xi_prev, state.xi_prev, plan.grid.t0)[1]
    return chord_jacobian_shape(blocks, state.xi_prev)


def generic_step(plan: RectanglePlan, state: RectangleState, j, left_vals, right_vals,
                 jacobian: ChordJacobian | None = None, refactor=True) -> Step:
    """One step with the generic solve, its ``carry`` the Jacobian. The banded solve uses
    ``jacobian`` (the factored Jacobian of an earlier step) unless it is ``None`` or
    ``refactor`` is true, and returns the last one factored; the node-by-node solves return
    ``jacobian`` as given."""
    lag, grid = plan.lagrangian, plan.grid
    dt, A = grid.dt, grid.A
    g = state.g
    eta_low = level_strains(lag, g, grid.ds)
    fixed = jnp.array([not plan.left_natural] + [False] * (A - 1) + [not plan.right_natural])
    target_g = g.at[0].set(left_vals[j + 1]).at[A].set(right_vals[j + 1])
    # the velocities of the prescribed ends (those of the other nodes are not read)
    ends = np.array([0, A])
    target_xi = jnp.zeros((A + 1, lag.dim)).at[ends].set(
        relative_rates(lag, g[ends], target_g[ends], dt))
    fixed_col, fixed_mat = fixed[:, None], fixed[:, None, None]
    banded_closed_form = plan.closed_form and not plan.local

    def level(xi):
        xi = jnp.where(fixed_col, target_xi, xi)
        high = (lag.closed_form_step.advance(plan, g, xi) if banded_closed_form
                else _advance(lag, g, xi, dt))
        return xi, jnp.where(fixed_mat, target_g, high)

    guess = jnp.where(fixed_col, target_xi, state.xi_prev)
    if not plan.local:
        z, up, up_scale, converged, residual, iterations, jacobian = _banded_solve(
            plan, g, state.known, state.known_scale, target_xi, state.xi_prev,
            grid.t0 + j * grid.dt, guess, jacobian, refactor)
        xi, high = level(z)
        ok = (converged > 0.5) | fixed
        rel = jnp.where(fixed, 0.0, residual)
        return Step(RectangleState(high, xi, up, up_scale), ok, rel,
                    iterations.astype(jnp.int64), rate=xi, carry=jacobian)
    local = _local_equation(plan, g, eta_low, state, fixed, target_xi)
    res = newton_blocks(local, guess, plan.rtol, plan.max_iter)
    xi, high = level(res.z)
    _, _, up, up_scale = _strip(plan, g, high, xi, eta_low)
    ok = res.converged | fixed
    rel = jnp.where(fixed, 0.0, res.residual)
    return Step(RectangleState(high, xi, up, up_scale), ok, rel, res.iterations, rate=xi,
                carry=jacobian)


@dataclasses.dataclass(frozen=True)
class RectangleStepper(Stepper):
    """The Lie rectangle march with the generic solve, trapezoidal or midpoint (module
    docstring): node by node for the trapezoidal cells of a split density, else the banded
    level solve. State: :class:`RectangleState`; rates: the velocities of every time edge of
    the strip, ``(A+1, dim)``; no ``end`` (the natural rows are equations of the next level);
    carried within a chunk: the factored Jacobian of the banded solve, factored at the
    chunk's first step. Checkpoints:
    :class:`~msvi.lie.rectangle_march_state.RectangleMarchState` of the ``direction``
    (``"time"``, or ``"space"`` for the transposed march)."""

    direction: str = "time"

    def init(self, plan, first, second):
        state = _initial_state(plan, first, second)
        return state, state.xi_prev

    def chunk_carry(self, plan, state, j):
        return _jacobian_placeholder(plan, state)

    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        return generic_step(plan, forced_state(plan, state, j), j, *sides, carry, first)

    def level(self, state):
        return state.g

    def rebuilt(self, plan, before, last, rate):
        """The state of level ``last``: the partials of the strip below it recomputed from
        the levels, at the velocities ``rate`` the march solved for."""
        return _initial_state(plan, before, last)._replace(xi_prev=rate)

    def checkpoint(self, plan, level, field, rates, residual, iterations, state,
                   substeps=None):
        return RectangleMarchState(level, field, rates, residual, iterations,
                                   tuple(np.asarray(x) for x in state),
                                   plan.lagrangian.quadrature, self.direction,
                                   None if substeps is None else np.asarray(substeps))

    def refined_step(self, plan, state, j, sides, parts: int) -> Step:
        """Step ``j`` as ``parts`` steps of ``h = Δt/parts`` (the driver's fallback for a
        failed level solve, :func:`refined_part`): each part solves the rows of its level
        with the partials of the part below, so the rows still telescope and the momentum
        maps of an invariant density are conserved through the step. ``rate``: the
        velocities of the whole step, ``τ^{-1}((g^j)^{-1} g^{j+1})/Δt``; ``converged`` and
        ``residual``: the worst over the parts (it stops at the first part that fails)."""
        current, ok, rel, its = state, None, None, 0
        for i in range(parts):
            step = refined_part(self, plan, current, j, sides, float(parts), float(i))
            ok = step.converged if ok is None else ok & step.converged
            rel = step.residual if rel is None else jnp.maximum(rel, step.residual)
            its += int(step.iterations)
            if not bool(jnp.all(step.converged)):
                break
            current = step.state
        rate = _whole_rate(plan, state.g, current.g)
        return Step(current, ok, rel, jnp.asarray(its), rate=rate)

    def check_resume(self, plan, resume, first, second) -> None:
        check_rectangle_resume(resume, plan.lagrangian, plan.grid, self.direction, first,
                               second)

    def restored(self, carried):
        return RectangleState(*(jnp.asarray(x, dtype=jnp.float64) for x in carried))


@dataclasses.dataclass(frozen=True)
class ClosedFormRectangleStepper(RectangleStepper):
    """The Lie rectangle march with the density's own step,
    ``plan.lagrangian.closed_form_step`` (``closed_form=True``): the same rows with the local
    solve written out. Nothing is carried within a chunk.

    **The contract of a closed-form rectangle step.** A value (hashable, compared by ``==``;
    e.g. a frozen dataclass: equal steps share compiled programs) called as
    ``step(plan, state, j, left_vals, right_vals) -> Step`` inside the compiled march, with

    * ``plan``: the :class:`RectanglePlan` (``plan.lagrangian`` the density, whose ``params``
      are traced; ``plan.grid`` with traced ``dt``, ``ds``; the static ``left_natural``,
      ``right_natural``, ``rtol``, ``max_iter``);
    * ``state``: the :class:`RectangleState` at level ``j`` (``g^j``, ``ξ^{j-1}``, the known
      part ``K = T^{10}(□_a^{j-1}) + T^{11}(□_{a-1}^{j-1})`` of the rows of level ``j`` and the
      magnitudes of its terms);
    * ``j``: the step (a traced integer); ``left_vals``, ``right_vals``: the prescribed
      elements at ``a = 0, A`` of every level, ``(N+1, n, n)`` (identities on natural sides);

    returning a :class:`~msvi.solvers.stepper.Step` with ``state`` the
    :class:`RectangleState` at level ``j+1`` (``g^{j+1}``, ``ξ^j``, and the partials of the
    new strip's upper corners computed at that ``ξ^j``, with their magnitudes),
    ``converged``, ``residual`` one entry per row ``a = 0..A`` (a prescribed node: ``True``,
    ``0``), ``iterations``, and ``rate = ξ^j`` ``(A+1, dim)`` (no ``end``, no ``carry``). It
    must solve the rows ``R_a^j = 0`` of the module docstring to the tolerance ``plan.rtol``
    (a prescribed node takes its given element exactly), keep the telescoping structure
    (``g^{j+1} = g^j τ(Δt ξ)``, the carried partials those of the velocities solved for), be
    pure JAX (no host callbacks) and differentiable as the implicit function of its rows.
    :class:`msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep` is one (trapezoidal
    cells only: the midpoint rule's level is banded)."""

    def chunk_carry(self, plan, state, j):
        return None

    def step(self, plan, state, j, sides, carry=None, first=True) -> Step:
        return plan.lagrangian.closed_form_step(plan, forced_state(plan, state, j), j, *sides)


def _between(lag, b0, b1, theta):
    """``b0 τ(θ τ^{-1}(b0^{-1} b1))``: the element a fraction ``θ`` of the way from ``b0`` to
    ``b1`` along the retraction's curve (exact for a constant ``b``; second order for a
    smooth prescribed motion, as the midpoint cells)."""
    group, tau = lag.group, lag.retraction
    return group.compose(b0, tau.tau(theta * tau.tau_inv(group.compose(group.inverse(b0), b1))))


@jax.jit
def _whole_rate(plan: RectanglePlan, g_low, g_high):
    return relative_rates(plan.lagrangian, g_low, g_high, plan.grid.dt)


@functools.partial(jax.jit, static_argnums=0)
def refined_part(stepper: RectangleStepper, plan: RectanglePlan, state: RectangleState, j,
                 sides, parts, i) -> Step:
    """Part ``i`` of step ``j`` taken in ``parts`` parts: the stepper's step on the grid of
    step ``h = Δt/parts`` starting at ``t_j + i h`` (so a load of time is evaluated at the
    part's own time), with the prescribed sides at ``t_j + (i+1) h`` from :func:`_between`
    the levels ``j, j+1`` of the side data. Compiled once: ``parts``, ``i`` and the steps
    are data."""
    grid = plan.grid
    h = grid.dt / parts
    sub = dataclasses.replace(plan, grid=dataclasses.replace(
        grid, dt=h, t0=grid.t0 + j * grid.dt + i * h))
    lag = plan.lagrangian
    theta = (i + 1.0) / parts
    # the last part ends on the prescribed element itself
    left, right = (v.at[1].set(jnp.where(i + 1.0 == parts, v[j + 1],
                                         _between(lag, v[j], v[j + 1], theta)))
                   for v in sides)
    return stepper.step(sub, state, 0, (left, right), stepper.chunk_carry(sub, state, 0),
                        True)


def stepper_for(plan: RectanglePlan, direction: str = "time") -> RectangleStepper:
    """The stepper of a plan: the density's closed-form step or the generic one, marching in
    ``direction`` (what its checkpoints record)."""
    if plan.closed_form and plan.local:
        return ClosedFormRectangleStepper(direction)
    return RectangleStepper(direction)
