"""Built-in problems for structure reports (``msvi verify``), one per model."""

from __future__ import annotations

import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ..structure.momentum import rotations, translations
from ..structure.report import Problem
from .elastic_string import elastic_string, helix
from .klein_gordon import klein_gordon
from .sine_gordon import kink, sine_gordon
from .wave import wave

__all__ = ["VERIFY_MODELS", "verify_problem", "default_problem"]


def _wave() -> Problem:
    g = Grid(N=40, A=30, dt=0.1, ds=0.1)
    s = g.positions
    phi0 = np.exp(-10 * (s - 1.5) ** 2)
    return Problem(wave(1.0), g, phi0, phi0 + 0.02 * np.sin(s), symmetry=translations(),
                   name="wave")


def _klein_gordon() -> Problem:
    g = Grid(N=40, A=30, dt=0.05, ds=0.1)
    s = g.positions
    return Problem(klein_gordon(1.0, 2.0), g, np.cos(2 * s), np.cos(2 * s) * np.cos(0.14),
                   name="klein-gordon")


def _sine_gordon() -> Problem:
    g = Grid(N=40, A=30, dt=0.05, ds=0.1, s0=-1.5)
    exact = kink(velocity=0.4)
    return Problem(sine_gordon(), g, exact(0.0, g.positions), exact(g.dt, g.positions),
                   name="sine-gordon")


def _string() -> Problem:
    g = Grid(N=40, A=20, dt=0.045, ds=0.05)
    q0 = helix(g.positions)
    return Problem(elastic_string(), g, q0, q0 + g.dt * np.cross([0.3, 0.1, 1.0], q0),
                   symmetry=rotations(), name="elastic-string")


VERIFY_MODELS = {
    "wave": (_wave, "linear wave, shift symmetry, free ends"),
    "klein-gordon": (_klein_gordon, "Klein-Gordon, free ends"),
    "sine-gordon": (_sine_gordon, "sine-Gordon kink, free ends"),
    "elastic-string": (_string, "nonlinear string in R^3, SO(3) symmetry, free ends"),
}


def verify_problem(name: str) -> Problem:
    """The built-in problem ``name`` (a key of :data:`VERIFY_MODELS`)."""
    if name not in VERIFY_MODELS:
        raise KeyError(f"unknown model {name!r}; built-in models: {', '.join(VERIFY_MODELS)}")
    return VERIFY_MODELS[name][0]()


def default_problem(lagrangian: DiscreteLagrangian, grid: Grid | None = None,
                    name: str = "model") -> Problem:
    """A problem for a bare density: smooth small initial data of every component on a
    default grid (``N = 30, A = 20, dt = 0.01, ds = 0.05``), free sides."""
    g = grid or Grid(N=30, A=20, dt=0.01, ds=0.05)
    s = g.positions[:, None]
    m = lagrangian.fiber_size
    phase = np.arange(m)[None, :]
    phi0 = 0.1 * np.sin(2 * np.pi * s / g.L + phase)
    phi1 = phi0 + g.dt * 0.1 * np.cos(2 * np.pi * s / g.L + phase)
    shape = (g.A + 1, *lagrangian.fiber_shape)
    return Problem(lagrangian, g, phi0.reshape(shape), phi1.reshape(shape), name=name)
