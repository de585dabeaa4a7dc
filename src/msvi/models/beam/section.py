"""Materials and cross-sections of the geometrically exact beam (SI units).

The beam axis is the third body axis ``d_3``; the section lies in the plane ``(d_1, d_2)``.
Section constants:

* area ``A``, second moments ``I1 = ∫ x_2² dA`` (bending about ``d_1``), ``I2 = ∫ x_1² dA``;
* torsion constant ``It`` (Saint-Venant): circle ``π r⁴/2``; rectangle ``b x h`` with
  ``b >= h`` (``b`` along ``d_1``): ``It = b h³ [1/3 - 0.21 (h/b)(1 - h⁴/(12 b⁴))]`` (Roark),
  which for a square of side ``a`` gives ``0.1406 a⁴``;
* shear factor ``k`` (Cowper): rectangle ``10(1+ν)/(12+11ν)``, circle ``6(1+ν)/(7+6ν)``.

The named shapes take the material's Poisson's ratio ``nu`` (a number, or the
:class:`Material` itself): ``CrossSection.square(0.01, Material.rubber())``. There is no
default, so that a rubber section cannot silently get the shear factor of steel.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["Material", "CrossSection"]

#: the smallest and largest section dimension [m] accepted by the named shapes: their fourth
#: powers (the second moments) stay normal float64 numbers
SIZE_RANGE = (1e-70, 1e70)


def _positive(value, name: str) -> float:
    if isinstance(value, (str, bytes, bool)):
        raise TypeError(f"{name} must be a number, got {name}={value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {name}={value!r}") from None
    if not math.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be positive and finite, got {name}={value!r}")
    return x


@dataclasses.dataclass(frozen=True)
class Material:
    """A linear elastic material: Young's modulus ``E`` [Pa], Poisson's ratio ``nu`` (or the
    shear modulus ``G`` [Pa]), density ``rho`` [kg/m³]. ``G = E / (2 (1 + nu))``."""

    E: float
    rho: float
    nu: float | None = None
    G: float | None = None
    name: str = "material"

    def __post_init__(self) -> None:
        object.__setattr__(self, "E", _positive(self.E, "E"))
        object.__setattr__(self, "rho", _positive(self.rho, "rho"))
        if (self.nu is None) == (self.G is None):
            raise ValueError("give exactly one of nu (Poisson's ratio) and G (shear modulus), "
                             f"got nu={self.nu!r}, G={self.G!r}")
        if self.nu is not None:
            try:
                if isinstance(self.nu, (str, bytes, bool)):
                    raise TypeError
                nu = float(self.nu)
            except (TypeError, ValueError):
                raise TypeError(f"nu must be a number, got nu={self.nu!r}") from None
            if not -1.0 < nu <= 0.5:
                raise ValueError(f"Poisson's ratio must satisfy -1 < nu <= 0.5, got nu={self.nu!r}")
            object.__setattr__(self, "nu", nu)
            object.__setattr__(self, "G", self.E / (2.0 * (1.0 + nu)))
        else:
            object.__setattr__(self, "G", _positive(self.G, "G"))
            nu = self.E / (2.0 * self.G) - 1.0
            if not -1.0 < nu <= 0.5:
                raise ValueError(f"E={self.E!r} and G={self.G!r} give Poisson's ratio "
                                 f"nu = E/(2G) - 1 = {nu:.6g}, outside -1 < nu <= 0.5")
            object.__setattr__(self, "nu", nu)

    @classmethod
    def steel(cls) -> Material:
        return cls(E=210e9, nu=0.3, rho=7850.0, name="steel")

    @classmethod
    def aluminium(cls) -> Material:
        return cls(E=70e9, nu=0.33, rho=2700.0, name="aluminium")

    @classmethod
    def rubber(cls) -> Material:
        return cls(E=1e6, nu=0.45, rho=1100.0, name="rubber")

    @classmethod
    def polyethylene(cls) -> Material:
        return cls(E=1e9, nu=0.42, rho=950.0, name="polyethylene")


@dataclasses.dataclass(frozen=True)
class CrossSection:
    """Section constants ``A, I1, I2, It`` [m², m⁴] and shear factors ``k1, k2``; use the
    constructors :meth:`square`, :meth:`rectangle`, :meth:`circle` or give them explicitly."""

    A: float
    I1: float
    I2: float
    It: float
    k1: float = 5.0 / 6.0
    k2: float = 5.0 / 6.0
    name: str = "explicit"

    def __post_init__(self) -> None:
        for key in ("A", "I1", "I2", "It", "k1", "k2"):
            object.__setattr__(self, key, _positive(getattr(self, key), key))

    @classmethod
    def rectangle(cls, b: float, h: float, nu: float | Material | None = None) -> CrossSection:
        """``b`` along ``d_1``, ``h`` along ``d_2``; ``nu``: the material's Poisson's ratio
        (or the material) for the Cowper shear factor."""
        b, h = _size(b, "b"), _size(h, "h")
        nu = _poisson(nu, "rectangle")
        long, short = max(b, h), min(b, h)
        It = long * short**3 * (1.0 / 3.0 - 0.21 * (short / long) * (1.0 - short**4 / (12 * long**4)))
        k = 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)
        return cls(A=b * h, I1=b * h**3 / 12.0, I2=h * b**3 / 12.0, It=It, k1=k, k2=k,
                   name=f"rectangle {b:g} x {h:g} m")

    @classmethod
    def square(cls, side: float, nu: float | Material | None = None) -> CrossSection:
        """A square of ``side``; ``nu``: the material's Poisson's ratio (or the material)."""
        side = _size(side, "side")
        section = cls.rectangle(side, side, _poisson(nu, "square"))
        return dataclasses.replace(section, name=f"square {side:g} m")

    @classmethod
    def circle(cls, radius: float, nu: float | Material | None = None) -> CrossSection:
        """A solid circle of ``radius``; ``nu``: the material's Poisson's ratio (or the
        material)."""
        r = _size(radius, "radius")
        nu = _poisson(nu, "circle")
        k = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
        return cls(A=math.pi * r**2, I1=math.pi * r**4 / 4, I2=math.pi * r**4 / 4,
                   It=math.pi * r**4 / 2, k1=k, k2=k, name=f"circle r={r:g} m")


def _size(value, name: str) -> float:
    """A section dimension whose powers up to the fourth stay normal numbers."""
    x = _positive(value, name)
    lo, hi = SIZE_RANGE
    if not lo <= x <= hi:
        raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}] m (its area and second moments "
                         f"would underflow or overflow), got {name}={value!r}")
    return x


def _poisson(nu, shape: str) -> float:
    """Poisson's ratio for the shear factor: a number in (-1, 0.5] or a :class:`Material`."""
    if isinstance(nu, Material):
        return nu.nu
    if nu is None:
        raise TypeError(f"CrossSection.{shape} needs the material's Poisson's ratio for the "
                        f"Cowper shear factor: pass nu=material.nu (or the material)")
    try:
        if isinstance(nu, (str, bytes, bool)):
            raise TypeError
        x = float(nu)
    except (TypeError, ValueError):
        raise TypeError(f"nu must be a number or a Material, got nu={nu!r}") from None
    if not -1.0 < x <= 0.5:
        raise ValueError(f"Poisson's ratio must satisfy -1 < nu <= 0.5, got nu={nu!r}")
    return x
