"""One time step on rectangle cells against one time step on triangles: sine-Gordon and
Klein–Gordon, A = 160 elements, measured side by side after compilation.

    python benchmarks/rectangle.py [--A 160] [--steps 2000] [--repeat 5]

For each model it prints the cost of one step (best of --repeat runs of --steps steps,
divided by the number of steps) for the triangle scheme (explicit, one vectorized local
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


def per_step(lagrangian, grid, phi0, phi1, left, right, repeat):
    run = lambda: msvi.time_stepping(lagrangian, grid, phi0, phi1, left=left, right=right,  # noqa: E731
                                     chunk=grid.N)
    sol = run()  # compile
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best / (grid.N - 1), int(sol.iterations.max())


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
    for name, (make, exact) in models.items():
        phi0, phi1 = np.asarray(exact(0.0, s)), np.asarray(exact(dt, s))
        left = np.asarray(exact(grid.times, s[0]))
        right = np.asarray(exact(grid.times, s[-1]))
        costs = {}
        for rule in RULES:
            costs[rule] = per_step(make(rule), grid, phi0, phi1, left, right, args.repeat)
        base = costs["triangle"][0]
        for rule in RULES:
            cost, its = costs[rule]
            print(f"{name:18s} {rule:12s} {cost * 1e6:8.1f} us/step  {its} Newton iterations  "
                  f"ratio to triangle {cost / base:5.2f}")


if __name__ == "__main__":
    main()
