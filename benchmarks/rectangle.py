"""One time step on rectangle cells against one time step on triangles: sine-Gordon and
Klein–Gordon, A = 160 elements, measured side by side after compilation.

    python benchmarks/rectangle.py [--A 160] [--steps 2000] [--repeat 5]

For each model it prints the cost of one step (best of --repeat runs of --steps steps,
divided by the number of steps; the repeats alternate between the schemes) for the triangle scheme (explicit, one vectorized local
Newton), the trapezoidal and the midpoint rectangle schemes (implicit across a: a
block-tridiagonal Newton solve per step), the Newton iterations per step, and the ratios to
the triangle step.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import msvi
from msvi.models import kink, klein_gordon, plane_wave, sine_gordon

RULES = ("triangle", "trapezoidal", "midpoint")


def timed(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--A", type=int, default=160)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()

    ds = 20.0 / args.A
    dt = 0.5 * ds
    grid = msvi.Grid(N=args.steps, A=args.A, dt=dt, ds=ds, s0=-10.0)
    s = grid.positions
    models = {
        "sine-gordon kink": (sine_gordon, kink(velocity=0.5)),
        "klein-gordon wave": (lambda q: klein_gordon(1.0, 1.0, q), plane_wave(2.0, 1.0, 1.0)),
    }
    print(f"A = {args.A} elements, {args.steps} steps, dt = {dt:g}, ds = {ds:g}; "
          f"best of {args.repeat}")
    runs, iterations = {}, {}
    for name, (make, exact) in models.items():
        phi0, phi1 = np.asarray(exact(0.0, s)), np.asarray(exact(dt, s))
        left = np.asarray(exact(grid.times, s[0]))
        right = np.asarray(exact(grid.times, s[-1]))
        for rule in RULES:
            lag = make(rule)

            def run(lag=lag, phi0=phi0, phi1=phi1, left=left, right=right):
                return msvi.time_stepping(lag, grid, phi0, phi1, left=left, right=right,
                                          chunk=grid.N)

            iterations[name, rule] = int(run().iterations.max())  # compiles
            runs[name, rule] = run
    # side by side: the repeats go round all the runs, so that a change of the machine's
    # load affects every run alike; the best of the repeats is kept
    best = {key: np.inf for key in runs}
    for _ in range(args.repeat):
        for key, run in runs.items():
            best[key] = min(best[key], timed(run))
    for name in models:
        base = best[name, "triangle"]
        for rule in RULES:
            cost = best[name, rule] / (grid.N - 1)
            print(f"{name:18s} {rule:12s} {cost * 1e6:8.1f} us/step  "
                  f"{iterations[name, rule]} Newton iterations  "
                  f"ratio to triangle {best[name, rule] / base:5.2f}")


if __name__ == "__main__":
    main()
