"""Beam time step on triangle and rectangle cells, and cost per unit of accuracy.

    python benchmarks/rectangle_beam.py [--steps 200] [--repeat 3] [--out docs/figures]

1. The free rubber beam (the ``free-beam`` scenario, 0.8 m, 1 cm square) at 160 elements,
   curvature 0.3/m, ``Δt = min(1e-4, Δs/(2c))``: the wall time of a time step after compilation for the
   triangle, trapezoidal and midpoint cells, and the ratio to the triangle (the generic local
   solve, as the rectangle cells use; and the beam's closed-form triangle step), with the
   closed-form local solves of the triangle and trapezoidal cells (``cayley_step``,
   ``trapezoidal_step``).
2. The steel cantilever of ``docs/beam_vibration.md``: for ``A = 20, 40, 80`` the error of the
   first bending frequency against Timoshenko (from the linearized scheme,
   ``msvi.models.beam.vibration.convergence_study`` at the same ``Δt``) and the measured
   wall time of one time step of the cantilever march (clamped at ``s = 0``, natural at
   ``s = L``), from which the wall time to march one period of that mode, ``(2π/ω_1)/Δt``
   steps, is extrapolated. The triangle and trapezoidal cells run at ``Δt`` from
   ``default_time_step`` (the explicit schemes' bound); the midpoint cell (the box scheme,
   stable at any Courant number) at the multiples ``--midpoint-dt`` of it (default 1, 10,
   100, 1000). Printed: ``Δt``, the Courant number ``c Δt/Δs``, residual evaluations per
   step, error, µs per step, seconds per period, and error x seconds (lower is better);
   figure ``rectangle_benchmark.png`` (error against wall time per period). The
   trapezoidal cell runs with both local solves (the generic one and the closed form).

    python benchmarks/rectangle_beam.py --parts accuracy --steps 100 --repeat 2 \
        --midpoint-dt 1 10 100 1000 --out /tmp
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import functools
import time
from pathlib import Path

import numpy as np

from msvi import Grid, NewtonError
from msvi.lie import lie_time_stepping
from msvi.models.beam import Beam, CrossSection, Material, advance, straight
from msvi.models.beam.scenarios import SPECS, build
from msvi.models.beam.vibration import convergence_study, default_time_step

CELLS = ("triangle", "trapezoidal", "midpoint")
#: every cell at the default rtol
RTOL = {"triangle": 1e-12, "trapezoidal": 1e-12, "midpoint": 1e-12}


def per_step(run, steps, repeat):
    run()  # compile
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best / steps


def free_beam(steps, repeat, A=160):
    """µs per step of each cell (and closed-form local solve) on the free beam, the runs of
    the cases alternated repeat by repeat (best of ``repeat`` each, after a compiling run), so
    that a slow spell of the machine touches every case alike."""
    runs = {}
    for cell in CELLS:
        spec = copy.deepcopy(SPECS["free-beam"])
        spec["quadrature"] = cell
        spec["initial"]["strain"] = [0.3, 0.0, 0.1, 0.0, 0.0, 1.0]
        scenario = build(spec)
        ds = 0.8 / A
        dt = min(1e-4, 0.5 * ds / scenario.beam.wave_speeds["axial"])
        case = dataclasses.replace(scenario, grid=Grid(N=steps, A=A, dt=dt, ds=ds))
        runs[cell] = functools.partial(case.run, rtol=RTOL[cell])
        if cell != "midpoint":
            # the beam's closed-form local solve of the same step (cayley_step for the
            # triangle, trapezoidal_step for the trapezoidal rectangle)
            runs[f"{cell}, closed form"] = functools.partial(case.run, rtol=RTOL[cell],
                                                             closed_form=True)
    for run in runs.values():
        run()  # compile
    best = dict.fromkeys(runs, np.inf)
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return {name: t / steps for name, t in best.items()}


def _cantilever_step(beam, A, dt, steps, repeat, cell, closed_form=False):
    """Wall time of one step of the cantilever march (clamped at s = 0, natural at s = L),
    after compilation (with the closed-form local solve if ``closed_form``); raises
    NewtonError if the march fails."""
    ds = 0.8 / A
    grid = Grid(N=steps, A=A, dt=dt, ds=ds)
    g0 = straight(grid)
    shape = np.linspace(0, 1, A + 1)[:, None]
    g1 = np.array(advance(g0, np.array([1e-3, 0, 0, 0, 1e-3, 0]) * shape, dt))
    g1[0] = g0[0]

    def run():
        return lie_time_stepping(beam.lagrangian, grid, g0, g1, left=g0[0], rtol=RTOL[cell],
                                 closed_form=closed_form)

    return per_step(run, steps, repeat), run


def cantilever(steps, repeat, As=(20, 40, 80), midpoint_factors=(1.0, 10.0, 100.0, 1000.0)):
    """Rows ``(cell, A, factor) -> (|error|, s per step, s per period, Δt, c Δt/Δs, mean
    residual evaluations per step)``: the triangle and trapezoidal cells at ``Δt`` from
    ``default_time_step`` (factor 1), the midpoint cell at ``factor`` times it."""
    steel = Material.steel()
    rows = {}
    for cell in CELLS:
        beam = Beam(steel, CrossSection.square(0.01, nu=steel.nu), quadrature=cell)
        c = max(beam.wave_speeds.values())
        factors = midpoint_factors if cell == "midpoint" else (1.0,)
        for factor in factors:
            st = convergence_study(beam, 0.8, As=As,
                                   dt=lambda ds, f=factor: f * default_time_step(beam, ds))
            for i, A in enumerate(As):
                ds = 0.8 / A
                dt = float(st["dt"][i])
                for closed in (False, True) if cell == "trapezoidal" else (False,):
                    label = f"{cell}, closed form" if closed else cell
                    try:
                        step, run = _cantilever_step(beam, A, dt, steps, repeat, cell, closed)
                    except NewtonError as err:
                        print(f"  {label} A = {A}, dt = {dt:.3g}: the march fails: {err}")
                        continue
                    evaluations = float(np.mean(run().iterations))
                    period = 2 * np.pi / st["omega"][i, 0]
                    rows[label, A, factor] = (abs(st["error"][i, 0]), step, step * period / dt,
                                              dt, c * dt / ds, evaluations)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    parser.add_argument("--parts", nargs="+", default=["step", "accuracy"])
    parser.add_argument("--midpoint-dt", nargs="+", type=float, default=[1.0, 10.0, 100.0, 1000.0],
                        metavar="FACTOR",
                        help="time steps of the midpoint rows, as multiples of "
                             "default_time_step (the explicit schemes' bound)")
    args = parser.parse_args()

    if "step" in args.parts:
        times = free_beam(args.steps, args.repeat)
        print("free rubber beam, 160 elements, time per step after compilation (ratios to the "
              "triangle with the generic local solve, and to the triangle with the beam's "
              "closed-form one):")
        closed = times["triangle, closed form"]
        for cell in (*CELLS, "triangle, closed form", "trapezoidal, closed form"):
            print(f"  {cell:24s} (rtol {1e-12:g}) {1e6 * times[cell]:9.0f} µs   ratio "
                  f"{times[cell] / times['triangle']:6.2f}   {times[cell] / closed:6.2f}")
    if "accuracy" not in args.parts:
        return

    rows = cantilever(args.steps, args.repeat, midpoint_factors=tuple(args.midpoint_dt))
    print("steel cantilever, bending 1 (Δt as a multiple of default_time_step; c Δt/Δs with "
          "the fastest wave speed; residual evaluations per step):")
    print("  | cell | A | Δt [s] | multiple | c Δt/Δs | evaluations | error | µs/step | "
          "s per period | error x s |")
    for (cell, A, factor), (err, step, period, dt, courant, evals) in rows.items():
        print(f"  | {cell} | {A} | {dt:.3g} | {factor:g} | {courant:.3g} | {evals:.2f} | "
              f"{err:.3e} | {1e6 * step:.0f} | {period:.4g} | {err * period:.3g} |")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
    series = ([(cell, 1.0) for cell in (*CELLS[:2], "trapezoidal, closed form")]
              + [("midpoint", f) for f in args.midpoint_dt])
    for (cell, factor), marker in zip(series, "os^vD<>ph", strict=False):
        pts = sorted((v[2], v[0], A) for (c, A, f), v in rows.items()
                     if c == cell and f == factor)
        if not pts:
            continue
        label = cell if cell != "midpoint" else f"midpoint, Δt x {factor:g}"
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], marker=marker, label=label)
        for x, y, A in pts:
            ax.annotate(f"A={A}", (x, y), fontsize=7, textcoords="offset points",
                        xytext=(4, 4))
    ax.set_xlabel("wall time to march one period of bending 1 [s] (extrapolated)")
    ax.set_ylabel("|ω_1/ω_Timoshenko - 1|")
    ax.set_title("Cantilever: accuracy against cost")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "rectangle_benchmark.png", dpi=110)
    print(f"figure: {args.out / 'rectangle_benchmark.png'}")


if __name__ == "__main__":
    main()
