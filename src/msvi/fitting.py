"""``msvi fit``: identify a beam's material constants from measured positions (docs/inverse.md).

The pipeline behind the command, usable on its own:

1. :func:`read_measurements` reads the measured positions: a ``solution.nc`` written by
   ``msvi run`` (every node at every level), a NetCDF file with a variable ``position``
   ``(time, component)`` (the tip) or ``(time, node, component)`` (the nodes of its coordinate
   ``node``), or a CSV file with the columns ``t,x,y,z`` (the tip) or ``t,node,x,y,z``.
   Times in seconds, positions in metres, nodes by their index ``a = 0..A``.
2. :func:`fit_beam` matches them to the configuration's grid (every time a level
   ``t_j = t0 + j Δt``, every node in ``0..A``), builds the forward model of
   :func:`msvi.inverse.beam_parameters` (the configuration's time march, its sides and local
   solve, with some of ``E, G, ρ`` unknown) and fits it by
   :func:`msvi.inverse.least_squares` from the configuration's values (or given ones).
3. :func:`write_fit` writes ``fit.json`` and ``fit.png`` (data against the fitted model)
   atomically into an output folder.

Bad input raises :class:`FitInputError` (the command's exit status 2) naming the value.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["FitInputError", "Measurements", "BeamFit", "PARAMETERS", "read_measurements",
           "fit_beam", "write_fit", "plot_fit", "tip_measurements"]

#: the parameters ``msvi fit`` identifies: name -> (unit, meaning)
PARAMETERS = {"E": ("Pa", "Young's modulus"), "G": ("Pa", "shear modulus"),
              "rho": ("kg/m^3", "density")}


class FitInputError(ValueError):
    """Measurements, a configuration or a parameter that a fit cannot use (exit status 2)."""


@dataclasses.dataclass(frozen=True)
class Measurements:
    """Measured positions ``(m, k, 3)`` [m] of the nodes ``nodes`` ``(k,)`` (indices ``a``) at
    the ``times`` ``(m,)`` [s]; ``source``: the file, ``kind``: ``"solution"``, ``"tip"`` or
    ``"nodes"``. A tip is the node ``None`` (the last node ``A`` of the configuration)."""

    times: np.ndarray
    nodes: tuple
    positions: np.ndarray
    source: str
    kind: str
    arclength: np.ndarray | None = None
    rotations: np.ndarray | None = None


def _finite(arr: np.ndarray, what: str, path: Path) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise FitInputError(f"{path}: {what} has a non-finite value at index {index}")


def _read_netcdf(path: Path) -> Measurements:
    from .io.results import read_netcdf

    try:
        ds = read_netcdf(path)
    except Exception as exc:     # OSError, ValueError of h5py/xarray for a damaged file
        raise FitInputError(f"{path} is unreadable: {type(exc).__name__}: {exc}") from None
    if "position" not in ds.variables:
        raise FitInputError(f"{path} has no variable 'position' (measured positions [m], "
                            f"(time, component) or (time, node, component)); it has "
                            f"{', '.join(map(str, ds.variables)) or 'none'}")
    pos = ds["position"]
    if "time" not in pos.dims or "time" not in ds.variables:
        raise FitInputError(f"{path}: 'position' must have a dimension 'time' with its "
                            f"coordinate [s], got dimensions {pos.dims}")
    if pos.ndim not in (2, 3) or pos.shape[-1] != 3:
        raise FitInputError(f"{path}: 'position' must be (time, component = 3) or (time, node, "
                            f"component = 3), got dimensions {pos.dims} of shape {pos.shape}")
    try:
        times = np.asarray(ds["time"].values, dtype=np.float64)
        values = np.asarray(pos.transpose("time", ...).values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FitInputError(f"{path}: 'position' or 'time' is not numeric: {exc}") from None
    _finite(times, "time", path)
    _finite(values, "position", path)
    arclength = None
    if values.ndim == 2:
        return Measurements(times, (None,), values[:, None], str(path), "tip")
    node_dim = pos.dims[1] if pos.dims[0] == "time" else [d for d in pos.dims if d != "time"][0]
    if node_dim in ds.variables:
        nodes_raw = np.asarray(ds[node_dim].values)
    else:
        nodes_raw = np.arange(values.shape[1])
    if not np.issubdtype(nodes_raw.dtype, np.integer):
        raise FitInputError(f"{path}: the coordinate {node_dim!r} must hold node indices a "
                            f"(integers), got dtype {nodes_raw.dtype}")
    if "arclength" in ds.variables and ds["arclength"].dims == (node_dim,):
        arclength = np.asarray(ds["arclength"].values, dtype=np.float64)
    kind = "solution" if ds.attrs.get("msvi_kind") == "beam" else "nodes"
    rotations = None
    if "rotation" in ds.variables:
        rot = ds["rotation"]
        if rot.ndim != 4 or rot.shape[-2:] != (3, 3) or rot.dims[:2] != pos.dims[:2]:
            raise FitInputError(f"{path}: 'rotation' must be (time, node, component, frame) "
                                f"with 3 x 3 matrices, got dimensions {rot.dims} of shape "
                                f"{rot.shape}")
        rotations = np.asarray(rot.values, dtype=np.float64)
        _finite(rotations, "rotation", path)
    return Measurements(times, tuple(int(a) for a in nodes_raw), values, str(path), kind,
                        arclength, rotations)


def _read_csv(path: Path) -> Measurements:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise FitInputError(f"{path} is unreadable: {exc}") from None
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    if not lines:
        raise FitInputError(f"{path} holds no rows")
    rows = list(csv.reader(lines))
    header = [h.strip() for h in rows[0]]
    if header not in (["t", "x", "y", "z"], ["t", "node", "x", "y", "z"]):
        raise FitInputError(f"{path}: the header must be 't,x,y,z' (the tip) or "
                            f"'t,node,x,y,z' (nodes), got {','.join(header)!r}")
    try:
        table = np.array([[float(x) for x in row] for row in rows[1:]], dtype=np.float64)
    except ValueError as exc:
        raise FitInputError(f"{path}: a value is not a number: {exc}") from None
    if table.ndim != 2 or table.shape[0] == 0 or table.shape[1] != len(header):
        raise FitInputError(f"{path}: every row must have {len(header)} numbers")
    _finite(table, "the table", path)
    if len(header) == 4:
        return Measurements(table[:, 0], (None,), table[:, None, 1:], str(path), "tip")
    times = np.unique(table[:, 0])
    nodes_f = np.unique(table[:, 1])
    if np.any(nodes_f != np.round(nodes_f)):
        raise FitInputError(f"{path}: the column 'node' must hold node indices a (integers), "
                            f"got {nodes_f[nodes_f != np.round(nodes_f)][0]!r}")
    nodes = tuple(int(a) for a in nodes_f)
    if table.shape[0] != len(times) * len(nodes):
        raise FitInputError(f"{path}: every time must have a row for every node "
                            f"({len(times)} times x {len(nodes)} nodes, {table.shape[0]} rows)")
    positions = np.full((len(times), len(nodes), 3), np.nan)
    ti = np.searchsorted(times, table[:, 0])
    ni = np.searchsorted(np.asarray(nodes, dtype=float), table[:, 1])
    positions[ti, ni] = table[:, 2:]
    if np.isnan(positions).any():
        raise FitInputError(f"{path}: a (time, node) pair appears twice")
    return Measurements(times, nodes, positions, str(path), "nodes")


def read_measurements(path: str | Path) -> Measurements:
    """The measured positions of a NetCDF (``.nc``) or CSV (``.csv``) file (module
    docstring)."""
    path = Path(path)
    if not path.exists():
        raise FitInputError(f"no measurement file at {path}")
    if not path.is_file():
        raise FitInputError(f"{path} is not a file")
    suffix = path.suffix.lower()
    if suffix in (".nc", ".nc4", ".netcdf", ".h5"):
        return _read_netcdf(path)
    if suffix == ".csv":
        return _read_csv(path)
    raise FitInputError(f"{path}: unknown format {suffix or '(no suffix)'!r}; give a NetCDF "
                        f"(.nc) or CSV (.csv) file")


def tip_measurements(solution: str | Path, noise: float = 0.0, seed: int = 0,
                     every: int = 1) -> Measurements:
    """The tip positions of a ``solution.nc`` of ``msvi run`` at every ``every``-th level, with
    independent Gaussian noise of standard deviation ``noise`` [m] added (the noisy tip
    trajectory of the example in docs/inverse.md); write them with :meth:`to_csv`."""
    m = read_measurements(solution)
    if m.kind != "solution":
        raise FitInputError(f"{solution} is not a solution.nc written by msvi run")
    rng = np.random.default_rng(seed)
    tip = m.positions[::every, -1:]
    return Measurements(m.times[::every], (None,),
                        tip + noise * rng.standard_normal(tip.shape), m.source, "tip")


def to_csv(measurements: Measurements, path: str | Path) -> Path:
    """Write tip measurements as the CSV ``t,x,y,z`` (atomically)."""
    from .io.atomic import atomic_open

    if measurements.kind != "tip":
        raise ValueError("to_csv writes tip measurements (t,x,y,z)")
    with atomic_open(path, "w", newline="") as fh:
        fh.write("t,x,y,z\n")
        for t, r in zip(measurements.times, measurements.positions[:, 0], strict=True):
            fh.write(",".join(repr(float(x)) for x in (t, *r)) + "\n")   # exact floats
    return Path(path)


Measurements.to_csv = to_csv   # type: ignore[attr-defined]


@dataclasses.dataclass(frozen=True)
class BeamFit:
    """The result of :func:`fit_beam`: the :class:`msvi.inverse.Fit`, the measurements, the
    levels ``j`` and nodes ``a`` they were matched to, the configuration's name and the
    ``status`` (``"ok"`` or ``"failed"``, with ``reason``)."""

    fit: object
    measurements: Measurements
    levels: np.ndarray
    nodes: np.ndarray
    config_name: str
    status: str
    reason: str = ""

    def as_dict(self) -> dict:
        fit = self.fit.as_dict()
        for name, entry in fit["parameters"].items():
            entry["unit"] = PARAMETERS[name][0]
        return {"status": self.status, **({"reason": self.reason} if self.reason else {}),
                "config": self.config_name, "data": self.measurements.source,
                "data_kind": self.measurements.kind,
                "parameters": fit["parameters"], "covariance": fit["covariance"],
                "residual_norm": fit["residual_norm"], "noise": fit["noise"],
                "measurements": fit["measurements"], "iterations": fit["jacobians"],
                "evaluations": fit["evaluations"], "converged": fit["converged"],
                "message": fit["message"],
                "times": {"first": float(self.measurements.times[0]),
                          "last": float(self.measurements.times[-1]),
                          "count": int(self.measurements.times.size)},
                "nodes": [int(a) for a in self.nodes]}


def _levels(times: np.ndarray, grid) -> np.ndarray:
    """The levels ``j`` of the measured times, refused unless each is a level of ``grid``."""
    j = np.round((times - grid.t0) / grid.dt)
    off = np.abs(times - (grid.t0 + j * grid.dt)) > 1e-6 * grid.dt + 1e-12 * abs(grid.t0)
    outside = (j < 0) | (j > grid.N)
    bad = np.flatnonzero(off | outside)
    if bad.size:
        t = float(times[bad[0]])
        raise FitInputError(f"the measured time t = {t!r} s is not a level of the "
                            f"configuration's grid t_j = t0 + j dt (t0 = {grid.t0:g}, dt = "
                            f"{grid.dt:g}, j = 0..{grid.N}, up to t = "
                            f"{grid.t0 + grid.N * grid.dt:g} s)")
    j = j.astype(int)
    if np.unique(j).size != j.size:
        raise FitInputError("the measured times hold one level twice")
    return j


def _nodes(measurements: Measurements, grid) -> np.ndarray:
    nodes = np.array([grid.A if a is None else a for a in measurements.nodes], dtype=int)
    bad = np.flatnonzero((nodes < 0) | (nodes > grid.A))
    if bad.size:
        raise FitInputError(f"the measured node a = {nodes[bad[0]]} is not a node of the "
                            f"configuration's grid (a = 0..{grid.A})")
    if measurements.arclength is not None:
        expected = grid.s0 + grid.ds * nodes
        off = np.abs(measurements.arclength - expected) > 1e-9 * max(grid.A * grid.ds, 1e-300)
        if off.any():
            k = int(np.argmax(off))
            raise FitInputError(f"the measured node a = {nodes[k]} is at arclength "
                                f"{measurements.arclength[k]:g} m, the configuration's at "
                                f"{expected[k]:g} m (s0 = {grid.s0:g}, ds = {grid.ds:g})")
    return nodes


def observed(measurements: Measurements, arm: float) -> np.ndarray:
    """What is fitted: the positions ``(m, k, 3)``, or, where the measurements hold
    rotations, the positions and two markers at the distance ``arm`` (the configuration's
    ``Δs``) along the section's directors ``d_1, d_2``, ``(m, k, 3, 3)``: the rotations
    enter in metres as the positions do."""
    r = measurements.positions
    if measurements.rotations is None:
        return r
    d = measurements.rotations
    return np.stack([r, r + arm * d[..., 0], r + arm * d[..., 1]], axis=2)


def fit_beam(config, measurements: Measurements, names: Sequence[str] = ("E", "G"),
             start: dict | None = None) -> BeamFit:
    """Fit the constants ``names`` of the beam of ``config`` (a time-stepping
    :class:`~msvi.config.BeamConfig`) to ``measurements``, from ``start`` (default: the
    configuration's own values)."""
    import jax.numpy as jnp

    from .config import BeamConfig, build
    from .inverse import beam_parameters, least_squares

    if not isinstance(config, BeamConfig):
        raise FitInputError(f"msvi fit identifies beam parameters: the configuration "
                            f"{config.name!r} is a {config.model} model")
    if config.march.direction != "time":
        raise FitInputError(f"msvi fit fits a time march: the configuration {config.name!r} "
                            f"has march.direction = {config.march.direction!r}")
    names = tuple(names)
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown:
        raise FitInputError(f"unknown parameter {unknown[0]!r}: msvi fit identifies "
                            f"{', '.join(PARAMETERS)}")
    if not names or len(set(names)) != len(names):
        raise FitInputError(f"give each parameter once, got {' '.join(names) or 'none'}")
    start = dict(start or {})
    extra = [n for n in start if n not in names]
    if extra:
        raise FitInputError(f"a start value for {extra[0]!r}, which is not fitted "
                            f"(--params {' '.join(names)})")
    try:
        scenario = build(config)
    except (ValueError, TypeError) as exc:
        raise FitInputError(str(exc)) from None
    grid, beam = scenario.grid, scenario.beam
    levels = _levels(measurements.times, grid)
    nodes = _nodes(measurements, grid)
    material = beam.material
    values = {"E": material.E, "G": material.G, "rho": material.rho}
    for name in names:
        x = start.get(name, values[name])
        if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise FitInputError(f"the start value of {name} must be a positive number, got "
                                f"{name}={x!r}")
        start[name] = float(x)
    first, second = scenario.data(grid)
    sides = [v(first, second) if callable(v) else v for v in scenario.sides]
    options = scenario.options
    js, as_ = jnp.asarray(levels), jnp.asarray(nodes)
    arm = grid.ds

    def observe(g):
        kept = g[js][:, as_]                     # (m, k, 4, 4)
        r = kept[..., :3, 3]
        if measurements.rotations is None:
            return r
        frame = kept[..., :3, :2]
        return jnp.stack([r, r + arm * frame[..., 0], r + arm * frame[..., 1]], axis=2)

    model = beam_parameters(beam, grid, first, second, left=sides[0], right=sides[1],
                            names=names, observe=observe,
                            closed_form=bool(options.get("closed_form", False)),
                            rtol=float(options.get("rtol", 1e-12)))
    fit = least_squares(model, observed(measurements, arm), {n: start[n] for n in names})
    status, reason = "ok", ""
    if not math.isfinite(fit.residual_norm) or not np.all(np.isfinite(fit.estimate)):
        status, reason = "failed", "the march did not converge at the estimate"
    elif not fit.converged:
        status, reason = "failed", f"the least-squares solver did not converge: {fit.message}"
    return BeamFit(fit, measurements, levels, nodes, config.name, status, reason)


def plot_fit(result: BeamFit, path: str | Path) -> Path:
    """``fit.png``: the measured positions of the last measured node (the tip) against the
    fitted model's, per component, and the residuals of every measurement."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .io.atomic import atomic_write

    m, fit = result.measurements, result.fit
    fitted = None if fit.fitted is None else np.asarray(fit.fitted)
    if fitted is not None and m.rotations is not None:
        fitted = fitted[:, :, 0]            # the positions, not the markers
    fig = Figure(figsize=(9.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    t = m.times
    node = int(result.nodes[-1])
    for k, (ax, label) in enumerate(zip(axes.flat[:3], "xyz", strict=False)):
        ax.plot(t, m.positions[:, -1, k], ".", ms=3, color="0.3", label="measured")
        if fitted is not None:
            ax.plot(t, fitted[:, -1, k], "-", color="C0", lw=1.2, label="fitted model")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{label} of node a = {node} [m]")
    axes[0, 0].legend(loc="best", fontsize=8)
    ax = axes[1, 1]
    if fitted is not None:
        residual = np.linalg.norm(fitted - m.positions, axis=-1)
        # below the rounding of the positions a residual is zero: drawn at that floor
        floor = np.finfo(np.float64).eps * max(float(np.abs(m.positions).max()), 1e-300)
        ax.semilogy(t, np.maximum(residual.max(axis=1), floor), "-", color="C3")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("largest |model - data| [m]")
    text = ", ".join(f"{n} = {e:.6g} ± {s:.2g}" for n, e, s in
                     zip(fit.names, fit.estimate, fit.standard_error, strict=True))
    fig.suptitle(f"{result.config_name}: {text}", fontsize=9)
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))


def write_fit(result: BeamFit, out: str | Path) -> list[Path]:
    """Write ``fit.json`` (strict JSON: a non-finite number is written as ``null``) and
    ``fit.png`` into the folder ``out``, each atomically."""
    from .io.atomic import atomic_open

    out = Path(out)

    def clean(x):
        if isinstance(x, float):
            return x if math.isfinite(x) else None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        return x

    path = out / "fit.json"
    with atomic_open(path, "w") as fh:
        json.dump(clean(result.as_dict()), fh, indent=2, allow_nan=False)
        fh.write("\n")
    return [path, plot_fit(result, out / "fit.png")]
