"""The beam on triangle and rectangle cells: frequencies, the seed's space stepping, and the
reconstruction of a time-stepping truth.

    python studies/rectangle_beam.py [--parts frequencies seed reconstruction] [--out docs/figures]

* ``frequencies``: the clamped-free steel cantilever (0.8 m, 1 cm square) against Timoshenko,
  A = 20..320, for the three cells; figure ``rectangle_frequencies.png``.
* ``seed``: space stepping of the seed's Sec. 5 data (``seed_end_motion`` with its non-rigid
  part scaled by ``deviation``) on the seed's grid with steel, for the three cells; where each
  run stops; figure ``rectangle_seed.png``.
* ``reconstruction``: a free rubber beam (curvature 0.3/m, twist 0.1/m, spinning) computed by
  time stepping with each cell, then reconstructed by space stepping with the same cell from
  its base slices, with the truth's first and last levels prescribed; figure
  ``rectangle_reconstruction.png``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from msvi import Grid, NewtonError
from msvi.lie import lie_space_stepping, lie_time_stepping
from msvi.models.beam import (
    Beam,
    CrossSection,
    Material,
    advance,
    from_strain,
    seed_end_motion,
)
from msvi.models.beam.scenarios import SCENARIOS
from msvi.models.beam.vibration import convergence_study

CELLS = ("triangle", "trapezoidal", "midpoint")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def frequencies(out: Path) -> None:
    steel = Material.steel()
    studies = {}
    for cell in CELLS:
        beam = Beam(steel, CrossSection.square(0.01, nu=steel.nu), quadrature=cell)
        start = time.perf_counter()
        st = convergence_study(beam, 0.8, As=(20, 40, 80, 160, 320))
        studies[cell] = st
        print(f"{cell}: ({time.perf_counter() - start:.1f} s)")
        for i, A in enumerate(st["A"]):
            print(f"  A = {A:4d}: " + ", ".join(f"{w:.6f} ({e:+.4e})" for w, e in
                                               zip(st["omega"][i], st["error"][i], strict=True)))
        print("  measured order: " + ", ".join(f"{p:.4f}" for p in st["order"]))
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True, sharey=True)
    names = ("bending 1", "bending 2", "torsion 1")
    for m, ax in enumerate(axes):
        for cell, marker in zip(CELLS, "os^", strict=True):
            st = studies[cell]
            ax.loglog(st["ds"], np.abs(st["error"][:, m]), marker=marker,
                      label=f"{cell} (order {st['order'][m]:.2f})")
        ax.set_title(f"cantilever {names[m]}")
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_xlabel("Δs [m]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("|ω/ω_Timoshenko - 1|")
    fig.savefig(out / "rectangle_frequencies.png", dpi=110)


def seed(out: Path, deviations=(0.0, 0.01, 0.1, 0.3, 0.5, 1.0)) -> None:
    grid = SCENARIOS["seed-beam-literal"].grid
    steel = Material.steel()
    reached = {}
    print(f"seed grid N = {grid.N}, A = {grid.A}, dt = {grid.dt}, ds = {grid.ds}, steel")
    for cell in CELLS:
        beam = Beam(steel, CrossSection.square(0.01, steel), quadrature=cell)
        for dev in deviations:
            g0, g1 = seed_end_motion(grid, dev)
            start = time.perf_counter()
            try:
                lie_space_stepping(beam.lagrangian, grid, g0, g1)
                result, a = "completes", grid.A
            except NewtonError as err:
                result, a = f"fails at (j, a) = {err.node}, residual {err.residual:.2f}", err.node[1]
            reached[cell, dev] = a
            print(f"  {cell:11s} deviation {dev:4.2f}: {result} ({time.perf_counter() - start:.1f} s)")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.8), constrained_layout=True)
    x = np.arange(len(deviations))
    for k, cell in enumerate(CELLS):
        ax.bar(x + (k - 1) * 0.27, [reached[cell, d] for d in deviations], width=0.27,
               label=cell)
    ax.axhline(grid.A, color="k", lw=0.8, ls="--")
    ax.set_xticks(x, [f"{d:g}" for d in deviations])
    ax.set_xlabel("deviation (1 = the seed's data)")
    ax.set_ylabel("last slice a reached (40 = complete)")
    ax.set_title("Space stepping of the seed's end motion (steel, Δs = 0.02, Δt = 0.04)")
    ax.legend(fontsize=8)
    fig.savefig(out / "rectangle_seed.png", dpi=110)


def reconstruct(beam, dt, N=300, A=40):
    grid = Grid(N=N, A=A, dt=dt, ds=0.8 / A)
    g0 = from_strain(grid, [0.3, 0.0, 0.1, 0.0, 0.0, 1.0])
    g1 = advance(g0, [0.0, 0.0, 3.0, 0.1, 0.0, 0.0], grid.dt)
    truth = lie_time_stepping(beam.lagrangian, grid, g0, g1).phi
    stop = None
    try:
        rec = lie_space_stepping(beam.lagrangian, grid, truth[:, 0], truth[:, 1],
                                 initial=truth[0], final=truth[-1]).phi
    except NewtonError as err:
        rec, stop = err.phi, err.node
    n = rec.shape[1]
    error = np.abs(rec[..., :3, 3] - truth[:, :n, :3, 3]).max(axis=(0, 2))
    return grid, error, stop


def reconstruction(out: Path, dts=(1e-4, 3e-4)) -> None:
    rubber = Material.rubber()
    results = []
    for cell in CELLS:
        beam = Beam(rubber, CrossSection.square(0.01, rubber), quadrature=cell)
        for dt in dts:
            start = time.perf_counter()
            try:
                grid, error, stop = reconstruct(beam, dt)
            except NewtonError as err:
                print(f"  {cell:11s} dt = {dt:.0e}: the time-stepping truth fails at {err.node}")
                continue
            results.append((cell, dt, grid, error, stop))
            print(f"  {cell:11s} dt = {dt:.0e}: stops at {stop or 'the end'}; error at "
                  f"s = 0.1 m {error[5] if len(error) > 5 else np.nan:.1e} m "
                  f"({time.perf_counter() - start:.1f} s)")
            print("      error [m] every 5th slice: " + " ".join(f"{e:.1e}" for e in error[::5]))
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.4), constrained_layout=True)
    styles = {"triangle": "-", "trapezoidal": "--", "midpoint": ":"}
    for cell, dt, grid, error, stop in results:
        s = grid.positions[: len(error)]
        label = f"{cell}, Δt = {dt:.0e}" + (f", fails at a = {stop[1]}" if stop else "")
        ax.semilogy(s[1:], np.maximum(error[1:], 1e-17), ls=styles[cell], marker="o", ms=2.5,
                    label=label)
    ax.set_xlabel("arclength s [m]")
    ax.set_ylabel("max centroid error over t [m]")
    ax.set_title("Reconstruction of a time-stepping truth (rubber, Δs = 0.02 m)")
    ax.set_xlim(0, 0.8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(out / "rectangle_reconstruction.png", dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="+", default=["frequencies", "seed", "reconstruction"])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for part in args.parts:
        print(f"== {part}")
        {"frequencies": frequencies, "seed": seed, "reconstruction": reconstruction}[part](args.out)


if __name__ == "__main__":
    main()

