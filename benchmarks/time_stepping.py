"""Time stepping sine-Gordon with A = 10^4 for 10^3 steps: msvi's generic autodiff march
against a hand-written vectorized NumPy leapfrog for the same equation, side by side.

    python benchmarks/time_stepping.py [--A 10000] [--steps 1000] [--repeat 3]

Prints both times (best of --repeat, after compilation), the ratio, and the largest
difference between the two solutions.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import msvi
from msvi.models import kink, sine_gordon


def numpy_leapfrog(phi0, phi1, n_steps, dt, ds, left, right):
    """(φ^{j+1} - 2φ^j + φ^{j-1})/Δt² = (φ_{a+1} - 2φ_a + φ_{a-1})/Δs² - sin φ_a^j."""
    out = np.empty((n_steps + 1, phi0.size))
    out[0], out[1] = phi0, phi1
    r2, dt2 = (dt / ds) ** 2, dt**2
    for j in range(1, n_steps):
        p, q, nxt = out[j - 1], out[j], out[j + 1]
        inner = q[1:-1]
        np.subtract(2.0 * inner, p[1:-1], out=nxt[1:-1])
        nxt[1:-1] += r2 * (q[2:] - 2.0 * inner + q[:-2]) - dt2 * np.sin(inner)
        nxt[0], nxt[-1] = left[j + 1], right[j + 1]
    return out


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return min(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--A", type=int, default=10_000)
    parser.add_argument("--steps", type=int, default=1_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    ds = 40.0 / args.A
    dt = 0.5 * ds
    grid = msvi.Grid(N=args.steps, A=args.A, dt=dt, ds=ds, s0=-20.0)
    exact = kink(velocity=0.5)
    s = grid.positions
    phi0, phi1 = np.asarray(exact(0.0, s)), np.asarray(exact(dt, s))
    left = np.asarray(exact(grid.times, -20.0))
    right = np.asarray(exact(grid.times, 20.0))
    lag = sine_gordon()

    def run_msvi():
        return msvi.time_stepping(lag, grid, phi0, phi1, left=left, right=right,
                                  chunk=args.steps).phi

    def run_numpy():
        return numpy_leapfrog(phi0, phi1, args.steps, dt, ds, left, right)

    start = time.perf_counter()
    run_msvi()
    compile_and_first = time.perf_counter() - start
    t_msvi, phi_msvi = best_of(run_msvi, args.repeat)
    t_numpy, phi_numpy = best_of(run_numpy, args.repeat)
    diff = np.abs(phi_msvi - phi_numpy).max()

    print(f"sine-Gordon, A = {args.A}, {args.steps} steps, dt = {dt:g}, ds = {ds:g}")
    print(f"msvi first call (compile + run) : {compile_and_first:8.3f} s")
    print(f"msvi time stepping (compiled)   : {t_msvi:8.3f} s  "
          f"({1e6 * t_msvi / args.steps:7.1f} us/step)")
    print(f"NumPy leapfrog                  : {t_numpy:8.3f} s  "
          f"({1e6 * t_numpy / args.steps:7.1f} us/step)")
    print(f"ratio msvi / NumPy              : {t_msvi / t_numpy:8.2f}")
    print(f"max |difference| of solutions   : {diff:.2e}")


if __name__ == "__main__":
    main()
