"""Named scalar-field scenarios: the sine-Gordon kink and the linear wave against d'Alembert.

As for the beam (:mod:`msvi.models.beam.scenarios`), each scenario is a plain specification
dictionary (the keys of ``docs/config.md``) that :func:`build` turns into a runnable
:class:`ScalarScenario`; both have exact solutions, so a run reports its error.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable

import jax.numpy as jnp
import numpy as np

from ..grid import Grid
from ..lagrangian import DiscreteLagrangian
from ..solvers import space_stepping, time_stepping
from ..solvers.solution import Solution
from .sine_gordon import kink, sine_gordon, sine_gordon_energy
from .wave import dalembert, wave, wave_energy

__all__ = ["ScalarScenario", "SCALAR_SPECS", "SCALAR_SCENARIOS", "build_scalar"]


@dataclasses.dataclass(frozen=True)
class ScalarScenario:
    """A density, a grid, an exact solution ``exact(t, s)`` and the march that samples it:
    ``direction = "time"`` starts from the exact levels ``j = 0, 1``, ``"space"`` from the
    exact slices ``a = 0, 1``; a side is ``"exact"`` (the exact values prescribed) or
    ``"natural"``."""

    name: str
    description: str
    lagrangian: DiscreteLagrangian
    grid: Grid
    exact: Callable
    energy: Callable[[np.ndarray, Grid], np.ndarray]
    direction: str = "time"
    sides: tuple[str, str] = ("exact", "exact")
    options: dict = dataclasses.field(default_factory=dict)
    spec: dict | None = None

    def run(self, **options) -> Solution:
        g, exact = self.grid, self.exact
        t, s = g.times, g.positions
        options = {**self.options, **options}
        if self.direction == "time":
            edges = (g.s0, g.s0 + g.L)
            sides = [(lambda tt, x=x: exact(tt, x)) if side == "exact" else "natural"
                     for side, x in zip(self.sides, edges)]
            return time_stepping(self.lagrangian, g, exact(t[0], s), exact(t[1], s),
                                 left=sides[0], right=sides[1], **options)
        edges = (g.t0, g.t0 + g.N * g.dt)
        sides = [(lambda ss, x=x: exact(x, ss)) if side == "exact" else "natural"
                 for side, x in zip(self.sides, edges)]
        return space_stepping(self.lagrangian, g, exact(t, s[0]), exact(t, s[1]),
                              initial=sides[0], final=sides[1], **options)

    def figures(self, solution: Solution) -> dict:
        """Error against the exact solution and the relative energy variation."""
        t, s = solution.grid.mesh()
        error = float(np.abs(solution.phi - np.asarray(self.exact(t, s))).max())
        energy = np.asarray(self.energy(solution.phi, solution.grid))
        return {"max_error_vs_exact": error,
                "energy_relative_variation": float(np.ptp(energy) / max(abs(energy[0]), 1e-300))}


def build_scalar(spec: dict) -> ScalarScenario:
    """The scenario of a specification with ``model = "sine-gordon"`` or ``"wave"``."""
    spec = copy.deepcopy(spec)
    grid = Grid(**spec["grid"])
    march = dict(spec.get("march", {}))
    direction = march.pop("direction", "time")
    sides = spec.get("sides", {})
    keys = ("left", "right") if direction == "time" else ("initial", "final")
    pair = tuple(sides.get(k, "exact") for k in keys)
    initial = spec["initial"]
    model = spec["model"]
    quadrature = spec.get("quadrature", "triangle")
    if model == "sine-gordon":
        if initial["kind"] != "kink":
            raise ValueError(f"initial.kind of sine-gordon must be kink, got {initial['kind']!r}")
        exact = kink(velocity=float(initial.get("velocity", 0.0)),
                     position=float(initial.get("position", 0.0)))
        lag = sine_gordon(quadrature)

        def energy(phi, g):
            return sine_gordon_energy(phi, g, quadrature)
    elif model == "wave":
        if initial["kind"] != "pulse":
            raise ValueError(f"initial.kind of wave must be pulse, got {initial['kind']!r}")
        c = float(spec.get("field", {}).get("c", 1.0))
        centre, width = float(initial["centre"]), float(initial["width"])
        exact = dalembert(lambda x: jnp.exp(-(((x - centre) / width) ** 2)), lambda x: 0.0 * x,
                          c=c)
        lag = wave(c, quadrature)

        def energy(phi, g, c=c):
            return wave_energy(phi, g, c, quadrature)
    else:
        raise ValueError(f"model must be sine-gordon or wave for a scalar scenario, got {model!r}")
    return ScalarScenario(spec["name"], spec.get("description", ""), lag, grid, exact, energy,
                          direction, pair, march, spec)


SCALAR_SPECS: dict[str, dict] = {s["name"]: s for s in [
    {"name": "sine-gordon-kink", "model": "sine-gordon",
     "description": "sine-Gordon kink, v = 0.5, on [-10, 10] with its exact ends, time "
                    "stepping to T = 10",
     "grid": {"N": 1000, "A": 400, "dt": 0.01, "ds": 0.05, "s0": -10.0},
     "march": {"direction": "time"},
     "initial": {"kind": "kink", "velocity": 0.5, "position": 0.0},
     "sides": {"left": "exact", "right": "exact"}},
    {"name": "wave", "model": "wave",
     "description": "linear wave at c dt = ds against d'Alembert's solution",
     "field": {"c": 1.0},
     "grid": {"N": 400, "A": 200, "dt": 0.01, "ds": 0.01},
     "march": {"direction": "time"},
     "initial": {"kind": "pulse", "centre": 0.7, "width": 40 ** -0.5},
     "sides": {"left": "exact", "right": "exact"}},
]}

SCALAR_SCENARIOS: dict[str, ScalarScenario] = {n: build_scalar(s) for n, s in SCALAR_SPECS.items()}
