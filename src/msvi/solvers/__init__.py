"""Solvers of the discrete covariant Euler–Lagrange equations: time stepping, space stepping,
and the global spacetime solve."""

from .boundary import NATURAL, Natural, Prescribed
from .solution import Solution
from .space_stepping import space_stepping
from .spacetime import prescribed_mask, solve_spacetime
from .time_stepping import time_stepping

__all__ = [
    "NATURAL",
    "Natural",
    "Prescribed",
    "Solution",
    "prescribed_mask",
    "solve_spacetime",
    "space_stepping",
    "time_stepping",
]
from .evolution_maps import space_evolution, time_evolution  # noqa: E402

__all__ += ["space_evolution", "time_evolution"]
