r"""Retractions ``tau: g -> G`` (``tau(0) = e``) bundled with their differentials.

The Lie group integrators of Sec. 4 take the retraction as a parameter: the discrete
velocities and strains (4.2) are ``xi = tau_inv(g_a^j^{-1} g_a^{j+1})/dt``,
``eta = tau_inv(g_a^j^{-1} g_{a+1}^j)/ds``, the variations (4.5) and the momenta
``mu = dtau_inv(dt xi)^T D_xi l_d`` use the right-trivialized differential (4.1)
``dtau_xi(eta) = (T_xi tau . eta) tau(xi)^{-1}`` and its inverse.

A retraction is a frozen, hashable value (usable as a static argument of ``jax.jit``)::

    from msvi.lie import se3, Cayley
    tau = Cayley(se3)          # tau.dim == 6
    g = tau.tau(xi)            # xi: (..., 6) -> g: (..., 4, 4)
    tau.dtau_inv(xi) @ eta     # (..., 6, 6) @ (..., 6)
"""

from __future__ import annotations

import dataclasses
from types import ModuleType
from typing import ClassVar

from msvi.lie import se3, so3

__all__ = [
    "Retraction",
    "Cayley",
    "Exponential",
    "cayley_so3",
    "cayley_se3",
    "exponential_so3",
    "exponential_se3",
]

_GROUP_API = ("dim", "hat", "vee", "compose", "inverse", "Ad", "coAd")


@dataclasses.dataclass(frozen=True, repr=False)
class Retraction:
    r"""A retraction on the group implemented by the module ``group`` (e.g. ``so3``, ``se3``).

    Subclasses name the group functions implementing ``tau``, ``tau^{-1}``, ``dtau`` and
    ``dtau^{-1}``. Equality and hashing are by (class, group).
    """

    group: ModuleType
    _names: ClassVar[tuple[str, str, str, str]] = ()

    def __post_init__(self):
        missing = [n for n in (*_GROUP_API, *self._names) if not hasattr(self.group, n)]
        if not self._names or missing:
            raise TypeError(
                f"{type(self).__name__}: group {self.group!r} lacks {missing or 'a retraction'}"
            )

    @property
    def dim(self) -> int:
        """Dimension of the Lie algebra (3 for so(3), 6 for se(3))."""
        return self.group.dim

    def tau(self, xi):
        r"""``tau(xi)``. xi: (..., dim) -> (..., n, n)"""
        return getattr(self.group, self._names[0])(xi)

    def tau_inv(self, g):
        r"""``tau^{-1}(g)``. g: (..., n, n) -> (..., dim)"""
        return getattr(self.group, self._names[1])(g)

    def dtau(self, xi):
        r"""Right-trivialized differential (4.1) as a matrix. xi: (..., dim) -> (..., dim, dim)"""
        return getattr(self.group, self._names[2])(xi)

    def dtau_inv(self, xi):
        r"""``dtau(xi)^{-1}`` as a matrix. xi: (..., dim) -> (..., dim, dim)"""
        return getattr(self.group, self._names[3])(xi)

    def __repr__(self) -> str:
        name = getattr(self.group, "__name__", repr(self.group)).rsplit(".", 1)[-1]
        return f"{type(self).__name__}({name})"


@dataclasses.dataclass(frozen=True, repr=False)
class Cayley(Retraction):
    r"""Cayley retraction ``cay(xi) = (I - hat(xi)/2)^{-1} (I + hat(xi)/2)``.

    ``cay^{-1}`` is defined for rotation angles ``< pi``; ``dcay``, ``dcay^{-1}`` are rational.
    """

    _names: ClassVar[tuple[str, str, str, str]] = ("cay", "cay_inv", "dcay", "dcay_inv")


@dataclasses.dataclass(frozen=True, repr=False)
class Exponential(Retraction):
    r"""Exponential retraction; ``log`` is its inverse for rotation angles ``<= pi``,
    ``dexp_xi = sum_k ad_xi^k/(k+1)!``."""

    _names: ClassVar[tuple[str, str, str, str]] = ("exp", "log", "dexp", "dexp_inv")


cayley_so3 = Cayley(so3)
cayley_se3 = Cayley(se3)
exponential_so3 = Exponential(so3)
exponential_se3 = Exponential(se3)
