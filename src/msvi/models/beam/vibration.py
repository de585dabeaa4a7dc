r"""Small vibrations of the discrete cantilever: the frequencies of the beam's time stepping.

The cantilever of length ``L = A Δs`` is clamped at ``a = 0`` (``g_0^j = e``) and free at
``a = A`` (zero traction (4.8), ``λ_{A-1}^j = 0``), without gravity, so that the straight,
unstressed beam at rest ``ḡ_a = (I, s_a d_3)`` is an equilibrium of the time stepping (4.7).

**Coordinates.** A perturbed level is ``g_a = ḡ_a τ(ζ_a)`` for the interior nodes
``a = 1..A-1``, ``ζ_a ∈ se(3) ≅ R^6`` (angular first). The clamped node carries no unknown, and
the free node is *not* a coordinate: the march fixes it at every level from the natural
condition, ``g_A = g_{A-1} τ(Δs η*)`` with ``λ(η*) = 0`` (the last segment unstrained); it is
computed that way here too, so the state of the one-step map is
``(ζ^{j-1}, ζ^j) ∈ R^{2n}``, ``n = 6 (A - 1)``, and the redundant end value never enters as an
independent variable (no spurious unit multipliers).

**The linearized scheme.** About ``ḡ`` at rest, ``ξ_a^j = (ζ_a^{j+1} - ζ_a^j)/Δt + O(ζ²)``
and (4.7), i.e. minus the interior rows ``R_a^j`` of (4.6), becomes the linear recurrence

    M (ζ^{j+1} - 2 ζ^j + ζ^{j-1}) / Δt² + K ζ^j = 0,                                    (R)

    M = ∂μ/∂ξ |_{ξ=0}   (block diagonal: the Legendre map of each node),
    K = -∂R^{space}/∂ζ |_{ζ=0}   (block tridiagonal, the free end node slaved as above),

both obtained by forward-mode differentiation of :func:`msvi.lie.stationarity` (no formula is
written by hand): ``M`` from the rows with the velocities ``ξ`` as variables, ``K`` from the
rows of a static level with ``ξ = 0``. ``K`` is the Hessian of the discrete potential energy in
the chart ``ζ -> ḡ τ(ζ)`` at a critical point, hence symmetric. A solution ``ζ^j = λ^j v`` of
(R) has ``λ + 1/λ = 2 - Δt² κ`` with ``K v = κ M v``: for ``0 < Δt² κ < 4`` the multipliers of
the one-step map ``(ζ^{j-1}, ζ^j) -> (ζ^j, ζ^{j+1})`` are ``λ = exp(± i ω Δt)`` on the unit
circle (the map is symplectic) with

    ω = (2/Δt) arcsin(Δt √κ / 2)          (→ √κ as Δt → 0; relative shift ≈ (ω Δt)²/24).

The generalized symmetric problem ``K v = κ M v`` is solved as a banded one (half-bandwidth 11)
for its lowest eigenvalues; this is exact for (R) and far cheaper than the ``2n x 2n``
multiplier problem. :func:`one_step_jacobian` differentiates the actual time step
(:func:`msvi.lie.triangle_step.generic_step`, with its Newton solve, end correction and re-orthonormalization)
so that the multipliers can be compared on small grids: forward mode through the Newton
iterations gives the implicit derivative, because the Newton correction computed at the
converged iterate is applied.

**Time step.** :func:`default_time_step` takes ``Δt = ½ min(Δs/c, 2/ω_c)`` (half the CFL
limit of the axial wave and half the rotary-shear limit), i.e. ``Δt`` scales with ``Δs`` once
the CFL limit is the smaller; ``Δt √κ_max / 2 < 1`` is checked on the computed ``κ_max``. The
time discretization then shifts the frequencies by ``(ω Δt)²/24`` (at most ``1.4e-6`` for the
modes studied here), negligible against the space error.

**What limits the order.** The triangle density puts the kinetic energy of the segment
``[s_a, s_{a+1}]`` at the node ``a`` (``a = 0..A-1``) and its strain on the segment. At the
free end, the zero-traction row (4.8) makes the last segment unstrained and its node ``A``
massless, so the discrete cantilever is a chain of ``A - 1`` equal node masses and ``A - 1``
elastic segments whose last mass stands for the material up to ``s_{A-1} + Δs/2``: it behaves
like a continuum of length ``L - Δs/2``. For torsion and axial motion this is exact:
``√κ_n = (2c/Δs) sin((2n-1)π / (2(2A-1)))``, the fixed-free chain, against
``(2n-1)π c / (2L - Δs)`` for the continuum of length ``L - Δs/2``. Hence a first-order error,
``≈ Δs/(2L)`` for torsion (``ω ∝ 1/L``) and ``≈ Δs/L`` for bending (``ω ∝ 1/L²``), while the
error against the Timoshenko values at ``L - Δs/2`` is second order.

**Mode types.** About the straight beam the linear problem splits into four: bending about
``d_1`` (``ζ`` components ``θ_1, u_2``), bending about ``d_2`` (``θ_2, u_1``), torsion
(``θ_3``) and axial (``u_3``). A mode's type is the group holding the largest share of its
kinetic norm ``v^T M v``; within a cluster of equal frequencies (``I_1 = I_2``) the
eigenvectors are first rotated to diagonalize the group shares simultaneously, so that each
returned vector lies in one group.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

from ...grid import Grid
from ...lie import se3
from ...lie.equations import stationarity
from ...lie.triangle_step import TrianglePlan, generic_step, initial_state
from .density import Beam
from .shapes import straight

__all__ = ["KINDS", "CantileverMatrices", "CantileverModes", "RectangleModes",
           "cantilever_matrices", "rectangle_cantilever_modes",
           "cantilever_modes", "convergence_study", "default_time_step", "measured_order",
           "one_step_jacobian", "one_step_map"]

KINDS = ("bending_d1", "bending_d2", "torsion", "axial")
_GROUPS = {"bending_d1": (0, 4), "bending_d2": (1, 3), "torsion": (2,), "axial": (5,)}


def _check(beam: Beam, L, A):
    if not isinstance(beam, Beam):
        raise TypeError(f"beam must be a msvi.models.beam.Beam, got {beam!r}")
    if any(beam.gravity) or not beam.lagrangian.invariant:
        raise ValueError(f"the straight beam at rest is an equilibrium only without gravity; got "
                         f"gravity={beam.gravity!r}")
    L = float(L)
    if not math.isfinite(L) or L <= 0:
        raise ValueError(f"L must be positive and finite, got L={L!r}")
    if isinstance(A, bool) or not isinstance(A, (int, np.integer)) or A < 3:
        raise ValueError(f"A must be an integer >= 3, got A={A!r}")
    return L, int(A)


def default_time_step(beam: Beam, ds: float) -> float:
    """``Δt = ½ min(Δs / c, 2 / ω_c)``: half the CFL limit of the fastest wave (speed ``c``)
    and half the rotary-shear limit ``2/ω_c``, ``ω_c = √(k G A / (ρ I))`` (the largest)."""
    c = max(beam.wave_speeds.values())
    omega_c = math.sqrt(float(np.max(beam.stiffness[3:5] / beam.inertia[:2][::-1])))
    return 0.5 * min(ds / c, 2.0 / omega_c)


def _grid(beam, L, A, dt):
    L, A = _check(beam, L, A)
    ds = L / A
    dt = default_time_step(beam, ds) if dt is None else float(dt)
    if not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be positive and finite, got dt={dt!r}")
    return Grid(N=2, A=A, dt=dt, ds=ds)


def _end_step(lag, base):
    """``τ(Δs η*)`` of the unstrained last segment: the base's own, ``ḡ_{A-1}^{-1} ḡ_A``. For a
    ``G``-invariant density (the beam without gravity) ``λ`` depends on ``η`` only, so the
    solution ``η*`` of (4.8) ``λ(η*) = 0`` is the same for every ``g_{A-1}`` and the free end
    is ``g_A = g_{A-1} τ(Δs η*)`` exactly as the march's end correction computes it (that the
    base satisfies (4.8) is checked: :attr:`CantileverMatrices.equilibrium`)."""
    return lag.group.compose(lag.group.inverse(base[-2]), base[-1])


def _level(lag, base, zeta):
    """``(e, ḡ_1 τ(ζ_1), ..., ḡ_{A-1} τ(ζ_{A-1}), g_A)`` with the free end from (4.8)."""
    inner = lag.group.compose(base[1:-1], lag.retraction.tau(zeta))
    end = lag.group.compose(inner[-1], _end_step(lag, base))
    return jnp.concatenate([jnp.eye(4)[None], inner, end[None]])


def one_step_map(beam: Beam, L: float, A: int, dt: float | None = None):
    """The cantilever's time step ``(ζ^{j-1}, ζ^j) -> ζ^{j+1}`` (each ``(A-1, 6)``) as a JAX
    function, through :func:`msvi.lie.triangle_step.generic_step` (``rtol = 1e-14``), and its grid."""
    grid = _grid(beam, L, A, dt)
    lag = beam.lagrangian
    plan = TrianglePlan(lag, grid, left_natural=False, right_natural=True, rtol=1e-14,
                        max_iter=25)
    base = jnp.asarray(straight(grid))
    sides = jnp.broadcast_to(jnp.eye(4), (grid.N + 1, 4, 4))
    group, tau = lag.group, lag.retraction

    def step(zeta_prev, zeta_cur):
        g_prev = _level(lag, base, zeta_prev)
        g_cur = _level(lag, base, zeta_cur)
        state, _ = initial_state(plan, g_prev, g_cur)
        new = generic_step(plan, state, 1, sides, sides).state
        return tau.tau_inv(group.compose(group.inverse(base[1:-1]), new.g_cur[1:-1]))

    return step, grid


def one_step_jacobian(beam: Beam, L: float, A: int, dt: float | None = None) -> np.ndarray:
    """The dense Jacobian ``[[0, I], [∂ζ^{j+1}/∂ζ^{j-1}, ∂ζ^{j+1}/∂ζ^j]]`` (``2n x 2n``,
    ``n = 6(A-1)``) of the one-step map at the straight beam at rest, by ``jax.jacfwd``
    through the time step. Meant for small ``A`` (verification of :func:`cantilever_modes`)."""
    step, grid = one_step_map(beam, L, A, dt)
    n = 6 * (grid.A - 1)
    zero = jnp.zeros((grid.A - 1, 6))
    jp, jc = jax.jit(jax.jacfwd(step, argnums=(0, 1)))(zero, zero)
    jp, jc = np.asarray(jp).reshape(n, n), np.asarray(jc).reshape(n, n)
    return np.block([[np.zeros((n, n)), np.eye(n)], [jp, jc]])


@functools.partial(jax.jit, static_argnums=(0, 1))
def _matrix_columns(lag, grid: Grid, base):
    """Forward-mode columns of the interior rows ``R_a^1`` (4.6) of a three-level field
    ``(g(ζ), g(ζ), g(ζ))`` with the velocities ``ξ^0 = ξ^p``, ``ξ^1 = ξ^c`` given (not
    recomputed from ``g``, so a static ``ζ`` carries no velocity): ``∂R/∂ζ`` by
    three-colouring the nodes (the rows have a three-node stencil) and ``∂R/∂ξ^{c,p}`` with
    one colour (the kinetic rows are node-local), all ``30`` tangents in one ``vmap``."""
    A, d = grid.A, lag.dim
    nodes = jnp.arange(1, A)
    pad = jnp.zeros((1, d))

    def rows(zeta, xi_cur, xi_prev):
        g = _level(lag, base, zeta)
        xi = jnp.stack([jnp.concatenate([pad, xi_prev]), jnp.concatenate([pad, xi_cur])])
        r = stationarity(lag, grid, jnp.stack([g, g, g]), xi=xi)
        return r[1, 1:A], r[1, A]

    zero = jnp.zeros((A - 1, d))
    basis = jnp.eye(d)
    colours = jnp.stack([(nodes % 3 == c).astype(float) for c in range(3)])   # (3, A-1)
    t_zeta = (colours[:, None, :, None] * basis[None, :, None, :]).reshape(3 * d, A - 1, d)
    t_xi = jnp.broadcast_to(basis[:, None, :], (d, A - 1, d))
    nz, nx = jnp.zeros((3 * d, A - 1, d)), jnp.zeros((d, A - 1, d))
    tangents = (jnp.concatenate([t_zeta, nx, nx]),
                jnp.concatenate([nz, t_xi, nx]),
                jnp.concatenate([nz, nx, t_xi]))
    cols, end_cols = jax.vmap(lambda tz, tc, tp: jax.jvp(rows, (zero, zero, zero),
                                                           (tz, tc, tp))[1])(*tangents)
    residual, end = rows(zero, zero, zero)
    k = 3 * d
    return cols[:k], end_cols[:k], cols[k:k + d], cols[k + d:], residual, end


@dataclasses.dataclass(frozen=True)
class CantileverMatrices:
    """``M`` (``(A-1, 6, 6)`` node blocks) and ``K`` (``(A-1, 3, 6, 6)``: the blocks coupling
    node ``a`` to ``a-1, a, a+1``) of (R), with checks of their structure."""

    grid: Grid
    M: np.ndarray
    K: np.ndarray
    asymmetry: float      # max |K - K^T| / max |K|
    mass_mismatch: float  # max |∂μ/∂ξ^j - ∂(Ad* μ)/∂ξ^{j-1}| / max |M|: (R) needs 0
    end_residual: float   # max |∂R_A/∂ζ| / max |K|: the natural row (4.8) at a = A, slaved
    equilibrium: float    # max |R| at the straight beam at rest (0: an equilibrium)

    def dense_K(self) -> np.ndarray:
        n1 = self.grid.A - 1
        out = np.zeros((n1, 6, n1, 6))
        for a in range(n1):
            for o, b in enumerate((a - 1, a, a + 1)):
                if 0 <= b < n1:
                    out[a, :, b, :] = self.K[a, o]
        return out.reshape(6 * n1, 6 * n1)

    def dense_M(self) -> np.ndarray:
        return scipy.linalg.block_diag(*self.M)


def cantilever_matrices(beam: Beam, L: float, A: int, dt: float | None = None
                        ) -> CantileverMatrices:
    """``M`` and ``K`` of the linearized cantilever (R) by autodiff of (4.6)."""
    grid = _grid(beam, L, A, dt)
    lag, d, n1 = beam.lagrangian, 6, grid.A - 1
    k_cols, end_cols, m_cur, m_prev, residual, end = (
        np.asarray(x) for x in _matrix_columns(lag, grid, jnp.asarray(straight(grid))))
    # rows R = -(M ä + K ζ): K = -∂R/∂ζ, M = -∂R/∂ξ^j · Δt.
    k_cols = -k_cols.reshape(3, d, n1, d)                 # [colour, k, row node, row comp]
    K = np.zeros((n1, 3, d, d))
    for a in range(n1):                                   # row node a+1
        for o, b in enumerate((a - 1, a, a + 1)):         # column node b+1
            if 0 <= b < n1:
                K[a, o] = k_cols[(b + 1) % 3, :, a, :].T
    M = -np.moveaxis(m_cur, 0, -1) * grid.dt              # (n1, row comp, col comp)
    M_prev = np.moveaxis(m_prev, 0, -1) * grid.dt
    scale = np.max(np.abs(K))
    asym = 0.0
    for a in range(n1 - 1):
        asym = max(asym, float(np.max(np.abs(K[a, 2] - K[a + 1, 0].T))))
    for a in range(n1):
        asym = max(asym, float(np.max(np.abs(K[a, 1] - K[a, 1].T))))
    return CantileverMatrices(grid, M, K, asym / scale,
                              float(np.max(np.abs(M - M_prev)) / np.max(np.abs(M))),
                              float(np.max(np.abs(end_cols))) / scale,
                              float(max(np.max(np.abs(residual)), np.max(np.abs(end)))))


@dataclasses.dataclass(frozen=True)
class CantileverModes:
    """The lowest vibration modes of the discrete cantilever, sorted by frequency.

    ``omega`` [rad/s] ``(k,)``; ``kind`` the mode type of each (:data:`KINDS`); ``shares``
    ``(k, 4)`` the share of ``v^T M v`` in each group; ``multipliers`` ``exp(i ω Δt)``;
    ``semi_discrete`` ``√κ`` (the ``Δt -> 0`` frequencies); ``shapes`` ``(k, A-1, 6)`` the mode
    vectors ``ζ`` (M-normalized); ``stability`` ``Δt √κ_max / 2`` (``< 1``: stable)."""

    grid: Grid
    omega: np.ndarray
    kind: tuple[str, ...]
    shares: np.ndarray
    multipliers: np.ndarray
    semi_discrete: np.ndarray
    shapes: np.ndarray
    stability: float
    matrices: CantileverMatrices

    def of(self, kind: str) -> np.ndarray:
        """The frequencies of the modes of ``kind``, ascending."""
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        return self.omega[[k == kind for k in self.kind]]


def _banded_lower(Kt: np.ndarray, bw: int) -> np.ndarray:
    n = Kt.shape[0]
    ab = np.zeros((bw + 1, n))
    for k in range(bw + 1):
        ab[k, : n - k] = np.diagonal(Kt, -k)
    return ab


def cantilever_modes(beam: Beam, L: float, A: int, dt: float | None = None,
                     n_modes: int = 24) -> CantileverModes:
    """The ``n_modes`` lowest modes of the linearized cantilever time stepping (R).

    ``L`` [m], ``A`` elements (``Δs = L/A``), ``dt`` [s] (default :func:`default_time_step`).
    Raises ``ValueError`` if ``Δt`` is outside the stability range ``Δt² κ_max < 4``."""
    mats = cantilever_matrices(beam, L, A, dt)
    grid = mats.grid
    n1 = grid.A - 1
    n = 6 * n1
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f"n_modes must be a positive integer, got n_modes={n_modes!r}")
    n_modes = min(int(n_modes), n)
    # K v = κ M v with M = C C^T (node blocks): K~ = C^{-1} K C^{-T}, banded, symmetric.
    C = np.linalg.cholesky(mats.M)                        # (n1, 6, 6)
    Ci = np.linalg.inv(C)
    Kt = np.zeros((n, n))
    for a in range(n1):
        for o, b in enumerate((a - 1, a, a + 1)):
            if 0 <= b < n1:
                Kt[6 * a: 6 * a + 6, 6 * b: 6 * b + 6] = Ci[a] @ mats.K[a, o] @ Ci[b].T
    Kt = 0.5 * (Kt + Kt.T)
    ab = _banded_lower(Kt, 11)
    kappa, Y = scipy.linalg.eig_banded(ab, lower=True, select="i",
                                       select_range=(0, n_modes - 1))
    kappa_max = scipy.linalg.eig_banded(ab, lower=True, eigvals_only=True, select="i",
                                        select_range=(n - 1, n - 1))[0]
    if kappa[0] <= 0:
        raise ValueError(f"K is not positive definite (lowest eigenvalue {kappa[0]:.3e})")
    stability = grid.dt * math.sqrt(kappa_max) / 2
    if stability >= 1:
        raise ValueError(f"dt = {grid.dt:g} s is outside the stability range of the time "
                         f"stepping: dt sqrt(kappa_max)/2 = {stability:.3f} >= 1 "
                         f"(take dt < {2 / math.sqrt(kappa_max):.3e} s)")
    Y = _separate(kappa, Y)
    V = np.einsum("aji,ajk->aik", Ci, Y.reshape(n1, 6, -1))           # v_a = C_a^{-T} y_a
    shares = np.stack([np.sum(Y.reshape(n1, 6, -1)[:, list(_GROUPS[k])] ** 2, axis=(0, 1))
                       for k in KINDS], axis=1)
    shares = shares / shares.sum(axis=1, keepdims=True)
    omega = 2.0 / grid.dt * np.arcsin(grid.dt * np.sqrt(kappa) / 2)
    kind = tuple(KINDS[i] for i in np.argmax(shares, axis=1))
    return CantileverModes(grid, omega, kind, shares, np.exp(1j * omega * grid.dt),
                           np.sqrt(kappa), np.moveaxis(V, -1, 0), float(stability), mats)


def _separate(kappa, Y, rtol=1e-8):
    """Rotate the eigenvectors of each cluster of equal ``κ`` so that every vector lies in one
    group: diagonalize ``Σ_G c_G Y^T P_G Y`` (``P_G`` the projector on the group's
    components) inside the cluster."""
    Y = Y.copy()
    n = Y.shape[0]
    comp = np.arange(n) % 6
    weights = np.zeros(n)
    for c, key in enumerate(KINDS):
        weights[np.isin(comp, _GROUPS[key])] = c + 1.0
    start = 0
    while start < len(kappa):
        stop = start + 1
        while stop < len(kappa) and kappa[stop] - kappa[start] <= rtol * kappa[start]:
            stop += 1
        if stop - start > 1:
            block = Y[:, start:stop]
            H = block.T @ (weights[:, None] * block)
            _, X = np.linalg.eigh(0.5 * (H + H.T))
            Y[:, start:stop] = block @ X
        start = stop
    return Y


_STUDY_MODES = (("bending_d1", 0), ("bending_d1", 1), ("torsion", 0))


@functools.partial(jax.jit, static_argnums=0)
def _rectangle_cell_jacobian(lag, dt, ds):
    """``∂T^{k}/∂ζ_l`` (``(4, 6, 4, 6)``) and ``T^k`` (``(4, 6)``) of one rectangle of the
    straight beam at rest, in the charts ``g_pq = ḡ_pq τ(ζ_pq)``. Without gravity the density
    is ``G``-invariant and every cell of the straight beam is the same up to a left translation,
    so this one matrix gives the linearized rows of every level and grid."""
    tau = lag.retraction
    h = se3.from_rotation_translation(jnp.eye(3), jnp.array([0.0, 0.0, 1.0]) * ds)
    base = jnp.stack([jnp.eye(4), jnp.eye(4), h, h])          # vertices 00, 10, 01, 11

    def terms(z):
        gs = tuple(base[k] @ tau.tau(z[k]) for k in range(4))
        xis, etas = lag.rates(gs, dt, ds)
        return lag.cell_terms(gs, xis, etas, dt, ds)[0]

    zero = jnp.zeros((4, lag.dim))
    return jax.jacfwd(terms)(zero), terms(zero)


def _rectangle_recurrence(lag, grid: Grid):
    """``(P_-, Q, P_+, R)``: the blocks ``∂R^1/∂ζ^0, ∂R^1/∂ζ^1, ∂R^1/∂ζ^2`` of the rows of
    level 1, ``R_a^1 = T^{00}(□_a^1) + T^{10}(□_a^0) + T^{01}(□_{a-1}^1) + T^{11}(□_{a-1}^0)``,
    on the nodes ``a = 1..A`` (clamp at ``a = 0``), dense ``(6A, 6A)``, and the rows at rest."""
    jac, value = (np.asarray(x) for x in _rectangle_cell_jacobian(lag, grid.dt, grid.ds))
    A, d = grid.A, lag.dim
    offsets = ((0, 0), (1, 0), (0, 1), (1, 1))
    mats = np.zeros((3, A + 1, d, A + 1, d))
    rows = np.zeros((A + 1, d))
    for strip in (0, 1):
        for k, (dk, ak) in enumerate(offsets):
            if strip + dk != 1:
                continue
            for c in range(A):
                rows[c + ak] += value[k]
                for m, (dm, am) in enumerate(offsets):
                    mats[strip + dm, c + ak, :, c + am, :] += jac[k, :, m, :]
    mats = mats[:, 1:, :, 1:, :].reshape(3, A * d, A * d)
    return mats[0], mats[1], mats[2], rows[1:]


@dataclasses.dataclass(frozen=True)
class RectangleModes:
    """The lowest modes of the linearized rectangle-cell cantilever, per mode type.

    ``frequencies[kind]``: ascending ``ω`` [rad/s]; ``stability``: ``Δt √κ̃_max / 2`` of the
    largest ``κ̃`` found with the ``n_modes`` requested (informative); ``asymmetry``: the largest
    of ``|P_+ - P_-|``, ``|P - Pᵀ|``, ``|Q - Qᵀ|`` relative to ``|Q|``; ``coupling``: the largest
    block between different mode types relative to ``|Q|`` (0: the types decouple)."""

    grid: Grid
    frequencies: dict
    asymmetry: float
    coupling: float
    equilibrium: float
    stability: float = 0.0

    def of(self, kind: str) -> np.ndarray:
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        return self.frequencies[kind]


def rectangle_cantilever_modes(beam: Beam, L: float, A: int, dt: float | None = None,
                               n_modes: int = 4) -> RectangleModes:
    r"""The ``n_modes`` lowest modes of each type of the rectangle-cell cantilever.

    Linearized about the straight beam at rest, the rows of level ``j`` of the rectangle
    (:mod:`msvi.lie.rectangle`) are a symmetric three-level recurrence
    ``P ζ^{j+1} + Q ζ^j + P ζ^{j-1} = 0`` on the nodes ``a = 1..A`` (the free end is a
    coordinate with its own natural row). Writing ``P = -(M̃/Δt² + K̃/4)``,
    ``Q = 2M̃/Δt² - K̃/2`` (an identity: ``M̃ = -Δt²(2P - Q)/4``, ``K̃ = -(2P + Q)``), a mode
    ``ζ^j = e^{iθj} v`` has ``K̃ v = (4/Δt²) tan²(θ/2) M̃ v``, so

        ω = (2/Δt) arctan(Δt √κ̃ / 2),   K̃ v = κ̃ M̃ v.

    Trapezoidal: the kinetic energy is lumped at the nodes (half a cell at the free end) and
    the strain is taken at the level itself, ``M̃ = M - Δt² K/4`` (Störmer-Verlet in time,
    ``sin(θ/2) = Δt √κ/2`` with ``K v = κ M v``). Midpoint: ``M̃ = M`` is the mass of the averaged
    velocities and ``K̃ = K``, the strain averaged over the two levels (the implicit midpoint
    rule in time). The four mode types decouple exactly (checked); each is solved as a
    dense symmetric-definite problem of size ``A`` or ``2A``."""
    if beam.quadrature == "triangle":
        raise ValueError("rectangle_cantilever_modes needs a beam with a rectangle quadrature")
    grid = _grid(beam, L, A, dt)
    lag, d, A = beam.lagrangian, 6, grid.A
    Pm, Q, Pp, residual = _rectangle_recurrence(lag, grid)
    scale = np.abs(Q).max()
    asym = max(np.abs(Pp - Pm).max(), np.abs(Pp - Pp.T).max(), np.abs(Q - Q.T).max()) / scale
    P = 0.5 * (Pp + Pm)
    Mt = -grid.dt**2 * (2 * P - Q) / 4
    Kt = -(2 * P + Q)
    Mt, Kt = 0.5 * (Mt + Mt.T), 0.5 * (Kt + Kt.T)
    comp = np.arange(A * d) % d
    groups = {k: np.isin(comp, _GROUPS[k]) for k in KINDS}
    coupling = 0.0
    for k1 in KINDS:
        for k2 in KINDS:
            if k1 != k2:
                coupling = max(coupling, np.abs(Q[np.ix_(groups[k1], groups[k2])]).max(),
                               np.abs(P[np.ix_(groups[k1], groups[k2])]).max())
    freqs, top = {}, 0.0
    for kind in KINDS:
        idx = groups[kind]
        m, k = Mt[np.ix_(idx, idx)], Kt[np.ix_(idx, idx)]
        try:
            np.linalg.cholesky(m)
        except np.linalg.LinAlgError:
            raise ValueError(f"dt = {grid.dt:g} s is outside the stability range of the "
                             f"{beam.quadrature} time stepping ({kind} modes)") from None
        count, size = min(int(n_modes), int(idx.sum())), int(idx.sum())
        # the lowest κ̃ as the largest 1/κ̃ of M̃ v = (1/κ̃) K̃ v: K̃ is well conditioned
        # relative to its lowest modes, while the midpoint's M̃ is nearly singular (the
        # velocity averaged over a cell does not see a checkerboard), which would cost the
        # lowest κ̃ of K̃ v = κ̃ M̃ v up to ε κ̃_max / κ̃_min of their accuracy
        try:
            inv = scipy.linalg.eigh(m, k, eigvals_only=True,
                                    subset_by_index=(size - count, size - 1))
        except np.linalg.LinAlgError:
            raise ValueError(f"K is not positive definite ({kind} modes)") from None
        kappa = np.sort(1.0 / inv)
        freqs[kind] = 2.0 / grid.dt * np.arctan(grid.dt * np.sqrt(kappa) / 2)
        top = max(top, grid.dt * math.sqrt(kappa[-1]) / 2)
    return RectangleModes(grid, freqs, float(asym), float(coupling / scale),
                          float(np.abs(np.asarray(residual)).max()), float(top))


def _modes_containing(beam, L, A, dt, counts: dict):
    """:func:`cantilever_modes` with enough modes to hold ``counts[kind]`` modes of each kind
    (:func:`rectangle_cantilever_modes` for the rectangle quadratures)."""
    if beam.quadrature != "triangle":
        return rectangle_cantilever_modes(beam, L, A, dt, max(counts.values()))
    n_modes = 24
    while True:
        modes = cantilever_modes(beam, L, A, dt, n_modes)
        if all(len(modes.of(k)) >= c for k, c in counts.items()) or n_modes >= 6 * (A - 1):
            return modes
        n_modes *= 2


def measured_order(A, errors) -> float:
    """The slope ``p`` of the least-squares line ``log|e| = p log(1/A) + c``."""
    return float(np.polyfit(np.log(1.0 / np.asarray(A, float)),
                            np.log(np.abs(np.asarray(errors, float))), 1)[0])


def convergence_study(beam: Beam, L: float, As=(20, 40, 80, 160, 320), dt=None,
                      modes=_STUDY_MODES) -> dict:
    """Discrete cantilever frequencies against the textbook values of
    :mod:`msvi.models.beam.timoshenko`, for ``A`` in ``As`` (``Δt`` from
    :func:`default_time_step` unless given, ``dt(ds)`` callable or a number).

    Returns ``{"A", "ds", "dt", "stability", "modes", "omega", "timoshenko", "error",
    "error_euler_bernoulli", "error_shifted", "order", "order_shifted"}``: ``omega[i, m]`` the
    discrete frequency of ``modes[m]`` (``(kind, index)``) on grid ``i``; ``error`` relative to
    Timoshenko at length ``L``; ``error_shifted`` relative to Timoshenko at ``L - Δs/2`` (the
    length the discrete free end behaves like, see the module notes); ``order`` the log-log
    slopes of ``|error|``."""
    from .timoshenko import cantilever_frequencies

    As = tuple(int(a) for a in As)
    n_ref = max(i for _, i in modes) + 1
    counts = {k: max(i for kk, i in modes if kk == k) + 1 for k, _ in modes}
    ref = cantilever_frequencies(beam, L, n_ref)
    ref_eb = cantilever_frequencies(beam, L, n_ref, theory="euler-bernoulli")
    out = {k: [] for k in ("ds", "dt", "stability", "omega", "error", "error_euler_bernoulli",
                           "error_shifted")}
    for A in As:
        ds = L / A
        step = dt(ds) if callable(dt) else dt
        m = _modes_containing(beam, L, A, step, counts)
        shifted = cantilever_frequencies(beam, L - ds / 2, n_ref)
        om = np.array([m.of(k)[i] for k, i in modes])
        out["ds"].append(ds)
        out["dt"].append(m.grid.dt)
        out["stability"].append(m.stability)
        out["omega"].append(om)
        out["error"].append(om / np.array([ref[k][i] for k, i in modes]) - 1)
        out["error_euler_bernoulli"].append(om / np.array([ref_eb[k][i] for k, i in modes]) - 1)
        out["error_shifted"].append(om / np.array([shifted[k][i] for k, i in modes]) - 1)
    out = {k: np.array(v) for k, v in out.items()}
    out.update(A=np.array(As), modes=tuple(modes),
               timoshenko=np.array([ref[k][i] for k, i in modes]),
               order=np.array([measured_order(As, out["error"][:, c]) for c in range(len(modes))]),
               order_shifted=np.array([measured_order(As, out["error_shifted"][:, c])
                                       for c in range(len(modes))]))
    return out


def _print_study(beam: Beam, L: float, study: dict) -> None:
    names = [f"{k} {i + 1}" for k, i in study["modes"]]
    print(f"# {beam.material.name} E={beam.material.E:g} Pa nu={beam.material.nu:g} "
          f"rho={beam.material.rho:g} kg/m3, {beam.section.name}, L={L:g} m, clamped-free")
    print("Timoshenko [rad/s]: " + ", ".join(f"{n} = {w:.6f}" for n, w in
                                              zip(names, study["timoshenko"], strict=True)))
    print("| A | ds [m] | dt [s] | dt sqrt(kmax)/2 | "
          + " | ".join(f"{n}: omega [rad/s], err" for n in names) + " |")
    print("|---" * (4 + len(names)) + "|")
    for i, A in enumerate(study["A"]):
        cells = " | ".join(f"{w:.6f}, {e:+.4e}" for w, e in
                           zip(study["omega"][i], study["error"][i], strict=True))
        print(f"| {A} | {study['ds'][i]:.5g} | {study['dt'][i]:.4g} | "
              f"{study['stability'][i]:.3f} | {cells} |")
    print("measured order (log-log fit): "
          + ", ".join(f"{n} {p:.4f}" for n, p in zip(names, study["order"], strict=True)))
    for i in range(1, len(study["A"])):
        r = np.log2(np.abs(study["error"][i - 1] / study["error"][i]))
        print(f"  order {study['A'][i - 1]}->{study['A'][i]}: " + ", ".join(f"{x:.4f}" for x in r))
    print("A * error: " + "; ".join(", ".join(f"{A * e:.4f}" for e in study["error"][i])
                                    for i, A in enumerate(study["A"])))
    print("error vs Euler-Bernoulli at L:")
    for i, A in enumerate(study["A"]):
        print(f"  A={A}: " + ", ".join(f"{e:+.4e}" for e in study["error_euler_bernoulli"][i]))
    print("error vs Timoshenko at L - ds/2:")
    for i, A in enumerate(study["A"]):
        print(f"  A={A}: " + ", ".join(f"{e:+.4e}" for e in study["error_shifted"][i]))
    print("measured order vs L - ds/2: "
          + ", ".join(f"{n} {p:.4f}" for n, p in zip(names, study["order_shifted"], strict=True)))


def main() -> None:  # pragma: no cover - the study behind docs/beam_vibration.md
    import time

    from .section import CrossSection, Material

    for material, side, L in ((Material.steel(), 0.01, 0.8), (Material.steel(), 0.01, 0.1)):
        beam = Beam(material, CrossSection.square(side, nu=material.nu))
        start = time.perf_counter()
        study = convergence_study(beam, L)
        _print_study(beam, L, study)
        print(f"({time.perf_counter() - start:.1f} s)\n")


if __name__ == "__main__":  # pragma: no cover
    main()
