"""Plain descriptions of the marches whose stability is analysed.

A :class:`Problem` names a model, the marching direction, the grid and the reference solution
about which the scheme is linearized:

* scalar models (``wave``, ``klein-gordon``, ``sine-gordon``): the constant state
  ``φ̄ = state`` (it must satisfy ``V'(φ̄) = 0``);
* ``beam`` (Sec. 5, (5.1)): the uniform beam with strain ``η̄ = strain`` (default
  ``E6 = (0,0,0,0,0,1)``, straight and unstressed) and velocity ``ξ̄ = velocity`` (default at
  rest), no gravity.

``sides`` are the conditions on the two sides the march does not cross (``a = 0, A`` for time
stepping, ``j = 0, N`` for space stepping): ``"natural"`` or ``"prescribed"``.

``quadrature`` is the discretization of the scalar models (:mod:`msvi.quadrature`): the
paper's triangles (``"triangle"``, the default) or rectangle cells (``"trapezoidal"``,
``"midpoint"``: the box scheme; docs/rectangle.md). The beam is analysed on triangles.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from ..grid import Cell, Grid
from ..quadrature import QUADRATURES, cell_of

__all__ = ["Problem", "MODELS", "MATERIALS", "BUILTIN", "builtin", "from_beam_scenario"]

MODELS = ("wave", "klein-gordon", "sine-gordon", "beam")
MATERIALS = ("steel", "aluminium", "polyethylene", "rubber")
DIRECTIONS = ("time", "space")


@dataclasses.dataclass(frozen=True)
class Problem:
    """One march: model, direction, grid ``(N, A, dt, ds)``, reference and sides.

    ``c``: wave speed of the scalar models (sine-Gordon has ``c = 1``); ``mass``: the
    Klein-Gordon mass (``V = m² φ²/2``); ``material``: a name of :data:`MATERIALS`;
    ``section``: the side of the square cross-section [m]; ``quadrature``: one of
    :data:`msvi.quadrature.QUADRATURES` (scalar models).
    """

    model: str
    direction: str
    dt: float
    ds: float
    N: int
    A: int
    c: float = 1.0
    mass: float = 1.0
    state: float = 0.0
    material: str = "steel"
    section: float = 0.01
    strain: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    velocity: tuple = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sides: tuple = ("natural", "natural")
    name: str = ""
    quadrature: str = "triangle"

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"unknown model {self.model!r}; choose from {', '.join(MODELS)}")
        if self.direction not in DIRECTIONS:
            raise ValueError(f"direction must be 'time' or 'space', got {self.direction!r}")
        for key in ("dt", "ds", "c", "section"):
            x = float(getattr(self, key))
            if not math.isfinite(x) or x <= 0:
                raise ValueError(f"{key} must be positive and finite, got {key}={x!r}")
            object.__setattr__(self, key, x)
        for key in ("N", "A"):
            v = getattr(self, key)
            if int(v) != v or int(v) < 2:
                raise ValueError(f"{key} must be an integer >= 2, got {key}={v!r}")
            object.__setattr__(self, key, int(v))
        if self.model == "beam" and self.material not in MATERIALS:
            raise ValueError(f"unknown material {self.material!r}; choose from "
                             f"{', '.join(MATERIALS)}")
        sides = tuple(str(s).lower() for s in self.sides)
        if len(sides) != 2 or any(s not in ("natural", "prescribed") for s in sides):
            raise ValueError(f"sides must be two of 'natural', 'prescribed', got {self.sides!r}")
        object.__setattr__(self, "sides", sides)
        if self.quadrature not in QUADRATURES:
            raise ValueError(f"unknown quadrature {self.quadrature!r}; choose from "
                             f"{', '.join(QUADRATURES)}")
        if self.model == "beam" and self.quadrature != "triangle":
            raise ValueError(f"the beam is analysed on triangles only, got "
                             f"quadrature={self.quadrature!r}")
        object.__setattr__(self, "strain", tuple(float(x) for x in self.strain))
        object.__setattr__(self, "velocity", tuple(float(x) for x in self.velocity))
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "state", float(self.state))

    # -- derived ---------------------------------------------------------------------------

    @property
    def grid(self) -> Grid:
        return Grid(N=self.N, A=self.A, dt=self.dt, ds=self.ds)

    @property
    def cell(self) -> Cell:
        """The cell of the density: :data:`msvi.grid.TRIANGLE` or :data:`msvi.grid.RECTANGLE`."""
        return cell_of(self.quadrature)

    @property
    def is_lie(self) -> bool:
        return self.model == "beam"

    @property
    def steps(self) -> int:
        """Steps of the march: ``N - 1`` (time) or ``A - 1`` (space), from two levels."""
        return (self.N if self.direction == "time" else self.A) - 1

    @property
    def transverse(self) -> int:
        """Intervals of the transverse direction: ``A`` (time stepping) or ``N``."""
        return self.A if self.direction == "time" else self.N

    def replace(self, **changes) -> Problem:
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """The fields; ``quadrature`` only where it is not the default ``"triangle"`` (so the
        specifications of maps written before it existed stay the same)."""
        out = dataclasses.asdict(self)
        if out["quadrature"] == "triangle":
            del out["quadrature"]
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Problem:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown problem keys {unknown}; known: {sorted(known)}")
        data = dict(data)
        for key in ("strain", "velocity", "sides"):
            if key in data:
                data[key] = tuple(data[key])
        return cls(**data)

    def lagrangian(self):
        """The density: a :class:`msvi.DiscreteLagrangian` or a :class:`msvi.lie.LieLagrangian`."""
        return _lagrangian(self.model, self.c, self.mass, self.material, self.section,
                           self.quadrature)

    def beam(self):
        if not self.is_lie:
            raise ValueError(f"model {self.model!r} is not a beam")
        return _beam(self.material, self.section)

    def wave_speeds(self) -> dict:
        """The characteristic speeds of the linearized model [length/time]."""
        if self.is_lie:
            return self.beam().wave_speeds
        return {"c": self.c if self.model != "sine-gordon" else 1.0}


@functools.lru_cache(maxsize=None)
def _beam(material: str, side: float):
    from ..models.beam import Beam, CrossSection, Material

    mat = getattr(Material, material)()
    return Beam(mat, CrossSection.square(side, mat.nu))


@functools.lru_cache(maxsize=None)
def _lagrangian(model: str, c: float, mass: float, material: str, section: float,
                quadrature: str = "triangle"):
    from ..models import klein_gordon, sine_gordon, wave

    if model == "wave":
        return wave(c, quadrature)
    if model == "klein-gordon":
        return klein_gordon(c=c, mass=mass, quadrature=quadrature)
    if model == "sine-gordon":
        return sine_gordon(quadrature)
    return _beam(material, section).lagrangian


def from_beam_scenario(name: str) -> Problem:
    """A beam scenario of :data:`msvi.models.beam.scenarios.SCENARIOS` as a problem: its
    grid, direction and sides, its material and section, linearized about the straight
    unstressed beam at rest (the seed's end motion is a large rigid motion; the scheme's
    stability is that of small perturbations of the beam it moves)."""
    from ..models.beam.scenarios import scenario

    sc = scenario(name)
    mat = sc.beam.material.name
    if mat not in MATERIALS:
        raise ValueError(f"scenario {name!r} uses the material {mat!r}, not one of {MATERIALS}")
    sides = tuple("natural" if (isinstance(s, str) and s == "natural") else "prescribed"
                  for s in sc.sides)
    side = float(np.sqrt(sc.beam.section.A))
    g = sc.grid
    return Problem("beam", sc.direction, g.dt, g.ds, g.N, g.A, material=mat, section=side,
                   sides=sides, name=name)


#: built-in scalar problems (beam scenarios are added by :func:`builtin`)
BUILTIN = {
    "wave": Problem("wave", "time", dt=0.045, ds=0.05, N=200, A=40, c=1.0, name="wave"),
    "wave-space": Problem("wave", "space", dt=0.055, ds=0.05, N=40, A=200, c=1.0,
                          name="wave-space"),
    "sine-gordon-kink": Problem("sine-gordon", "time", dt=0.05, ds=0.1, N=400, A=200,
                                state=0.0, name="sine-gordon-kink"),
}


def builtin(name: str) -> Problem:
    """A built-in problem by name: :data:`BUILTIN` or a beam scenario."""
    if name in BUILTIN:
        return BUILTIN[name]
    from ..models.beam.scenarios import SCENARIOS

    if name in SCENARIOS:
        return from_beam_scenario(name)
    raise KeyError(f"unknown scenario {name!r}; choose from "
                   f"{', '.join([*BUILTIN, *SCENARIOS])}")
