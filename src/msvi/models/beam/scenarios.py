"""Named beam scenarios: the seed's Sec. 5 example and its Fig. 5 and Fig. 8 settings, and
two time-stepping problems (a free beam, a cantilever).

Every scenario is built from a *specification*: a plain dictionary of numbers and names
(material, section, gravity, retraction, grid, march direction and solver options, initial
data, sides) that :func:`build` turns into a :class:`BeamScenario`. The command line reads
the same dictionaries from TOML files (validated by :mod:`msvi.config`, documented in
``docs/config.md``), so a built-in scenario and a config file are one thing.

The seed gives geometry, steps and end data but no material. The seed scenarios use steel
(``E = 210 GPa``, ``ν = 0.3``, ``ρ = 7850 kg/m³``) on the 1 cm square section; see
``docs/beam.md`` for what the scheme does with these and other materials.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable

import numpy as np

from ...grid import Grid
from ...lie import Cayley, Exponential, lie_space_stepping, lie_time_stepping, se3
from ...solvers.solution import Solution
from .density import QUADRATURES, Beam
from .end_motion import EndMotion, PoseTable, TwistTable, WindowedTwist
from .reconstruction import Measurements, Truth, add_noise, driven_truth, measure
from .section import CrossSection, Material
from .seed import XI_0, seed_end_motion
from .shapes import advance, from_strain
from .statics import StaticSolution, cantilever_equilibrium

__all__ = ["BeamScenario", "SCENARIOS", "SPECS", "build", "scenario"]

#: The rotation taking the straight beam along ``z`` to a horizontal one along ``-y``.
HORIZONTAL = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
MATERIALS = {"steel": Material.steel, "aluminium": Material.aluminium,
             "rubber": Material.rubber, "polyethylene": Material.polyethylene}
RETRACTIONS = {"cayley": Cayley(se3), "exponential": Exponential(se3)}


@dataclasses.dataclass(frozen=True)
class BeamScenario:
    """A beam, a grid and the data of a march.

    ``direction`` is ``"space"`` (data: the slices ``g[:, 0], g[:, 1]``, natural conditions at
    ``j = 0, N``), ``"time"`` (data: the levels ``g^0, g^1`` and the two side conditions) or
    ``"static"`` (the equilibrium of a cantilever: :meth:`equilibrium`). ``options``: keyword
    arguments of the march (``rtol``, ``max_iter``, ``chunk``, ``forcing``, ``max_halvings``;
    ``load_steps`` of a static solve);
    ``spec``: the specification it was built from (``None`` for one assembled by hand).
    """

    name: str
    description: str
    beam: Beam
    grid: Grid
    direction: str
    data: Callable[[Grid], tuple]
    sides: tuple = ("natural", "natural")
    options: dict = dataclasses.field(default_factory=dict)
    spec: dict | None = None
    driven: DrivenEnd | None = None

    def truth(self, on_level=None) -> Truth:
        """The driven truth of a ``driven-end`` scenario (:func:`driven_truth`)."""
        if self.driven is None or self.driven.motion is None:
            raise ValueError(f"scenario {self.name!r} has no driven truth (initial.kind is not "
                             f"driven-end)")
        d = self.driven
        return driven_truth(self.beam, self.grid, d.motion, refine=d.refine, dt=d.dt,
                            on_level=on_level)

    def measurements(self, truth: Truth | None = None) -> Measurements:
        """What the space march starts from: the truth's end measured with the scenario's
        noise, or the file of a ``measured-end`` scenario (its times checked against the
        grid's)."""
        d = self.driven
        if d is None:
            raise ValueError(f"scenario {self.name!r} does not start from measurements")
        if d.motion is None:
            return measurements_from_file(d.file, self.grid)
        data = measure(self.truth() if truth is None else truth, self.grid)
        if any(d.noise.get(k, 0.0) for k in ("position", "rotation", "strain")):
            data = add_noise(data, self.grid.ds, retraction=self.beam.retraction, **d.noise)
        return data

    def equilibrium(self) -> StaticSolution:
        """The static equilibrium of a ``static`` scenario: the cantilever clamped where the
        initial shape puts its node ``0``, under gravity and the scenario's loads
        (:func:`~msvi.models.beam.statics.cantilever_equilibrium`, ``load_steps`` and the
        tolerances of its options)."""
        if self.direction != "static":
            raise ValueError(f"scenario {self.name!r} is a {self.direction} march, not static")
        clamp = self.data(self.grid)[0][0]
        opts = dict(self.options)
        return cantilever_equilibrium(self.beam, self.grid.A, self.grid.ds, clamp=clamp,
                                      loads=opts.pop("forcing", None), **opts)

    def first_levels(self, data: tuple | None = None) -> tuple:
        """The first two levels of the march, ``data`` or the scenario's own, with each
        prescribed or clamped end at its motion's poses (:meth:`PrescribedEnd.start`: a
        ``ValueError`` naming the key for a motion that does not start at the end)."""
        first, second = self.data(self.grid) if data is None else data
        for side in self.sides:
            if isinstance(side, PrescribedEnd):
                second = side.start(first, second)
        return first, second

    def run(self, data: tuple | None = None, **options) -> Solution:
        """The march from the scenario's data, or from ``data = (first, second)``; a scenario
        of measurements (``driven-end``, ``measured-end``) starts from
        :meth:`measurements` (for ``driven-end``, its truth is computed first). A static
        scenario: :meth:`equilibrium`."""
        if self.direction == "static":
            return self.equilibrium()
        if data is None and self.driven is not None:
            measured = self.measurements()
            data = (measured.g0, measured.g1)
        first, second = self.first_levels(data)
        march = lie_space_stepping if self.direction == "space" else lie_time_stepping
        keys = ("initial", "final") if self.direction == "space" else ("left", "right")
        sides = {k: (v(first, second) if callable(v) else v) for k, v in zip(keys, self.sides)}
        return march(self.beam.lagrangian, self.grid, first, second, **sides,
                     **{**self.options, **options})


@dataclasses.dataclass(frozen=True, eq=False)
class DrivenEnd:
    """The data of a space march measured at the end of a beam: a driven truth (``motion``,
    the truth's ``refine`` and ``dt``, the measurement ``noise``) or, with ``motion = None``,
    the measurement ``file``."""

    motion: EndMotion | None
    refine: int = 1
    dt: float | None = None
    noise: dict = dataclasses.field(default_factory=dict)
    file: str | None = None


def measurements_from_file(path: str, grid: Grid) -> Measurements:
    """The end and the section at ``s = Δs`` read from ``path`` (:mod:`msvi.io.measurements`),
    at exactly the grid's times ``t0 + jΔt`` (to ``1e-9 Δt``)."""
    from ...io.measurements import MeasurementError, read_poses

    t, g = read_poses(path, (0, 1))
    expected = grid.t0 + grid.dt * np.arange(grid.N + 1)
    if t.size != expected.size:
        raise MeasurementError(f"{path}: {t.size} rows of times; the grid (N = {grid.N}) needs "
                               f"N + 1 = {expected.size}, t = {grid.t0:g} .. {expected[-1]:g} s")
    off = np.abs(t - expected) > 1e-9 * grid.dt
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise MeasurementError(f"{path}: row {k + 1}, column t: t = {float(t[k])!r} but the grid's "
                               f"time t_{k} = t0 + {k} dt = {float(expected[k])!r}")
    return Measurements(t, g[:, 0], g[:, 1])


def _motion_from_file(path: str) -> EndMotion:
    from ...io.measurements import read_poses

    t, g = read_poses(path, (0,))
    return PoseTable(t, g[:, 0])


def _material(spec: dict) -> Material:
    spec = dict(spec)
    preset = spec.pop("preset", None)
    if preset is not None:
        if preset not in MATERIALS:
            raise ValueError(f"material.preset must be one of {', '.join(MATERIALS)}, "
                             f"got {preset!r}")
        base = MATERIALS[preset]()
        if not spec:
            return base
        spec.setdefault("E", base.E)
        spec.setdefault("rho", base.rho)
        if "G" not in spec:
            spec.setdefault("nu", base.nu)
        spec.setdefault("name", preset)
    return Material(**spec)


def _section(spec: dict, nu: float) -> CrossSection:
    spec = dict(spec)
    shape = spec.pop("shape")
    if shape == "square":
        return CrossSection.square(spec["side"], nu)
    if shape == "rectangle":
        return CrossSection.rectangle(spec["width"], spec["height"], nu)
    if shape == "circle":
        return CrossSection.circle(spec["radius"], nu)
    if shape == "explicit":
        return CrossSection(**spec)
    raise ValueError(f"section.shape must be square, rectangle, circle or explicit, got {shape!r}")


def _initial(spec: dict, retraction) -> Callable[[Grid], tuple]:
    kind = spec["kind"]
    if kind == "seed-end-motion":
        deviation = float(spec.get("deviation", 1.0))
        return lambda grid: seed_end_motion(grid, deviation)
    if kind == "shape":
        strain = np.asarray(spec.get("strain", [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]), float)
        velocity = np.asarray(spec.get("velocity", [0.0] * 6), float)
        horizontal = spec.get("orientation", "vertical") == "horizontal"

        def data(grid: Grid):
            g0 = from_strain(grid, strain, retraction=retraction)
            if horizontal:
                g0 = np.einsum("ij,ajk->aik", HORIZONTAL, g0)
            if not velocity.any():
                return g0, g0.copy()
            return g0, advance(g0, velocity, grid.dt, retraction=retraction)

        return data
    if kind in ("driven-end", "measured-end"):
        return None     # the scenario's measurements (BeamScenario.measurements)
    raise ValueError(f"initial.kind must be seed-end-motion, shape, driven-end or "
                     f"measured-end, got {kind!r}")


def _driven(spec: dict, grid: Grid) -> DrivenEnd | None:
    kind = spec["kind"]
    if kind == "measured-end":
        return DrivenEnd(None, file=str(spec["file"]))
    if kind != "driven-end":
        return None
    if spec.get("motion_file"):
        motion = _motion_from_file(spec["motion_file"])
    else:
        motion = WindowedTwist(tuple(spec.get("twist", XI_0)), grid.t0 + grid.N * grid.dt,
                               spec.get("window", "sin4"))
    noise = {"position": 0.0, "rotation": 0.0, "strain": 0.0, "seed": 0,
             **spec.get("noise", {})}         # the defaults of the configuration's noise table
    return DrivenEnd(motion, int(spec.get("truth_refine", 1)), spec.get("truth_dt"),
                     {k: noise[k] for k in ("position", "rotation", "strain", "seed")})


#: Beams built so far, by their constants (see :func:`_beam`); the oldest are dropped first.
_BEAMS: dict[tuple, Beam] = {}
_BEAMS_KEPT = 32


def _beam(material: Material, section: CrossSection, gravity: tuple, retraction: str,
          quadrature: str) -> Beam:
    """One :class:`Beam` per set of constants: scenarios built from equal specifications share
    it, and with it the compiled marches and diagnostics (their ``jit`` caches key on the
    density's identity), so that a run resumed, or repeated, in the same process does not
    compile again. A ``Beam`` is immutable, so sharing it changes no result."""
    key = (material, section, gravity, retraction, quadrature)
    beam = _BEAMS.pop(key, None)
    if beam is None:
        beam = Beam(material, section, gravity=gravity, retraction=RETRACTIONS[retraction],
                    quadrature=quadrature)
    _BEAMS[key] = beam                      # the most recent last
    while len(_BEAMS) > _BEAMS_KEPT:
        del _BEAMS[next(iter(_BEAMS))]
    return beam


@dataclasses.dataclass(frozen=True, eq=False)
class PrescribedEnd:
    """The motion of a prescribed end ``node`` (``0``, or ``A`` or ``-1``) at the grid's
    levels, from the file of the configuration key ``key``, or, for a clamped end, its pose
    in the first level: called with the first two levels, the poses ``(N+1, 4, 4)`` or one
    pose ``(4, 4)`` for every level; :meth:`start` makes the first two levels agree with it
    (a clamped end does not move at level 1 with the initial velocity)."""

    key: str
    node: int
    poses_of: Callable[[np.ndarray], np.ndarray]

    def __call__(self, g0, g1) -> np.ndarray:
        return self.poses_of(np.asarray(g0))

    def start(self, g0, g1) -> np.ndarray:
        """The second level with the end at the motion's pose of level 1 (the initial
        velocity moves the other nodes); a first level whose end is not at the motion's
        first pose is refused, naming the key (the end would jump at the first step)."""
        poses = np.asarray(self(g0, g1))
        first, second = (poses, poses) if poses.ndim == 2 else (poses[0], poses[1])
        gap = float(np.abs(np.asarray(g0)[self.node] - first).max())
        if gap > 1e-9 * max(1.0, float(np.abs(first[:3, 3]).max())):
            raise ValueError(f"{self.key}: the motion starts {gap:.3g} (largest entry of the "
                             f"4 x 4 pose) away from where the initial shape puts node "
                             f"{self.node}; start the beam where the motion starts")
        g1 = np.array(g1, dtype=np.float64)
        g1[self.node] = second
        return g1


def _prescribed(path: str, grid: Grid, side: str) -> PrescribedEnd:
    """The motion of a prescribed side from the file ``path`` (:mod:`msvi.io.measurements`):
    the section 0 of a pose CSV file, the first (``left``) or last (``right``) node of a
    NetCDF one, or the body twists of a twist CSV file, integrated (:class:`TwistTable`) from
    the end's pose in the first level at the grid's first time."""
    from ...io.measurements import MeasurementError, is_twist_file, read_poses, read_twists

    key = f"sides.{side}_motion"
    end = grid.A if side == "right" else 0
    try:
        if is_twist_file(path):
            relative = TwistTable(*read_twists(path)).poses(grid.times)
            anchor = np.linalg.inv(relative[0])
            return PrescribedEnd(key, end, lambda g0: g0[end] @ anchor @ relative)
        netcdf = not str(path).lower().endswith(".csv")
        t, g = read_poses(path, (end if netcdf else 0,))
        poses = PoseTable(t, g[:, 0]).poses(grid.times)
    except (MeasurementError, ValueError) as exc:
        raise ValueError(f"{key}: {exc}") from None
    return PrescribedEnd(key, end, lambda g0: poses)


def _side(name: str):
    if name == "natural":
        return "natural"
    if name in ("clamped-first", "clamped-last"):   # the end held where it starts
        side, node = ("left", 0) if name == "clamped-first" else ("right", -1)
        return PrescribedEnd(f"sides.{side}", node, lambda g0: g0[node])
    raise ValueError(f"side must be natural or clamped, got {name!r}")


def _amplitude(table: dict, key: str):
    """The ``Table`` of a load's ``table`` rows or ``table_file`` (CSV ``t``, ``value``)."""
    from .loads import Table
    from ...io.tables import read_table

    if table.get("table") is not None:
        rows = np.asarray(table["table"], float)
        return Table(rows[:, 0], rows[:, 1])
    if table.get("table_file"):
        try:
            t, v = read_table(table["table_file"], "value")
        except ValueError as exc:
            raise ValueError(f"{key}.table_file: {exc}") from None
        return Table(t, v)
    return None


def _loads(loads: dict, damping: dict):
    """The :class:`~msvi.models.beam.loads.BeamLoads` of the ``loads`` and ``damping`` tables
    (``None``: neither loads nor damping)."""
    from .loads import BeamLoads, Damping, DistributedLoad, PointLoad

    point = tuple(PointLoad(int(p["node"]), tuple(p.get("force", (0.0,) * 3)),
                            tuple(p.get("torque", (0.0,) * 3)),
                            p.get("frame", "spatial") == "body",
                            _amplitude(p, f"loads.point.{k}"))
                  for k, p in enumerate(loads.get("point", [])))
    distributed = tuple(DistributedLoad(tuple(p.get("force", (0.0,) * 3)),
                                        tuple(p.get("torque", (0.0,) * 3)),
                                        p.get("frame", "spatial") == "body",
                                        _amplitude(p, f"loads.distributed.{k}"))
                        for k, p in enumerate(loads.get("distributed", [])))
    out = BeamLoads(point, distributed, Damping(damping.get("mass", 0.0),
                                                damping.get("stiffness", 0.0)))
    return None if out.empty else out


def build(spec: dict) -> BeamScenario:
    """The scenario of a specification (see ``docs/config.md`` for every key and unit).

    The optional top-level key ``"quadrature"`` selects the cells of the beam's density:
    ``"triangle"`` (default, the paper's), ``"trapezoidal"``, ``"midpoint"`` or
    ``"time-midpoint"`` (rectangle cells, :mod:`msvi.lie.rectangle`); time stepping accepts
    every choice, space stepping every one but ``"time-midpoint"`` (whose space march is
    refused, :class:`msvi.lie.rectangle_step.RectanglePlan`)."""
    spec = copy.deepcopy(spec)
    material = _material(spec["material"])
    section = _section(spec["section"], material.nu)
    name = spec.get("retraction", "cayley")
    if name not in RETRACTIONS:
        raise ValueError(f"retraction must be one of {', '.join(RETRACTIONS)}, got {name!r}")
    retraction = RETRACTIONS[name]
    quadrature = spec.get("quadrature", "triangle")
    if quadrature not in QUADRATURES:
        raise ValueError(f"quadrature must be one of {', '.join(QUADRATURES)}, got "
                         f"{quadrature!r}")
    gravity = tuple(float(x) for x in spec.get("gravity", (0.0, 0.0, 0.0)))
    beam = _beam(material, section, gravity, name, quadrature)
    grid = Grid(**spec["grid"])
    march = dict(spec.get("march", {}))
    direction = march.pop("direction", "time")
    load_steps = march.pop("load_steps", 1)
    local_solve = march.pop("local_solve", "generic")
    if local_solve not in ("generic", "closed-form"):
        raise ValueError(f"march.local_solve must be 'generic' or 'closed-form', got "
                         f"{local_solve!r}")
    if local_solve == "closed-form":
        if (direction != "time" or quadrature not in ("triangle", "trapezoidal", "time-midpoint")
                or getattr(beam.lagrangian, "closed_form_step", None) is None):
            raise ValueError("march.local_solve = 'closed-form' is the time step of the "
                             "triangle, trapezoidal or time-midpoint cells with the Cayley map; "
                             f"got direction {direction!r}, quadrature {quadrature!r}, "
                             f"retraction {name!r}")
        march["closed_form"] = True
    max_halvings = march.pop("max_halvings", None)
    if max_halvings is not None:
        if direction == "time" and quadrature != "triangle":
            march["max_halvings"] = max_halvings
        elif max_halvings != 0:
            raise ValueError(f"march.max_halvings: failed steps are retaken in parts by the "
                             f"time march on rectangle cells only; got direction "
                             f"{direction!r}, quadrature {quadrature!r}")
    sides = spec.get("sides", {})
    if direction == "space":
        pair = (sides.get("initial", "natural"), sides.get("final", "natural"))
        if pair != ("natural", "natural"):
            raise ValueError(f"space stepping takes natural sides at j = 0, N, got {pair}")
        sides_t = ("natural", "natural")
    else:
        left, right = sides.get("left", "natural"), sides.get("right", "natural")
        sides_t = (_prescribed(sides["left_motion"], grid, "left") if left == "prescribed"
                   else _side("clamped-first" if left == "clamped" else left),
                   _prescribed(sides["right_motion"], grid, "right") if right == "prescribed"
                   else _side("clamped-last" if right == "clamped" else right))
        forcing = _loads(spec.get("loads", {}), spec.get("damping", {}))
        if forcing is not None:
            march["forcing"] = forcing
    if direction == "static":
        for key in ("chunk",):
            march.pop(key, None)
        march["load_steps"] = int(load_steps)
    driven = _driven(spec["initial"], grid) if direction == "space" else None
    return BeamScenario(spec["name"], spec.get("description", ""), beam, grid, direction,
                        _initial(spec["initial"], retraction), sides_t, march, spec, driven)


def _seed_spec(name, description, N, A, dt, ds, deviation=1.0, driven=False,
               nodes=None, times=None) -> dict:
    initial = ({"kind": "driven-end", "twist": [float(x) for x in XI_0], "window": "sin4"}
               if driven else {"kind": "seed-end-motion", "deviation": deviation})
    spec = {"name": name, "description": description, "model": "beam",
            "material": {"preset": "steel"}, "section": {"shape": "square", "side": 0.01},
            "gravity": [0.0, 0.0, 0.0], "retraction": "cayley",
            "grid": {"N": N, "A": A, "dt": dt, "ds": ds},
            "march": {"direction": "space"}, "initial": initial,
            "sides": {"initial": "natural", "final": "natural"}}
    if nodes is not None or times is not None:
        spec["output"] = {k: v for k, v in (("nodes", nodes), ("times", times)) if v is not None}
    return spec


#: the seed's Figs. 4 and 6: the nodes s = 13, 23, 31, 40 Δs and the snapshot times [s]
SEED_NODES = [13, 23, 31, 40]
SEED_TIMES = [0.1, 0.6, 1.25, 1.4, 1.45, 1.95]

def _rubber_spec(name, description, N, A, dt, ds, initial, sides, gravity) -> dict:
    return {"name": name, "description": description, "model": "beam",
            "material": {"preset": "rubber"}, "section": {"shape": "square", "side": 0.01},
            "gravity": list(gravity), "retraction": "cayley",
            "grid": {"N": N, "A": A, "dt": dt, "ds": ds},
            "march": {"direction": "time", "chunk": 256}, "initial": initial, "sides": sides}


#: the steel cantilever of the stiff problems: 0.8 m, 1 cm square, 80 elements, horizontal
STEEL_EI = 210e9 * 0.01**4 / 12


def _static_spec() -> dict:
    force = -5.0 * STEEL_EI / 0.8**2        # F L²/(E I) = 5: a large deflection
    return {"name": "static-cantilever",
            "description": "steel cantilever (0.8 m, 1 cm square, 80 elements) in static "
                           "equilibrium under gravity and a dead tip force with FL^2/EI = 5, "
                           "in 4 load steps",
            "model": "beam", "material": {"preset": "steel"},
            "section": {"shape": "square", "side": 0.01}, "gravity": [0.0, 0.0, -9.81],
            "retraction": "cayley", "grid": {"N": 2, "A": 80, "dt": 1.0, "ds": 0.01},
            "march": {"direction": "static", "load_steps": 4},
            "initial": {"kind": "shape", "orientation": "horizontal"},
            "sides": {"left": "clamped", "right": "natural"},
            "loads": {"point": [{"node": 80, "force": [0.0, 0.0, force]}]}}


SPECS: dict[str, dict] = {s["name"]: s for s in [
    _seed_spec("seed-beam", "Sec. 5, end to end: steel, L = 0.8 m, 1 cm square, T = 2 s, "
               "ds = 0.02, dt = 0.04; the end s = 0 driven with the seed's twist xi_0 times "
               "sin^4(pi t/T) (at rest at t = 0, T, as the zero-momentum conditions ask), a "
               "time-stepping truth, then space stepping from the measured motion and strain of "
               "the end", 50, 40, 0.04, 0.02, driven=True, nodes=SEED_NODES, times=SEED_TIMES),
    _seed_spec("seed-beam-long", "as seed-beam over t^N = 150 dt = 6 s (Fig. 5)", 150, 40,
               0.04, 0.02, driven=True, nodes=[40]),
    _seed_spec("seed-fig8-L3", "Fig. 8 left: ds = 0.01, dt = 0.1105, L = 3 m, driven as "
               "seed-beam", 18, 300, 0.1105, 0.01, driven=True),
    _seed_spec("seed-fig8-L6", "Fig. 8 right: ds = 0.02, dt = 0.2291047, L = 6 m, driven as "
               "seed-beam", 9, 300, 0.2291047, 0.02, driven=True),
    _seed_spec("seed-beam-literal", "Sec. 5 with the seed's end data exactly as stated "
               "(constant twists xi_0, xi_1; an end shear of about 1.4 by t = 1.36 s): fails at "
               "(j, a) = (34, 2), docs/beam.md", 50, 40, 0.04, 0.02, nodes=SEED_NODES,
               times=SEED_TIMES),
    _seed_spec("seed-beam-gentle", "seed-beam-literal with 1% of the non-rigid part of the end "
               "motion: a setting that completes", 50, 40, 0.04, 0.02, deviation=0.01),
    _rubber_spec("free-beam", "rubber beam, free ends, no gravity, released bent and twisted "
                 "with a spin; dt = 1e-4, 2000 steps", 2000, 40, 1e-4, 0.02,
                 {"kind": "shape", "strain": [2.0, 0.0, 1.0, 0.0, 0.0, 1.0],
                  "velocity": [0.0, 0.0, 3.0, 0.1, 0.0, 0.0], "orientation": "vertical"},
                 {"left": "natural", "right": "natural"}, (0.0, 0.0, 0.0)),
    _rubber_spec("cantilever", "horizontal rubber cantilever clamped at s = 0, falling under "
                 "gravity from rest; dt = 1e-4, 3000 steps", 3000, 40, 1e-4, 0.02,
                 {"kind": "shape", "strain": [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
                  "velocity": [0.0] * 6, "orientation": "horizontal"},
                 {"left": "clamped", "right": "natural"}, (0.0, 0.0, -9.81)),
    _static_spec(),
]}

SCENARIOS: dict[str, BeamScenario] = {name: build(spec) for name, spec in SPECS.items()}


def scenario(name: str) -> BeamScenario:
    if name not in SCENARIOS:
        raise KeyError(f"unknown beam scenario {name!r}; choose from {', '.join(SCENARIOS)}")
    return SCENARIOS[name]
