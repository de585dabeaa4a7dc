"""Energies, momentum maps and strains of a beam solution.

* ``E_L^j = Σ_{a=0}^{A-1} Δs [K(ξ_a^j) + Φ(η_a^j) + Π(g_a^j)]``, ``j = 0..N-1``: (5.4) on the
  triangles of level ``j``, the energy of the time evolution [J].
* ``E_N,a = Σ_{j=0}^{N-1} Δt [-K(ξ_a^j) - <C (η_a^j - E6), E6> - Φ(η_a^j) + Π(g_a^j)]``,
  ``a = 0..A-1``: (5.5), the energy of the space evolution (not a physical energy) [J s/m].
* ``J_L`` (3.28), (4.16): ``Σ_a J^2(Δ_a^j)``, the total linear and angular momentum in the
  spatial frame, ``(angular, linear)`` [kg m²/s, kg m/s]; ``J_N = Σ_j J^3(Δ_a^j)
  = Σ_j Δt Ad*_{(g_a^j)^{-1}} λ_a^j``, the time integral of the force and moment transmitted
  through the section ``a``.

For a beam on rectangle cells (``quadrature`` trapezoidal or midpoint) the energies are the
same quadratures of the energy densities ``K + Φ + Π`` and ``-K - <C(η-E6), E6> - Φ + Π`` over
the strip of cells ``j`` (slice strip ``a``), approximations at ``t_{j+1/2}`` (``s_{a+1/2}``),
and the momentum maps those of :func:`msvi.lie.rectangle.rectangle_momentum_maps`; ``xi``
then has the shape ``(N, A+1, 6)`` of the rectangle march's ``info["xi"]`` and ``eta`` that
of its ``info["eta"]``, ``(N+1, A, 6)``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...grid import Grid
from ...lie.equations import strains, velocities
from ...lie.momentum import lie_momentum_maps
from ...structure.evolution import space_momenta, time_momenta
from .density import E6, Beam

__all__ = ["energy_and_scale", "time_energy", "space_energy", "momentum_maps", "strain_range",
           "rates"]


def _rectangle_rates(beam, grid, g):
    g = jnp.asarray(g)
    return g, velocities(beam.lagrangian, grid, g), strains(beam.lagrangian, grid, g)


@jax.jit
def _both_rates(lagrangian, grid: Grid, g):
    return velocities(lagrangian, grid, g), strains(lagrangian, grid, g)


def rates(beam: Beam, grid: Grid, g) -> tuple[np.ndarray, np.ndarray]:
    """The velocities ``ξ`` ``(N, A+1, 6)`` and strains ``η`` ``(N+1, A, 6)`` of the field
    ``g`` (4.2), on the time and space edges of the beam's cells."""
    # one compiled program (about 1 s) rather than the operations one by one (about 10 s),
    # compiled once per shape and cell: the density and the grid are its data
    xi, eta = _both_rates(beam.lagrangian, grid, jnp.asarray(g, dtype=jnp.float64))
    return np.asarray(xi), np.asarray(eta)


def _rectangle_quadrature(beam, density, g, xi, eta):
    """``¼ Σ_{p,q} density(g_pq, ξ_q, η_p)`` (trapezoidal) or at the averaged rates
    (midpoint, the ``g`` part averaged over the corners), ``(N, A)``."""
    gs = (g[:-1, :-1], g[1:, :-1], g[:-1, 1:], g[1:, 1:])
    x0, x1, e0, e1 = xi[:, :-1], xi[:, 1:], eta[:-1], eta[1:]
    if beam.quadrature == "trapezoidal":
        pairs = ((x0, e0), (x0, e1), (x1, e0), (x1, e1))
    elif beam.quadrature == "time-midpoint":
        em = 0.5 * (e0 + e1)
        pairs = ((x0, em), (x0, em), (x1, em), (x1, em))
    else:
        pairs = ((0.5 * (x0 + x1), 0.5 * (e0 + e1)),) * 4
    return 0.25 * sum(density(gk, x, e) for gk, (x, e) in zip(gs, pairs, strict=True))


def energy_and_scale(beam: Beam, grid: Grid, g, space: bool = False):
    """``(E, S)``: the energy ``E_L`` (5.4) at each level ``j = 0..N-1`` (with ``space``:
    ``E_N`` (5.5) at each slice ``a = 0..A-1``; rectangles: of each strip of cells), and the
    same sums of the magnitudes of its terms (``Σ Δs (K + Φ + |Π|)`` for ``E_L``), the scale
    against which a variation of the energy is small or large (the energy itself can be
    zero: a beam at rest at the height of zero potential). One evaluation of the terms."""
    lag = beam.lagrangian
    e6 = jnp.asarray(E6)

    def terms(gk, x, e):
        if not space:
            return beam.kinetic(x), beam.strain_energy(e), beam.potential(gk)
        axial = jnp.sum(jnp.asarray(beam.stiffness) * (e - e6) * e6, axis=-1)
        return -beam.kinetic(x), -axial, -beam.strain_energy(e), beam.potential(gk)

    def both(gk, x, e):
        t = terms(gk, x, e)
        return jnp.stack([sum(t), sum(jnp.abs(term) for term in t)])

    if beam.quadrature != "triangle":
        g, xi, eta = _rectangle_rates(beam, grid, g)
        density = _rectangle_quadrature(beam, both, g, xi, eta)
    else:
        xi = velocities(lag, grid, g)[:, :-1]
        eta = strains(lag, grid, g)[:-1]
        density = both(jnp.asarray(g)[:-1, :-1], xi, eta)
    # a sum over the nodes of each level (Δs), or of each slice (Δt)
    E, S = (grid.dt * jnp.sum(density, axis=1)) if space else (grid.ds * jnp.sum(density, axis=2))
    return np.asarray(E), np.asarray(S)


def time_energy(beam: Beam, grid: Grid, g, magnitudes: bool = False) -> np.ndarray:
    """``E_L`` (5.4) at each level ``j = 0..N-1`` (rectangles: of each strip of cells);
    ``magnitudes=True``: the sums of the magnitudes of its terms (:func:`energy_and_scale`)."""
    return energy_and_scale(beam, grid, g)[int(bool(magnitudes))]


def space_energy(beam: Beam, grid: Grid, g, magnitudes: bool = False) -> np.ndarray:
    """``E_N`` (5.5) at each slice ``a = 0..A-1`` (rectangles: of each slice strip);
    ``magnitudes=True``: the sums of the magnitudes of its terms (:func:`energy_and_scale`)."""
    return energy_and_scale(beam, grid, g, space=True)[int(bool(magnitudes))]


def momentum_maps(beam: Beam, grid: Grid, g, xi=None, eta=None, deviations: bool = False):
    """``(J_L, J_N, J_L scale, J_N scale)``: ``J_L^+`` per level ``(N, 6)`` and ``J_N^+`` per
    slice ``(A, 6)``, with the sums of the magnitudes of their terms. Pass the ``xi``
    (``eta``) of a time (space) march to use the rates it solved for; on triangles, with
    ``deviations=True`` they are the deviations from the density's origin (a space march's
    ``info["eta_deviation"]``, ``η - E6`` with all its digits)."""
    if beam.quadrature != "triangle":
        from ...grid import RECTANGLE
        from ...lie.rectangle import rectangle_momentum_maps

        J = rectangle_momentum_maps(beam.lagrangian, grid, g, xi=xi, eta=eta)
        _, JL, sl = time_momenta(J, RECTANGLE)
        _, JN, sn = space_momenta(J, RECTANGLE)
        return np.asarray(JL), np.asarray(JN), np.asarray(sl), np.asarray(sn)
    J = lie_momentum_maps(beam.lagrangian, grid, g, xi=xi, eta=eta, deviations=deviations)
    _, JL, sl = time_momenta(J)
    _, JN, sn = space_momenta(J)
    return np.asarray(JL), np.asarray(JN), np.asarray(sl), np.asarray(sn)


def strain_range(beam: Beam, grid: Grid, g) -> dict:
    """The largest strains reached: bending/twist ``|Ω|`` [1/m], shear ``|Γ_12|`` and axial
    ``|Γ_3 - 1|``."""
    if beam.quadrature != "triangle":
        eta = np.asarray(_rectangle_rates(beam, grid, g)[2])
    else:
        eta = np.asarray(strains(beam.lagrangian, grid, g))
    return {"curvature": float(np.abs(eta[..., :3]).max()),
            "shear": float(np.abs(eta[..., 3:5]).max()),
            "axial": float(np.abs(eta[..., 5] - 1.0).max())}
