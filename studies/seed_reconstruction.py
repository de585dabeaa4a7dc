"""The seed's Sec. 5 as a pipeline: reconstruct a driven beam from the motion and strain of its
end, against the coarse grid, the material, the length and the measurement noise.

    python studies/seed_reconstruction.py [--out docs/figures/seed_reconstruction.png]
                                          [--parts grids materials lengths noise]

The truth: the beam (1 cm square, at rest, straight) driven at s = 0 by the seed's twist xi_0
times sin^4(pi t/T), T = 2 s, free at s = L, computed by time stepping at 0.8 of the explicit
bound (msvi.models.beam.reconstruction.driven_truth). The measurements: the end and the section
at s = ds of the coarse grid at its times (with Gaussian noise in the noise part). The
reconstruction: space stepping with zero momentum at t = 0, T (Sec. 5.2). For each setting it
prints the stability prediction of the coarse grid (growth factor G, verdict), the largest
position and rotation errors against the truth (over every node of the coarse grid) and at the
free end, or where the march stops.

- grids: steel, L = 0.8 m, (dt, ds) = (0.04, 0.02), (0.02, 0.01), (0.01, 0.005), against one
  truth at ds = 0.0025 kept every 0.01 s (the measured convergence order per halving);
- materials: steel, aluminium, polyethylene, rubber on the seed's grid;
- lengths: steel, L = 0.4, 0.8, 1.6 m on the seed's steps;
- noise: steel on the seed's grid, position noise sigma = 1e-10 .. 1e-6 m, 5 seeds each: the
  measured free-end error over sigma G.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from msvi import Grid
from msvi.models.beam import Beam, CrossSection, Material
from msvi.models.beam.end_motion import WindowedTwist
from msvi.models.beam.reconstruction import add_noise, driven_truth, errors, measure, reconstruct
from msvi.models.beam.seed import XI_0
from msvi.stability import Problem, stability_check

T = 2.0
MOTION = WindowedTwist(tuple(XI_0), T, "sin4")
MATERIALS = {"steel": Material.steel, "aluminium": Material.aluminium,
             "polyethylene": Material.polyethylene, "rubber": Material.rubber}


def beam_of(material: str) -> Beam:
    m = MATERIALS[material]()
    return Beam(m, CrossSection.square(0.01, m))


def prediction(beam: Beam, grid: Grid):
    problem = Problem(model="beam", direction="space", dt=grid.dt, ds=grid.ds, N=grid.N,
                      A=grid.A, sides=("natural", "natural"), section=0.01)
    return stability_check(problem, lagrangian=beam.lagrangian, wave_speeds=beam.wave_speeds)


def one(beam, grid, truth, data=None):
    pred = prediction(beam, grid)
    data = measure(truth, grid) if data is None else data
    start = time.perf_counter()
    rec = reconstruct(beam, grid, data)
    wall = time.perf_counter() - start
    e = errors(rec.g, truth, grid)
    stop = None if rec.completed else (rec.failure.node, rec.failure.residual)
    return pred, e, stop, wall


def line(label, pred, e, stop):
    G = pred.amplification
    where = "completes" if stop is None else f"stops at {stop[0]}, residual {stop[1]:.2g}"
    return (f"{label:28s} G = {G:9.3g} ({pred.verdict:8s})  largest {e['position'].max():9.3g} m "
            f"{e['rotation'].max():9.3g} rad  free end {e['free_end_position']:9.3g} m  "
            f"({e['slices']} slices) {where}")


def grids(results):
    beam = beam_of("steel")
    finest = Grid(N=200, A=160, dt=0.01, ds=0.005)
    start = time.perf_counter()
    truth = driven_truth(beam, finest, MOTION, refine=2)
    print(f"truth: ds = {truth.ds}, dt = {truth.dt:.4g} s, {truth.steps} steps, "
          f"{time.perf_counter() - start:.0f} s")
    previous = None
    for k, (dt, ds) in enumerate([(0.04, 0.02), (0.02, 0.01), (0.01, 0.005)]):
        grid = Grid(N=round(T / dt), A=round(0.8 / ds), dt=dt, ds=ds)
        pred, e, stop, _ = one(beam, grid, truth)
        largest = float(e["position"].max())
        order = "" if previous is None else f"  order {math.log2(previous / largest):.2f}"
        print(line(f"dt = {dt}, ds = {ds}", pred, e, stop) + order)
        results["grids"].append((dt, ds, e, pred.amplification))
        previous = largest


def materials(results):
    grid = Grid(N=50, A=40, dt=0.04, ds=0.02)
    for name in MATERIALS:
        beam = beam_of(name)
        truth = driven_truth(beam, grid, MOTION)
        pred, e, stop, _ = one(beam, grid, truth)
        print(line(name, pred, e, stop) + f"  (truth dt {truth.dt:.3g} s, {truth.steps} steps)")
        results["materials"].append((name, e, stop))


def lengths(results):
    beam = beam_of("steel")
    for L in (0.4, 0.8, 1.6):
        grid = Grid(N=50, A=round(L / 0.02), dt=0.04, ds=0.02)
        truth = driven_truth(beam, grid, MOTION)
        pred, e, stop, _ = one(beam, grid, truth)
        print(line(f"L = {L} m", pred, e, stop))
        results["lengths"].append((L, e, stop))


def noise(results):
    beam = beam_of("steel")
    grid = Grid(N=50, A=40, dt=0.04, ds=0.02)
    truth = driven_truth(beam, grid, MOTION)
    clean = measure(truth, grid)
    G = prediction(beam, grid).amplification
    for sigma in (1e-10, 1e-9, 1e-8, 1e-7, 1e-6):
        free, stops = [], 0
        for seed in range(5):
            _, e, stop, _ = one(beam, grid, truth,
                                add_noise(clean, grid.ds, position=sigma, seed=seed))
            if stop is None:
                free.append(e["free_end_position"])
            else:
                stops += 1
        mean = float(np.mean(free)) if free else float("nan")
        print(f"sigma = {sigma:7.0e} m: mean free-end error {mean:9.3g} m = "
              f"{mean / (sigma * G):6.3f} sigma G (G = {G:.3g}); {stops} of 5 stopped")
        results["noise"].append((sigma, mean, G))


def figure(results, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    ax = axes[0]
    for dt, ds, e, _ in results["grids"]:
        s = ds * np.arange(e["position_per_slice"].size)
        ax.semilogy(s[1:], np.maximum(e["position_per_slice"][1:], 1e-17), marker=".",
                    label=f"Δt = {dt}, Δs = {ds}")
    ax.set(xlabel="s [m]", ylabel="largest position error over t [m]",
           title="steel, L = 0.8 m: the coarse grid")
    ax.legend(fontsize=8)
    ax = axes[1]
    for name, e, stop in results["materials"]:
        s = 0.02 * np.arange(e["position_per_slice"].size)
        ax.semilogy(s[1:], np.maximum(e["position_per_slice"][1:], 1e-17), marker=".",
                    label=name + ("" if stop is None else f" (stops at a = {stop[0][1]})"))
    ax.set(xlabel="s [m]", title="Δt = 0.04, Δs = 0.02: the material")
    ax.legend(fontsize=8)
    ax = axes[2]
    if results["noise"]:
        sigma, mean, G = (np.array(x) for x in zip(*results["noise"]))
        ax.loglog(sigma, mean, "o-", label="measured (mean of 5 seeds)")
        ax.loglog(sigma, sigma * G, "k--", label="σ G (stability prediction)")
    ax.set(xlabel="σ of the position noise [m]", ylabel="free-end position error [m]",
           title="steel, seed grid: measurement noise")
    ax.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"figure: {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/seed_reconstruction.png"))
    parser.add_argument("--parts", nargs="+", default=["grids", "materials", "lengths", "noise"])
    args = parser.parse_args()
    results = {"grids": [], "materials": [], "lengths": [], "noise": []}
    for part in args.parts:
        print(f"-- {part}")
        {"grids": grids, "materials": materials, "lengths": lengths, "noise": noise}[part](
            results)
    figure(results, args.out)


if __name__ == "__main__":
    main()
