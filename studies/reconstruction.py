"""Reconstruct a time-stepping truth by space stepping from the motion of its base.

    python studies/reconstruction.py [--out docs/figures/reconstruction.png]

The truth is a free rubber beam (0.8 m, 1 cm square, no gravity) released bent and twisted
with a spin, computed by time stepping on the grid ``Δs = 0.02``, ``T = 300 Δt``. Space
stepping then starts from the base slices ``g[:, 0], g[:, 1]`` of the truth, with the truth's
first and last levels prescribed at ``j = 0, N``, on the same grid, and marches along the
beam. It prints, for each ``Δt``, the largest centroid error on every fifth slice and where
the reconstruction stops, and draws the error against arclength.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from msvi import Grid, NewtonError
from msvi.lie import lie_space_stepping, lie_time_stepping
from msvi.models.beam import Beam, CrossSection, Material, advance, from_strain


def reconstruct(beam, dt, N=300, A=40):
    grid = Grid(N=N, A=A, dt=dt, ds=0.8 / A)
    g0 = from_strain(grid, [2.0, 0.0, 1.0, 0.0, 0.0, 1.0])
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/reconstruction.png"))
    parser.add_argument("--dts", type=float, nargs="+", default=[5e-5, 1e-4, 2e-4, 3e-4])
    args = parser.parse_args()
    beam = Beam(Material.rubber(), CrossSection.square(0.01, Material.rubber()))
    c = beam.wave_speeds
    results = []
    for dt in args.dts:
        grid, error, stop = reconstruct(beam, dt)
        results.append((dt, grid, error, stop))
        courant = ", ".join(f"{k} {v * dt / grid.ds:.2f}" for k, v in c.items())
        print(f"dt = {dt:.1e} (c dt/ds: {courant}); stops at {stop or 'the end'}")
        print("  error [m] every 5th slice: " + " ".join(f"{e:.1e}" for e in error[::5]))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    for dt, grid, error, stop in results:
        s = grid.positions[: len(error)]
        label = f"Δt = {dt:.0e} s" + (f", fails at a = {stop[1]}" if stop else "")
        ax.semilogy(s[1:], np.maximum(error[1:], 1e-17), marker="o", ms=3, label=label)
    ax.set_xlabel("arclength s [m]")
    ax.set_ylabel("max centroid error over t [m]")
    ax.set_title("Space-stepping reconstruction of a time-stepping truth (rubber, Δs = 0.02 m)")
    ax.set_xlim(0, 0.8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
