"""Lie groups SO(3) and SE(3), retractions, and the Lie group integrator of Sec. 4."""

from msvi.lie import se3, so3
from msvi.lie.retractions import Cayley, Exponential, Retraction

__all__ = ["so3", "se3", "Retraction", "Cayley", "Exponential"]
