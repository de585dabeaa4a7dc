"""The geometrically exact beam in SE(3): the density (5.1) on the triangle.

``l(ξ, η) = ½ <J ξ, ξ> - ½ <C (η - E6), η - E6> - Π(g)`` with ``ξ = (ω, γ)``,
``η = (Ω, Γ)`` (angular first), ``E6 = (0, 0, 0, 0, 0, 1)``,

    J = diag(ρ I1, ρ I2, ρ (I1 + I2), ρ A, ρ A, ρ A),
    C = diag(E I1, E I2, G It, k1 G A, k2 G A, E A),

and the gravity potential per unit length ``Π(g) = -ρ A <a_g, r>`` for the gravitational
acceleration ``a_g`` (e.g. ``(0, 0, -9.81)``) and the centroid ``r`` of ``g = (Λ, r)``. The
triangle density is ``l_d = Δt Δs l(ξ_a^j, η_a^j)`` at ``g = g_a^j``: its units are J·s, so the
momentum maps and energies below come out in SI units.

``quadrature`` selects the cell: ``"triangle"`` (the paper's, above), or the rectangle
quadratures of :mod:`msvi.lie.rectangle` applied to the same ``l``: ``"trapezoidal"``
(``Δt Δs/4 Σ_{p,q} l(g_pq, ξ_q, η_p)`` over the four corners), ``"midpoint"`` (the box
scheme, ``Δt Δs [K(ξ̄) - Φ(η̄) - ¼ Σ_{p,q} Π(g_pq)]`` with the edge averages
``ξ̄ = (ξ_0 + ξ_1)/2``, ``η̄ = (η_0 + η_1)/2``) and ``"time-midpoint"``
(``Δt Δs [½(K(ξ_0) + K(ξ_1)) - Φ(η̄) - ¼ Σ_{p,q} Π(g_pq)]``: implicit in the stiffness, for
stiff beams at time steps far above the explicit cells' bound; docs/rectangle_lie.md).
"""

from __future__ import annotations

import dataclasses
import functools

import jax.numpy as jnp
import numpy as np

from ...lie import Cayley, Retraction, se3
from ...lie.lagrangian import LieLagrangian
from ...lie.rectangle import LieRectangleLagrangian
from ...solvers._validate import check_instance, real_vector
from .cayley_step import CayleyBeamStep
from .midpoint_cells import CayleyTimeMidpointBeamCells
from .params import BeamParams, section_params
from .section import CrossSection, Material
from .trapezoidal_step import CayleyTrapezoidalBeamStep

__all__ = ["Beam", "E6", "QUADRATURES", "beam_density", "beam_lagrangian"]

QUADRATURES = ("triangle", "trapezoidal", "midpoint", "time-midpoint")

E6 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def _lagrangian_of_strain(g, xi, e, params: BeamParams):
    """``l`` (5.1) at the strain ``η = E6 + e``, from its deviation ``e`` itself."""
    kinetic = 0.5 * jnp.sum(params.inertia * xi**2, axis=-1)
    strain = 0.5 * jnp.sum(params.stiffness * e**2, axis=-1)
    potential = -params.line_density * jnp.sum(params.gravity * g[..., :3, 3], axis=-1)
    return kinetic - strain - potential


def beam_lagrangian(g, xi, eta, params: BeamParams):
    """``l(g, ξ, η) = ½ <J ξ, ξ> - ½ <C (η - E6), η - E6> + ρA <a_g, r>`` (5.1) per unit time
    and length [J/m], with the constants ``params`` (one function for every beam: the marches
    compiled for it take the constants as data)."""
    return _lagrangian_of_strain(g, xi, eta - jnp.asarray(E6), params)


def beam_density(g, xi, e, dt, ds, params: BeamParams):
    """The triangle density ``l_d = Δt Δs l(g, ξ, E6 + e)`` of (5.1) [J s], written in the
    deviation ``e = η - E6`` of the strain from the straight unstressed beam's (the origin
    ``η° = E6`` of :attr:`Beam.lagrangian`: the axial strain keeps all its digits)."""
    return dt * ds * _lagrangian_of_strain(g, xi, e, params)


@dataclasses.dataclass(frozen=True, eq=False)
class Beam:
    """A beam of ``material`` and ``section`` under ``gravity`` [m/s²], discretized by the
    cells of ``quadrature`` (:data:`QUADRATURES`)."""

    material: Material
    section: CrossSection
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    retraction: Retraction = dataclasses.field(default_factory=lambda: Cayley(se3))
    quadrature: str = "triangle"

    def __post_init__(self) -> None:
        if self.quadrature not in QUADRATURES:
            raise ValueError(f"quadrature must be one of {QUADRATURES}, got "
                             f"{self.quadrature!r}")
        check_instance(self.material, (Material,), "material")
        check_instance(self.section, (CrossSection,), "section")
        check_instance(self.retraction, (Retraction,), "retraction")
        object.__setattr__(self, "gravity", real_vector(self.gravity, 3, "gravity"))
        if self.retraction.dim != 6:
            raise ValueError(f"the beam lives on SE(3); got the retraction {self.retraction!r}")

    @property
    def inertia(self) -> np.ndarray:
        """The diagonal of ``J`` [kg m, kg/m]."""
        return np.asarray(self.params.inertia)

    @property
    def stiffness(self) -> np.ndarray:
        """The diagonal of ``C`` [N m², N]."""
        return np.asarray(self.params.stiffness)

    @property
    def wave_speeds(self) -> dict:
        """Axial, shear and torsion wave speeds [m/s]."""
        m, s = self.material, self.section
        return {"axial": float(np.sqrt(m.E / m.rho)),
                "shear": float(np.sqrt(min(s.k1, s.k2) * m.G / m.rho)),
                "torsion": float(np.sqrt(m.G * s.It / (m.rho * (s.I1 + s.I2))))}

    def kinetic(self, xi):
        """``K(ξ) = ½ <J ξ, ξ>`` per unit length [J/m]."""
        return 0.5 * jnp.sum(jnp.asarray(self.inertia) * xi**2, axis=-1)

    def strain_energy(self, eta):
        """``Φ(η) = ½ <C (η - E6), η - E6>`` per unit length [J/m]."""
        e = eta - jnp.asarray(E6)
        return 0.5 * jnp.sum(jnp.asarray(self.stiffness) * e**2, axis=-1)

    def potential(self, g):
        """``Π(g) = -ρ A <a_g, r>`` per unit length [J/m]."""
        r = g[..., :3, 3]
        return -self.material.rho * self.section.A * jnp.sum(jnp.asarray(self.gravity) * r, axis=-1)

    def continuous(self, g, xi, eta):
        """``l(g, ξ, η) = K(ξ) - Φ(η) - Π(g)`` (5.1) per unit time and length [J/m]."""
        return self.kinetic(xi) - self.strain_energy(eta) - self.potential(g)

    @property
    def name(self) -> str:
        return f"beam({self.material.name}, {self.section.name})"

    @functools.cached_property
    def lagrangian(self) -> LieLagrangian | LieRectangleLagrangian:
        """The trivialized density of (5.1) on the cells of :attr:`quadrature`: the triangle's
        ``Δt Δs l(ξ, η)`` (a :class:`~msvi.lie.LieLagrangian`) or a
        :class:`~msvi.lie.rectangle.LieRectangleLagrangian`, with the beam's constants as its
        ``params``: every beam of the same cell, retraction and gravity (zero or not) shares
        the compiled marches. On triangles its strain origin is ``E6``
        (:class:`~msvi.lie.LieLagrangian`'s ``origin``): the density is written in
        ``η - E6``, so that a space march carries the axial strain with all its digits."""
        invariant = not any(self.gravity)
        cayley = isinstance(self.retraction, Cayley)
        if self.quadrature != "triangle":
            closed = {"trapezoidal": CayleyTrapezoidalBeamStep,
                      "time-midpoint": CayleyTimeMidpointBeamCells}.get(self.quadrature)
            return LieRectangleLagrangian(
                beam_lagrangian, self.retraction, self.quadrature, invariant=invariant,
                name=f"{self.name} {self.quadrature}",
                closed_form_step=closed() if cayley and closed is not None else None,
                params=self.params)
        return LieLagrangian(beam_density, self.retraction, invariant=invariant,
                             name=self.name, closed_form_step=CayleyBeamStep() if cayley else None,
                             params=self.params, origin=(None, tuple(E6)))

    @functools.cached_property
    def params(self) -> BeamParams:
        """The constants of (5.1) as the density's ``params``
        (:func:`~msvi.models.beam.params.section_params`)."""
        m = self.material
        return section_params(self.section, E=m.E, G=m.G, rho=m.rho, gravity=self.gravity)
