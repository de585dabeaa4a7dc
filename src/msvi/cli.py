"""The ``msvi`` command."""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import click
import numpy as np

from . import __version__

SCENARIOS = {
    "sine-gordon-kink": "sine-Gordon kink, v = 0.5, on [-10, 10] with its exact ends, "
                        "time stepping to T = 10 (the default)",
    "wave": "linear wave at c dt = ds against d'Alembert's solution",
}


def _atomic_save_npz(path: Path, **arrays) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
    return g, sol, {"max_error_vs_exact": error,
                    "energy_relative_variation": float(np.ptp(energy) / energy[0])}


def _run_wave():
    import jax.numpy as jnp

    from .grid import Grid
    from .models import dalembert, on_grid, wave
    from .solvers import time_stepping

    exact = dalembert(lambda x: jnp.exp(-40 * (x - 0.7) ** 2), lambda x: 0.0 * x)
    g = Grid(N=400, A=200, dt=0.01, ds=0.01)
    ref = on_grid(exact, g)
    sol = time_stepping(wave(1.0), g, ref[0], ref[1], left=lambda t: exact(t, 0.0),
                        right=lambda t: exact(t, g.L))
    return g, sol, {"max_error_vs_exact": float(np.abs(sol.phi - ref).max())}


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
    for name, text in SCENARIOS.items():
        click.echo(f"{name:20s} {text}")


@main.command()
@click.argument("scenario", default="sine-gordon-kink")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Folder for solution.npz and summary.json (default ./msvi-output/SCENARIO).")
def run(scenario: str, out: Path | None) -> None:
    """Run a built-in SCENARIO and print its figures of merit."""
    runners = {"sine-gordon-kink": _run_kink, "wave": _run_wave}
    if scenario not in runners:
        click.echo(f"msvi: unknown scenario {scenario!r}; choose from {', '.join(runners)}",
                   err=True)
        sys.exit(2)
    start = time.perf_counter()
    g, sol, figures = runners[scenario]()
    summary = {"scenario": scenario, "status": "ok", "N": g.N, "A": g.A, "dt": g.dt,
               "ds": g.ds, "wall_time_s": time.perf_counter() - start,
               "largest_newton_residual": float(sol.residual.max()), **figures}
    out = out or Path("msvi-output") / scenario
    _atomic_save_npz(out / "solution.npz", phi=sol.phi, t=g.times, s=g.positions)
    tmp = out / ".summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(tmp, out / "summary.json")
    for key, value in summary.items():
        click.echo(f"{key:28s} {value:.6g}" if isinstance(value, float) else f"{key:28s} {value}")
    click.echo(f"{'written to':28s} {out}")
