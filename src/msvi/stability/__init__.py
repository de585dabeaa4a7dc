"""Linear stability of the time and space marches on the paper's triangles and on rectangle
cells (trapezoidal and midpoint rules, ``Problem.quadrature``), and its maps.

See docs/stability.md for the derivation; :func:`predict` gives the per-step spectral radius
and the amplification over the whole march of a :class:`Problem`, :func:`observe` measures the
same from perturbed nonlinear runs, :func:`sweep` maps both over ``(Δt, Δs)``.
"""

from .predict import Prediction, predict, stability_check
from .problems import Problem

__all__ = ["Problem", "Prediction", "predict", "stability_check"]
