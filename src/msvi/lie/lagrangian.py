"""Trivialized discrete Lagrangian densities on a Lie group ``G`` (Sec. 4).

A density on ``G`` is written in the trivialized variables (4.2) of the triangle
``Δ_a^j = ((j,a), (j+1,a), (j,a+1))``:

    ξ_a^j = τ^{-1}((g_a^j)^{-1} g_a^{j+1}) / Δt,     η_a^j = τ^{-1}((g_a^j)^{-1} g_{a+1}^j) / Δs,

    l̄_d(g, ξ, η, dt, ds)          (or, with ``explicit=True``, ``l̄_d(g, ξ, η, dt, ds, j, a)``),

with ``g: (n, n)`` a group element and ``ξ, η: (dim,)`` Lie algebra coordinates. Then
``L_d(g_a^j, g_a^{j+1}, g_{a+1}^j) = l̄_d(g_a^j, ξ_a^j, η_a^j)``. The momenta are

    μ = (dτ^{-1}_{Δt ξ})^T D_ξ l̄_d,       λ = (dτ^{-1}_{Δs η})^T D_η l̄_d,

and ``(g^{-1} D_g l̄_d)·ζ = d/dε l̄_d(g (I + ε ζ^), ξ, η)`` is the left-trivialized derivative in
``g``; all three come from automatic differentiation, the differentials of ``τ`` from the
retraction's closed forms.

**An origin of the rates.** A density may be written in the deviations of the rates from a
constant origin ``(ξ°, η°)`` (``origin``): ``l̄_d(g, ξ - ξ°, η - η°)``. The beam's is
``η° = E6``, the strain of the straight unstressed beam: a steel beam's axial strain of 1e-8
is then carried with all its digits, where ``η_3 = 1 + ε`` would hold it to half an ulp of 1
(``E A 2^-53`` of rounding in every axial force). The marches solve for the deviations
(:func:`msvi.lie.triangle_step.generic_step`), so the rate a space march solves for (the
strain) keeps its digits; :meth:`LieLagrangian.__call__`, :meth:`~LieLagrangian.partials` and
:meth:`~LieLagrangian.momenta` take the rates themselves, and the ``*_of_deviations`` methods
the deviations.

The integrators of :mod:`msvi.lie.marching` need the density to be *split*:
``∂²l̄_d/∂ξ∂η = 0`` (kinetic part in ``ξ``, strain part in ``η``, each possibly depending on
``g``), which every model here is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..lagrangian import cached_transpose, replaced, with_params
from ..pytree import register
from .retractions import Retraction

__all__ = ["LieLagrangian"]


class OnGroup:
    """The group of a density's ``retraction``, its algebra's dimension and its matrix size
    (4 for SE(3), 3 for SO(3)), for the densities on triangles and on rectangles."""

    @property
    def group(self):
        return self.retraction.group

    @property
    def dim(self) -> int:
        return self.retraction.dim

    @property
    def matrix_size(self) -> int:
        return 4 if self.dim == 6 else 3


@dataclasses.dataclass(frozen=True, eq=False)
class LieLagrangian(OnGroup):
    """A trivialized discrete density ``l̄_d(g, ξ, η)`` on the group of ``retraction``.

    Args:
        density: ``density(g, xi, eta, dt, ds)`` (or with ``j, a`` when ``explicit``)
            returning a scalar; it includes the cell measure ``dt*ds``.
        retraction: the retraction ``τ`` (e.g. ``Cayley(se3)``) that defines (4.2).
        explicit: whether the density depends on the cell indices ``(j, a)``.
        invariant: whether ``l̄_d`` does not depend on ``g`` (the G-invariant, reduced case
            of (4.19)-(4.20)); then ``D_g l̄_d = 0`` is not evaluated.
        name: a label.
        closed_form_step: optionally, the time step of the triangle march (4.7) for this
            density with its local solve written out (e.g.
            :class:`msvi.models.beam.cayley_step.CayleyBeamStep`): a value with the
            public contract of a closed-form triangle step
            (:class:`~msvi.lie.triangle_step.ClosedFormTriangleStepper`), used by
            :func:`~msvi.lie.marching.lie_time_stepping` with ``closed_form=True``. It must
            solve the same equations as the generic step, and compare equal to every step
            built the same way (it is part of the key of the compiled march).
        params: the model's parameters (any pytree of arrays) or ``None``; with parameters
            the density takes them last, ``density(g, xi, eta, dt, ds, params)``.
        origin: ``None``, or ``(ξ°, η°)`` with each ``None`` (zero) or ``dim`` floats: the
            density's ``xi``, ``eta`` arguments are then the deviations ``ξ - ξ°``,
            ``η - η°`` of the rates (module docstring).

    A density is a pytree (:mod:`msvi.pytree`) whose leaves are ``params``: the marches take
    it as data, so one compiled march serves every density of the same function (a new
    material is new ``params``, not a new program).
    """

    density: Callable
    retraction: Retraction
    explicit: bool = False
    invariant: bool = False
    name: str = "lie density"
    closed_form_step: Callable | None = None
    params: object = None
    origin: tuple | None = None

    def __post_init__(self) -> None:
        if not callable(self.density):
            raise TypeError(f"density must be callable, got {self.density!r}")
        if not isinstance(self.retraction, Retraction):
            raise TypeError(f"retraction must be a msvi.lie.Retraction, got {self.retraction!r}")
        object.__setattr__(self, "origin", _checked_origin(self.origin, self.retraction.dim))
        with jax.ensure_compile_time_eval():   # concrete checks, even inside a jit trace
            self._check()

    def __call__(self, g, xi, eta, dt, ds, j=0, a=0):
        """``l̄_d(g, ξ, η)`` at the rates ``ξ, η`` themselves."""
        return self.of_deviations(g, self.deviation(xi, 0), self.deviation(eta, 1), dt, ds, j, a)

    def of_deviations(self, g, x, e, dt, ds, j=0, a=0):
        """``l̄_d`` at the deviations ``x = ξ - ξ°``, ``e = η - η°`` of the rates (the
        density function itself)."""
        extra = () if self.params is None else (self.params,)
        if self.explicit:
            return self.density(g, x, e, dt, ds, j, a, *extra)
        return self.density(g, x, e, dt, ds, *extra)

    # -- the origin of the rates -------------------------------------------------------------

    def deviation(self, rate, k: int):
        """``ξ - ξ°`` (``k = 0``) or ``η - η°`` (``k = 1``); the rate itself without an origin
        (no operation at all: the same program as a density without one)."""
        o = None if self.origin is None else self.origin[k]
        return rate if o is None else rate - jnp.asarray(o)

    def rate(self, deviation, k: int):
        """``ξ° + x`` (``k = 0``) or ``η° + e`` (``k = 1``): the inverse of :meth:`deviation`."""
        o = None if self.origin is None else self.origin[k]
        return deviation if o is None else jnp.asarray(o) + deviation

    def with_params(self, params) -> LieLagrangian:
        """The same density with other parameters (not checked again; may be traced)."""
        return with_params(self, params)

    def _check(self) -> None:
        n, d = self.matrix_size, self.dim
        args = (jax.ShapeDtypeStruct((n, n), jnp.float64), jax.ShapeDtypeStruct((d,), jnp.float64),
                jax.ShapeDtypeStruct((d,), jnp.float64), 0.3, 0.7)
        try:
            out = jax.eval_shape(lambda *x: self(*x), *args)
        except Exception as exc:
            raise ValueError(f"density {self.name!r} failed to evaluate on (g, xi, eta) of "
                             f"shapes ({n}, {n}), ({d},), ({d},): {type(exc).__name__}: {exc}") from exc
        if getattr(out, "shape", None) != ():
            raise ValueError(f"density {self.name!r} must return a scalar, got shape "
                             f"{getattr(out, 'shape', type(out).__name__)}")
        rng = np.random.default_rng(4)
        # one compiled program (not the operations one by one, a compilation each)
        mixed = jax.jit(jax.jacfwd(jax.grad(lambda x, e: self(jnp.eye(n), x, e, 0.3, 0.7),
                                            argnums=0), argnums=1))
        for _ in range(2):
            block = np.asarray(mixed(jnp.asarray(rng.standard_normal(d)) * 0.1,
                                     jnp.asarray(rng.standard_normal(d)) * 0.1))
            if not np.all(block == 0.0):
                raise ValueError(f"density {self.name!r} is not split: its mixed derivative "
                                 f"d2l/dxi deta is not zero; the Lie group integrators need "
                                 f"l(g, xi, eta) = K(g, xi) + P(g, eta)")

    # -- trivialized partials ----------------------------------------------------------------

    def partials(self, g, xi, eta, dt, ds, j=0, a=0):
        """``(g^{-1} D_g l̄, D_ξ l̄, D_η l̄)`` at one cell, each ``(dim,)``."""
        return self.partials_of_deviations(g, self.deviation(xi, 0), self.deviation(eta, 1),
                                           dt, ds, j, a)

    def partials_of_deviations(self, g, x, e, dt, ds, j=0, a=0):
        """:meth:`partials` at the deviations ``x, e`` of the rates (``D_ξ l̄ = D_x l̄``)."""
        group = self.group
        basis = jnp.eye(self.dim)
        d_xi, d_eta = jax.grad(lambda u, v: self.of_deviations(g, u, v, dt, ds, j, a),
                               argnums=(0, 1))(x, e)
        if self.invariant:
            d_g = jnp.zeros(self.dim)
        else:
            def along(zeta):
                return jax.jvp(lambda h: self.of_deviations(h, x, e, dt, ds, j, a), (g,),
                               (g @ group.hat(zeta),))[1]

            d_g = jax.vmap(along)(basis)
        return d_g, d_xi, d_eta

    def momenta(self, g, xi, eta, dt, ds, j=0, a=0):
        """``(g^{-1} D_g l̄, μ, λ)`` of (4.6) at one cell."""
        return self.momenta_of_deviations(g, self.deviation(xi, 0), self.deviation(eta, 1),
                                          dt, ds, j, a)

    def momenta_of_deviations(self, g, x, e, dt, ds, j=0, a=0):
        """:meth:`momenta` at the deviations ``x, e`` of the rates."""
        tau = self.retraction
        d_g, d_xi, d_eta = self.partials_of_deviations(g, x, e, dt, ds, j, a)
        mu = tau.dtau_inv(dt * self.rate(x, 0)).T @ d_xi
        lam = tau.dtau_inv(ds * self.rate(e, 1)).T @ d_eta
        return d_g, mu, lam

    def untrivialized(self) -> Callable:
        """``L_d(g0, g1, g2, dt, ds, j, a) = l̄_d(g0, τ^{-1}(g0^{-1} g1)/dt, τ^{-1}(g0^{-1} g2)/ds)``."""
        group, tau = self.group, self.retraction

        def L(g0, g1, g2, dt, ds, j=0, a=0):
            inv = group.inverse(g0)
            xi = tau.tau_inv(group.compose(inv, g1)) / dt
            eta = tau.tau_inv(group.compose(inv, g2)) / ds
            return self(g0, xi, eta, dt, ds, j, a)

        return L

    def transposed(self) -> LieLagrangian:
        """(Cached: the same object on every call, so compiled solvers are reused.)"""
        return cached_transpose(self)

    def _make_transposed(self) -> LieLagrangian:
        """The density of the space evolution: ``l̄'(g, ξ', η'; dt', ds') = l̄(g, η', ξ'; ds', dt')``
        (time and space exchanged, as for :meth:`msvi.DiscreteLagrangian.transposed`)."""
        origin = None if self.origin is None else self.origin[::-1]
        return replaced(self, density=SwappedRates(self.density, self.explicit),
                        name=f"{self.name} (transposed)", closed_form_step=None, origin=origin)


register(LieLagrangian, data=("params",),
         static=("density", "retraction", "explicit", "invariant", "closed_form_step",
                 "origin"),
         labels=("name",))


def _checked_origin(origin, dim: int):
    """``origin`` as ``None`` or a pair of ``None``/``dim``-tuples of floats (hashable: it is
    part of the key of the compiled marches); a ``ValueError`` naming the value otherwise."""
    if origin is None:
        return None
    if not isinstance(origin, (tuple, list)) or len(origin) != 2:
        raise ValueError(f"origin must be None or a pair (xi0, eta0), got {origin!r}")
    out = []
    for name, o in zip(("xi0", "eta0"), origin, strict=True):
        if o is None:
            out.append(None)
            continue
        arr = np.asarray(o, dtype=float)
        if arr.shape != (dim,) or not np.isfinite(arr).all():
            raise ValueError(f"origin: {name} must be None or {dim} finite numbers, got {o!r}")
        out.append(tuple(float(v) for v in arr))
    return None if out == [None, None] else tuple(out)


@dataclasses.dataclass(frozen=True)
class SwappedRates:
    """``l̄'(g, ξ', η', dt', ds', ...) = l̄(g, η', ξ', ds', dt', ...)`` (with ``j, a`` exchanged
    when explicit; trailing arguments such as ``params`` passed on). A value, so that the
    transpositions of one function share compiled programs."""

    density: Callable
    explicit: bool

    def __call__(self, g, xi, eta, dt, ds, *rest):
        if self.explicit:
            j, a, *extra = rest
            return self.density(g, eta, xi, ds, dt, a, j, *extra)
        return self.density(g, eta, xi, ds, dt, *rest)
