"""Beam benchmarks: space stepping of the seed scenarios and time-stepping throughput.

    python benchmarks/beam.py [--repeat 5] [--sizes 40 80 160 320 640] [--steps 500]

Prints, after compilation: the wall time of the `seed-beam-gentle` space stepping (the seed's
grid and end motion with 1% of its non-rigid part; the seed's own data stop at a = 2, see
docs/beam.md) and of `seed-beam` up to its failure; then the time stepper of a free rubber
beam at several numbers of elements, in µs per step and per element-step, with the generic
local solve and with the beam's closed-form one.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from msvi import Grid, NewtonError
from msvi.models.beam.scenarios import SCENARIOS


def best(fn, repeat):
    fn()  # compile
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[40, 80, 160, 320, 640])
    parser.add_argument("--steps", type=int, default=500)
    args = parser.parse_args()

    gentle = SCENARIOS["seed-beam-gentle"]
    t = best(gentle.run, args.repeat)
    print(f"seed-beam-gentle space stepping (N = {gentle.grid.N}, A = {gentle.grid.A}): "
          f"{1e3 * t:7.1f} ms")

    seed = SCENARIOS["seed-beam"]

    def run_seed():
        try:
            seed.run()
        except NewtonError:
            pass

    t = best(run_seed, args.repeat)
    print(f"seed-beam space stepping up to its failure at a = 2:           {1e3 * t:7.1f} ms")

    free = SCENARIOS["free-beam"]
    c = free.beam.wave_speeds["axial"]
    print(f"free rubber beam, dt = min({free.grid.dt:g}, ds / (2c)), c = {c:.1f} m/s, "
          f"{args.steps} steps:")
    print("(generic: the Newton solve with automatic differentiation; closed form: "
          "msvi.models.beam.cayley_step, the same equations; both timed in this run)")
    print(f"{'elements':>9s} {'dt':>9s} {'generic us/step':>16s} {'closed us/step':>15s} "
          f"{'closed us/(step*element)':>25s} {'ratio':>6s}")
    for A in args.sizes:
        ds = 0.8 / A
        dt = min(free.grid.dt, 0.5 * ds / c)  # time stepping needs c dt <= ds
        grid = Grid(N=args.steps, A=A, dt=dt, ds=ds)
        case = dataclasses.replace(free, grid=grid)
        reps = max(1, args.repeat // 2)
        tg = best(lambda: case.run(closed_form=False), reps)
        tc = best(lambda: case.run(closed_form=True), reps)
        us_g, us_c = 1e6 * tg / args.steps, 1e6 * tc / args.steps
        print(f"{A:9d} {dt:9.2e} {us_g:16.1f} {us_c:15.1f} {us_c / A:25.3f} {us_g / us_c:6.2f}")


if __name__ == "__main__":
    main()
