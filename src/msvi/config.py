"""Run configurations: the TOML files that ``msvi run`` accepts, validated before any work.

A configuration is a TOML document with a ``model`` key (``"beam"``, ``"sine-gordon"`` or
``"wave"``) and the tables of that model; ``docs/config.md`` lists every key with its units.
It is validated against the schema below (pydantic): unknown keys, wrong types and values
out of range are all reported at once, each with its dotted path (``grid.dt``) and the
reason, as a :class:`ConfigError`, before anything is computed. Each built-in scenario is
such a configuration (``msvi scenario show NAME`` prints it), so ::

    msvi scenario show cantilever > my.toml     # edit, then
    msvi run my.toml

Numbers are SI: metres, seconds, kilograms, pascals.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Literal, Union

import tomli_w
from pydantic import (AfterValidator, BaseModel, ConfigDict, Field, TypeAdapter,
                      ValidationError, model_validator)

__all__ = ["ConfigError", "Config", "BeamConfig", "ScalarConfig", "builtin_configs",
           "builtin_config", "load_config", "parse_config", "resolve", "as_dict", "to_toml", "build"]


class ConfigError(ValueError):
    """A configuration that cannot be run; ``problems`` lists ``(dotted path, reason)``."""

    def __init__(self, problems: list[tuple[str, str]], source: str = "config"):
        self.problems = problems
        self.source = source
        lines = [f"{path}: {reason}" if path else reason for path, reason in problems]
        super().__init__(f"{source}: " + "; ".join(lines))


Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Twist = Annotated[list[Finite], Field(min_length=6, max_length=6)]


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


#: the largest configuration file read [bytes], and the deepest nesting of its tables/arrays
MAX_CONFIG_BYTES = 1 << 20
MAX_CONFIG_DEPTH = 32
#: the largest magnitude of a grid coordinate (``t0 + N dt``, ``s0 + A ds``): products and
#: squares of the coordinates in the outputs stay finite
MAX_COORDINATE = 1e150


def _check_name(name: str) -> str:
    """A run's name is one folder name inside the output root: no separators, no ``..``."""
    if not 1 <= len(name) <= 200:
        raise ValueError(f"must have 1 to 200 characters (got {len(name)})")
    bad = [c for c in ("/", "\\", "\0") if c in name]
    if bad or name in (".", "..") or name.startswith(".") or name != name.strip():
        raise ValueError(f"must be a plain folder name (no '/', no leading '.', no '..', no "
                         f"surrounding spaces), got {name!r}")
    if any(ord(c) < 32 for c in name):
        raise ValueError(f"must not hold control characters, got {name!r}")
    return name


class GridTable(_Table):
    """The spacetime grid (Sec. 3.1.1): ``N`` time steps of ``dt`` [s], ``A`` space steps of
    ``ds`` [m], origin ``(t0, s0)``."""

    N: Annotated[int, Field(ge=2)]
    A: Annotated[int, Field(ge=2)]
    dt: Positive
    ds: Positive
    t0: Finite = 0.0
    s0: Finite = 0.0

    @model_validator(mode="after")
    def _representable(self):
        """The coordinates of every node are finite and distinct: ``t0 + N dt`` and
        ``s0 + A ds`` within ``±MAX_COORDINATE``, and one step moves the coordinate."""
        for origin, step, count, o, d, n in ((self.t0, self.dt, self.N, "t0", "dt", "N"),
                                             (self.s0, self.ds, self.A, "s0", "ds", "A")):
            end = abs(origin) + count * step
            if not end <= MAX_COORDINATE:
                raise ValueError(f"{o} + {n} {d} = {origin!r} + {count} x {step!r} is beyond "
                                 f"{MAX_COORDINATE:g}: the coordinates would overflow")
            if origin + step == origin or (origin + count * step) - step == origin + count * step:
                raise ValueError(f"{d} = {step!r} is below the resolution of the coordinates "
                                 f"near {o} = {origin!r}: the nodes would coincide")
        return self


class MarchTable(_Table):
    """The march: direction, the local Newton tolerance and iteration cap, and ``chunk``:
    the steps per compiled call, which is also the checkpoint interval of time stepping."""

    direction: Literal["time", "space"] = "time"
    rtol: Annotated[float, Field(gt=0, lt=1e-2)] = 1e-12
    max_iter: Annotated[int, Field(ge=1, le=1000)] = 25
    chunk: Annotated[int, Field(ge=1, le=1_000_000)] = 256


class BeamMarchTable(MarchTable):
    """The beam's march: as :class:`MarchTable`, with ``direction = "static"`` for the static
    equilibrium of a cantilever (msvi.models.beam.statics: Newton's method in the strains
    with ``load_steps`` equal load steps, each bisected when it fails), and
    ``local_solve``: ``"closed-form"`` for the beam's closed-form local solve of time
    stepping with the Cayley map on triangles
    (:class:`msvi.models.beam.cayley_step.CayleyBeamStep`) or trapezoidal rectangles
    (:class:`msvi.models.beam.trapezoidal_step.CayleyTrapezoidalBeamStep`), or its
    closed-form cells of the banded level solve on time-midpoint rectangles
    (:class:`msvi.models.beam.midpoint_cells.CayleyTimeMidpointBeamCells`), the same
    equations, several times faster; ``"generic"`` for the Newton solve with automatic
    differentiation. ``max_halvings``: how often a failed step of the time march on
    rectangle cells is halved before the run is reported as failed (default: 3 on the
    midpoint and time-midpoint cells, 0 on the trapezoidal;
    :func:`msvi.lie.rectangle_marching.rectangle_time_stepping`)."""

    direction: Literal["time", "space", "static"] = "time"
    local_solve: Literal["generic", "closed-form"] = "generic"
    load_steps: Annotated[int, Field(ge=1, le=10_000)] = 1
    max_halvings: Annotated[int, Field(ge=0, le=10)] | None = None


class MaterialTable(_Table):
    """A preset (``steel``, ``aluminium``, ``rubber``, ``polyethylene``), optionally with some
    of its constants overridden, or all of ``E`` [Pa], ``rho`` [kg/m³] and one of ``nu`` or
    ``G`` [Pa]."""

    preset: Literal["steel", "aluminium", "rubber", "polyethylene"] | None = None
    E: Positive | None = None
    rho: Positive | None = None
    nu: Annotated[float, Field(gt=-1.0, le=0.5)] | None = None
    G: Positive | None = None
    name: str | None = None

    @model_validator(mode="after")
    def _complete(self):
        if self.nu is not None and self.G is not None:
            raise ValueError("give at most one of nu and G")
        if self.preset is None:
            missing = [k for k in ("E", "rho") if getattr(self, k) is None]
            if self.nu is None and self.G is None:
                missing.append("nu or G")
            if missing:
                raise ValueError(f"without a preset, give {', '.join(missing)}")
        return self


class SquareSection(_Table):
    shape: Literal["square"]
    side: Positive


class RectangleSection(_Table):
    shape: Literal["rectangle"]
    width: Positive    # along d1
    height: Positive   # along d2


class CircleSection(_Table):
    shape: Literal["circle"]
    radius: Positive


class ExplicitSection(_Table):
    shape: Literal["explicit"]
    A: Positive
    I1: Positive
    I2: Positive
    It: Positive
    k1: Positive = 5.0 / 6.0
    k2: Positive = 5.0 / 6.0


Section = Annotated[Union[SquareSection, RectangleSection, CircleSection, ExplicitSection],
                    Field(discriminator="shape")]


class SeedEndMotion(_Table):
    """The seed's end data (Sec. 5); ``deviation`` scales the non-rigid part of ``ξ_1``."""

    kind: Literal["seed-end-motion"]
    deviation: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 1.0


class ShapeInitial(_Table):
    """A beam of constant ``strain`` (Ω1..3 [1/m], Γ1..3 [1]) given the uniform body
    velocity ``velocity`` (ω1..3 [1/s], v1..3 [m/s]); ``orientation`` ``vertical`` (along
    +z) or ``horizontal`` (along -y)."""

    kind: Literal["shape"]
    strain: Twist = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    velocity: Twist = [0.0] * 6
    orientation: Literal["vertical", "horizontal"] = "vertical"


class NoiseTable(_Table):
    """Gaussian measurement noise (standard deviations): ``position`` [m] on each coordinate of
    both measured sections, ``rotation`` [rad] on each body-frame rotation angle, ``strain``
    [1/m, 1] on each component of the end strain; ``seed`` of the generator."""

    position: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    rotation: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    strain: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.0
    seed: Annotated[int, Field(ge=0)] = 0


class DrivenEnd(_Table):
    """Space stepping from what a sensor measures at the end ``s = 0`` of a driven beam
    (docs/beam.md): a truth is computed by time stepping the beam at rest whose end moves with
    the body ``twist`` (ω1..3 [1/s], v1..3 [m/s]) times the ``window`` (``sin4``:
    ``sin⁴(πt/T)``, ``sin2``: ``sin²(πt/T)``, both starting and ending at rest; ``none``:
    constant), or with the poses of
    ``motion_file`` (CSV or NetCDF, docs/config.md), free at ``s = L``; the measurements are
    the end and the section at ``s = Δs`` at the grid's times, with ``noise``. ``truth_refine``:
    the truth's elements per element of the grid; ``truth_dt`` [s]: its time step (default
    0.8 of the explicit bound)."""

    kind: Literal["driven-end"]
    twist: Twist = [0.0, -0.85, 0.0, 0.0, -0.1, 0.0]
    window: Literal["sin2", "sin4", "none"] = "sin4"
    motion_file: str | None = None
    truth_refine: Annotated[int, Field(ge=1, le=64)] = 1
    truth_dt: Positive | None = None
    noise: NoiseTable = NoiseTable()


class MeasuredEnd(_Table):
    """Space stepping from measurements read from ``file`` (CSV or NetCDF, docs/config.md):
    the poses of the end ``s = 0`` and of the section at ``s = Δs`` at the grid's times."""

    kind: Literal["measured-end"]
    file: str


BeamInitial = Annotated[Union[SeedEndMotion, ShapeInitial, DrivenEnd, MeasuredEnd],
                        Field(discriminator="kind")]
SPACE_DATA = ("seed-end-motion", "driven-end", "measured-end")


class BeamSides(_Table):
    """Time stepping: ``left`` (``a = 0``) and ``right`` (``a = A``), ``natural`` (zero
    traction (4.8)), ``clamped`` (held where it starts) or ``prescribed`` (moved through the
    poses of ``left_motion`` / ``right_motion``: a CSV file of one section's poses, a
    NetCDF ``solution.nc``, whose first or last node is read, or a CSV file of the end's
    body twists, integrated from its pose at the start; docs/config.md). Space
    stepping: ``initial`` and ``final`` (``j = 0, N``), natural only (zero momentum (4.9))."""

    left: Literal["natural", "clamped", "prescribed"] | None = None
    right: Literal["natural", "clamped", "prescribed"] | None = None
    left_motion: str | None = None
    right_motion: str | None = None
    initial: Literal["natural"] | None = None
    final: Literal["natural"] | None = None

    @model_validator(mode="after")
    def _motions(self):
        for side in ("left", "right"):
            kind, motion = getattr(self, side), getattr(self, f"{side}_motion")
            if kind == "prescribed" and not motion:
                raise ValueError(f"{side} = 'prescribed' needs {side}_motion, the file of its "
                                 f"poses or twists")
            if motion and kind != "prescribed":
                raise ValueError(f"{side}_motion is the motion of a prescribed side: give "
                                 f"{side} = 'prescribed'")
        return self


def _increasing_rows(rows: list[list[float]]) -> list[list[float]]:
    for k in range(1, len(rows)):
        if not rows[k][0] > rows[k - 1][0]:
            raise ValueError(f"row {k} (from 0): the times must increase strictly, got "
                             f"t = {rows[k][0]!r} after {rows[k - 1][0]!r}")
    return rows


TableRows = Annotated[list[Annotated[list[Finite], Field(min_length=2, max_length=2)]],
                      Field(min_length=1), AfterValidator(_increasing_rows)]


class _LoadTable(_Table):
    force: Vector3 = [0.0, 0.0, 0.0]
    torque: Vector3 = [0.0, 0.0, 0.0]
    frame: Literal["spatial", "body"] = "spatial"
    table: TableRows | None = None
    table_file: str | None = None

    @model_validator(mode="after")
    def _one_table(self):
        if self.table is not None and self.table_file is not None:
            raise ValueError("give at most one of table and table_file")
        return self


class PointLoadTable(_LoadTable):
    """A force ``force`` [N] and a torque ``torque`` [N m] at the node ``node`` (``0..A``),
    fixed in space (``frame = "spatial"``: a dead load) or in the node's body frame
    (``"body"``: a follower load), times the amplitude of ``table`` (rows ``[t, value]``,
    ``t`` [s] increasing, interpolated linearly, held at the end values) or of
    ``table_file`` (a CSV file with the columns ``t`` [s] and ``value``); constant without
    either."""

    node: Annotated[int, Field(ge=0)]


class DistributedLoadTable(_LoadTable):
    """A force [N/m] and a torque [N m/m] per unit length along the whole beam, ``frame`` and
    amplitude as for a point load."""


class LoadsTable(_Table):
    """The loads besides gravity (time stepping): ``point`` and ``distributed`` lists of
    tables (``[[loads.point]]`` in TOML)."""

    point: Annotated[list[PointLoadTable], Field(max_length=64)] = []
    distributed: Annotated[list[DistributedLoadTable], Field(max_length=16)] = []


NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class DampingTable(_Table):
    """Rayleigh damping ``α M + β K`` (time stepping): ``mass`` ``α`` [1/s] on the velocities
    and ``stiffness`` ``β`` [s] on the strain rates (Kelvin–Voigt), numbers or six factors
    (angular first). A mode of frequency ``ω`` gets the damping ratio ``α/(2ω) + βω/2``."""

    mass: NonNegative | Annotated[list[NonNegative], Field(min_length=6, max_length=6)] = 0.0
    stiffness: NonNegative | Annotated[list[NonNegative],
                                       Field(min_length=6, max_length=6)] = 0.0


class OutputTable(_Table):
    """``paraview_stride``: every how many levels a ParaView frame is written (0: about 50
    frames in all); ``nodes``: the nodes ``a`` whose trajectories are drawn (default four
    spread to the free end); ``times`` [s]: the times of the snapshots (default evenly
    spread)."""

    paraview_stride: Annotated[int, Field(ge=0)] = 0
    nodes: Annotated[list[Annotated[int, Field(ge=0)]], Field(max_length=12)] | None = None
    times: Annotated[list[Finite], Field(max_length=12)] | None = None


class BeamConfig(_Table):
    """A geometrically exact beam in SE(3) (Sec. 5). ``quadrature``: the cells of the
    discrete density, the paper's triangles or rectangles with the trapezoidal, the
    midpoint or the time-midpoint rule (:mod:`msvi.lie.rectangle`)."""

    model: Literal["beam"]
    name: Annotated[str, AfterValidator(_check_name)] = "beam"
    description: str = ""
    material: MaterialTable
    section: Section
    gravity: Vector3 = [0.0, 0.0, 0.0]
    retraction: Literal["cayley", "exponential"] = "cayley"
    quadrature: Literal["triangle", "trapezoidal", "midpoint", "time-midpoint"] = "triangle"
    grid: GridTable
    march: BeamMarchTable = BeamMarchTable()
    initial: BeamInitial
    sides: BeamSides = BeamSides()
    loads: LoadsTable = LoadsTable()
    damping: DampingTable = DampingTable()
    output: OutputTable = OutputTable()

    @model_validator(mode="after")
    def _consistent(self):
        space = self.march.direction == "space"
        if space and (self.loads.point or self.loads.distributed):
            raise ValueError("loads act in time stepping: space stepping takes none")
        if space and (self.damping.mass or self.damping.stiffness):
            raise ValueError("damping acts in time stepping: space stepping takes none")
        held = {0: self.sides.left, self.grid.A: self.sides.right}
        for k, load in enumerate(self.loads.point):
            if load.node > self.grid.A:
                raise ValueError(f"loads.point.{k}.node: node {load.node} is beyond the last "
                                 f"node A = {self.grid.A}")
            if held.get(load.node) in ("clamped", "prescribed"):
                raise ValueError(f"loads.point.{k}.node: node {load.node} is "
                                 f"{held[load.node]}: a load there does no work")
        if self.march.direction == "static":
            return self._static()
        if space and self.initial.kind not in SPACE_DATA:
            raise ValueError("space stepping starts from end data: initial.kind must be "
                             "one of " + ", ".join(SPACE_DATA))
        if not space and self.initial.kind in SPACE_DATA:
            raise ValueError("time stepping starts from a shape: initial.kind must be shape")
        if space and self.quadrature == "time-midpoint":
            raise ValueError("quadrature: the space march of time-midpoint cells is not "
                             "run (it marches the space-midpoint cell, whose level solve "
                             "amplifies the checkerboard: docs/rectangle_lie.md); use "
                             "trapezoidal or midpoint cells for space stepping")
        if space and (self.sides.left or self.sides.right):
            raise ValueError("space stepping has sides initial/final, not left/right")
        if not space and (self.sides.initial or self.sides.final):
            raise ValueError("time stepping has sides left/right, not initial/final")
        if self.initial.kind == "shape":
            _admissible_shape(self.initial, self.grid)
        return self

    def _static(self):
        """A static solve: the cantilever (left clamped, right natural) from the straight
        beam at rest (``initial.kind = "shape"`` with the default strain and no velocity; its
        ``orientation`` places the clamp), constant loads, no damping."""
        if self.initial.kind != "shape":
            raise ValueError("a static solve starts from the straight beam: initial.kind must "
                             "be shape")
        if (list(self.initial.strain) != [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
                or any(self.initial.velocity)):
            raise ValueError("a static solve starts from the straight beam at rest: leave "
                             "initial.strain and initial.velocity at their defaults")
        if self.sides.left != "clamped" or (self.sides.right or "natural") != "natural":
            raise ValueError("a static solve is of a cantilever: sides.left = 'clamped', "
                             "sides.right = 'natural'")
        if self.damping.mass or self.damping.stiffness:
            raise ValueError("damping: a static equilibrium does not depend on damping; "
                             "remove the damping table")
        for kind in ("point", "distributed"):
            for k, load in enumerate(getattr(self.loads, kind)):
                if load.table is not None or load.table_file is not None:
                    raise ValueError(f"loads.{kind}.{k}: a static solve takes constant loads "
                                     f"(march.load_steps ramps them); remove its table")
        return self


def _admissible_shape(initial: ShapeInitial, grid: GridTable) -> None:
    """The admissible initial data of time stepping (docs/safety.md): a positive stretch
    ``Γ3 > 0`` (``Γ3 <= 0`` turns the section inside out), and less than a half turn of the
    section per element (``Δs |Ω| < π``) and per step (``Δt |ω| < π``), inside the domain of
    the retraction's inverse on SO(3)."""
    gamma3 = initial.strain[5]
    if not gamma3 > 0:
        raise ValueError(f"initial.strain: the stretch Gamma3 = strain[5] must be > 0 (a "
                         f"section turned inside out otherwise), got {gamma3!r}")
    turn = grid.ds * math.sqrt(sum(x * x for x in initial.strain[:3]))
    if not turn < math.pi:
        raise ValueError(f"initial.strain: the section turns by ds |Omega| = {turn:.4g} rad "
                         f"per element, not below pi: outside the domain of the rotation's "
                         f"retraction (refine grid.ds or reduce the curvature)")
    spin = grid.dt * math.sqrt(sum(x * x for x in initial.velocity[:3]))
    if not spin < math.pi:
        raise ValueError(f"initial.velocity: the section turns by dt |omega| = {spin:.4g} rad "
                         f"per step, not below pi: outside the domain of the rotation's "
                         f"retraction (reduce grid.dt or the angular velocity)")


class FieldTable(_Table):
    """``c``: the wave speed [m/s] of the wave equation."""

    c: Positive = 1.0


class KinkInitial(_Table):
    kind: Literal["kink"]
    velocity: Annotated[float, Field(gt=-1.0, lt=1.0)] = 0.0
    position: Finite = 0.0


class PulseInitial(_Table):
    kind: Literal["pulse"]
    centre: Finite
    width: Positive


class ScalarSides(_Table):
    """``exact`` (the exact solution's values prescribed) or ``natural``."""

    left: Literal["exact", "natural"] | None = None
    right: Literal["exact", "natural"] | None = None
    initial: Literal["exact", "natural"] | None = None
    final: Literal["exact", "natural"] | None = None


class ScalarConfig(_Table):
    """A scalar field with an exact solution: the sine-Gordon kink or a wave pulse."""

    model: Literal["sine-gordon", "wave"]
    name: Annotated[str, AfterValidator(_check_name)] = "scalar"
    description: str = ""
    quadrature: Literal["triangle", "trapezoidal", "midpoint", "time-midpoint"] = "triangle"
    field: FieldTable = FieldTable()
    grid: GridTable
    march: MarchTable = MarchTable()
    initial: Annotated[Union[KinkInitial, PulseInitial], Field(discriminator="kind")]
    sides: ScalarSides = ScalarSides()
    output: OutputTable = OutputTable()

    @model_validator(mode="after")
    def _consistent(self):
        wanted = {"sine-gordon": "kink", "wave": "pulse"}[self.model]
        if self.initial.kind != wanted:
            raise ValueError(f"a {self.model} run starts from initial.kind = {wanted!r}")
        if self.model == "sine-gordon" and self.field.c != 1.0:
            raise ValueError("the sine-Gordon scenario is written in units with c = 1")
        return self


Config = Annotated[Union[BeamConfig, ScalarConfig], Field(discriminator="model")]
_ADAPTER = TypeAdapter(Config)
_TAGS = {"beam", "sine-gordon", "wave"}


def _problems(error: ValidationError) -> list[tuple[str, str]]:
    out = []
    for item in error.errors():
        loc = [str(x) for x in item["loc"]]
        if loc and loc[0] in _TAGS:
            loc = loc[1:]
        # drop the discriminator tags pydantic inserts for tagged unions
        loc = [x for x in loc if x not in ("square", "rectangle", "circle", "explicit",
                                           "seed-end-motion", "shape", "driven-end",
                                           "measured-end", "kink", "pulse")]
        message = item["msg"].removeprefix("Value error, ")
        if item["type"] == "union_tag_invalid":
            ctx = item["ctx"]
            loc.append(ctx["discriminator"].strip("'"))
            message = f"must be one of {ctx['expected_tags']} (got {ctx['tag']!r})"
        elif item["type"] == "extra_forbidden":
            message = "unknown key"
        elif ("input" in item and item["type"] not in ("missing", "union_tag_invalid")
              and not isinstance(item["input"], dict) and "got " not in message):
            message = f"{message} (got {item['input']!r})"
        out.append((".".join(loc), message))
    return out


def parse_config(data: dict, source: str = "config") -> BeamConfig | ScalarConfig:
    """Validate a configuration given as a dictionary (e.g. parsed TOML)."""
    if not isinstance(data, dict):
        raise ConfigError([("", f"a configuration is a table, got {type(data).__name__}")],
                          source)
    if "model" not in data:
        raise ConfigError([("model", "missing: give beam, sine-gordon or wave")], source)
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as exc:
        raise ConfigError(_problems(exc), source) from None


def load_config(path: str | Path) -> BeamConfig | ScalarConfig:
    """Read and validate a TOML configuration file."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError([("", f"{size} bytes: a configuration has at most "
                                    f"{MAX_CONFIG_BYTES} bytes")], str(path))
        text = path.read_text()
    except OSError as exc:
        raise ConfigError([("", f"cannot read it: {exc.strerror or exc}")], str(path)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError([("", f"not UTF-8 text: {exc.reason} at byte {exc.start}")],
                          str(path)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([("", f"not valid TOML: {exc}")], str(path)) from None
    except RecursionError:
        raise ConfigError([("", f"nested too deeply (at most {MAX_CONFIG_DEPTH} levels)")],
                          str(path)) from None
    depth = _depth(data)
    if depth > MAX_CONFIG_DEPTH:
        raise ConfigError([("", f"nested {depth} levels deep (at most {MAX_CONFIG_DEPTH})")],
                          str(path))
    config = parse_config(data, str(path))
    if "name" not in data:
        stem = re.sub(r"[^A-Za-z0-9._+-]", "-", path.stem).lstrip(".") or "config"
        config = config.model_copy(update={"name": stem[:200]})
    return config


def _depth(value, level: int = 0) -> int:
    """The nesting depth of parsed TOML (tables and arrays), stopping past the limit."""
    if level > MAX_CONFIG_DEPTH:
        return level
    items = value.values() if isinstance(value, dict) else value if isinstance(value, list) else ()
    return max((_depth(v, level + 1) for v in items), default=level)


def builtin_configs() -> dict[str, BeamConfig | ScalarConfig]:
    """The built-in scenarios as validated configurations."""
    from .models.beam.scenarios import SPECS
    from .models.scalar_scenarios import SCALAR_SPECS

    return {name: parse_config(spec, f"scenario {name}")
            for name, spec in {**SPECS, **SCALAR_SPECS}.items()}


def builtin_config(name: str) -> BeamConfig | ScalarConfig:
    configs = builtin_configs()
    if name not in configs:
        raise ConfigError([("", f"unknown scenario {name!r}; choose from {', '.join(configs)}")],
                          "scenario")
    return configs[name]


def resolve(target: str) -> BeamConfig | ScalarConfig:
    """A built-in scenario name, or the path of a TOML configuration."""
    path = Path(target)
    if target.endswith(".toml") or path.is_file():
        return load_config(path)
    return builtin_config(target)


def as_dict(config: BeamConfig | ScalarConfig) -> dict:
    """The configuration as plain data, without the keys left unset (``None``)."""
    return config.model_dump(mode="json", exclude_none=True)


def to_toml(config: BeamConfig | ScalarConfig) -> str:
    """The configuration as a TOML document that :func:`load_config` reads back."""
    data = as_dict(config)
    # no empty lists of loads: an edited file appends its [[loads.point]] tables
    loads = data.get("loads", {})
    for key in [k for k, v in loads.items() if v == []]:
        del loads[key]
    if "loads" in data and not loads:
        del data["loads"]
    head = {k: data.pop(k) for k in ("model", "name", "description") if k in data}
    for key in list(data):
        if not isinstance(data[key], dict):
            head[key] = data.pop(key)
    text = tomli_w.dumps({**head, **data})
    # numbers arrays on one line: gravity = [0.0, 0.0, -9.81]
    return re.sub(r"\[\n((?:    [^\n\[\]]+,\n)+)\]",
                  lambda m: "[" + ", ".join(x.strip().rstrip(",") for x in
                                            m.group(1).splitlines()) + "]", text)


def build(config: BeamConfig | ScalarConfig):
    """The runnable scenario of a configuration: a ``BeamScenario`` or ``ScalarScenario``."""
    data = as_dict(config)
    if isinstance(config, BeamConfig):
        from .models.beam.scenarios import build as build_beam

        return build_beam(data)
    from .models.scalar_scenarios import build_scalar

    return build_scalar(data)

