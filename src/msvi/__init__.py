"""msvi: multisymplectic variational integrators on (1+1)-dimensional spacetime grids.

Importing msvi switches JAX to float64: the conservation laws the theory makes exact are
checked to round-off, which float32 cannot resolve.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)

from . import equations, models, quadrature  # noqa: E402
from .errors import NewtonError, SingularJacobianError, SubstepWarning  # noqa: E402
from .flows import FAST_COMPILE, Evolution, space_flow, time_flow  # noqa: E402
from .grid import RECTANGLE, TRIANGLE, Cell, Grid  # noqa: E402
from .lagrangian import DiscreteLagrangian  # noqa: E402
from .quadrature import discretize  # noqa: E402
from .solvers import (  # noqa: E402
    NATURAL,
    Natural,
    Prescribed,
    Solution,
    solve_spacetime,
    space_stepping,
    time_stepping,
)

__version__ = "0.1.0"

__all__ = [
    "NATURAL",
    "RECTANGLE",
    "TRIANGLE",
    "Cell",
    "DiscreteLagrangian",
    "Evolution",
    "FAST_COMPILE",
    "Grid",
    "Natural",
    "NewtonError",
    "Prescribed",
    "SingularJacobianError",
    "Solution",
    "SubstepWarning",
    "discretize",
    "equations",
    "models",
    "quadrature",
    "solve_spacetime",
    "space_flow",
    "space_stepping",
    "time_flow",
    "time_stepping",
]
