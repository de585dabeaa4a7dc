"""The ``msvi`` command."""

from __future__ import annotations

import json
import sys
from functools import partial
from pathlib import Path

import click
import numpy as np

from . import __version__
from .errors import from_interrupt

@click.group()
@click.version_option(__version__, prog_name="msvi")
def main() -> None:
    """Multisymplectic variational integrators."""


def _load_problem(model: str):
    """A built-in model name, or ``package.module:factory`` returning a
    :class:`~msvi.structure.report.Problem` or a :class:`~msvi.DiscreteLagrangian`."""
    import importlib

    from .lagrangian import DiscreteLagrangian
    from .models.catalog import VERIFY_MODELS, default_problem, verify_problem
    from .structure.report import Problem

    if model in VERIFY_MODELS:
        return verify_problem(model)
    if ":" not in model:
        raise click.UsageError(f"unknown model {model!r}: use one of {', '.join(VERIFY_MODELS)} "
                               f"or package.module:factory")
    module_name, _, attr = model.partition(":")
    if not module_name or module_name.startswith(".") or not attr:
        raise click.UsageError(f"cannot load model {model!r}: give an absolute "
                               f"package.module:factory")
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except SystemExit as exc:
        raise click.UsageError(f"cannot load model {model!r}: its module called "
                               f"sys.exit({exc.code!r}) on import") from None
    except Exception as exc:   # ImportError, SyntaxError, whatever the module raises
        raise click.UsageError(f"cannot load model {model!r}: {type(exc).__name__}: {exc}") from None
    if not callable(factory):
        raise click.UsageError(f"cannot load model {model!r}: {attr} is a "
                               f"{type(factory).__name__}, not a factory")
    try:
        made = factory()
    except SystemExit as exc:
        raise click.UsageError(f"model factory {model!r} called sys.exit({exc.code!r})") from None
    except Exception as exc:
        raise click.UsageError(f"model factory {model!r} failed: {type(exc).__name__}: {exc}") from None
    if isinstance(made, DiscreteLagrangian):
        return default_problem(made, name=model)
    if isinstance(made, Problem):
        return made
    raise click.UsageError(f"model factory {model!r} must return a msvi.DiscreteLagrangian or a "
                           f"msvi.structure.report.Problem, got {type(made).__name__}")


def _check_density(problem) -> None:
    """The density is finite on the problem's data (a density that is not, e.g. +inf
    everywhere, has zero or NaN derivatives and would pass checks vacuously)."""
    lag, g = problem.lagrangian, problem.grid
    phi0, phi1 = np.asarray(problem.phi0), np.asarray(problem.phi1)
    if not (np.isfinite(phi0).all() and np.isfinite(phi1).all()):
        raise ValueError("the problem's data phi0, phi1 are not finite")
    if problem.direction == "time":   # the triangle ((0,0), (1,0), (0,1))
        values = (phi0[0], phi1[0], phi0[1])
    else:                             # slices: phi0 = phi[:, 0], phi1 = phi[:, 1]
        values = (phi0[0], phi0[1], phi1[0])
    value = np.asarray(lag(*values, dt=g.dt, ds=g.ds))
    if not np.isfinite(value).all():
        raise ValueError(f"the density is not finite on the problem's data (L_d = "
                         f"{value.ravel()[0]!r} on the first cell)")


def _switch_direction(problem, direction: str):
    """March the other way from the first two slices of the problem's own solution."""
    import dataclasses

    from .solvers import space_stepping, time_stepping

    march = time_stepping if problem.direction == "time" else space_stepping
    phi = np.asarray(march(problem.lagrangian, problem.grid, problem.phi0, problem.phi1).phi)
    if not np.isfinite(phi).all():
        raise ValueError(f"the {problem.direction} march of the problem's own solution is not "
                         f"finite, so it gives no data for the other direction")
    first, second = (phi[:, 0], phi[:, 1]) if direction == "space" else (phi[0], phi[1])
    return dataclasses.replace(problem, direction=direction, phi0=first, phi1=second)


@main.command()
@click.argument("model")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@click.option("--direction", type=click.Choice(["time", "space"]), default=None,
              help="March in time (sides a = 0, A) or in space (sides j = 0, N).")
@click.option("--sides", type=click.Choice(["natural", "prescribed"]), default=None,
              help="Natural conditions on both sides, or the initial values held fixed there.")
def verify(model: str, as_json: bool, direction: str | None, sides: str | None) -> None:
    """Structure report for MODEL: a built-in name or package.module:factory."""
    import dataclasses

    from .structure.report import verify as run_verify

    problem = _load_problem(model)
    try:
        _check_density(problem)
        if direction is not None and direction != problem.direction:
            problem = _switch_direction(problem, direction)
        if sides == "prescribed":
            first = np.asarray(problem.phi0)
            problem = dataclasses.replace(problem, sides=(first[0], first[-1]))
        checks, run = run_verify(problem)
    except Exception as exc:
        click.echo(f"msvi: model {model!r} failed to evaluate: {type(exc).__name__}: {exc}",
                   err=True)
        sys.exit(2)
    if as_json:
        click.echo(json.dumps({**run, "checks": [dataclasses.asdict(c) for c in checks]},
                              indent=2))
        return
    click.echo(f"structure report: {run['model']} ({run['density']}), {run['direction']} "
               f"evolution, sides {run['sides'][0]}/{run['sides'][1]}, "
               f"N={run['grid']['N']}, A={run['grid']['A']}")
    click.echo(f"{'check':44s} {'equation':14s} {'residual':>10s}  {'theory':34s} verdict")
    for c in checks:
        verdict = "ok" if c.holds else ("FAILS" if c.holds is False else "-")
        click.echo(f"{c.name:44s} {c.equation:14s} {c.residual:10.2e}  {c.predicted:34s} {verdict}")


@main.command()
def scenarios() -> None:
    """List the built-in scenarios."""
    from .config import builtin_configs

    for name, config in builtin_configs().items():
        click.echo(f"{name:18s} {config.description}")


@main.group()
def scenario() -> None:
    """Built-in scenarios as configurations."""


@scenario.command("show")
@click.argument("name")
def scenario_show(name: str) -> None:
    """Print scenario NAME as a TOML configuration that `msvi run` accepts back."""
    from .config import ConfigError, builtin_config, to_toml

    try:
        config = builtin_config(name)
    except ConfigError as exc:
        _fail(str(exc), 2)
    click.echo(to_toml(config), nl=False)


def _fail(message: str, status: int):
    click.echo(f"msvi: {message}", err=True)
    sys.exit(status)


@main.command()
@click.argument("target", default="seed-beam", metavar="[SCENARIO | CONFIG.toml]")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default ./msvi-output/NAME).")
@click.option("--resume", is_flag=True,
              help="Continue an interrupted time-stepping run from its checkpoint.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no report.")
@click.option("-v", "--verbose", is_flag=True, help="Solver details on stderr.")
@click.option("--force", is_flag=True,
              help="Run a march that is predicted unstable (the prediction is recorded in "
                   "summary.json).")
@click.option("--debug", is_flag=True, help="Show the traceback of an error.")
def run(target: str, out: Path | None, resume: bool, quiet: bool, verbose: bool,
        force: bool, debug: bool) -> None:
    """Run a built-in SCENARIO (default: the seed's beam example) or a CONFIG.toml.

    Writes solution.nc, summary.json, the figures and (beam) ParaView files into the output
    folder. Before computing, the memory needed, the predicted stability of the march and
    the output folder are checked (docs/safety.md). Exit status 0 on success, 1 on a
    numerical failure (what was computed is still written) or an output that cannot be
    written, 2 on bad input (nothing computed, no folder created).
    """
    from .config import BeamConfig, resolve
    from .runner import run as run_config

    def log(message: str) -> None:
        click.echo(f"msvi: {message}", err=True)

    interrupted = "interrupted"
    try:
        config = resolve(target)
        if isinstance(config, BeamConfig) and config.march.direction == "time":
            interrupted = (f"interrupted; `msvi run {target} --resume` continues the run from "
                           f"its last checkpoint")
        else:       # the scalar fields, and the beam's space and static solves
            interrupted = ("interrupted; this run writes no checkpoint (only the beam's time "
                           "stepping does): run it again to start over")
        out = out or Path("msvi-output") / config.name
        if not resume and not quiet and (out / "checkpoint.npz").exists():
            log(f"{out / 'checkpoint.npz'} holds an interrupted run; starting over (add "
                f"--resume to continue it instead)")
        progress = not quiet and sys.stderr.isatty()
        result = run_config(config, out, resume=resume, progress=progress,
                            log=log if verbose else None, force=force)
    except (Exception, KeyboardInterrupt) as exc:     # each kind gets its exit status
        _run_failed(exc, debug, interrupted)
    summary = result.summary
    stability = summary.get("stability", {})
    if stability.get("forced") and not quiet:
        g = stability["amplification"]
        g = f"{g:.4g}" if isinstance(g, float) else f"10^{stability['log10_amplification']:.4g}"
        log(f"--force: ran a march predicted unstable (G = {g}); recorded in summary.json")
    if not quiet:
        for key, value in summary.items():
            if key in ("failure", "largest_strain", "description", "stability"):
                continue
            click.echo(f"{key:28s} {value:.6g}" if isinstance(value, float)
                       else f"{key:28s} {value}")
        if "largest_strain" in summary:
            strains = ", ".join(f"{k} {v:.3g}" for k, v in summary["largest_strain"].items())
            click.echo(f"{'largest strain':28s} {strains}")
        click.echo(f"{'written to':28s} {out}")
    if result.status != "ok":
        hint = " (see docs/beam.md)" if config.name.startswith("seed") else ""
        _fail(f"{config.name}: {summary['failure']['message']}{hint}", 1)


def _results_folder(folder: Path) -> Path:
    if not (folder / "summary.json").exists() and not (folder / "solution.nc").exists():
        _fail(f"{folder} holds no msvi results (no summary.json or solution.nc)", 2)
    return folder


@main.command()
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
def show(folder: Path) -> None:
    """Print the summary of a finished run in FOLDER (exit status 2 when there is none or it
    cannot be read)."""
    path = _results_folder(folder) / "summary.json"
    if not path.is_file():
        _fail(f"{path} does not exist (the run was interrupted before writing it; `msvi plot "
              f"{folder}` redraws the figures from solution.nc)", 2)
    try:
        summary = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        _fail(f"{path} is unreadable: {type(exc).__name__}: {exc}", 2)
    if not isinstance(summary, dict):
        _fail(f"{path} is not an msvi summary (a JSON {type(summary).__name__}, not an object)",
              2)
    for key, value in summary.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}"
                              for k, v in value.items())
        elif isinstance(value, float):
            value = f"{value:.6g}"
        click.echo(f"{key:28s} {value}")


@main.command()
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
def plot(folder: Path) -> None:
    """Redraw the figures of a run in FOLDER from its solution.nc alone (a static run's
    equilibrium.png from its equilibrium.nc)."""
    import os

    from .io.results import read_netcdf
    from .plots import plot_all, plot_equilibrium

    path = _results_folder(folder) / "solution.nc"
    static = path.with_name("equilibrium.nc")
    draw = plot_all
    if not path.exists() and static.is_file():
        path, draw = static, lambda ds, out: [plot_equilibrium(ds, out / "equilibrium.png")]
    if not path.exists():
        _fail(f"{path} does not exist (the run stopped before any result)", 2)
    if not path.is_file():
        _fail(f"{path} is not a file", 2)
    try:
        dataset = read_netcdf(path)
    except Exception as exc:   # OSError, ValueError of h5py/xarray for a damaged file
        _fail(f"{path} is unreadable: {type(exc).__name__}: {exc}", 2)
    kind = dataset.attrs.get("msvi_kind")
    needed = {"beam": ("position", "rotation", "E_L", "E_N", "J_L", "J_N"),
              "scalar field": ("phi",),
              "beam equilibrium": ("position", "load_factor")}.get(kind)
    if needed is None:
        _fail(f"{path} is not an msvi solution (attribute msvi_kind = {kind!r})", 2)
    missing = [v for v in needed if v not in dataset.variables]
    if missing:
        _fail(f"{path} lacks the variables {', '.join(missing)} of a {kind} solution", 2)
    if not os.access(folder, os.W_OK | os.X_OK):
        _fail(f"{folder} is not writable: the figures cannot be drawn there", 2)
    try:
        figures = draw(dataset, folder)
    except OSError as exc:
        _fail(f"cannot write the figures into {folder}: {exc.strerror or exc}", 2)
    except (KeyError, ValueError, IndexError, TypeError) as exc:
        _fail(f"{path} cannot be drawn: {type(exc).__name__}: {exc}", 2)
    for figure in figures:
        click.echo(str(figure))


@main.command()
@click.argument("target", default="seed-beam", metavar="[SCENARIO | CONFIG.toml]")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default ./msvi-output/NAME-reconstruct).")
@click.option("--data", "data", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Measurements (CSV or NetCDF of the end and the section at s = ds, "
                   "docs/config.md) instead of a computed truth.")
@click.option("--noise-position", type=float, default=None,
              help="Standard deviation of the noise on the measured positions [m].")
@click.option("--noise-rotation", type=float, default=None,
              help="Standard deviation of the noise on the measured rotations [rad].")
@click.option("--noise-strain", type=float, default=None,
              help="Standard deviation of the noise on the measured end strain [1/m, 1].")
@click.option("--seed", type=int, default=None, help="Seed of the noise.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no report.")
@click.option("-v", "--verbose", is_flag=True, help="Solver details on stderr.")
@click.option("--force", is_flag=True, help="Run a march that is predicted unstable.")
@click.option("--debug", is_flag=True, help="Show the traceback of an error.")
def reconstruct(target: str, out: Path | None, data: Path | None, noise_position, noise_rotation,
                noise_strain, seed, quiet: bool, verbose: bool, force: bool,
                debug: bool) -> None:
    """Reconstruct a beam from the motion and strain of one end (the seed's Sec. 5).

    TARGET is a beam scenario or CONFIG.toml whose march is space stepping from a driven end
    (initial.kind = "driven-end", default: seed-beam): a truth is computed by time stepping
    the beam driven at s = 0, its end is measured at the grid's times (with the --noise-*
    standard deviations), and the beam is reconstructed by space stepping. With --data the
    measurements are read from a file and there is no truth. Prints the predicted stability
    and noise amplification first; writes what `msvi run` writes and truth.nc,
    measurements.csv, reconstruction_error.png. Exit status as `msvi run`.
    """
    from .config import BeamConfig, as_dict, parse_config, resolve
    from .runner import InputError, run as run_config

    def log(message: str) -> None:
        click.echo(f"msvi: {message}", err=True)

    try:
        config = resolve(target)
        if not isinstance(config, BeamConfig) or config.march.direction != "space":
            raise InputError(f"{target}: reconstruct needs a beam configuration marching in "
                             f"space (march.direction = \"space\")")
        spec = as_dict(config)
        spec["name"] = f"{config.name}-reconstruct"
        if data is not None:
            spec["initial"] = {"kind": "measured-end", "file": str(data)}
        noise = {k: v for k, v in (("position", noise_position), ("rotation", noise_rotation),
                                    ("strain", noise_strain), ("seed", seed)) if v is not None}
        if noise:
            if spec["initial"]["kind"] != "driven-end":
                raise InputError("--noise-* and --seed need a computed truth "
                                 "(initial.kind = \"driven-end\", not --data)")
            spec["initial"]["noise"] = {**spec["initial"].get("noise", {}), **noise}
        if spec["initial"]["kind"] not in ("driven-end", "measured-end"):
            raise InputError(f"{target}: initial.kind = {spec['initial']['kind']!r}; reconstruct "
                             f"starts from a driven end (driven-end) or --data")
        config = parse_config(spec, str(target))
        out = out or Path("msvi-output") / config.name
        progress = not quiet and sys.stderr.isatty()
        sigma = max((noise.get(k, 0.0) for k in ("position", "rotation", "strain")),
                    default=0.0)
        result = run_config(config, out, progress=progress, log=log if verbose else None,
                            force=force,
                            on_stability=None if quiet else partial(_print_prediction,
                                                                    sigma=sigma))
    except (Exception, KeyboardInterrupt) as exc:     # each kind gets its exit status
        _run_failed(exc, debug, "interrupted")
    summary = result.summary
    if not quiet:
        truth = summary.get("truth")
        if truth:
            click.echo(f"{'truth':28s} {truth['steps']} steps of dt = {truth['dt']:.4g} s "
                       f"(explicit bound {truth['explicit_bound_dt']:.4g} s), "
                       f"{truth['wall_time_s']:.1f} s")
        err = summary.get("reconstruction_error")
        if err:
            click.echo(f"{'error at the free end':28s} position {err['free_end_position_m']:.3g} m,"
                       f" rotation {err['free_end_rotation_rad']:.3g} rad")
            click.echo(f"{'largest error':28s} position {err['largest_position_m']:.3g} m, "
                       f"rotation {err['largest_rotation_rad']:.3g} rad")
        for key in ("status", "steps_computed", "momentum_map_drift", "noether_residual",
                    "wall_time_s"):
            if key in summary:
                value = summary[key]
                click.echo(f"{key:28s} {value:.6g}" if isinstance(value, float)
                           else f"{key:28s} {value}")
        click.echo(f"{'written to':28s} {out}")
    if result.status != "ok":
        _fail(f"{config.name}: {summary['failure']['message']}", 1)


def _run_failed(exc: BaseException, debug: bool, interrupted: str) -> None:
    """The exit of `msvi run` and `msvi reconstruct` for an exception ``exc``: 1 for an output
    that cannot be written, 2 for bad input, 130 for an interrupt (``interrupted`` says what
    is kept), also one that came back as another error (:func:`msvi.errors.from_interrupt`),
    1 for an internal error (one line); ``--debug`` re-raises."""
    from .config import ConfigError
    from .runner import InputError, OutputError

    if debug:
        raise exc
    if from_interrupt(exc):     # a Ctrl-C, possibly come back as a library's error
        _fail(interrupted, 130)
    if isinstance(exc, OutputError):
        _fail(str(exc), 1)
    if isinstance(exc, (ConfigError, InputError, ValueError, TypeError)):
        _fail(str(exc), 2)
    _fail(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the "
          f"traceback)", 1)


def _print_prediction(st: dict, sigma: float = 0.0) -> None:
    """The stability prediction of a space march and the noise amplification it implies,
    printed before the march."""
    G = st.get("amplification")
    if isinstance(G, float):
        click.echo(f"{'predicted stability':28s} {st.get('verdict')} (growth factor G = "
                   f"{G:.3g}, threshold {st.get('threshold', 0):.3g})")
        click.echo(f"{'noise amplification':28s} a measurement error of sigma becomes about "
                   f"{G:.3g} sigma along the beam"
                   + (f": {sigma * G:.3g} for sigma = {sigma:.3g}" if sigma else ""))
    else:
        click.echo(f"{'predicted stability':28s} {st.get('verdict')}")


@main.command()
@click.argument("config_file", metavar="CONFIG.toml")
@click.option("--data", "data", required=True, metavar="MEASURED",
              help="Measured positions: a solution.nc of msvi run, a NetCDF file with "
                   "'position' (time[, node], component), or a CSV t,x,y,z or t,node,x,y,z "
                   "(seconds, metres; docs/inverse.md).")
@click.option("--params", "names", multiple=True, metavar="NAME",
              help="A parameter to identify: E, G or rho (repeatable, or several in one "
                   "quoted list; default E G).")
@click.option("--start", "starts", multiple=True, metavar="NAME=VALUE",
              help="A start value (default: the configuration's value).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default ./msvi-output/fit-NAME).")
def fit(config_file: str, data: str, names: tuple[str, ...], starts: tuple[str, ...],
        out: Path | None) -> None:
    """Identify the beam parameters of CONFIG.toml (or a built-in scenario) from measured
    positions: writes fit.json (estimates, standard errors, residual, iterations, start
    values) and fit.png into the output folder. Exit status 0 on success, 1 on a failed fit,
    2 on bad input."""
    from .config import ConfigError, resolve
    from .fitting import FitInputError, fit_beam, read_measurements, write_fit
    from .safety import InputError, OutputFolder

    params = [n for chunk in (names or ("E G",)) for n in chunk.replace(",", " ").split()]
    try:
        start = {}
        for item in starts:
            key, sep, value = item.partition("=")
            try:
                start[key.strip()] = float(value) if sep else None
            except ValueError:
                start[key.strip()] = None
            if start[key.strip()] is None:
                raise FitInputError(f"--start takes NAME=VALUE with a number, got {item!r}")
        config = resolve(config_file)
        measurements = read_measurements(data)
        out = out or Path("msvi-output") / f"fit-{config.name}"
        folder = OutputFolder(out, disk=1 << 20)
        folder.check()
        result = fit_beam(config, measurements, params, start)
        with folder:
            files = write_fit(result, out)
    except OSError as exc:
        _fail(f"writing the fit into {out} failed: {exc.strerror or exc}", 1)
    except (ConfigError, FitInputError, InputError, ValueError, TypeError) as exc:
        if from_interrupt(exc):     # a Ctrl-C, possibly come back as a library's error
            _fail("interrupted; nothing was written", 130)
        _fail(str(exc), 2)
    except KeyboardInterrupt:
        _fail("interrupted; nothing was written", 130)
    except Exception as exc:  # an internal error: one line
        if from_interrupt(exc):
            _fail("interrupted; nothing was written", 130)
        _fail(f"internal error: {type(exc).__name__}: {exc}", 1)
    f = result.fit
    click.echo(f"fit of {config.name} to {data}: {f.measurements} measurements, "
               f"{f.jacobians} iterations ({f.evaluations} evaluations)")
    for name, value, error, x0 in zip(f.names, f.estimate, f.standard_error, f.start,
                                      strict=True):
        click.echo(f"  {name:4s} = {value:.10g} ± {error:.3g}   (start {x0:.6g})")
    click.echo(f"  residual norm {f.residual_norm:.6g} m, noise {f.noise:.3g} m")
    click.echo(f"  written to {', '.join(str(p) for p in files)}")
    if result.status != "ok":
        _fail(f"the fit failed: {result.reason}", 1)


def _stability_problem(path: str):
    """A TOML configuration as the plain problem of the stability analysis."""
    from .config import BeamConfig, ConfigError, load_config
    from .stability.problems import MATERIALS, Problem

    try:
        config = load_config(path)
    except ConfigError as exc:
        raise click.UsageError(str(exc)) from None
    g, march = config.grid, config.march
    common = {"direction": march.direction, "dt": g.dt, "ds": g.ds, "N": g.N, "A": g.A,
              "name": config.name}
    if isinstance(config, BeamConfig):
        preset, section = config.material.preset, config.section
        overridden = [k for k in ("E", "rho", "nu", "G") if getattr(config.material, k) is not None]
        if preset not in MATERIALS or overridden or section.shape != "square":
            raise click.UsageError(f"{path}: the stability analysis of the beam takes a material "
                                   f"preset ({', '.join(MATERIALS)}) without overrides and a "
                                   f"square section")
        sides = ("natural", "natural")
        if march.direction == "time":
            sides = tuple("prescribed" if s in ("clamped", "prescribed") else "natural"
                          for s in (config.sides.left, config.sides.right))
        extra = {}
        if config.initial.kind == "shape":
            extra = {"strain": tuple(config.initial.strain),
                     "velocity": tuple(config.initial.velocity)}
        return Problem(model="beam", material=preset, section=section.side, sides=sides,
                       **extra, **common)
    keys = ("left", "right") if march.direction == "time" else ("initial", "final")
    sides = tuple("natural" if getattr(config.sides, k) == "natural" else "prescribed"
                  for k in keys)
    return Problem(model=config.model, c=config.field.c, sides=sides, **common)


def _register_stability() -> None:
    from .stability import cli as stability_cli

    stability_cli.CONFIG_LOADER = _stability_problem
    main.add_command(stability_cli.stability)


_register_stability()
