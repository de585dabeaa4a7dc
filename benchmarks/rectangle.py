"""One time step on rectangle cells against one time step on triangles: sine-Gordon and
Klein–Gordon, A = 160 elements, measured side by side after compilation; then the cost per
unit of accuracy on the sine-Gordon kink.

    python benchmarks/rectangle.py [--A 160] [--steps 2000] [--repeat 5] [--accuracy-only]
                                   [--clock cpu] [--steps-only] [--previous REV]

For each model it prints the cost of one step (best of --repeat runs of --steps steps,
divided by the number of steps; the repeats alternate between the schemes) for the triangle scheme (explicit, one vectorized local
Newton), the trapezoidal and the midpoint rectangle schemes (implicit across a: a
block-tridiagonal Newton solve per step), the Newton iterations per step, and the ratios to
the triangle step. With ``--previous REV`` the rectangle rules run also with the level step
(``src/msvi/solvers/level_step.py``) of the git revision ``REV``, in the same process, their
repeats alternating with the others, and the largest difference of the two marches is printed
(the previous step's march computes the known part of each step's rows itself, as that
revision's march did; see ``level_step_carried``).

Cost per unit of accuracy: the moving kink (velocity 0.5, exact solution), prescribed ends,
Δt = Δs/2, marched to t = 4 on four grids (Δs = 0.2 .. 0.025); for each scheme the wall time
of the whole march after compilation (best of --repeat, alternating), the largest error at
t = 4 and their product, error x seconds (lower is better: less error for the same time).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import msvi
from msvi.models import kink, klein_gordon, plane_wave, sine_gordon
from msvi.solvers import rectangle_step as stepping   # the stepper looks these names up here

RULES = ("triangle", "trapezoidal", "midpoint")


CLOCK = time.perf_counter
CLOCK_NAME = "wall"


def timed(run) -> float:
    start = CLOCK()
    run()
    return CLOCK() - start


def previous_level_step(rev: str):
    """The module ``msvi.solvers.level_step`` as of the git revision ``rev``, loaded next to
    the present one (as ``msvi.solvers._level_step_previous``)."""
    root = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "show", f"{rev}:src/msvi/solvers/level_step.py"], cwd=root,
                            check=True, capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "level_step_previous.py"
    path.write_text(source)
    name = "msvi.solvers._level_step_previous"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def accuracy(repeat: int) -> None:
    """Error reached against wall time, the kink on four grids, the three schemes."""
    exact = kink(velocity=0.5)
    T = 4.0
    runs, errors, sizes = {}, {}, []
    for ds in (0.2, 0.1, 0.05, 0.025):
        dt = 0.5 * ds
        grid = msvi.Grid(N=round(T / dt), A=round(20 / ds), dt=dt, ds=ds, s0=-10.0)
        sizes.append((ds, grid))
        s = grid.positions
        phi0, phi1 = np.asarray(exact(0.0, s)), np.asarray(exact(dt, s))
        left = np.asarray(exact(grid.times, s[0]))
        right = np.asarray(exact(grid.times, s[-1]))
        final = np.asarray(exact(T, s))
        for rule in RULES:
            lag = sine_gordon(rule)

            def run(lag=lag, grid=grid, phi0=phi0, phi1=phi1, left=left, right=right):
                return msvi.time_stepping(lag, grid, phi0, phi1, left=left, right=right,
                                          chunk=grid.N)

            errors[ds, rule] = float(np.abs(run().phi[-1] - final).max())  # compiles
            runs[ds, rule] = run
    best = {key: np.inf for key in runs}
    for _ in range(repeat):
        for key, run in runs.items():
            best[key] = min(best[key], timed(run))
    print(f"\nsine-gordon kink to t = {T:g}, dt = ds/2: max error at t = {T:g}, {CLOCK_NAME} time "
          f"of the march, error x seconds; best of {repeat}")
    print(f"{'ds':>6s} {'A':>4s} {'N':>4s}  " + "  ".join(f"{rule:>30s}" for rule in RULES))
    for ds, grid in sizes:
        cols = []
        for rule in RULES:
            err, sec = errors[ds, rule], best[ds, rule]
            cols.append(f"{err:9.2e} {sec * 1e3:8.2f} ms {err * sec:9.2e}")
        print(f"{ds:6.3f} {grid.A:4d} {grid.N:4d}  " + "  ".join(cols))


def whole_level_tests(level_step):
    """A level step of an earlier revision, which takes no ``nodes`` argument: its tests of
    the whole level stand for those of every node (the march reduces them alike)."""
    def step(*args, nodes=False, **kwargs):
        return level_step(*args, **kwargs)

    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--A", type=int, default=160)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--accuracy-only", action="store_true",
                        help="only the cost per unit of accuracy")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="wall time, or the process's CPU time (steadier on a machine "
                             "shared with other work)")
    parser.add_argument("--steps-only", action="store_true",
                        help="only the cost of a step (no cost per unit of accuracy)")
    parser.add_argument("--previous", metavar="REV", default=None,
                        help="also run the rectangle rules with the level step of this git "
                             "revision, side by side")
    args = parser.parse_args()
    global CLOCK, CLOCK_NAME
    CLOCK = time.perf_counter if args.clock == "wall" else time.process_time
    CLOCK_NAME = args.clock
    print(f"clock: {args.clock}")
    if args.accuracy_only:
        accuracy(args.repeat)
        return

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
    present, carries = stepping.level_step, stepping.carries_known
    previous = previous_level_step(args.previous) if args.previous else None
    versions = {"": present}
    if previous is not None:
        versions[f" @{args.previous}"] = whole_level_tests(previous.level_step)
    runs, iterations, results = {}, {}, {}
    for name, (make, exact) in models.items():
        phi0, phi1 = np.asarray(exact(0.0, s)), np.asarray(exact(dt, s))
        left = np.asarray(exact(grid.times, s[0]))
        right = np.asarray(exact(grid.times, s[-1]))
        for rule in RULES:
            for tag, step in versions.items():
                if tag and rule == "triangle":
                    continue
                # a new density per version: the compiled march is cached per density, and
                # the level step it calls is the one in place when it is compiled
                lag = make(rule)

                def run(lag=lag, phi0=phi0, phi1=phi1, left=left, right=right):
                    return msvi.time_stepping(lag, grid, phi0, phi1, left=left, right=right,
                                              chunk=grid.N)

                stepping.level_step = step
                if tag:   # the previous step computes the known part of its rows itself
                    stepping.carries_known = lambda plan: False
                try:
                    result = run()  # compiles
                finally:
                    stepping.level_step = present
                    stepping.carries_known = carries
                iterations[name, rule + tag] = int(result.iterations.max())
                results[name, rule + tag] = result.phi
                runs[name, rule + tag] = run
    # side by side: the repeats go round all the runs, so that a change of the machine's
    # load affects every run alike; the best of the repeats is kept
    best = {key: np.inf for key in runs}
    for _ in range(args.repeat):
        for key, run in runs.items():
            best[key] = min(best[key], timed(run))
    for name in models:
        base = best[name, "triangle"]
        for key in [k for (n, k) in runs if n == name]:
            cost = best[name, key] / (grid.N - 1)
            line = (f"{name:18s} {key:24s} {cost * 1e6:8.1f} us/step  "
                    f"{iterations[name, key]} Newton iterations  "
                    f"ratio to triangle {best[name, key] / base:5.2f}")
            if previous is not None and key != "triangle" and "@" not in key:
                diff = np.abs(results[name, key] - results[name, f"{key} @{args.previous}"])
                line += f"  max difference from @{args.previous} {diff.max():.1e}"
            print(line)
    if not args.steps_only:
        accuracy(args.repeat)


if __name__ == "__main__":
    main()
