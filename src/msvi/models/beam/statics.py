r"""Static equilibrium of a cantilever: the discrete beam (5.1) at rest under gravity and
loads, by a Newton (chord) iteration in the strains with load continuation.

At rest the kinetic energy vanishes and every cell of a level sees the same strains, so the
static problem of the discrete beam differs between the cells only in the weights of its
potential: the configuration ``g_0, ..., g_A`` of one level is a stationary point of the
discrete potential energy (the negative of the density (5.1) at ``ξ = 0``, summed over the
level)

    V = Σ_{a<A} Δs Φ(η_a) + Σ_a w_a Δs Π(g_a) - <F, r_A>,
    η_a = τ^{-1}(g_a^{-1} g_{a+1})/Δs,   Φ(η) = ½ <C(η - E6), η - E6>,

with the weights ``w_a`` of the cell's quadrature for the gravity potential (those of
:func:`msvi.lie.forcing.space_weights`: ``1, ..., 1, 0`` on triangles, whose density puts the
gravity of a segment at its first node, ``½, 1, ..., 1, ½`` on rectangles; the equilibrium is
then exactly the state at rest of the cell's time march) and ``F`` a dead force at the free
end (spatial frame), and of the virtual work of the follower loads at the free end (a force
``f`` and a moment ``m`` in its body frame) and of the nodal forces ``f_a(g)`` of any other
loads (:mod:`msvi.models.beam.loads`, with the same weights for loads per length): the
discrete Lagrange-d'Alembert principle of the loads,

    δV = <(m, f), ζ_A> + Σ_a <f_a(g), ζ_a>   for every variation ``δg_a = g_a ζ̂_a``.

**Unknowns: the strains.** With the clamped end ``g_0`` given, the configuration is
``g_{a+1} = g_a τ(Δs (E6 + e_a))`` for the deviations ``e_a = η_a - E6`` (``a = 0..A-1``),
a diffeomorphism near the straight beam, so that ``V`` is stationary in ``g`` exactly when it
is in ``e``. Working in ``e`` keeps every digit of the axial and shear strains (the
``g``-coordinates would round them to ``ε |r|/Δs``, for a steel beam a force of ``EA ε |r|/Δs``
against loads of newtons: the rate origin of ``msvi.lie.LieLagrangian``, in statics). The
rows ``R(e) = ∂V/∂e - Q(e)`` (``Q`` the generalized follower loads, ``(∂ζ_A/∂e)^T (m, f)``)
and their Jacobian (dense, ``6A x 6A``, forward mode) are compiled once per ``A``; the
material, the grid step and the loads are data.

**Load continuation.** The loads are applied as ``λ (F, f, m)`` for ``λ = 1/K, 2/K, ..., 1``,
each load step solved from the equilibrium of the last by the chord (simplified Newton)
iteration ``e ← e - J^{-1} R(e)``. The Jacobian ``J`` is factored (LU) at the first iterate
of the continuation, and again at any iterate whose relative residual is above
:data:`REFRESH` times that of the iterate before it (the step from it is then Newton's); a
load step starts with the factors of the last (after a bisection, with those of its first
iterate). The Jacobian costs ``6A`` forward-mode products of the
rows, a row evaluation and a solve with the factors one each (at ``A = 160``: 0.49 s against
6 ms), so that a few chord steps cost less than one Newton step. A step that does not
converge in ``max_iter`` iterations (evaluations of the rows) is bisected (up to
``max_bisections`` times, each reported in :attr:`StaticSolution.load_factors`); one that
still fails raises :class:`~msvi.errors.NewtonError` naming the node of the worst row and
its residual, with the equilibria reached so far kept in ``.phi``. Convergence:
``max |R| <= rtol S`` with ``S`` the largest magnitude of the internal and the external
terms of the rows.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from ...errors import NewtonError
from ...grid import Grid
from ...lie import se3
from ...lie.forcing import space_weights
from .density import E6, Beam
from .loads import BeamLoads
from .params import BeamParams

__all__ = ["StaticSolution", "cantilever_equilibrium", "straight_clamp"]


@dataclasses.dataclass(frozen=True)
class StaticSolution:
    """A static equilibrium: ``strain`` ``(A, 6)`` the deviations ``e_a = η_a - E6``;
    ``load_factors`` the load steps ``λ`` solved (the last is 1), with their ``iterations``
    (evaluations of the rows), final relative ``residual`` and equilibrium configurations
    ``path`` ``(K, A+1, 4, 4)``; :attr:`g` the last of them."""

    strain: np.ndarray
    load_factors: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    path: np.ndarray

    @property
    def g(self) -> np.ndarray:
        """The configuration ``(A+1, 4, 4)`` under the full loads."""
        return self.path[-1]

    @property
    def tip(self) -> np.ndarray:
        """The position of the free end ``r_A`` [m]."""
        return self.g[-1, :3, 3]


def straight_clamp(axis=(0.0, 0.0, 1.0)) -> np.ndarray:
    """The clamped element ``g_0``: the origin, with the beam's axis ``d_3`` along ``axis``
    (the identity for the default ``z``)."""
    d3 = np.asarray(axis, float)
    d3 = d3 / np.linalg.norm(d3)
    if np.allclose(d3, (0.0, 0.0, 1.0)):
        return np.eye(4)
    d1 = np.cross((0.0, 0.0, 1.0), d3)
    d1 /= np.linalg.norm(d1)
    g = np.eye(4)
    g[:3, :3] = np.stack([d1, np.cross(d3, d1), d3], axis=1)
    return g


def _configuration(tau, g0, e, ds):
    """``g_{a+1} = g_a τ(Δs (E6 + e_a))``: ``(A+1, 4, 4)``."""
    def link(g, ea):
        nxt = se3.compose(g, tau(ds * (jnp.asarray(E6) + ea)))
        return nxt, nxt

    _, rest = jax.lax.scan(link, g0, e)
    return jnp.concatenate([g0[None], rest])


@functools.partial(jax.jit, static_argnums=0)
def _level(retraction, g0, e, ds):
    """:func:`_configuration` compiled once per retraction and ``A`` (the equilibria kept)."""
    return _configuration(retraction.tau, g0, e, ds)


def _rows(tau, params: BeamParams, g0, e, ds, loads, forcing, factor, grid, weights):
    """``(R, S)``: the rows ``∂V/∂e - Q`` ``(A, 6)`` and the scale of their terms."""
    dead, follower = loads[:3], loads[3:]          # F (spatial); (m, f) (body frame)

    def internal(e):
        return ds * jnp.sum(0.5 * params.stiffness * e ** 2)

    def external(e):
        g = _configuration(tau, g0, e, ds)
        gravity = -params.line_density * g[:, :3, 3] @ params.gravity
        return ds * jnp.sum(weights * gravity) - dead @ g[-1, :3, 3]

    def twists(e, d):
        """``ζ_a = (g_a^{-1} δg_a)^∨`` of every node for the variation ``d`` of the strains."""
        g, dg = jax.jvp(lambda x: _configuration(tau, g0, x, ds), (e,), (d,))
        return jax.vmap(lambda a, b: se3.vee(se3.compose(se3.inverse(a), b)))(g, dg)

    inner = jax.grad(internal)(e)
    outer = jax.grad(external)(e)
    # Q = Σ_a (∂ζ_a/∂e)^T f_a: the transpose of the nodes' tangent map, by reverse mode, for
    # the follower loads at the tip (m, f) and the nodal forces f_a(g) of ``forcing``
    f = jnp.zeros((e.shape[0] + 1, 6)).at[-1].set(follower)
    if forcing is not None:
        g = _configuration(tau, g0, e, ds)
        f = f + factor * forcing.nodal(None, grid, g, g, 0.0, weights)
    _, pullback = jax.vjp(lambda d: twists(e, d), jnp.zeros_like(e))
    (q,) = pullback(f)
    rows = inner + outer - q
    scale = jnp.max(jnp.abs(inner)) + jnp.max(jnp.abs(outer)) + jnp.max(jnp.abs(q))
    return rows, scale


#: the chord iteration of a load step factors the Jacobian again at an iterate whose relative
#: residual is above this fraction of the last one's (as :func:`msvi.solvers.banded.chord_banded`)
REFRESH = 0.25


@functools.partial(jax.jit, static_argnums=0)
def _factored_jacobian(retraction, params, g0, e, ds, loads, forcing, factor, grid, weights):
    """The LU factors of the rows' Jacobian ``∂R/∂e`` at ``e`` (dense, ``6A x 6A``, from
    ``6A`` forward-mode products)."""
    tau = retraction.tau
    _, jac = jax.linearize(
        lambda x: _rows(tau, params, g0, x, ds, loads, forcing, factor, grid, weights)[0], e)
    n = e.size
    dense = jax.vmap(lambda v: jac(v.reshape(e.shape)).ravel())(jnp.eye(n)).T
    return jax.scipy.linalg.lu_factor(dense)


@functools.partial(jax.jit, static_argnums=0)
def _chord_step(retraction, params, g0, e, ds, loads, forcing, factor, grid, weights, lu):
    """One correction with the factored Jacobian ``lu`` (of this or an earlier iterate):
    ``(e - J^{-1} R(e), max|R|/S at e, row of the worst node)``."""
    rows, scale = _rows(retraction.tau, params, g0, e, ds, loads, forcing, factor, grid,
                        weights)
    step = jax.scipy.linalg.lu_solve(lu, rows.ravel()).reshape(e.shape)
    worst = jnp.max(jnp.abs(rows), axis=1)
    rel = jnp.max(worst) / jnp.where(scale > 0, scale, 1.0)
    ok = jnp.all(jnp.isfinite(step))
    return jnp.where(ok, e - step, e), rel, jnp.argmax(worst)


def cantilever_equilibrium(beam: Beam, A: int, ds: float, *, tip_force=(0.0, 0.0, 0.0),
                           tip_follower_force=(0.0, 0.0, 0.0),
                           tip_follower_moment=(0.0, 0.0, 0.0), clamp=None,
                           loads: BeamLoads | None = None,
                           load_steps: int = 1, rtol: float = 1e-12, max_iter: int = 25,
                           max_bisections: int = 6) -> StaticSolution:
    """The equilibrium of a beam of ``A`` elements of length ``ds`` clamped at ``a = 0``
    (``clamp``: its element ``g_0``, default :func:`straight_clamp`) and free at ``a = A``,
    under its gravity and the loads at the free end (module docstring):

    * ``tip_force`` ``F`` [N], a dead force in the spatial frame;
    * ``tip_follower_force`` ``f`` [N] and ``tip_follower_moment`` ``m`` [N m], in the body
      frame ``(d_1, d_2, d_3)`` of the free end (turning with it);
    * ``loads``: point and distributed loads anywhere (a
      :class:`~msvi.models.beam.loads.BeamLoads` without damping or time amplitudes), by
      their virtual work ``Σ_a <f_a(g), ζ_a>``.

    ``load_steps``: the number ``K`` of equal load steps. The retraction is the beam's.
    Returns a :class:`StaticSolution`; a load step that fails after ``max_bisections``
    bisections raises :class:`~msvi.errors.NewtonError` (node ``(0, a)``, its residual, the
    configurations of the load steps reached in ``.phi``)."""
    if int(A) != A or A < 1:
        raise ValueError(f"A must be a positive integer, got {A!r}")
    if not (np.isfinite(ds) and ds > 0):
        raise ValueError(f"ds must be a positive finite number, got {ds!r}")
    if int(load_steps) != load_steps or load_steps < 1:
        raise ValueError(f"load_steps must be a positive integer, got {load_steps!r}")
    tip = np.concatenate([np.asarray(x, float).reshape(3) for x in
                          (tip_force, tip_follower_moment, tip_follower_force)])
    if not np.all(np.isfinite(tip)):
        raise ValueError(f"the loads must be finite, got tip_force={tip_force!r}, "
                         f"tip_follower_force={tip_follower_force!r}, "
                         f"tip_follower_moment={tip_follower_moment!r}")
    forcing = loads
    if forcing is not None:
        if not isinstance(forcing, BeamLoads):
            raise ValueError(f"loads must be a BeamLoads, got {forcing!r}")
        if forcing.damping is not None:
            raise ValueError("a static solve takes no damping (the equilibrium does not "
                             "depend on it)")
        timed = [f"{kind}[{k}]" for kind in ("point", "distributed")
                 for k, load in enumerate(getattr(forcing, kind)) if load.amplitude is not None]
        if timed:
            raise ValueError(f"a static solve takes constant loads (its load steps ramp "
                             f"them); {', '.join(timed)} has a time amplitude")
        for k, load in enumerate(forcing.point):
            if load.node > A:
                raise ValueError(f"point[{k}]: node must be 0..A = 0..{A}, got {load.node}")
        forcing = None if forcing.empty else forcing
    grid = Grid(N=2, A=int(A), dt=1.0, ds=float(ds))
    weights = space_weights("triangle" if beam.quadrature == "triangle" else "rectangle",
                            int(A))
    g0 = jnp.asarray(straight_clamp() if clamp is None else clamp, dtype=jnp.float64)
    e = jnp.zeros((int(A), 6))
    ds_ = jnp.asarray(float(ds))
    done, factors, iters, residuals, kept = 0.0, [], [], [], []
    increment = 1.0 / load_steps
    bisections, lu = 0, None
    while done < 1.0 - 1e-15:
        target = min(1.0, done + increment)
        step_loads, step_factor = jnp.asarray(target * tip), jnp.asarray(target)

        def at(x, step_loads=step_loads, step_factor=step_factor):
            return (beam.retraction, beam.params, g0, x, ds_, step_loads, forcing, step_factor,
                    grid, weights)

        trial, rel, node, last = e, np.inf, 0, np.inf
        if lu is None:
            lu = _factored_jacobian(*at(trial))
        for it in range(1, max_iter + 1):
            nxt, rel, node = _chord_step(*at(trial), lu)
            rel = float(rel)
            if rel <= rtol:
                break
            if not rel <= REFRESH * last:
                # the step into this iterate contracted too little: Newton's step from it
                lu = _factored_jacobian(*at(trial))
                nxt, _, _ = _chord_step(*at(trial), lu)
            last = rel
            trial = nxt
        if rel <= rtol:
            e, done = trial, target
            factors.append(target), iters.append(it), residuals.append(rel)
            kept.append(np.asarray(_level(beam.retraction, g0, e, ds_)))
            continue
        bisections += 1
        if bisections > max_bisections:
            phi = (np.stack(kept) if kept
                   else np.asarray(_level(beam.retraction, g0, e, ds_))[None])
            raise NewtonError(
                f"static solve failed at node (j, a) = (0, {int(node) + 1}) at load factor "
                f"{target:.6g} after {max_iter} iterations and {max_bisections} bisections: "
                f"relative residual {rel:.3e} > rtol = {rtol:g}; the equilibria of the load "
                f"factors {[round(f, 6) for f in factors]} are kept in .phi",
                node=(0, int(node) + 1), residual=rel, iterations=max_iter, phi=phi)
        increment /= 2.0
        lu = None
    return StaticSolution(np.asarray(e), np.asarray(factors), np.asarray(iters),
                          np.asarray(residuals), np.stack(kept))
