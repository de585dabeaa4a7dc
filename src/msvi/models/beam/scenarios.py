"""Named beam scenarios: the seed's Sec. 5 example and its Fig. 5 and Fig. 8 settings, and
two time-stepping problems (a free beam, a cantilever).

The seed gives geometry, steps and end data but no material. The seed scenarios use steel
(``E = 210 GPa``, ``ν = 0.3``, ``ρ = 7850 kg/m³``) on the 1 cm square section; see
``docs/beam.md`` for what the scheme does with these and other materials.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ...grid import Grid
from ...lie import lie_space_stepping, lie_time_stepping
from ...solvers.solution import Solution
from .density import Beam
from .section import CrossSection, Material
from .seed import seed_end_motion
from .shapes import advance, from_strain, straight

__all__ = ["BeamScenario", "SCENARIOS", "scenario"]


@dataclasses.dataclass(frozen=True)
class BeamScenario:
    """A beam, a grid and the data of a march.

    ``direction`` is ``"space"`` (data: the slices ``g[:, 0], g[:, 1]``, natural conditions at
    ``j = 0, N``) or ``"time"`` (data: the levels ``g^0, g^1`` and the two side conditions).
    """

    name: str
    description: str
    beam: Beam
    grid: Grid
    direction: str
    data: Callable[[Grid], tuple]
    sides: tuple = ("natural", "natural")

    def run(self, **options) -> Solution:
        first, second = self.data(self.grid)
        march = lie_space_stepping if self.direction == "space" else lie_time_stepping
        keys = ("initial", "final") if self.direction == "space" else ("left", "right")
        sides = {k: (v(first, second) if callable(v) else v) for k, v in zip(keys, self.sides)}
        return march(self.beam.lagrangian, self.grid, first, second, **sides, **options)


def _steel_beam(gravity=(0.0, 0.0, 0.0)) -> Beam:
    return Beam(Material.steel(), CrossSection.square(0.01), gravity=gravity)


def _rubber_beam(gravity=(0.0, 0.0, 0.0)) -> Beam:
    return Beam(Material.rubber(), CrossSection.square(0.01), gravity=gravity)


def _seed(name, description, N, A, dt, ds, deviation=1.0) -> BeamScenario:
    return BeamScenario(name, description, _steel_beam(), Grid(N=N, A=A, dt=dt, ds=ds), "space",
                        lambda grid: seed_end_motion(grid, deviation))


def _free_beam(grid: Grid):
    g0 = from_strain(grid, [2.0, 0.0, 1.0, 0.0, 0.0, 1.0])
    return g0, advance(g0, [0.0, 0.0, 3.0, 0.1, 0.0, 0.0], grid.dt)


def _cantilever(grid: Grid):
    g0 = straight(grid)
    g0 = np.einsum("ij,ajk->aik", np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0],
                                            [0, 0, 0, 1.0]]), g0)  # horizontal, along +y
    return g0, g0.copy()


SCENARIOS: dict[str, BeamScenario] = {
    s.name: s for s in [
        _seed("seed-beam", "Sec. 5: L = 0.8 m, 1 cm square, T = 2 s, ds = 0.02, dt = 0.04, space "
              "stepping from the seed's end motion and strain", 50, 40, 0.04, 0.02),
        _seed("seed-beam-long", "as seed-beam with t^N = 150 dt (Fig. 5)", 150, 40, 0.04, 0.02),
        _seed("seed-fig8-L3", "Fig. 8 left: ds = 0.01, dt = 0.1105, L = 3 m", 18, 300, 0.1105, 0.01),
        _seed("seed-fig8-L6", "Fig. 8 right: ds = 0.02, dt = 0.2291047, L = 6 m", 9, 300,
              0.2291047, 0.02),
        _seed("seed-beam-gentle", "seed-beam with 1% of the non-rigid part of the end motion: a "
              "setting that completes", 50, 40, 0.04, 0.02, deviation=0.01),
        BeamScenario("free-beam", "rubber beam, free ends, no gravity, released bent and twisted "
                     "with a spin; dt = 1e-4, 2000 steps", _rubber_beam(),
                     Grid(N=2000, A=40, dt=1e-4, ds=0.02), "time", _free_beam),
        BeamScenario("cantilever", "horizontal rubber cantilever clamped at s = 0, falling under "
                     "gravity from rest; dt = 1e-4, 3000 steps", _rubber_beam((0.0, 0.0, -9.81)),
                     Grid(N=3000, A=40, dt=1e-4, ds=0.02), "time", _cantilever,
                     sides=(lambda g0, g1: g0[0], "natural")),
    ]
}


def scenario(name: str) -> BeamScenario:
    if name not in SCENARIOS:
        raise KeyError(f"unknown beam scenario {name!r}; choose from {', '.join(SCENARIOS)}")
    return SCENARIOS[name]
