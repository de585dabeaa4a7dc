r"""Rectangle cells on a Lie group: the trapezoidal and midpoint discretizations of Sec. 4.

A field theory on ``G`` is given by its *continuous* trivialized Lagrangian density
``l(g, ξ, η)`` (per unit time and length; ``ξ = g^{-1} g_t``, ``η = g^{-1} g_s``), e.g. the beam
(5.1) ``½<Jξ, ξ> - ½<C(η - E6), η - E6> - Π(g)``. On the rectangle

    □_a^j = ((j,a), (j+1,a), (j,a+1), (j+1,a+1)),    g_pq = g_{a+q}^{j+p},

the velocities live on the two time edges and the strains on the two space edges, through
the retraction as in (4.2):

    ξ_q = τ^{-1}(g_0q^{-1} g_1q) / Δt     (q = 0, 1: the edges at s_a, s_{a+1}),
    η_p = τ^{-1}(g_p0^{-1} g_p1) / Δs     (p = 0, 1: the edges at t_j, t_{j+1}).

Two quadratures give the trivialized discrete density ``l̄_d(g_00, g_10, g_01, g_11; ξ, η)``:

* ``"trapezoidal"``: the average over the four corner triangles, the corner ``(p, q)`` using
  the two edges of the rectangle that meet there::

      l̄_d = Δt Δs/4 Σ_{p,q} l(g_pq, ξ_q, η_p);

* ``"midpoint"`` (the box scheme): the density at the cell centre, with the averaged rates
  ``ξ̄ = (ξ_0 + ξ_1)/2``, ``η̄ = (η_0 + η_1)/2``. Group elements cannot be averaged, so the
  dependence on ``g`` is averaged over the corners instead::

      l̄_d = Δt Δs/4 Σ_{p,q} l(g_pq, ξ̄, η̄).

  For ``l = K(ξ) - Φ(η) - Π(g)`` (the beam) this is ``Δt Δs [K(ξ̄) - Φ(η̄) - ¼ Σ Π(g_pq)]``;
  for a ``G``-invariant ``l`` it is exactly ``Δt Δs l(ξ̄, η̄)``;

* ``"time-midpoint"``: the trapezoidal rule in space and the midpoint rule in time, each time
  edge with its own velocity and the strain averaged over the two levels::

      l̄_d = Δt Δs/4 Σ_{p,q} l(g_pq, ξ_q, η̄).

  For the beam, ``Δt Δs [½(K(ξ_0) + K(ξ_1)) - Φ(η̄) - ¼ Σ Π(g_pq)]``: lumped masses and the
  implicit midpoint rule in the stiffness, on every linear mode Newmark's average
  acceleration (unconditionally stable), without the box scheme's checkerboard mode, which
  ``ξ̄`` and ``η̄`` together do not see (docs/rectangle_lie.md, "Stiff beams");

* ``"space-midpoint"``: its transpose, ``Δt Δs/4 Σ_{p,q} l(g_pq, ξ̄, η_p)``, the density of
  the space evolution of a time-midpoint field (:meth:`LieRectangleLagrangian.transposed`).

The first two reduce to the vector-space rules of :mod:`msvi.quadrature` for ``G = R^n``
(``τ = id``); all four are second-order quadratures of ``∫ l dt ds``, symmetric under
``t -> -t``, ``s -> -s``.

**Trivialized partials** (the analogue of (4.3)). With the momenta of each edge

    μ_q = (dτ^{-1}_{Δt ξ_q})^T D_{ξ_q} l̄_d,       λ_p = (dτ^{-1}_{Δs η_p})^T D_{η_p} l̄_d,

and ``d_pq = g_pq^{-1} D_{g_pq} l̄_d`` (the explicit dependence on the corner elements), the
left-trivialized partial derivatives ``T^{pq} = g_pq^{-1} D_{g_pq} L_d`` of the untrivialized
density are (from ``δξ_q = dτ^{-1}_{Δtξ_q}(Ad_{τ(Δtξ_q)} ζ_1q - ζ_0q)/Δt`` for
``g -> g τ(ζ)``)::

    T^{00} = d_00 - μ_0/Δt - λ_0/Δs
    T^{10} = d_10 + Ad*_{τ(Δt ξ_0)} μ_0/Δt - λ_1/Δs
    T^{01} = d_01 - μ_1/Δt + Ad*_{τ(Δs η_0)} λ_0/Δs
    T^{11} = d_11 + Ad*_{τ(Δt ξ_1)} μ_1/Δt + Ad*_{τ(Δs η_1)} λ_1/Δs

(vertex order ``(00, 10, 01, 11)``, that of :data:`msvi.grid.RECTANGLE`). The coefficient of
``ζ_a^j`` in the variation of the action (4.6) is then

    R_a^j = T^{00}(□_a^j) + T^{10}(□_a^{j-1}) + T^{01}(□_{a-1}^j) + T^{11}(□_{a-1}^{j-1}),

the Lie group DCEL of the rectangle at interior nodes, with the absent cells dropped on the
sides (zero traction at ``a = 0, A``, zero momentum at ``j = 0, N``, as (4.8)-(4.10)).
:func:`generic_stationarity` computes the same rows for any cell by automatic differentiation
of the action along ``g_a^j -> g_a^j τ(ζ_a^j)``; the tests check both routes against each
other, and against (4.6)-(4.10) on triangles.

**Momentum maps** of the left translations ``g -> h g`` (as (4.16)): ``J^k(□) =
Ad*_{g_k^{-1}} T^k``. Because ``g_1q = g_0q τ(Δt ξ_q)``, the time momentum map of a strip is
``J_L^+ = Σ_k∈{10,11} J^k = Σ_a Ad*_{(g_a^j)^{-1}} (μ_0(□_a^j) + μ_1(□_{a-1}^j))/Δt`` plus the
``d_pq`` terms (which vanish for an invariant density): the spatial momentum of the nodes
with the mass of both neighbouring cells.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..equations import assemble
from ..grid import RECTANGLE, Cell, Grid
from ..lagrangian import cached_transpose, replaced, with_params
from ..pytree import register
from .equations import check_group_field, strains, velocities
from .lagrangian import OnGroup
from .retractions import Retraction

__all__ = ["QUADRATURES", "LieRectangleLagrangian", "rectangle_cell_terms",
           "rectangle_stationarity", "rectangle_stationarity_scale", "rectangle_momentum_maps",
           "rectangle_velocities", "generic_stationarity", "untrivialized_triangle"]

QUADRATURES = ("trapezoidal", "midpoint", "time-midpoint", "space-midpoint")
_TRANSPOSED = {"trapezoidal": "trapezoidal", "midpoint": "midpoint",
               "time-midpoint": "space-midpoint", "space-midpoint": "time-midpoint"}


@dataclasses.dataclass(frozen=True, eq=False)
class LieRectangleLagrangian(OnGroup):
    """The rectangle-cell density of a continuous trivialized Lagrangian on ``G``.

    Args:
        lagrangian: ``l(g, ξ, η)``, a scalar per unit time and length (no cell measure; the
            quadrature multiplies by ``Δt Δs``).
        retraction: ``τ`` of (4.2), e.g. ``Cayley(se3)``.
        quadrature: ``"trapezoidal"``, ``"midpoint"``, ``"time-midpoint"`` or
            ``"space-midpoint"`` (module docstring).
        invariant: whether ``l`` does not depend on ``g`` (then ``d_pq = 0``).
        name: a label.
        params: the model's parameters (any pytree of arrays) or ``None``; with parameters
            ``l`` takes them last, ``lagrangian(g, xi, eta, params)``.
        closed_form_step: optionally, what the time march of this density uses with
            ``closed_form=True`` (:func:`~msvi.lie.rectangle_marching.rectangle_time_stepping`)
            in place of automatic differentiation. On trapezoidal cells, the time step with
            its local solve written out (e.g.
            :class:`msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep`): a value
            with the public contract of a closed-form rectangle step
            (:class:`~msvi.lie.rectangle_step.ClosedFormRectangleStepper`). On the cells of a
            banded level (midpoint, time-midpoint), the cells written out for the generic
            banded solve (e.g.
            :class:`msvi.models.beam.midpoint_cells.CayleyTimeMidpointBeamCells`, whose
            docstring states that contract). Either must give the rows of the generic one.

    ``split`` (detected): whether ``∂²l/∂ξ∂η = 0``.

    Instances compare by identity (static ``jit`` arguments). A density is also a pytree whose
    leaves are ``params`` (:mod:`msvi.pytree`), taken as data by the marches.
    """

    lagrangian: Callable
    retraction: Retraction
    quadrature: str = "trapezoidal"
    invariant: bool = False
    name: str = "lie rectangle density"
    closed_form_step: Callable | None = None
    params: object = None

    cell = RECTANGLE

    def __post_init__(self) -> None:
        if not callable(self.lagrangian):
            raise TypeError(f"lagrangian must be callable, got {self.lagrangian!r}")
        if not isinstance(self.retraction, Retraction):
            raise TypeError(f"retraction must be a msvi.lie.Retraction, got {self.retraction!r}")
        if self.quadrature not in QUADRATURES:
            raise ValueError(f"unknown rectangle quadrature {self.quadrature!r}; use one of "
                             f"{QUADRATURES}")
        closed = self.closed_form_step
        if closed is not None and self.quadrature == "trapezoidal" and not callable(closed):
            raise ValueError(f"the closed_form_step of trapezoidal cells is a step of the "
                             f"march (a callable); got {closed!r}")
        if closed is not None and self.quadrature != "trapezoidal" \
                and not callable(getattr(closed, "cells", None)):
            raise ValueError(f"the closed_form_step of {self.quadrature!r} cells is the cells of "
                             f"the banded level solve (a value with a `cells` method, e.g. "
                             f"msvi.models.beam.midpoint_cells.CayleyTimeMidpointBeamCells); "
                             f"got {closed!r}")
        n, d = self.matrix_size, self.dim
        args = (jax.ShapeDtypeStruct((n, n), jnp.float64), jax.ShapeDtypeStruct((d,), jnp.float64),
                jax.ShapeDtypeStruct((d,), jnp.float64))
        try:
            out = jax.eval_shape(self.continuous, *args)
        except Exception as exc:
            raise ValueError(f"lagrangian {self.name!r} failed to evaluate on (g, xi, eta) of "
                             f"shapes ({n}, {n}), ({d},), ({d},): {type(exc).__name__}: "
                             f"{exc}") from exc
        if getattr(out, "shape", None) != ():
            raise ValueError(f"lagrangian {self.name!r} must return a scalar, got shape "
                             f"{getattr(out, 'shape', type(out).__name__)}")
        with jax.ensure_compile_time_eval():   # concrete checks, even inside a jit trace
            object.__setattr__(self, "split", self._detect_split())

    def _detect_split(self) -> bool:
        """Whether ``∂²l/∂ξ∂η = 0`` (exact autodiff zero at two random points). Then the
        trapezoidal rows of a level are local: ``R_a^j`` depends on ``ξ_a^j`` only (``μ_q``
        on ``ξ_q``, ``λ_0`` on the known level), and the march solves them node by node."""
        rng = np.random.default_rng(4)
        n, d = self.matrix_size, self.dim
        mixed = jax.jacfwd(jax.grad(lambda x, e: self.continuous(jnp.eye(n), x, e), argnums=0),
                           argnums=1)
        for _ in range(2):
            block = np.asarray(mixed(jnp.asarray(0.1 * rng.standard_normal(d)),
                                     jnp.asarray(0.1 * rng.standard_normal(d))))
            if not np.all(block == 0.0):
                return False
        return True

    # -- the density --------------------------------------------------------------------------

    def continuous(self, g, xi, eta):
        """``l(g, ξ, η)`` with the density's ``params``."""
        if self.params is None:
            return self.lagrangian(g, xi, eta)
        return self.lagrangian(g, xi, eta, self.params)

    def with_params(self, params) -> LieRectangleLagrangian:
        """The same density with other parameters (not checked again; may be traced)."""
        return with_params(self, params)

    def density(self, gs, xis, etas, dt, ds):
        """``l̄_d`` at one cell: ``gs = (g00, g10, g01, g11)``, ``xis = (ξ_0, ξ_1)``,
        ``etas = (η_0, η_1)`` (sequences or leading axes)."""
        l = self.continuous
        g00, g10, g01, g11 = gs[0], gs[1], gs[2], gs[3]
        if self.quadrature == "trapezoidal":
            total = (l(g00, xis[0], etas[0]) + l(g10, xis[0], etas[1])
                     + l(g01, xis[1], etas[0]) + l(g11, xis[1], etas[1]))
        elif self.quadrature == "time-midpoint":
            em = 0.5 * (etas[0] + etas[1])
            total = (l(g00, xis[0], em) + l(g10, xis[0], em)
                     + l(g01, xis[1], em) + l(g11, xis[1], em))
        elif self.quadrature == "space-midpoint":
            xm = 0.5 * (xis[0] + xis[1])
            total = (l(g00, xm, etas[0]) + l(g10, xm, etas[1])
                     + l(g01, xm, etas[0]) + l(g11, xm, etas[1]))
        else:
            xm, em = 0.5 * (xis[0] + xis[1]), 0.5 * (etas[0] + etas[1])
            total = l(g00, xm, em) + l(g10, xm, em) + l(g01, xm, em) + l(g11, xm, em)
        return 0.25 * dt * ds * total

    def rates(self, gs, dt, ds):
        """``(ξ_0, ξ_1), (η_0, η_1)`` of (4.2) from the four corners."""
        group, tau = self.group, self.retraction
        g00, g10, g01, g11 = gs

        def rel(a, b):
            return group.compose(group.inverse(a), b)

        xis = (tau.tau_inv(rel(g00, g10)) / dt, tau.tau_inv(rel(g01, g11)) / dt)
        etas = (tau.tau_inv(rel(g00, g01)) / ds, tau.tau_inv(rel(g10, g11)) / ds)
        return xis, etas

    def untrivialized(self) -> Callable:
        """``L_d(g00, g10, g01, g11, dt, ds)`` with the rates computed from the corners."""
        def L(g00, g10, g01, g11, dt, ds):
            gs = (g00, g10, g01, g11)
            xis, etas = self.rates(gs, dt, ds)
            return self.density(gs, xis, etas, dt, ds)

        return L

    # -- partials -----------------------------------------------------------------------------

    def partials(self, gs, xis, etas, dt, ds):
        """``(d: (4, dim), D_ξ: (2, dim), D_η: (2, dim))`` at one cell."""
        gs = jnp.stack(list(gs))
        xis, etas = jnp.stack(list(xis)), jnp.stack(list(etas))
        d_xi, d_eta = jax.grad(lambda x, e: self.density(gs, x, e, dt, ds),
                               argnums=(0, 1))(xis, etas)
        if self.invariant:
            d_g = jnp.zeros((4, self.dim))
        else:
            group = self.group

            def perturbed(z):
                return self.density(group.compose(gs, jnp.eye(gs.shape[-1]) + group.hat(z)),
                                    xis, etas, dt, ds)

            d_g = jax.grad(perturbed)(jnp.zeros((4, self.dim)))
        return d_g, d_xi, d_eta

    def cell_terms(self, gs, xis, etas, dt, ds):
        """``(T: (4, dim), |T|: (4, dim), μ: (2, dim), λ: (2, dim))`` at one cell: the
        trivialized partials of the module notes and the sums of the magnitudes of their
        terms (the scale of their round-off)."""
        tau, group = self.retraction, self.group
        d_g, d_xi, d_eta = self.partials(gs, xis, etas, dt, ds)
        xis, etas = jnp.stack(list(xis)), jnp.stack(list(etas))
        mu = jnp.einsum("qij,qi->qj", tau.dtau_inv(dt * xis), d_xi)      # (dτ^{-1})^T D
        lam = jnp.einsum("pij,pi->pj", tau.dtau_inv(ds * etas), d_eta)
        amu = group.coAd(tau.tau(dt * xis), mu)                          # Ad*_{τ(Δtξ_q)} μ_q
        alam = group.coAd(tau.tau(ds * etas), lam)
        m0, m1 = mu[0] / dt, mu[1] / dt
        am0, am1 = amu[0] / dt, amu[1] / dt
        l0, l1 = lam[0] / ds, lam[1] / ds
        al0, al1 = alam[0] / ds, alam[1] / ds
        T = jnp.stack([d_g[0] - m0 - l0, d_g[1] + am0 - l1, d_g[2] - m1 + al0,
                       d_g[3] + am1 + al1])
        a = jnp.abs
        S = jnp.stack([a(d_g[0]) + a(m0) + a(l0), a(d_g[1]) + a(am0) + a(l1),
                       a(d_g[2]) + a(m1) + a(al0), a(d_g[3]) + a(am1) + a(al1)])
        return T, S, mu, lam

    # -- transposition ------------------------------------------------------------------------

    def transposed(self) -> LieRectangleLagrangian:
        """(Cached.) The density of the space evolution: ``l'(g, ξ', η') = l(g, η', ξ')``.
        With ``(j', a') = (a, j)`` the corner ``(p, q)`` becomes ``(q, p)``, the time edges
        the space edges; the trapezoidal and midpoint rules are symmetric under this
        exchange, time-midpoint and space-midpoint are each other's transpose, so that
        ``L'_d(g'; Δt', Δs') = L_d(g; Δs', Δt')``."""
        return cached_transpose(self)

    def _make_transposed(self) -> LieRectangleLagrangian:
        return replaced(self, lagrangian=SwappedArguments(self.lagrangian),
                        quadrature=_TRANSPOSED[self.quadrature],
                        name=f"{self.name} (transposed)", closed_form_step=None)


register(LieRectangleLagrangian, data=("params",),
         static=("lagrangian", "retraction", "quadrature", "invariant", "closed_form_step",
                 "split"),
         labels=("name",))


@dataclasses.dataclass(frozen=True)
class SwappedArguments:
    """``l'(g, ξ', η', ...) = l(g, η', ξ', ...)``: the continuous Lagrangian of the space
    evolution (a value: transpositions of one function share compiled programs)."""

    lagrangian: Callable

    def __call__(self, g, xi, eta, *rest):
        return self.lagrangian(g, eta, xi, *rest)


# -- fields on a grid -------------------------------------------------------------------------

def rectangle_velocities(lag: LieRectangleLagrangian, grid: Grid, g) -> jax.Array:
    """``ξ_a^j = τ^{-1}((g_a^j)^{-1} g_a^{j+1})/Δt`` on every time edge, ``(N, A+1, dim)``."""
    return velocities(lag, grid, g)


@functools.partial(jax.jit, static_argnums=(0, 1))
def _cell_terms(lag, grid: Grid, g, xi, eta):

    def one(g00, g10, g01, g11, x0, x1, e0, e1):
        return lag.cell_terms((g00, g10, g01, g11), (x0, x1), (e0, e1), grid.dt, grid.ds)

    f = jax.vmap(jax.vmap(one))
    return f(g[:-1, :-1], g[1:, :-1], g[:-1, 1:], g[1:, 1:], xi[:, :-1], xi[:, 1:],
             eta[:-1], eta[1:])


def rectangle_cell_terms(lag: LieRectangleLagrangian, grid: Grid, g, xi=None, eta=None):
    """``(T, |T|, μ, λ)`` at every cell: ``T, |T|: (4, N, A, dim)`` (vertex order of
    :data:`~msvi.grid.RECTANGLE`), ``μ, λ: (N, A, 2, dim)``.

    ``xi``: the velocities ``(N, A+1, dim)`` a time march solved for (``info["xi"]``),
    ``eta``: the strains ``(N+1, A, dim)`` a space march solved for (``info["eta"]``), used
    instead of recomputing them from ``g`` (which loses ``ε/(Δt|ξ|)`` to rounding)."""
    g = check_group_field(lag, grid, g)
    xi = rectangle_velocities(lag, grid, g) if xi is None else jnp.asarray(xi, jnp.float64)
    eta = strains(lag, grid, g) if eta is None else jnp.asarray(eta, jnp.float64)
    if xi.shape != (grid.N, grid.A + 1, lag.dim):
        raise ValueError(f"xi must have shape (N, A+1, dim) = {(grid.N, grid.A + 1, lag.dim)}, "
                         f"got {xi.shape}")
    if eta.shape != (grid.N + 1, grid.A, lag.dim):
        raise ValueError(f"eta must have shape (N+1, A, dim) = "
                         f"{(grid.N + 1, grid.A, lag.dim)}, got {eta.shape}")
    T, S, mu, lam = _cell_terms(lag, grid, g, xi, eta)
    return jnp.moveaxis(T, 2, 0), jnp.moveaxis(S, 2, 0), mu, lam


def rectangle_stationarity(lag: LieRectangleLagrangian, grid: Grid, g, xi=None, eta=None) -> jax.Array:
    """The coefficients ``R_a^j`` of ``ζ_a^j`` in the variation of the action, the rectangle
    version of (4.6): ``(N+1, A+1, dim)``."""
    T, _, _, _ = rectangle_cell_terms(lag, grid, g, xi, eta)
    return assemble(list(T), RECTANGLE, grid)


def rectangle_stationarity_scale(lag: LieRectangleLagrangian, grid: Grid, g, xi=None, eta=None):
    """The same sums over the magnitudes of the terms."""
    _, S, _, _ = rectangle_cell_terms(lag, grid, g, xi, eta)
    return assemble(list(S), RECTANGLE, grid)


def rectangle_momentum_maps(lag: LieRectangleLagrangian, grid: Grid, g, basis=None, xi=None,
                            eta=None):
    """``<J^k(□_a^j), b_i> = <Ad*_{g_k^{-1}} T^k, b_i>`` for the left translations of ``G`` (or
    of the subgroup spanned by the rows of ``basis``): ``(4, N, A, r)``. Sum them with
    :func:`msvi.structure.evolution.time_momenta` (``cell=RECTANGLE``) for ``J_L`` and
    :func:`~msvi.structure.evolution.space_momenta` for ``J_N``."""
    g = check_group_field(lag, grid, g)
    group = lag.group
    basis = jnp.eye(lag.dim) if basis is None else jnp.asarray(basis, dtype=jnp.float64)
    T, _, _, _ = rectangle_cell_terms(lag, grid, g, xi, eta)
    N, A = grid.N, grid.A
    out = []
    for t, (dj, da) in zip(T, RECTANGLE.offsets, strict=True):
        gk = g[dj:dj + N, da:da + A]
        out.append(group.coAd(group.inverse(gk), t) @ basis.T)
    return jnp.stack(out)


# -- the generic DCEL by automatic differentiation --------------------------------------------

def untrivialized_triangle(lagrangian) -> Callable:
    """``L_d(g00, g10, g01, dt, ds)`` of a triangle :class:`~msvi.lie.LieLagrangian`."""
    L = lagrangian.untrivialized()
    return lambda g0, g1, g2, dt, ds: L(g0, g1, g2, dt, ds)


@functools.partial(jax.jit, static_argnums=(0, 1, 2, 3))
def generic_stationarity(density: Callable, cell: Cell, retraction: Retraction, grid: Grid, g):
    """``R_a^j = ∂/∂ζ_a^j S_d(g τ(ζ))|_{ζ=0}``, ``S_d = Σ_cells L_d(g at the cell's vertices)``:
    the coefficient of the right-trivialized variation ``ζ = g^{-1} δg`` at every node, for
    any cell and any untrivialized density ``density(*vertex_elements, dt, ds)``, by reverse-
    mode autodiff of the whole action. Shape ``(N+1, A+1, dim)``. For the triangle it is
    (4.6)-(4.10); for the rectangle, :func:`rectangle_stationarity`."""
    g = jnp.asarray(g, dtype=jnp.float64)
    group = retraction.group
    N, A = grid.N, grid.A
    cells = jax.vmap(jax.vmap(lambda *gs: density(*gs, grid.dt, grid.ds)))

    def action(z):
        h = group.compose(g, retraction.tau(z))
        return jnp.sum(cells(*(h[dj:dj + N, da:da + A] for dj, da in cell.offsets)))

    return jax.grad(action)(jnp.zeros((*grid.shape, retraction.dim)))


def is_rectangle(lagrangian) -> bool:
    return isinstance(lagrangian, LieRectangleLagrangian)

