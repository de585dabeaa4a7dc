"""``msvi stability``: predicted stability of a march, and predicted-versus-observed maps.

    msvi stability predict SCENARIO [--json] [--dt .. --ds .. --N .. --A .. --direction ..]
    msvi stability predict --model wave --dt 0.05 --ds 0.05 --N 100 --A 40 --direction time
    msvi stability predict --model wave --cell midpoint --dt 0.2 --ds 0.05 --N 40 --A 16
    msvi stability map --model wave --dt-range 0.036 0.066 15 --ds-range 0.04 0.06 14 \\
        --param direction --values time,space --out msvi-output/stability/wave

A TOML configuration path in place of SCENARIO goes through :data:`CONFIG_LOADER` (a function
``path -> Problem`` that the configuration layer sets).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import click
import numpy as np

from .predict import DEFAULT_THRESHOLD, predict, stability_check
from ..quadrature import QUADRATURES
from .problems import BUILTIN, MATERIALS, MODELS, Problem, builtin

__all__ = ["stability", "CONFIG_LOADER", "problem_from"]

#: ``path -> Problem`` for configuration files (set by the configuration layer); ``None``: only
#: scenario names and explicit options are accepted
CONFIG_LOADER: Callable[[str], Problem] | None = None

_OVERRIDES = ("model", "direction", "dt", "ds", "N", "A", "c", "material", "state",
              "quadrature")


def problem_from(target: str | None, **options) -> Problem:
    """A problem from a scenario name or config path, with explicit options applied."""
    given = {k: v for k, v in options.items() if v is not None}
    if "sides" in given:
        given["sides"] = tuple(s.strip() for s in given["sides"].split(","))
    if target is None:
        missing = [k for k in ("model", "dt", "ds", "N", "A") if k not in given]
        if missing:
            raise click.UsageError(f"without a scenario, give {', '.join('--' + m for m in missing)}")
        given.setdefault("direction", "time")
        return Problem(**given)
    if Path(target).suffix == ".toml" or Path(target).is_file():
        if CONFIG_LOADER is None:
            raise click.UsageError(f"configuration files are not supported here: {target!r}")
        base = CONFIG_LOADER(target)
    else:
        try:
            base = builtin(target)
        except KeyError as exc:
            raise click.UsageError(str(exc.args[0])) from None
    return base.replace(**given) if given else base


def _problem_options(f):
    opts = [
        click.option("--model", type=click.Choice(MODELS), default=None),
        click.option("--direction", type=click.Choice(["time", "space"]), default=None),
        click.option("--dt", type=float, default=None, help="time step"),
        click.option("--ds", type=float, default=None, help="space step"),
        click.option("--N", "N", type=int, default=None, help="time intervals"),
        click.option("--A", "A", type=int, default=None, help="space intervals"),
        click.option("--c", type=float, default=None, help="wave speed (scalar models)"),
        click.option("--material", type=click.Choice(MATERIALS), default=None),
        click.option("--state", type=float, default=None, help="constant reference state"),
        click.option("--sides", default=None, help="e.g. natural,prescribed"),
        click.option("--cell", "--quadrature", "quadrature", type=click.Choice(QUADRATURES),
                     default=None, help="cells of the scalar models: the paper's triangles "
                     "(default) or rectangles by the trapezoidal or midpoint (box) rule"),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


@click.group(name="stability")
def stability() -> None:
    """Linear stability of time and space stepping (docs/stability.md)."""


@stability.command("predict")
@click.argument("target", required=False)
@_problem_options
@click.option("--threshold", type=float, default=DEFAULT_THRESHOLD, show_default=True,
              help="K: unstable iff the amplification over the march exceeds K")
@click.option("--json", "as_json", is_flag=True, help="print the prediction as JSON")
@click.option("--quick", is_flag=True,
              help="the fast check of `msvi run` (powers 2^i of the one-step matrix, or the "
                   "symbol alone on large grids) instead of every power")
def predict_command(target, threshold, as_json, quick, **options) -> None:
    """Predicted per-step spectral radius, amplification over the march, most dangerous mode
    and verdict of TARGET (a scenario: """ + ", ".join(BUILTIN) + """, or a beam scenario).

    Exit status 0 with a verdict (stable or unstable), 2 for bad input (a step, count, speed,
    side or threshold out of range, or a march too large for the full prediction)."""
    try:
        problem = problem_from(target, **options)
        pred = (stability_check if quick else predict)(problem, threshold)
    except (ValueError, TypeError, NotImplementedError, MemoryError) as exc:
        hint = ("" if quick or "beyond the" not in str(exc)
                else " (--quick gives the fast prediction)")
        raise click.UsageError(f"{exc}{hint}") from None
    d = pred.to_dict()
    if as_json:
        click.echo(json.dumps(d, indent=2, default=_json))
        return
    if pred.method != "matrix":
        click.echo(f"{problem.name or problem.model}: {problem.direction} stepping, "
                   f"N = {problem.N}, A = {problem.A}, {pred.method} prediction: per-step symbol "
                   f"radius {pred.symbol_radius:.6f}, amplification over {pred.steps} steps "
                   f"G = {pred.amplification:.4g} (at step {pred.peak_step})")
        click.echo(f"verdict: {pred.verdict} (K = {threshold:g}, margin {pred.margin:+.2f} "
                   f"decades)")
        return
    p = problem
    cells = "" if p.quadrature == "triangle" else f" ({p.quadrature} rectangle cells)"
    click.echo(f"{p.name or p.model}: {p.model}{cells}, {p.direction} stepping, dt = {p.dt:g}, "
               f"ds = {p.ds:g}, N = {p.N}, A = {p.A}, sides {p.sides[0]}/{p.sides[1]}")
    click.echo("courant numbers c dt/ds: " + ", ".join(f"{k} {v:.4g}"
                                                        for k, v in d["courant"].items()))
    click.echo(f"per-step spectral radius: symbol {d['symbol_radius']:.6f} (theta = "
               f"{d['symbol_theta']:.4f}), finite matrix {d['radius']:.6f}; per-step "
               f"{'stable' if d['per_step_stable'] else 'unstable'}")
    click.echo(f"amplification over {d['steps']} steps: G = {d['amplification']:.4g} (rms, at "
               f"step {d['peak_step']}), worst case {d['worst_amplification']:.4g}")
    m = d["mode"]
    click.echo(f"most dangerous mode: {m['component']} ({100 * m['component_fraction']:.0f}%), "
               f"transverse wavenumber index {m['wavenumber_index']} (theta = {m['theta']:.3f})")
    click.echo(f"verdict: {d['verdict']} (K = {threshold:g}, margin {d['margin']:+.2f} decades)")


def _json(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, (np.generic,)):
        return obj.item()
    return str(obj)


def _range(values):
    lo, hi, n = values
    if not (lo > 0 and hi >= lo and int(n) >= 1):
        raise click.BadParameter(f"a range is LOW HIGH COUNT with 0 < LOW <= HIGH, got {values}")
    return tuple(float(x) for x in np.geomspace(lo, hi, int(n)))


@stability.command("map")
@click.argument("target", required=False)
@_problem_options
@click.option("--dt-range", nargs=3, type=float, required=True, help="LOW HIGH COUNT (log)")
@click.option("--ds-range", nargs=3, type=float, required=True, help="LOW HIGH COUNT (log)")
@click.option("--param", default=None, help="a further problem field to vary (e.g. material)")
@click.option("--values", default=None, help="its comma-separated values")
@click.option("--length", type=float, default=None, help="keep L = A ds fixed")
@click.option("--duration", type=float, default=None, help="keep T = N dt fixed")
@click.option("--eps", type=float, default=1e-10, show_default=True)
@click.option("--threshold", type=float, default=DEFAULT_THRESHOLD, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--out", "out", type=click.Path(file_okay=False), required=True)
@click.option("--scheduler", default=None, help="address of a running Dask scheduler")
@click.option("--workers", type=int, default=2, show_default=True,
              help="workers of the LocalCluster (without --scheduler)")
@click.option("--serial", is_flag=True, help="no Dask: compute in this process")
@click.option("--resume", is_flag=True, help="continue an interrupted map in --out")
@click.option("--max-cells", type=int, default=None, help="compute at most this many cells")
@click.option("--figure", type=click.Path(dir_okay=False), default=None,
              help="where to draw the map (default OUT/map.png)")
def map_command(target, dt_range, ds_range, param, values, length, duration, eps, threshold,
                seed, out, scheduler, workers, serial, resume, max_cells, figure,
                **options) -> None:
    """Predicted and observed verdicts over a (dt, ds) grid, written to OUT/map.nc."""
    from .figure import map_figure
    from .sweep import MapSpec, sweep

    try:
        given = {k: v for k, v in options.items() if v is not None}
        base_opts = dict(given)
        for key, default in (("dt", dt_range[0]), ("ds", ds_range[0])):
            base_opts.setdefault(key, default)
        base = problem_from(target, **base_opts)
        vals: tuple = (None,)
        if param is not None:
            if not values:
                raise click.UsageError("--param needs --values")
            vals = tuple(_coerce(param, v.strip()) for v in values.split(","))
        spec = MapSpec(base, _range(dt_range), _range(ds_range), param=param, values=vals,
                       length=length, duration=duration, eps=eps, seed=seed,
                       threshold=threshold, name=Path(out).name)
        result = sweep(spec, out, scheduler=scheduler, n_workers=workers, serial=serial,
                       resume=resume, max_cells=max_cells)
    except (ValueError, FileExistsError, NotImplementedError) as exc:
        raise click.ClickException(str(exc)) from None
    ds = result.dataset
    click.echo(f"{len(result.computed)} cells computed, {len(result.skipped)} already done; "
               f"{ds.attrs['cells_done']}/{ds.attrs['cells']} in {out}")
    click.echo(f"agreement of predicted and observed verdicts: {100 * ds.attrs['agreement']:.1f}%")
    if result.complete:
        path = map_figure(ds, figure or Path(out) / "map.png")
        click.echo(f"map: {Path(out) / 'map.nc'}, figure: {path}")
    else:
        click.echo("incomplete: run again with --resume")


def _coerce(param: str, text: str):
    import dataclasses

    for f in dataclasses.fields(Problem):
        if f.name == param:
            if f.type in ("float", float):
                return float(text)
            if f.type in ("int", int):
                return int(text)
    return text
