"""Accuracy per cost on the shipped rubber cantilever: the wall time each code needs to bring
its tip trajectory within 1e-2, 1e-3 and 1e-4 of the largest tip deflection of its own
converged reference, at whatever element count and step it needs. msvi (the triangle and the
trapezoidal rectangle cells, each with its closed-form local solve) against PyElastica 1.0.0
(CosseratRod + PositionVerlet), side by side in one run on one core.

    /tmp/pye-venv/bin/python benchmarks/accuracy_per_cost.py [--until 1.5] [--repeat 3]
        [--elements 10 20 40 80 160] [--fractions 1 0.5 0.25 0.125]
        [--references 320 640] [--msvi-reference-fraction 0.25] [--cells triangle
        trapezoidal] [--pyelastica-elements 160 320] [--bound-elements A [A ...]]
        [--bound-steps 5000] [--core C]

The problem is that of benchmarks/pyelastica_cantilever.py (0.8 m, radius 5 mm, E = 1 MPa,
nu = 0.45, rho = 1100 kg/m^3, clamped at s = 0, released straight from rest under gravity),
simulated for ``--until`` seconds: 1.5 s by default, the window of that benchmark's accuracy
test (after about 1.6 s the tip whips, and the trajectories of every step tried there differ
from the reference by about 3%).

What is done:

1. Each code runs a ladder of grids: ``A`` from ``--elements`` (PyElastica's from
   ``--pyelastica-elements`` where given), and at each ``A`` the steps ``f dt_max(A)`` for
   ``f`` from ``--fractions`` (``1, 1/2, 1/4, 1/8``), with ``dt_max(A) = dt_40 (40/A)`` the
   largest stable step measured at 40 elements scaled by the CFL condition (both codes are
   explicit in the stiffness): ``dt_40 = 2.46e-4`` for msvi's triangle, ``2.55e-4`` for PyElastica;
   the trapezoidal cell's bound is the triangle's (docs/rectangle_lie.md). A run that fails
   (a Newton failure, a non-finite or runaway state) is reported and skipped.
2. Each code's reference (``--references``, msvi's and PyElastica's element counts): msvi's
   trapezoidal cell (second order in space and time) at 320 elements and ``dt_max(320)/4``;
   PyElastica at 640 elements and ``dt_max(640)/2`` (``--reference-fraction``; at 1280
   elements and ``dt_max/2`` its energy left the 5% band of the stability test at 0.54 s). The
   error of a run is the largest distance of its tip from the reference's over the run (at
   2001 common times, each trajectory a cubic spline through its recorded levels: linear
   interpolation between 1500 levels was itself off by 2.0e-4 of the deflection, 3.3e-7 for
   the spline through 3000), divided by the reference's largest deflection.
   The distance between the two references is printed too (the difference of the two
   discrete models, not an error of either).
3. The reference's own error: the errors of the code whose reference it is (PyElastica, and
   msvi's trapezoidal cell) are fitted by ``C (1/A^p - 1/A_ref^p)`` through its finest rung
   (``p = 1`` for PyElastica, ``2`` for the trapezoidal cell: their measured orders in
   space), and ``C / A_ref^p`` is added to the error of every run of that code (for msvi,
   of both cells), so that a run is within a tolerance only if its error against the
   converged solution is (by the triangle inequality, to the accuracy of the fit).
4. For each tolerance, the cheapest run of each code within it is timed again, best of
   ``--repeat``, the codes alternated. msvi's time is the whole ``lie_time_stepping`` call
   after compilation, keeping every ``k``-th level (``save_every``, about 3000 levels); a
   PyElastica time is its stepping loop (building the system is outside it), without
   recording.
5. (``--bound-elements A ...``) Where PyElastica's ladder reaches a tolerance nowhere, a
   measured lower bound of its cost: its first-order fit gives the element count it needs,
   about ``C / tol``; for the largest ``A`` given below it, the run at ``A`` elements and
   ``dt_max(A)`` (a step larger than it is stable at there: at 1280 elements it left the
   energy band at half of it) costs its steps times the cost per step measured over
   ``--bound-steps`` steps, and any run that reaches the tolerance costs more.

PyElastica is not a dependency of msvi: see benchmarks/pyelastica_cantilever.py for its
virtualenv. Without it, the msvi half runs.
"""

from __future__ import annotations

import os

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false"
                           " intra_op_parallelism_threads=1").strip()
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import logging
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pyelastica_cantilever as pc  # noqa: E402  (the problem, PyElastica's system)

from msvi import Grid, NewtonError  # noqa: E402
from msvi.lie import lie_time_stepping  # noqa: E402
from msvi.models.beam import Beam  # noqa: E402

TOLERANCES = (1e-2, 1e-3, 1e-4)
DT_40 = {"triangle": 2.46e-4, "trapezoidal": 2.46e-4, "PyElastica": 2.55e-4}
KEPT = 3000                        # levels kept by msvi's runs (about)


def dt_max(code: str, A: int) -> float:
    return DT_40[code] * 40 / A


class Msvi:
    """msvi's runs of one cell, closed-form local solve."""

    def __init__(self, cell: str):
        self.cell = cell
        self.beam = Beam(pc.MATERIAL, pc.section(), gravity=(0.0, 0.0, -pc.GRAVITY),
                         quadrature=cell)

    def prepared(self, A: int, n: int, until: float):
        grid = Grid(N=n, A=A, dt=until / n, ds=pc.L / A)
        g0, g1 = pc.msvi_levels(grid)
        keep = max(1, n // KEPT)

        def run():
            return lie_time_stepping(self.beam.lagrangian, grid, g0, g1, left=g0[0],
                                     right="natural", closed_form=True, save_every=keep)

        return grid, run

    def tip(self, A: int, n: int, until: float, timed: bool = True):
        """``(times, tip, seconds of the second call, None)`` or ``(.., why)``; with
        ``timed=False`` (a reference) one call, its seconds including the compilation."""
        grid, run = self.prepared(A, n, until)
        try:
            if timed:
                run()                                    # compiles
            start = time.perf_counter()
            sol = run()
            wall = time.perf_counter() - start
        except NewtonError as err:
            return None, None, None, f"Newton failed at (j, a) = {err.node}"
        tip = np.asarray(sol.phi[:, -1, :3, 3])
        clamp = np.asarray(sol.phi[:, 0, :3, 3])
        if not np.isfinite(tip).all() or np.linalg.norm(tip - clamp, axis=-1).max() > 1.5 * pc.L:
            return None, None, None, "not finite, or the tip beyond 1.5 L of the clamp"
        return grid.times[sol.info["levels"]] if "levels" in sol.info else grid.times, tip, \
            wall, None

    def timed(self, A: int, n: int, until: float, repeat: int) -> float:
        _, run = self.prepared(A, n, until)
        run()
        best = math.inf
        for _ in range(repeat):
            start = time.perf_counter()
            run()
            best = min(best, time.perf_counter() - start)
        return best


class PyElastica:
    cell = "PyElastica"

    def tip(self, A: int, n: int, until: float):
        pc.ELEMENTS, pc.T = A, until
        start = time.perf_counter()
        times, tip, why = pc.pyelastica_tip(n)
        wall = time.perf_counter() - start
        return times, tip, wall, why

    def timed(self, A: int, n: int, until: float, repeat: int) -> float:
        pc.ELEMENTS, pc.T = A, until
        return min(pc.pyelastica_loop(n) for _ in range(repeat))

    def per_step(self, A: int, n: int, until: float, steps: int, repeat: int) -> float:
        """The wall time of one step of the run ``(A, n)``: ``steps`` of its steps timed
        (best of ``repeat``), divided by ``steps``. An explicit step costs the same at every
        time, so ``n`` times this is the cost of the whole run."""
        pc.ELEMENTS, pc.T = A, until * steps / n            # the same dt = until / n
        return min(pc.pyelastica_loop(steps) for _ in range(repeat)) / steps


def ladder(code, elements, fractions, until, reference):
    """Every run of the ladder: ``{(A, n): (error, wall)}`` against ``reference``."""
    ref_t, ref_tip = reference
    amp = pc.deflection(ref_tip).max()
    runs = {}
    for A in elements:
        for f in fractions:
            n = max(2, math.ceil(until / (f * dt_max(code.cell, A))))
            times, tip, wall, why = code.tip(A, n, until)
            if why:
                print(f"  {code.cell:11s} A = {A:3d}, dt = {until / n:.3e}: {why}", flush=True)
                continue
            error = pc.compare(times, tip, ref_t, ref_tip, until) / amp
            runs[A, n] = error, wall
            print(f"  {code.cell:11s} A = {A:3d}, dt = {until / n:.3e} ({n} steps): error "
                  f"{error:.2e}, {wall:.3f} s", flush=True)
    return runs


#: the order in space of the error of the codes whose reference is of their own kind
#: (measured: docs/performance.md), for the fit below; msvi's triangle is measured against the
#: trapezoidal reference, whose error is the trapezoidal fit's
ORDER = {"trapezoidal": 2, "PyElastica": 1}


def cheapest(runs, tol, reference_error=0.0):
    """The cheapest run whose error bound, its error against the reference plus the
    reference's own (estimated) error, is within ``tol``."""
    ok = [(wall, key) for key, (error, wall) in runs.items() if error + reference_error <= tol]
    return min(ok)[1] if ok else None


def fitted_constant(runs, reference: int, order: int) -> tuple[float, int, int] | None:
    """``(C, A, A')`` of the fit ``e(A) = C (1/A^p - 1/A_ref^p)`` (``p = order``) of a code's
    errors against its reference at ``A_ref = reference`` elements, through the finest ladder
    rung ``A`` (its smallest error at that ``A``: the step's share is negligible there) and
    checked at the next finest ``A'``; ``None`` with fewer than two element counts. The
    converged error at ``A`` elements is then about ``C / A^p``, the reference's own about
    ``C / A_ref^p``."""
    by_A = {}
    for (A, _), (error, _) in runs.items():
        by_A[A] = min(error, by_A.get(A, math.inf))
    if len(by_A) < 2:
        return None
    finest, second = sorted(by_A)[::-1][:2]
    return by_A[finest] / (finest**-order - reference**-order), finest, second


def reference_error(name, runs, reference, order):
    """The estimated error of a code's reference (``C / A_ref^p`` of :func:`fitted_constant`),
    printed with the fit; 0 where the ladder has one element count."""
    fit = fitted_constant(runs, reference, order)
    if fit is None:
        print(f"{name}: one element count in the ladder, no fit; errors against the reference")
        return 0.0
    C, finest, second = fit
    best_second = min(e for (a, _), (e, _) in runs.items() if a == second)
    ref = C / reference**order
    print(f"{name}: e(A) = C (1/A^{order} - 1/{reference}^{order}) through A = {finest} gives "
          f"C = {C:.4g} ({C * (second**-order - reference**-order):.2e} at A = {second}, "
          f"measured {best_second:.2e}); its reference's own error is about {ref:.2e}, added "
          f"to the error of each run (a bound of its error against the converged solution)")
    return ref


def bound_of_cost(code, runs, reference, tol, mine, A, steps, until, repeat):
    """A measured lower bound of PyElastica's cost at a tolerance its ladder does not reach:
    its first-order fit says how many elements it needs (about ``C / tol``); a run at fewer
    elements (the largest of the counts ``A`` below that), at its CFL-scaled largest step
    (larger than any step it is stable at there), costs ``n`` steps of the cost per step
    measured here, and a finer or more accurate run costs more."""
    fit = fitted_constant(runs, reference, ORDER["PyElastica"])
    if fit is None:
        print(f"tolerance {tol:g}: PyElastica's ladder has one element count: no fit")
        return
    C = fit[0]
    needed = C / tol
    below = [a for a in A if a < needed]
    if not below:
        print(f"tolerance {tol:g}: the first-order fit (C = {C:.3f}) needs about {needed:.0f} "
              f"elements, not more than any of --bound-elements {A}: no bound")
        return
    A = max(below)                      # the strongest bound of those given
    n = math.ceil(until / dt_max("PyElastica", A))
    step = code.per_step(A, n, until, steps, repeat)
    print(f"tolerance {tol:g}: PyElastica's converged error C/A reaches {tol:g} at about "
          f"{needed:.0f} elements (C = {C:.3f}). A run at {A} elements and dt_max({A}) = "
          f"{until / n:.3e} s ({n} steps) costs {step * 1e6:.1f} us per step (best of "
          f"{repeat}, {steps} steps), {n * step:.1f} s in all: PyElastica / msvi's best cell "
          f">= {n * step / mine:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--until", type=float, default=1.5, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs, best taken")
    parser.add_argument("--elements", type=int, nargs="+", default=[10, 20, 40, 80, 160])
    parser.add_argument("--fractions", type=float, nargs="+", default=[1.0, 0.5, 0.25, 0.125],
                        help="the steps of the ladder, as fractions of dt_max(A)")
    parser.add_argument("--references", type=int, nargs=2, default=[320, 640],
                        metavar=("MSVI", "PYELASTICA"), help="the references' element counts")
    parser.add_argument("--reference-fraction", type=float, default=0.5,
                        help="PyElastica's reference step, as a fraction of dt_max")
    parser.add_argument("--msvi-reference-fraction", type=float, default=0.25,
                        help="msvi's reference step, as a fraction of dt_max")
    parser.add_argument("--cells", nargs="+", default=["triangle", "trapezoidal"],
                        choices=["triangle", "trapezoidal"], help="msvi's cells in the ladder")
    parser.add_argument("--bound-elements", type=int, nargs="+", default=None,
                        help="for a tolerance that PyElastica's ladder does not reach: the "
                             "element counts of the runs whose measured cost bounds its cost "
                             "from below (the largest below the count that its first-order "
                             "fit needs is taken)")
    parser.add_argument("--bound-steps", type=int, default=5000,
                        help="the steps timed for that bound (its cost per step)")
    parser.add_argument("--pyelastica-elements", type=int, nargs="+", default=None,
                        help="PyElastica's ladder, where it differs from --elements (its "
                             "reference must be finer than its ladder, and at its stable "
                             "steps a PyElastica reference costs more than msvi's)")
    parser.add_argument("--core", type=int, default=None, help="the core to pin to")
    args = parser.parse_args()
    ref_ms, ref_pe = args.references
    if hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        print(f"pinned to CPU core {core}, one thread each")
    until = args.until
    print(f"rubber cantilever of benchmarks/pyelastica_cantilever.py over [0, {until:g} s]; "
          f"tolerances {', '.join(f'{t:g}' for t in TOLERANCES)} of the largest deflection")

    codes = [Msvi(cell) for cell in args.cells]
    if pc.ea is not None:
        logging.getLogger("elastica").setLevel(logging.WARNING)
        warnings.filterwarnings("ignore", module="elastica")
        codes.append(PyElastica())
    else:
        print("PyElastica is not importable here: the msvi half only")

    start = time.perf_counter()
    n_ref = math.ceil(until / (args.msvi_reference_fraction * dt_max("trapezoidal", ref_ms)))
    t, tip, _, why = Msvi("trapezoidal").tip(ref_ms, n_ref, until, timed=False)
    if why:
        raise RuntimeError(f"msvi's reference: {why}")
    references = {"msvi": (t, tip)}
    print(f"msvi reference: trapezoidal, {ref_ms} elements, dt = {until / n_ref:.3e}, largest "
          f"deflection {pc.deflection(tip).max():.5f} m ({time.perf_counter() - start:.0f} s)",
          flush=True)
    if pc.ea is not None:
        start = time.perf_counter()
        n_ref = math.ceil(until / (args.reference_fraction * dt_max("PyElastica", ref_pe)))
        t, tip, _, why = codes[-1].tip(ref_pe, n_ref, until)
        if why:
            raise RuntimeError(f"PyElastica's reference: {why}")
        references["PyElastica"] = (t, tip)
        gap = pc.compare(*references["msvi"], t, tip, until) / pc.deflection(tip).max()
        print(f"PyElastica reference: {ref_pe} elements, dt = {until / n_ref:.3e}, largest "
              f"deflection {pc.deflection(tip).max():.5f} m "
              f"({time.perf_counter() - start:.0f} s); the two references differ by "
              f"{gap:.2e} of it", flush=True)

    runs = {}
    for code in codes:
        ref = references["PyElastica" if code.cell == "PyElastica" else "msvi"]
        elements = args.elements
        if code.cell == "PyElastica" and args.pyelastica_elements is not None:
            elements = args.pyelastica_elements
        runs[code.cell] = ladder(code, elements, args.fractions, until, ref)

    print()
    # msvi's reference is its trapezoidal cell: the error of that cell's fit, for both cells
    if "trapezoidal" in runs:
        msvi_ref = reference_error("trapezoidal", runs["trapezoidal"], ref_ms, ORDER["trapezoidal"])
    else:
        print("msvi: no trapezoidal runs to estimate its reference's error from: errors "
              "against the reference")
        msvi_ref = 0.0
    refs = {cell: msvi_ref for cell in args.cells}
    if "PyElastica" in runs:
        refs["PyElastica"] = reference_error("PyElastica", runs["PyElastica"], ref_pe,
                                             ORDER["PyElastica"])
    print(f"\nThe cheapest run of each code within each tolerance, timed again (best of "
          f"{args.repeat}, the codes alternated):")
    print("| tolerance | code | A | dt [s] | error against the reference, and with its own "
          "| wall [s] |")
    print("| --- | --- | --- | --- | --- | --- |")
    best = {}
    for tol in TOLERANCES:
        for code in codes:
            key = cheapest(runs[code.cell], tol, refs[code.cell])
            if key is None:
                print(f"| {tol:g} | {code.cell} | none of the ladder | | | |", flush=True)
                continue
            A, n = key
            wall = code.timed(A, n, until, args.repeat)
            best[tol, code.cell] = wall
            print(f"| {tol:g} | {code.cell} | {A} | {until / n:.3e} | "
                  f"{runs[code.cell][key][0]:.2e}, {runs[code.cell][key][0] + refs[code.cell]:.2e} "
                  f"| {wall:.3f} |", flush=True)
    if pc.ea is not None:
        print()
        for tol in TOLERANCES:
            pe = best.get((tol, "PyElastica"))
            mine = [best[tol, c] for c in ("triangle", "trapezoidal") if (tol, c) in best]
            if pe is not None and mine:
                print(f"tolerance {tol:g}: PyElastica / msvi's best cell = {pe / min(mine):.2f}")
            elif pe is None and mine and args.bound_elements is not None:
                bound_of_cost(codes[-1], runs["PyElastica"], ref_pe, tol, min(mine),
                              args.bound_elements, args.bound_steps, until, args.repeat)


if __name__ == "__main__":
    main()
