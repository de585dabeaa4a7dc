"""Beam benchmarks: space stepping of the seed scenarios and time-stepping throughput.

    python benchmarks/beam.py [--repeat 5] [--sizes 40 80 160 320 640] [--steps 513 2049]

Prints, after compilation: the wall time of the `seed-beam-gentle` space stepping (the seed's
grid and end motion with 1% of its non-rigid part; the seed's own data stop at a = 2, see
docs/beam.md) and of `seed-beam` up to its failure; then the time stepper of a free rubber
beam at several numbers of elements A, with the generic local solve and with the beam's
closed-form one.

The cost of a step is the difference of two runs of different lengths (``--steps N1 N2``,
best of ``--repeat`` each) divided by ``N2 - N1``: what one more step costs, without the fixed
costs of a call (building and validating the initial levels, dispatch), which would otherwise
dominate at small A. The table gives it in µs per step and per element-step, and a least
squares fit ``t(A) = t_0 + b A`` per local solve with the largest relative deviation of the
measurements from it: throughput grows linearly in A when the fit holds and ``t_0`` is small
beside ``b A``. The columns "alone" time the compiled chunks of the march by themselves (from
the same first levels, ``msvi.solvers.driver.run_chunk``), without
returning the history: the difference to the whole call is the cost of storing every level,
``(A+1) x 16`` doubles of ``g`` and ``A x 6`` of ``ξ`` per step, which grows with A too but
leaves the caches at a few hundred elements.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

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


def step_alone(case, closed: bool, repeat: int, chunks: int = 4) -> float:
    """µs per step of ``chunks`` compiled chunks of 256 steps of the march of ``case`` alone."""
    import jax
    import jax.numpy as jnp

    from msvi.lie.march_data import side_values
    from msvi.lie.triangle_step import TrianglePlan, initial_state, stepper_for
    from msvi.solvers.boundary import Natural, as_condition
    from msvi.solvers.driver import run_chunk

    lag, grid = case.beam.lagrangian, case.grid
    g0, g1 = (jnp.asarray(x) for x in case.data(grid))
    left, right = (as_condition(v, k) for v, k in zip(case.sides, ("a=0", "a=A")))
    plan = TrianglePlan(lag, grid, isinstance(left, Natural), isinstance(right, Natural), 1e-12,
                        25, closed)
    stepper = stepper_for(plan)
    sides = (jnp.asarray(side_values(lag, grid, left, "first")),
             jnp.asarray(side_values(lag, grid, right, "last")))
    init = jax.jit(initial_state)

    def run():
        state, _ = init(plan, g0, g1)
        for k in range(chunks):
            state, out = run_chunk(stepper, plan, state,
                                   np.arange(1 + 256 * k, 1 + 256 * (k + 1)), sides)
        jax.block_until_ready((state, out))

    return 1e6 * best(run, repeat) / (256 * chunks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[40, 80, 160, 320, 640])
    parser.add_argument("--steps", type=int, nargs=2, default=[513, 2049],
                        metavar=("N1", "N2"),
                        help="the two run lengths (N - 1 a multiple of the march's chunk of 256 "
                             "steps, which a run always computes whole)")
    args = parser.parse_args()

    gentle = SCENARIOS["seed-beam-gentle"]
    t = best(gentle.run, args.repeat)
    print(f"seed-beam-gentle space stepping (N = {gentle.grid.N}, A = {gentle.grid.A}): "
          f"{1e3 * t:7.1f} ms")

    seed = SCENARIOS["seed-beam-literal"]

    def run_seed():
        try:
            seed.run()
        except NewtonError:
            pass

    t = best(run_seed, args.repeat)
    print(f"seed-beam-literal space stepping up to its failure at a = 2:           {1e3 * t:7.1f} ms")

    free = SCENARIOS["free-beam"]
    c = free.beam.wave_speeds["axial"]
    n1, n2 = args.steps
    if not 2 <= n1 < n2:
        raise SystemExit(f"--steps needs 2 <= N1 < N2, got {n1} {n2}")
    print(f"free rubber beam, dt = min({free.grid.dt:g}, ds / (2c)), c = {c:.1f} m/s; cost of a "
          f"step from runs of {n1} and {n2} steps:")
    print("(generic: the Newton solve with automatic differentiation; closed form: "
          "msvi.models.beam.cayley_step, the same equations; both timed in this run)")
    print(f"{'elements':>9s} {'dt':>9s} {'generic us/step':>16s} {'closed us/step':>15s} "
          f"{'generic us/(step*el)':>21s} {'closed us/(step*el)':>20s} {'ratio':>6s} "
          f"{'generic alone':>14s} {'closed alone':>13s}")
    sizes, cost = [], {"generic": [], "closed form": [], "generic alone": [],
                       "closed form alone": []}
    for A in args.sizes:
        ds = 0.8 / A
        dt = min(free.grid.dt, 0.5 * ds / c)  # time stepping needs c dt <= ds
        reps = max(1, args.repeat // 2)
        per_step = {}
        for name, closed in (("generic", False), ("closed form", True)):
            t = [best(lambda n=n: dataclasses.replace(free, grid=Grid(N=n, A=A, dt=dt, ds=ds))
                      .run(closed_form=closed), reps) for n in (n1, n2)]
            per_step[name] = 1e6 * (t[1] - t[0]) / (n2 - n1)
            cost[name].append(per_step[name])
            case = dataclasses.replace(free, grid=Grid(N=n2, A=A, dt=dt, ds=ds))
            per_step[name + " alone"] = step_alone(case, closed, reps)
            cost[name + " alone"].append(per_step[name + " alone"])
        sizes.append(A)
        g, k = per_step["generic"], per_step["closed form"]
        print(f"{A:9d} {dt:9.2e} {g:16.1f} {k:15.1f} {g / A:21.3f} {k / A:20.3f} {g / k:6.2f} "
              f"{per_step['generic alone']:14.1f} {per_step['closed form alone']:13.1f}")
    if len(sizes) >= 3:
        a = np.asarray(sizes, dtype=float)
        for name, t in cost.items():
            t = np.asarray(t)
            b, t0 = np.polyfit(a, t, 1)
            dev = np.max(np.abs(t - (t0 + b * a)) / t)
            slope = np.polyfit(np.log(a[-3:]), np.log(t[-3:]), 1)[0]
            print(f"{name}: t(A) = {t0:.1f} + {b:.3f} A us per step (largest deviation "
                  f"{dev:.0%}); log-log slope over the last three sizes {slope:.2f}")


if __name__ == "__main__":
    main()
