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
