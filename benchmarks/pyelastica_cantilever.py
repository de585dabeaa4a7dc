"""A 2 s rubber cantilever under gravity, 40 elements: msvi's beam time stepper against
PyElastica 1.0.0's CosseratRod + PositionVerlet, side by side in one run, on one CPU core.

    python benchmarks/pyelastica_cantilever.py [--repeat 3] [--tol 0.01] [--window 1.5]
        [--ref-dt 2.5e-5] [--start consistent|copy] [--pyelastica-dt DT] [--msvi-dt DT]
        [--space-convergence] [--no-pin] [--core C]

PyElastica is not a dependency of msvi: install it in a separate environment,

    python3 -m venv /tmp/pye-venv
    /tmp/pye-venv/bin/pip install -e . "pyelastica==1.0.0"
    /tmp/pye-venv/bin/python benchmarks/pyelastica_cantilever.py

Without ``elastica`` importable the script says so and runs the msvi half only.

The problem: a horizontal rod of length 0.8 m, circular section of radius 5 mm, rubber
(E = 1 MPa, nu = 0.45, G = E / (2 (1 + nu)), rho = 1100 kg/m^3), clamped (position and
orientation) at s = 0, free at s = L, released straight from rest under gravity 9.81 m/s^2
perpendicular to it, simulated for T = 2 s with 40 elements and no damping. Both codes get
the same A, I, polar constant 2I, EA, EI, G(2I) and the shear stiffness k G A with PyElastica
1.0.0's own shear factor k = 27/28 (``alpha_c`` in its rod factory); the remaining differences
of the two discrete models are listed in docs/performance.md.

What is done, in order:

1. PyElastica: its largest stable step ``T / n`` is found by bisection on the integer number
   of steps ``n``. A run is stable if every sampled state is finite, the tip stays within
   1.5 L of the clamp, and the total energy (kinetic + bending + shear + gravity) stays within
   5% of ``m g L`` of its initial value for the whole 2 s.
2. msvi: its largest stable step, by the same bisection and test (plus: every local Newton
   solve converges); a reference run at ``--ref-dt``; then, from the largest stable step down
   a ladder, the first step whose tip trajectory over ``[0, --window]`` agrees with the
   reference to within ``--tol`` of the largest tip deflection at every sample time. The
   window stops before the tip whips (after about 1.6 s), where every step tried, down to
   ``5e-5``, differs from the reference by about 3%. msvi's march is explicit in the strains,
   so its step is bounded by stability much as PyElastica's is. Its second level is the rest
   state advanced consistently to second order (``--start``, see :func:`msvi_levels`).
3. Timing (best of ``--repeat`` after a first, compiling run, the codes alternated run by
   run): PyElastica at its largest stable step and msvi at its accuracy-chosen step (the 2 s
   simulation each: the headline ratio), then each at the other's step for the cost per step.
   PyElastica's timed loop only steps (building the system and recording are outside it);
   msvi's is the whole ``lie_time_stepping`` call from the two given levels (built outside
   it), which validates its input and returns the full field history, and, alternated with
   it, the same call keeping the first and last levels only (``save_every = N``: what
   PyElastica's loop keeps).
4. The tip displacement at t = 2 s, the largest tip deflection, and the difference of the two
   codes' tip trajectories; with ``--space-convergence``, the same difference at 40, 80 and
   160 elements over the first second.

Both codes run on one thread: the environment variables below are set before any import, and
the process is pinned to one core (``--no-pin`` to leave it free, ``--core`` to choose).
"""

from __future__ import annotations

import os

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false"
                           " intra_op_parallelism_threads=1").strip()
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse
import dataclasses
import logging
import math
import time
import warnings

import numpy as np
from scipy.interpolate import CubicSpline  # (a dependency of JAX)

from msvi import Grid, NewtonError
from msvi.lie import lie_time_stepping
from msvi.models.beam import (
    Beam,
    CrossSection,
    Material,
    advance,
    straight,
    time_energy,
)

try:
    import elastica as ea
except ImportError:  # pragma: no cover - depends on the environment
    ea = None

# -- the problem --------------------------------------------------------------------------

L = 0.8                  # m
ELEMENTS = 40
RADIUS = 0.005           # m
T = 2.0                  # s
GRAVITY = 9.81           # m/s^2, along -z; the rod lies along -y, d1 = x, d2 = z
MATERIAL = Material(E=1e6, nu=0.45, rho=1100.0, name="rubber")
K_SHEAR = 27.0 / 28.0    # PyElastica 1.0.0's alpha_c (rod/factory_function.py)
DIRECTION = np.array([0.0, -1.0, 0.0])
NORMAL = np.array([1.0, 0.0, 0.0])
# the straight beam along +z turned into the rod along -y: d3 = -y, d1 = x, d2 = z
HORIZONTAL = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])

MASS = MATERIAL.rho * math.pi * RADIUS**2 * L
ENERGY_SCALE = MASS * GRAVITY * L   # m g L [J]


def section() -> CrossSection:
    circle = CrossSection.circle(RADIUS, nu=MATERIAL.nu)
    return dataclasses.replace(circle, k1=K_SHEAR, k2=K_SHEAR, name=f"circle r={RADIUS:g} m")


BEAM = Beam(MATERIAL, section(), gravity=(0.0, 0.0, -GRAVITY))


def steps_for(dt: float) -> int:
    return max(2, round(T / dt))


def deflection(tip: np.ndarray) -> np.ndarray:
    return np.linalg.norm(tip - tip[0], axis=-1)


def compare(times_a, tip_a, times_b, tip_b, until=T, samples=2001):
    """Largest distance between two tip trajectories at common sample times in [0, until],
    each interpolated by a cubic spline through its recorded times. (Linear interpolation
    between the 1500 levels, 1 ms apart, that the msvi runs of accuracy_per_cost.py kept was
    itself off by 2.0e-4 of the rubber cantilever's deflection: a floor under every error it
    measured.)"""
    t = np.linspace(0.0, until, samples)
    a = CubicSpline(times_a, tip_a, axis=0)(t)
    b = CubicSpline(times_b, tip_b, axis=0)(t)
    return float(np.linalg.norm(a - b, axis=-1).max())


# -- msvi ---------------------------------------------------------------------------------

def msvi_grid(dt: float) -> Grid:
    n = steps_for(dt)
    return Grid(N=n, A=ELEMENTS, dt=T / n, ds=L / ELEMENTS)


START = {"start": "consistent", "local_solve": "closed-form"}  # set from the options in main()


def msvi_levels(grid: Grid):
    """The first two levels of the march, ``g^0`` (straight, horizontal) and ``g^1``.

    ``consistent``: ``g^1 = g^0 τ(Δt ξ)`` with the body velocity ``ξ = (0, R^T a_g Δt/2)``
    of every free node, which is the velocity at ``t = Δt/2`` of a beam released from rest (at
    rest and straight, its acceleration is ``a_g``). The march's momenta of the first step are
    those of ``ξ^0``, a velocity at the half step, as in the Störmer-Verlet scheme it
    generalizes; ``copy`` (``g^1 = g^0``, as the ``cantilever`` scenario does) gives the beam
    the velocity ``-a_g Δt/2`` at ``t = 0`` instead, an O(Δt) error that makes the whole
    trajectory first order in ``Δt``.
    """
    g0 = np.einsum("ij,ajk->aik", HORIZONTAL, straight(grid))
    if START["start"] == "copy":
        return g0, g0.copy()
    twist = np.zeros((grid.A + 1, 6))
    acc = np.array([0.0, 0.0, -GRAVITY])
    twist[1:, 3:] = 0.5 * grid.dt * np.einsum("aji,j->ai", g0[1:, :3, :3], acc)  # R^T a_g
    return g0, advance(g0, twist, grid.dt)


def msvi_prepared(dt: float, closed_form: bool | None = None, history: bool = True):
    """The first two levels built (untimed, as PyElastica's system is), and the 2 s simulation
    to run from them: a function returning the ``Solution`` (``phi``: ``(N+1, A+1, 4, 4)``),
    with the beam's closed-form local solve (``--local-solve closed-form``, the default) or
    the generic one. ``history=False``: keep the first and the last level only
    (``save_every = N``), as PyElastica's timed loop, which records nothing."""
    grid = msvi_grid(dt)
    g0, g1 = msvi_levels(grid)
    if closed_form is None:
        closed_form = START["local_solve"] == "closed-form"
    save_every = 1 if history else grid.N
    return lambda: lie_time_stepping(BEAM.lagrangian, grid, g0, g1, left=g0[0],
                                     right="natural", closed_form=closed_form,
                                     save_every=save_every)


def msvi_run(dt: float, closed_form: bool | None = None):
    """The 2 s simulation (:func:`msvi_prepared`, run once)."""
    return msvi_prepared(dt, closed_form)()


def msvi_energy(sol) -> np.ndarray:
    """``E_L`` (5.4) per level [J]: kinetic + strain + gravity."""
    return time_energy(BEAM, sol.grid, sol.phi)


def msvi_tip(dt: float):
    """``(times, tip (N+1, 3), None)`` or ``(None, None, why)`` for a failed or unstable run
    (the stability test of PyElastica's runs, plus a Newton failure)."""
    try:
        sol = msvi_run(dt)
    except NewtonError as err:
        return None, None, f"Newton failed at (j, a) = {err.node}"
    tip = np.asarray(sol.phi[:, -1, :3, 3])
    if not np.all(np.isfinite(sol.phi)):
        return None, None, "not finite"
    if np.linalg.norm(tip - sol.phi[:, 0, :3, 3], axis=-1).max() > 1.5 * L:
        return None, None, "tip beyond 1.5 L"
    energy = msvi_energy(sol)
    drift = np.abs(energy - energy[0]).max()
    if not drift <= 0.05 * ENERGY_SCALE:
        return None, None, f"energy off by {drift / ENERGY_SCALE:.2g} m g L"
    return sol.grid.times, tip, None


# -- PyElastica ---------------------------------------------------------------------------

if ea is not None:
    class _Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing):
        pass


def pyelastica_system():
    sim = _Simulator()
    rod = ea.CosseratRod.straight_rod(ELEMENTS, np.zeros(3), DIRECTION, NORMAL, L, RADIUS,
                                      MATERIAL.rho, youngs_modulus=MATERIAL.E,
                                      shear_modulus=MATERIAL.G)
    sim.append(rod)
    sim.constrain(rod).using(ea.OneEndFixedBC, constrained_position_idx=(0,),
                             constrained_director_idx=(0,))
    sim.add_forcing_to(rod).using(ea.GravityForces,
                                  acc_gravity=np.array([0.0, 0.0, -GRAVITY]))
    sim.finalize()
    return sim, rod


def pyelastica_energy(rod) -> float:
    gravity = np.array([0.0, 0.0, -GRAVITY])
    potential = -float(np.sum(rod.mass * (gravity @ rod.position_collection)))
    return float(rod.compute_translational_energy() + rod.compute_rotational_energy()
                 + rod.compute_bending_energy() + rod.compute_shear_energy()) + potential


def pyelastica_tip(n: int, check_every: int = 50):
    """``(times, tip (n+1, 3), None)`` or ``(None, None, why)``: the 2 s run with ``n`` steps,
    recording the tip every step and checking stability every ``check_every`` steps."""
    sim, rod = pyelastica_system()
    stepper = ea.PositionVerlet()
    dt = np.float64(T / n)
    t = np.float64(0.0)
    tip = np.empty((n + 1, 3))
    tip[0] = rod.position_collection[:, -1]
    base = rod.position_collection[:, 0].copy()
    e0 = pyelastica_energy(rod)
    for i in range(1, n + 1):
        t = stepper.step(sim, t, dt)
        tip[i] = rod.position_collection[:, -1]
        if i % check_every == 0 or i == n:
            if not np.all(np.isfinite(rod.position_collection)):
                return None, None, f"not finite at t = {float(t):.3f} s"
            if np.linalg.norm(tip[i] - base) > 1.5 * L:
                return None, None, f"tip beyond 1.5 L at t = {float(t):.3f} s"
            drift = abs(pyelastica_energy(rod) - e0)
            if not drift <= 0.05 * ENERGY_SCALE:
                return None, None, (f"energy off by {drift / ENERGY_SCALE:.2g} m g L at "
                                    f"t = {float(t):.3f} s")
    return np.arange(n + 1) * float(dt), tip, None


def pyelastica_loop(n: int) -> float:
    """Build the system (untimed), then the timed 2 s stepping loop: its wall time [s]."""
    sim, _ = pyelastica_system()
    stepper = ea.PositionVerlet()
    dt = np.float64(T / n)
    t = np.float64(0.0)
    start = time.perf_counter()
    for _ in range(n):
        t = stepper.step(sim, t, dt)
    return time.perf_counter() - start


def largest_step(name: str, why_unstable):
    """Bisection on the number of steps ``n`` (``dt = T / n``): ``(smallest stable n, largest
    unstable n or None)``; ``why_unstable(n)`` is ``None`` for a stable run."""
    unstable, stable = None, None
    for n in (1000, 2000, 4000, 8000, 16000, 32000):  # dt = 2e-3 ... 6.25e-5
        why = why_unstable(n)
        print(f"  {name} dt = {T / n:.4e} ({n} steps): {why or 'stable'}", flush=True)
        if why is None:
            stable = n
            break
        unstable = n
    if stable is None:
        raise RuntimeError(f"{name} was unstable at every step tried")
    if unstable is None:
        return stable, None
    while stable - unstable > max(1, stable // 200):   # to 0.5% in dt
        mid = (stable + unstable) // 2
        why = why_unstable(mid)
        print(f"  {name} dt = {T / mid:.4e} ({mid} steps): {why or 'stable'}", flush=True)
        if why is None:
            stable = mid
        else:
            unstable = mid
    return stable, unstable


def space_convergence(until: float = 1.0) -> None:
    """The two codes at 40, 80 and 160 elements over ``[0, until]``: do their tip
    trajectories approach each other as the elements shrink?"""
    global ELEMENTS, T
    saved = ELEMENTS, T
    T = until
    runs = {}
    try:
        for elements in (40, 80, 160):
            ELEMENTS = elements
            n = steps_for(0.8 * 2.4e-4 * 40 / elements)  # below both stability limits
            ms, pe = msvi_tip(T / n), pyelastica_tip(n)
            if ms[2] or pe[2]:
                print(f"  {elements} elements: msvi {ms[2] or 'ok'}, PyElastica {pe[2] or 'ok'}")
                return
            runs[elements] = ms, pe
            amp = deflection(ms[1]).max()
            print(f"  {elements:3d} elements, dt = {T / n:.3e}: msvi - PyElastica "
                  + ", ".join(f"{compare(*ms[:2], *pe[:2], u) / amp:.2%} over [0, {u:g} s]"
                              for u in (until / 2, until)), flush=True)
        for elements in (40, 80):
            for k, name in ((0, "msvi"), (1, "PyElastica")):
                a, b = runs[elements][k], runs[160][k]
                amp = deflection(b[1]).max()
                print(f"  {name} {elements} elements - {name} 160 elements: "
                      + ", ".join(f"{compare(*a[:2], *b[:2], u) / amp:.2%} over [0, {u:g} s]"
                                  for u in (until / 2, until)))
    finally:
        ELEMENTS, T = saved


# -- main ---------------------------------------------------------------------------------

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs, best taken")
    parser.add_argument("--tol", type=float, default=0.01,
                        help="msvi's accuracy test: trajectory error / largest tip deflection")
    parser.add_argument("--window", type=float, default=1.5,
                        help="msvi's accuracy test looks at the tip over [0, window] seconds")
    parser.add_argument("--start", choices=("consistent", "copy"), default="consistent",
                        help="msvi's second level: released from rest to second order, or "
                             "g^1 = g^0 (first order; see msvi_levels)")
    parser.add_argument("--local-solve", choices=("closed-form", "generic"), default="closed-form",
                        help="msvi's local solve: the beam's closed form (CayleyBeamStep) or the "
                             "generic Newton solve with automatic differentiation")
    parser.add_argument("--ref-dt", type=float, default=2.5e-5, help="msvi's reference step")
    parser.add_argument("--msvi-dt", type=float, default=None,
                        help="skip msvi's step selection and use this step")
    parser.add_argument("--pyelastica-dt", type=float, default=None,
                        help="skip PyElastica's bisection and use this step")
    parser.add_argument("--space-convergence", action="store_true",
                        help="also run both codes at 40, 80, 160 elements over 1 s")
    parser.add_argument("--no-pin", action="store_true", help="do not pin to one core")
    parser.add_argument("--core", type=int, default=None, help="the core to pin to")
    args = parser.parse_args()
    START["start"] = args.start
    START["local_solve"] = args.local_solve

    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
        print(f"pinned to CPU core {core}; one thread each (XLA_FLAGS={os.environ['XLA_FLAGS']},"
              f" NUMBA_NUM_THREADS=1, OMP_NUM_THREADS=1)")
    print(f"cantilever: L = {L} m, {ELEMENTS} elements, circle r = {RADIUS} m, rubber E = "
          f"{MATERIAL.E:g} Pa, nu = {MATERIAL.nu}, G = {MATERIAL.G:.6g} Pa, rho = {MATERIAL.rho:g} "
          f"kg/m^3, shear factor k = 27/28, g = {GRAVITY} m/s^2, T = {T} s, no damping; msvi's "
          f"start: {args.start}")
    c = BEAM.wave_speeds
    print(f"  wave speeds: axial {c['axial']:.1f} m/s, shear {c['shear']:.1f} m/s; "
          f"ds / c_axial = {L / ELEMENTS / c['axial']:.3e} s")

    have_pe = ea is not None
    if not have_pe:
        print("\nPyElastica is not importable here: only the msvi half runs. To compare, install "
              "it in a separate environment:\n    python3 -m venv /tmp/pye-venv\n"
              "    /tmp/pye-venv/bin/pip install -e . \"pyelastica==1.0.0\"\n"
              "    /tmp/pye-venv/bin/python benchmarks/pyelastica_cantilever.py\n")
    else:
        logging.getLogger("elastica").setLevel(logging.WARNING)
        warnings.filterwarnings("ignore", module="elastica")
        from importlib.metadata import version

        print(f"PyElastica {version('pyelastica')} (numba compiles on first use)")

    # 1. PyElastica's largest stable step -------------------------------------------------
    pe_n = pe_times = pe_tipv = None
    if have_pe:
        start = time.perf_counter()
        pyelastica_tip(20)  # compile
        print(f"PyElastica first call (numba compilation): {time.perf_counter() - start:.1f} s")
        if args.pyelastica_dt is None:
            print("PyElastica: bisection for the largest stable step")
            pe_n, pe_unstable = largest_step("PyElastica", lambda n: pyelastica_tip(n)[2])
            print(f"PyElastica largest stable step: dt = {T / pe_n:.4e} s ({pe_n} steps); "
                  + (f"unstable at dt = {T / pe_unstable:.4e} s ({pe_unstable} steps)"
                     if pe_unstable else "(stable at the largest step tried)"))
        else:
            pe_n = steps_for(args.pyelastica_dt)
        pe_times, pe_tipv, why = pyelastica_tip(pe_n)
        if why:
            raise RuntimeError(f"PyElastica at dt = {T / pe_n:.4e}: {why}")

    # 2. msvi's step by accuracy -----------------------------------------------------------
    start = time.perf_counter()
    ref_times, ref_tip, why = msvi_tip(args.ref_dt)
    if why:
        raise RuntimeError(f"msvi reference at dt = {args.ref_dt:g}: {why}")
    print(f"msvi reference dt = {T / steps_for(args.ref_dt):.4e} s ({steps_for(args.ref_dt)} "
          f"steps, compile + run {time.perf_counter() - start:.1f} s): largest tip deflection "
          f"{deflection(ref_tip).max():.4f} m")
    amplitude = deflection(ref_tip).max()
    if args.msvi_dt is None:
        print("msvi: bisection for the largest stable step")
        ms_stable, ms_unstable = largest_step("msvi", lambda n: msvi_tip(T / n)[2])
        print(f"msvi largest stable step: dt = {T / ms_stable:.4e} s ({ms_stable} steps); "
              + (f"unstable at dt = {T / ms_unstable:.4e} s ({ms_unstable} steps)"
                 if ms_unstable else "(stable at the largest step tried)"))
        print(f"msvi: the largest stable step whose tip trajectory over [0, {args.window:g} s] "
              f"is within {args.tol:g} x {amplitude:.4f} m of the reference (the error over "
              f"[0, 2 s] in brackets)")
        ladder = [ms_stable] + [n for n in (10000, 12500, 16000, 20000, 25000, 40000)
                                if n > ms_stable]
        ms_n = None
        for n in ladder:
            times, tip, why = msvi_tip(T / n)
            ok = False
            if why is None:
                err = compare(times, tip, ref_times, ref_tip, args.window)
                full = compare(times, tip, ref_times, ref_tip)
                ok = err <= args.tol * amplitude
                why = (f"error {err / amplitude:.3%} ({full / amplitude:.2%})"
                       + ("" if ok else ": too large"))
            print(f"  msvi dt = {T / n:.4e} ({n} steps): {why}", flush=True)
            if ok:
                ms_n = n
                break
        if ms_n is None:
            raise RuntimeError("no msvi step passed the accuracy test")
    else:
        ms_n = steps_for(args.msvi_dt)
    ms_times, ms_tip, why = msvi_tip(T / ms_n)
    if why:
        raise RuntimeError(f"msvi at dt = {T / ms_n:.4e}: {why}")
    print(f"msvi step: dt = {T / ms_n:.4e} s ({ms_n} steps)")

    # 3. timing -----------------------------------------------------------------------------
    rows = []

    def timed(fn):
        start = time.perf_counter()
        fn()
        return time.perf_counter() - start

    def time_pair(n_ms, n_pe, label_ms, label_pe, end_only=False):
        """msvi at ``n_ms`` steps and PyElastica at ``n_pe``, alternated run by run so that
        both see the same load; best of ``repeat`` each. ``end_only``: msvi also keeping the
        first and last levels only (``save_every = N``), in the same alternation."""
        runs_ms, runs_end, runs_pe = [], [], []
        run = msvi_prepared(T / n_ms)
        run_end = msvi_prepared(T / n_ms, history=False) if end_only else None
        try:
            run()  # compiles for this grid (or reuses)
            if end_only:
                run_end()
        except NewtonError as err:
            print(f"  msvi at dt = {T / n_ms:.4e}: fails ({err.node}); not timed")
            n_ms = None
        for _ in range(args.repeat):
            if n_ms is not None:
                runs_ms.append(timed(run))
                if end_only:
                    runs_end.append(timed(run_end))
            if have_pe:
                runs_pe.append(pyelastica_loop(n_pe))
        t_ms = min(runs_ms) if runs_ms else None
        t_end = min(runs_end) if runs_end else None
        t_pe = min(runs_pe) if runs_pe else None
        if t_ms is not None:
            rows.append(("msvi", label_ms, n_ms, t_ms))
        if t_end is not None:
            rows.append(("msvi", f"{label_ms}, end only", n_ms, t_end))
        if t_pe is not None:
            rows.append(("PyElastica", label_pe, n_pe, t_pe))
        return t_ms, t_end, t_pe

    print(f"\ntiming, best of {args.repeat} after compilation (msvi and PyElastica alternated):")
    t_ms, t_end, t_pe = time_pair(ms_n, pe_n,
                                  "chosen step" if args.msvi_dt else "accuracy-chosen step",
                                  "largest stable step", end_only=True)
    if have_pe and pe_n != ms_n:
        time_pair(pe_n, ms_n, "PyElastica's step", "msvi's step")
    if START["local_solve"] == "closed-form":
        # the generic local solve at the same step, for the ratio of the two msvi variants
        run = msvi_prepared(T / ms_n, closed_form=False)
        run()
        generic = min(timed(run) for _ in range(max(1, args.repeat // 2)))
        rows.append(("msvi", "generic local solve", ms_n, generic))
    print(f"{'code':>10s} {'step':>22s} {'dt [s]':>11s} {'steps':>7s} {'wall [s]':>9s} "
          f"{'us/step':>8s}")
    for code, label, n, t in rows:
        print(f"{code:>10s} {label:>22s} {T / n:11.4e} {n:7d} {t:9.3f} {1e6 * t / n:8.1f}")
    if t_pe is not None and t_ms is not None:
        print(f"2 s simulation, wall time msvi / PyElastica = {t_ms / t_pe:.2f} "
              f"(PyElastica / msvi = {t_pe / t_ms:.2f}; the requirement asks PyElastica / msvi "
              f">= 2), msvi returning every level")
        print(f"2 s simulation, wall time msvi / PyElastica = {t_end / t_pe:.2f} "
              f"(PyElastica / msvi = {t_pe / t_end:.2f}), msvi keeping the first and last "
              f"levels (save_every = N), PyElastica's timed loop recording nothing")

    # 4. the tips ---------------------------------------------------------------------------
    print("\ntip at t = 2 s (clamp at the origin, rod along -y, gravity along -z):")

    def describe(name, times, tip):
        d, w = tip[-1] - tip[0], deflection(tip)
        print(f"  {name:<30s} position {np.array2string(tip[-1], precision=4)} m, displacement "
              f"{np.array2string(d, precision=4)} m (|.| = {np.linalg.norm(d):.4f} m), largest "
              f"deflection {w.max():.4f} m at t = {times[np.argmax(w)]:.3f} s")

    describe(f"msvi dt = {T / ms_n:.3e}", ms_times, ms_tip)
    describe(f"msvi reference dt = {args.ref_dt:.3e}", ref_times, ref_tip)
    if have_pe:
        describe(f"PyElastica dt = {T / pe_n:.3e}", pe_times, pe_tipv)
        end = np.linalg.norm(ms_tip[-1] - pe_tipv[-1])
        print(f"  |tip_msvi(2 s) - tip_PyElastica(2 s)| = {end:.4f} m = {end / amplitude:.2%} "
              f"of the largest deflection; largest distance of the two tip trajectories over "
              f"[0, {args.window:g} s]: "
              f"{compare(ms_times, ms_tip, pe_times, pe_tipv, args.window) / amplitude:.2%}, "
              f"over [0, 2 s]: {compare(ms_times, ms_tip, pe_times, pe_tipv) / amplitude:.2%}")
        print(f"  largest deflection: msvi {deflection(ms_tip).max():.4f} m, PyElastica "
              f"{deflection(pe_tipv).max():.4f} m, relative difference "
              f"{abs(deflection(ms_tip).max() / deflection(pe_tipv).max() - 1):.2%}")
        fine_n = 4 * pe_n
        ft, ftip, why = pyelastica_tip(fine_n)
        if why is None:
            own = [compare(pe_times, pe_tipv, ft, ftip, u) / amplitude for u in (args.window, T)]
            ref = [compare(ft, ftip, ref_times, ref_tip, u) / amplitude for u in (args.window, T)]
            print(f"  PyElastica at dt / 4 = {T / fine_n:.3e}: its own step error over "
                  f"[0, {args.window:g} s] {own[0]:.3%} ([0, 2 s]: {own[1]:.2%}) of the largest "
                  f"deflection; distance to the msvi reference over [0, {args.window:g} s] "
                  f"{ref[0]:.2%} ([0, 2 s]: {ref[1]:.2%})")
        if args.space_convergence:
            print("\nspace convergence: largest tip distance / largest deflection")
            space_convergence()


if __name__ == "__main__":
    main()
