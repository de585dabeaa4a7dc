"""The ``msvi`` command."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import click
import numpy as np

from . import __version__

SCALAR_SCENARIOS = {
    "sine-gordon-kink": "sine-Gordon kink, v = 0.5, on [-10, 10] with its exact ends, "
                        "time stepping to T = 10",
    "wave": "linear wave at c dt = ds against d'Alembert's solution",
}


def _all_scenarios() -> dict[str, str]:
    from .models.beam.scenarios import SCENARIOS as BEAM

    return {**{name: sc.description for name, sc in BEAM.items()}, **SCALAR_SCENARIOS}


def _write_json(path: Path, data: dict) -> None:
    from .io.atomic import atomic_write

    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(data, indent=2) + "\n"))


def _partial_beam_solution(scenario, err):
    """What a failed beam march computed, as a Solution on the shorter grid (or None)."""
    import dataclasses

    from .solvers.solution import Solution

    g = err.phi
    grid = scenario.grid
    if scenario.direction == "space":
        done = g.shape[1] - 1
        if done < 2:
            return None
        short = dataclasses.replace(grid, A=done)
    else:
        done = g.shape[0] - 1
        if done < 2:
            return None
        short = dataclasses.replace(grid, N=done)
    return Solution(g, short, f"lie {scenario.direction} stepping (stopped)", np.zeros(0),
                    np.zeros(0, dtype=int))


def _beam_figures(beam, solution) -> dict:
    from .grid import TRIANGLE
    from .lie import lie_momentum_maps
    from .models.beam import momentum_maps, space_energy, strain_range, time_energy
    from .structure.momentum import rectangle_sum

    grid, g = solution.grid, solution.phi
    xi, eta = solution.info.get("xi"), solution.info.get("eta")
    JL, JN, sl, sn = momentum_maps(beam, grid, g, xi=xi, eta=eta)
    value, scale = rectangle_sum(lie_momentum_maps(beam.lagrangian, grid, g, xi=xi, eta=eta),
                                 TRIANGLE, grid)
    space = solution.method.startswith("lie space")
    J, Js, E = (JN, sn, space_energy(beam, grid, g)) if space else (JL, sl, time_energy(beam, grid, g))
    return {
        "momentum_map": "J_N" if space else "J_L",
        "momentum_map_drift": float(np.abs(J - J[0]).max() / np.abs(Js).max()),
        "energy": "E_N" if space else "E_L",
        "energy_relative_variation": float(np.ptp(E) / max(abs(E[0]), 1e-300)),
        "noether_residual": float(np.abs(np.asarray(value)).max() / np.abs(np.asarray(scale)).max()),
        "largest_strain": strain_range(beam, grid, g),
    }


def _run_beam(name: str, out: Path) -> int:
    from . import NewtonError
    from .io.paraview import write_paraview
    from .io.results import beam_dataset, write_netcdf
    from .models.beam.scenarios import SCENARIOS
    from .plots import plot_all

    scenario = SCENARIOS[name]
    start = time.perf_counter()
    summary = {"scenario": name, "description": scenario.description, "status": "ok",
               "material": scenario.beam.material.name, "section": scenario.beam.section.name,
               "N": scenario.grid.N, "A": scenario.grid.A, "dt": scenario.grid.dt,
               "ds": scenario.grid.ds}
    try:
        solution = scenario.run()
    except NewtonError as err:
        summary.update(status="failed", failure={"node": list(err.node),
                                                  "residual": err.residual, "message": str(err)})
        solution = _partial_beam_solution(scenario, err)
    summary["wall_time_s"] = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    if solution is not None:
        summary.update(_beam_figures(scenario.beam, solution))
        config = {"scenario": name, "N": scenario.grid.N, "A": scenario.grid.A,
                  "dt": scenario.grid.dt, "ds": scenario.grid.ds}
        ds = beam_dataset(scenario.beam, solution, config=config)
        write_netcdf(ds, out / "solution.nc")
        plot_all(ds, out)
        write_paraview(ds, out / "paraview", stride=max(1, solution.grid.N // 50))
    _write_json(out / "summary.json", summary)
    for key, value in summary.items():
        if key in ("failure", "largest_strain", "description"):
            continue
        click.echo(f"{key:28s} {value:.6g}" if isinstance(value, float) else f"{key:28s} {value}")
    if "largest_strain" in summary:
        strains = ", ".join(f"{k} {v:.3g}" for k, v in summary["largest_strain"].items())
        click.echo(f"{'largest strain':28s} {strains}")
    click.echo(f"{'written to':28s} {out}")
    if summary["status"] != "ok":
        click.echo(f"msvi: {name}: {summary['failure']['message']} (see docs/beam.md)", err=True)
        return 1
    return 0


def _run_kink():
    from .grid import Grid
    from .models import kink, sine_gordon, sine_gordon_energy
    from .solvers import time_stepping

    exact = kink(velocity=0.5)
    g = Grid(N=1000, A=400, dt=0.01, ds=0.05, s0=-10.0)
    sol = time_stepping(sine_gordon(), g, exact(0.0, g.positions), exact(g.dt, g.positions),
                        left=lambda t: exact(t, -10.0), right=lambda t: exact(t, 10.0))
    t, s = g.mesh()
    error = float(np.abs(sol.phi - np.asarray(exact(t, s))).max())
    energy = sine_gordon_energy(sol.phi, g)
    return g, sol, energy, {"max_error_vs_exact": error,
                            "energy_relative_variation": float(np.ptp(energy) / energy[0])}


def _run_wave():
    import jax.numpy as jnp

    from .grid import Grid
    from .models import dalembert, on_grid, wave, wave_energy
    from .solvers import time_stepping

    exact = dalembert(lambda x: jnp.exp(-40 * (x - 0.7) ** 2), lambda x: 0.0 * x)
    g = Grid(N=400, A=200, dt=0.01, ds=0.01)
    ref = on_grid(exact, g)
    sol = time_stepping(wave(1.0), g, ref[0], ref[1], left=lambda t: exact(t, 0.0),
                        right=lambda t: exact(t, g.L))
    return g, sol, wave_energy(sol.phi, g), {"max_error_vs_exact": float(np.abs(sol.phi - ref).max())}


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
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError) as exc:
        raise click.UsageError(f"cannot load model {model!r}: {type(exc).__name__}: {exc}") from None
    try:
        made = factory()
    except Exception as exc:
        raise click.UsageError(f"model factory {model!r} failed: {type(exc).__name__}: {exc}") from None
    if isinstance(made, DiscreteLagrangian):
        return default_problem(made, name=model)
    if isinstance(made, Problem):
        return made
    raise click.UsageError(f"model factory {model!r} must return a msvi.DiscreteLagrangian or a "
                           f"msvi.structure.report.Problem, got {type(made).__name__}")


def _switch_direction(problem, direction: str):
    """March the other way from the first two slices of the problem's own solution."""
    import dataclasses

    from .solvers import space_stepping, time_stepping

    march = time_stepping if problem.direction == "time" else space_stepping
    phi = march(problem.lagrangian, problem.grid, problem.phi0, problem.phi1).phi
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
    if direction is not None and direction != problem.direction:
        problem = _switch_direction(problem, direction)
    if sides == "prescribed":
        first = np.asarray(problem.phi0)
        problem = dataclasses.replace(problem, sides=(first[0], first[-1]))
    try:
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
    for name, text in _all_scenarios().items():
        click.echo(f"{name:18s} {text}")


@main.command()
@click.argument("scenario", default="seed-beam")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default ./msvi-output/SCENARIO).")
def run(scenario: str, out: Path | None) -> None:
    """Run a built-in SCENARIO (default: the seed's beam example) and write its results.

    Beam scenarios write solution.nc, summary.json, figures and ParaView files; exit status
    1 when the march fails (what was computed is still written), 2 on bad input.
    """
    runners = {"sine-gordon-kink": _run_kink, "wave": _run_wave}
    known = _all_scenarios()
    if scenario not in known:
        click.echo(f"msvi: unknown scenario {scenario!r}; choose from {', '.join(known)}",
                   err=True)
        sys.exit(2)
    if scenario not in runners:
        sys.exit(_run_beam(scenario, out or Path("msvi-output") / scenario))
    from .io.results import scalar_dataset, write_netcdf
    from .plots import plot_all

    start = time.perf_counter()
    g, sol, energy, figures = runners[scenario]()
    summary = {"scenario": scenario, "status": "ok", "N": g.N, "A": g.A, "dt": g.dt,
               "ds": g.ds, "wall_time_s": time.perf_counter() - start,
               "largest_newton_residual": float(sol.residual.max()), **figures}
    out = out or Path("msvi-output") / scenario
    out.mkdir(parents=True, exist_ok=True)
    ds = scalar_dataset(sol, energy=energy, config={"scenario": scenario})
    write_netcdf(ds, out / "solution.nc")
    plot_all(ds, out)
    _write_json(out / "summary.json", summary)
    for key, value in summary.items():
        click.echo(f"{key:28s} {value:.6g}" if isinstance(value, float) else f"{key:28s} {value}")
    click.echo(f"{'written to':28s} {out}")


def _results_folder(folder: Path) -> Path:
    if not (folder / "summary.json").exists() and not (folder / "solution.nc").exists():
        click.echo(f"msvi: {folder} holds no msvi results (no summary.json or solution.nc)",
                   err=True)
        sys.exit(2)
    return folder


@main.command()
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
def show(folder: Path) -> None:
    """Print the summary of a finished run in FOLDER."""
    summary = json.loads((_results_folder(folder) / "summary.json").read_text())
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
    """Redraw the figures of a run in FOLDER from its solution.nc alone."""
    from .io.results import read_netcdf
    from .plots import plot_all

    path = _results_folder(folder) / "solution.nc"
    if not path.exists():
        click.echo(f"msvi: {path} does not exist (the run stopped before any result)", err=True)
        sys.exit(2)
    for figure in plot_all(read_netcdf(path), folder):
        click.echo(str(figure))
