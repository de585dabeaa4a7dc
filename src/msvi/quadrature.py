"""Discrete densities from a continuous first-order Lagrangian: one quadrature per cell kind.

A field theory on ``(t, s)`` is given by its Lagrangian density ``L(y, y_t, y_s)`` (a JAX
function of a field value and its two first derivatives, each of the fiber shape ``F``,
returning a scalar). A *quadrature* turns it into a discrete density ``L_d ≈ ∫_cell L dt ds``
on one kind of cell (:mod:`msvi.grid`). With the vertex values of the cell of origin
``(j, a)`` written ``y_pq = φ_{a+q}^{j+p}``:

``"triangle"`` (the paper's ``Δ_a^j = ((j,a),(j+1,a),(j,a+1))``, Sec. 3.1.1)::

    L_d(y00, y10, y01) = Δt Δs L(y00, (y10 - y00)/Δt, (y01 - y00)/Δs)

``"trapezoidal"`` (rectangle ``((j,a),(j+1,a),(j,a+1),(j+1,a+1))``; generalized trapezoidal
rule): the average of the triangle rule over the four corner triangles of the rectangle. The
corner triangle at ``(p, q)`` has the vertices ``(p,q), (1-p,q), (p,1-q)``; its differences
are taken along its two edges of the rectangle, always oriented towards increasing ``t`` and
``s``, so that the corner triangles of the other three orientations approximate the same
``y_t, y_s``::

    L_d = Δt Δs/4 Σ_{p,q ∈ {0,1}} L(y_pq, (y1q - y0q)/Δt, (yp1 - yp0)/Δs)

``"midpoint"`` (rectangle; the box scheme): ``L`` at the centre of the cell, with the
averaged value and the averaged edge differences::

    L_d = Δt Δs L((y00 + y10 + y01 + y11)/4,
                  (y10 - y00 + y11 - y01)/(2Δt), (y01 - y00 + y11 - y10)/(2Δs))

The rectangle rules are second-order accurate quadratures of ``∫ L``, exact for affine fields
and symmetric under the reflections ``t -> -t``, ``s -> -s`` of the cell; the triangle rule is
first order. The density includes the cell measure ``Δt Δs``, as the conventions require.

A Lagrangian with parameters takes them as its last argument, ``L(y, y_t, y_s, p)``:
``discretize(L, ..., params=p)`` passes them on (``L_d(..., dt, ds, p)``), so that a march
takes them as data (a new ``p`` reuses its compiled program, and derivatives with respect to
``p`` flow: :meth:`~msvi.lagrangian.DiscreteLagrangian.with_params`).

The energy density ``H = <y_t, ∂L/∂y_t> - L`` (autodiff) goes through the same rule:
:func:`strip_energy` is the discrete energy of the strip of cells between levels ``j`` and
``j+1``.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

from .grid import RECTANGLE, TRIANGLE, Cell, Grid
from .lagrangian import DiscreteLagrangian, cell_values

__all__ = ["QUADRATURES", "FieldLagrangian", "cell_of", "discretize", "energy_density",
           "rule", "strip_energy"]

FieldLagrangian = Callable[..., jax.Array]
"""``L(y, y_t, y_s) -> scalar``, each argument of the fiber shape (``L(y, y_t, y_s, p)`` with
parameters ``p``)."""

QUADRATURES = ("triangle", "trapezoidal", "midpoint")
"""The quadratures, each naming the kind of cell it lives on (:func:`cell_of`)."""


def _check(quadrature: str) -> str:
    if quadrature not in QUADRATURES:
        raise ValueError(f"unknown quadrature {quadrature!r}; use one of {QUADRATURES}")
    return quadrature


def cell_of(quadrature: str) -> Cell:
    """The cell a quadrature lives on: :data:`TRIANGLE` or :data:`RECTANGLE`."""
    return TRIANGLE if _check(quadrature) == "triangle" else RECTANGLE


def rule(L: FieldLagrangian, quadrature: str) -> Callable[..., jax.Array]:
    """The discrete density ``density(*vertex_values, dt, ds, *params)`` of ``L`` by
    ``quadrature`` (``params``: the trailing arguments of ``L``, none or one).

    The vertices are in the order of the cell's offsets: ``(y00, y10, y01)`` for the
    triangle, ``(y00, y10, y01, y11)`` for the rectangle.
    """
    quadrature = _check(quadrature)
    if quadrature == "triangle":
        def triangle(y00, y10, y01, dt, ds, *p):
            return dt * ds * L(y00, (y10 - y00) / dt, (y01 - y00) / ds, *p)

        return triangle
    if quadrature == "trapezoidal":
        def trapezoidal(y00, y10, y01, y11, dt, ds, *p):
            vt0, vt1 = (y10 - y00) / dt, (y11 - y01) / dt   # time edges at s_a, s_{a+1}
            vs0, vs1 = (y01 - y00) / ds, (y11 - y10) / ds   # space edges at t_j, t_{j+1}
            corners = (L(y00, vt0, vs0, *p) + L(y10, vt0, vs1, *p) + L(y01, vt1, vs0, *p)
                       + L(y11, vt1, vs1, *p))
            return 0.25 * dt * ds * corners

        return trapezoidal

    def midpoint(y00, y10, y01, y11, dt, ds, *p):
        centre = 0.25 * (y00 + y10 + y01 + y11)
        vt = (y10 - y00 + y11 - y01) / (2.0 * dt)
        vs = (y01 - y00 + y11 - y10) / (2.0 * ds)
        return dt * ds * L(centre, vt, vs, *p)

    return midpoint


def discretize(L: FieldLagrangian, fiber_shape=(), quadrature: str = "triangle", *,
               name: str | None = None, split: bool | None = None,
               params=None) -> DiscreteLagrangian:
    """The :class:`~msvi.lagrangian.DiscreteLagrangian` of ``L`` by ``quadrature`` on its cell.

    Args:
        L: ``L(y, y_t, y_s)``, a scalar.
        fiber_shape: the shape ``F`` of the field values.
        quadrature: ``"triangle"``, ``"trapezoidal"`` or ``"midpoint"``.
        name: a label (default: ``"<quadrature> density"``).
        split: passed on (triangle cells only; ``None`` detects it).
        params: the parameters ``p`` of ``L(y, y_t, y_s, p)`` (a pytree; ``None``: ``L``
            takes none).
    """
    cell = cell_of(quadrature)
    return DiscreteLagrangian(rule(L, quadrature), fiber_shape, cell=cell,
                              split=split if cell is TRIANGLE else False,
                              name=name or f"{quadrature} density", params=params)


def energy_density(L: FieldLagrangian) -> FieldLagrangian:
    """``H(y, y_t, y_s) = <y_t, ∂L/∂y_t> - L``, the energy density of ``L`` (autodiff)."""
    def H(y, vt, vs):
        value, dvt = jax.value_and_grad(lambda v: L(y, v, vs))(vt)
        return jnp.sum(vt * dvt) - value

    return H


def strip_energy(L: FieldLagrangian, grid: Grid, phi, quadrature: str):
    """The discrete energy of each strip of cells ``j = 0..N-1``, shape ``(N,)``:

        E^{j+1/2} = (1/Δt) Σ_{a=0}^{A-1} H_d(cell (j, a)),

    ``H_d`` the quadrature of the energy density :func:`energy_density`. For the triangle
    rule this is ``Σ_a Δs H(φ_a^j, (φ_a^{j+1}-φ_a^j)/Δt, (φ_{a+1}^j-φ_a^j)/Δs)``, a first-order
    approximation of the energy at ``t_j``; for the rectangle rules it is a second-order
    approximation of the energy at ``t_{j+1/2} = t_j + Δt/2``.
    """
    cell = cell_of(quadrature)
    density = rule(energy_density(L), quadrature)
    phi = jnp.asarray(phi, dtype=jnp.float64)
    values = cell_values(phi, cell, grid)   # each (N, A, *F)

    def at(*ys):
        return density(*ys, grid.dt, grid.ds)

    return jnp.sum(jax.vmap(jax.vmap(at))(*values), axis=1) / grid.dt
