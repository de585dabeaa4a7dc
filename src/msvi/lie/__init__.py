"""Lie groups SO(3), SE(3), retractions, and the Lie group integrator of Sec. 4."""

from msvi.lie import se3, so3
from msvi.lie.equations import stationarity, strains, trivialized_partials, velocities
from msvi.lie.evolution import lie_space_lagrangian, lie_time_lagrangian
from msvi.lie.lagrangian import LieLagrangian
from msvi.lie.marching import MarchState, lie_space_stepping, lie_time_stepping
from msvi.lie.momentum import lie_momentum_maps
from msvi.lie.rectangle import (
                                LieRectangleLagrangian,
                                generic_stationarity,
                                rectangle_momentum_maps,
                                rectangle_stationarity,
)
from msvi.lie.retractions import Cayley, Exponential, Retraction

__all__ = [
    "so3",
    "se3",
    "Retraction",
    "Cayley",
    "Exponential",
    "LieLagrangian",
    "LieRectangleLagrangian",
    "generic_stationarity",
    "rectangle_momentum_maps",
    "rectangle_stationarity",
    "MarchState",
    "lie_momentum_maps",
    "lie_space_lagrangian",
    "lie_space_stepping",
    "lie_time_lagrangian",
    "lie_time_stepping",
    "stationarity",
    "strains",
    "trivialized_partials",
    "velocities",
]
