"""Stiff rods: msvi's beam marches (the implicit time-midpoint cells and the triangle) against
PyElastica 1.0.0, side by side in one run, one CPU core: the wall time each code needs to
reach a tip error of 1% and of 0.1% of the largest tip deflection, each against its own
converged reference, and the difference of the two codes' converged answers.

    python benchmarks/pyelastica_stiff.py [--problems steel small-rod suture]
        [--cells time-midpoint triangle] [--midpoint-cells closed-form|generic] [--elements 40]
        [--repeat 2] [--pyelastica-budget 600] [--pyelastica-bound-only] [--no-pin] [--core C]

PyElastica is not a dependency of msvi: run it from an environment that has both (see
``benchmarks/pyelastica_cantilever.py``); without ``elastica`` importable the msvi half runs.

The problems (horizontal cantilevers along ``-y``, clamped at ``s = 0``, released straight
from rest under gravity ``9.81 m/s²`` along ``-z``, no damping; circular sections, because
PyElastica's rods are built from a radius: the "1 cm square" steel beam is the 1 cm
diameter circle here):

* ``steel``: ``L = 0.8 m``, radius 5 mm, ``E = 210 GPa``, ``ν = 0.3``, ``ρ = 7850 kg/m³``,
  ``T = 2 s`` (22 periods of the first bending mode);
* ``small-rod`` (PyElastica's issue #310): ``L = 3 mm``, radius 0.3 mm, ``E = 14 MPa``,
  ``G = E/3``, ``ρ = 2300 kg/m³``, ``T`` ten periods of the first bending mode;
* ``suture`` (a suture-like thread): ``L = 10 cm``, radius 0.2 mm, ``E = 750 MPa``,
  ``G = E/3``, ``ρ = 1300 kg/m³``, ``T = 2 s``.

Both codes get the same ``A``, ``I``, ``2I``, ``EA``, ``EI``, ``G 2I`` and ``k G A`` with
PyElastica's shear factor ``k = 27/28``.

What is done, for each problem:

1. msvi, on each of ``--cells`` (the time-midpoint cells with the globalized banded level
   solve, their cells in closed form unless ``--midpoint-cells generic``, and the triangle
   with the closed-form local solve, explicit in the stiffness: its steps above ``Δs/c``
   (``c = sqrt(E/ρ)``) or ``2/sqrt(kGA/(ρI))`` are not tried): the steps ``Δt = T/n`` for
   ``n = 250, 500, 1000, ...`` and a reference at twice the finest, on the same cell; the
   error of each is the largest distance of its tip trajectory from the reference's (cubic
   splines at 2001 times in ``[0, T]``) over the largest tip deflection; the largest step
   reaching each tolerance is found by bisection on ``n`` to 2% between the ladder's steps
   (as PyElastica's largest stable step); the cost of a tolerance is the wall time of the
   cheapest run that reaches it, after a first, compiling run (best of ``--repeat``): a
   larger step is not always cheaper, its level solves taking more iterations.
2. PyElastica (``CosseratRod`` + ``PositionVerlet``): its largest stable step by bisection on
   ``n`` (stable: finite, the tip within 1.5 L of the clamp, the energy within 5% of
   ``m g L``), its error there against its own run at a quarter of that step (an explicit
   scheme far below its accuracy limit: the stability bound decides its step), and the wall
   time of the stable run. A problem whose stable run would take more than
   ``--pyelastica-budget`` seconds (from the cost per step measured on a short run) is not run:
   the estimated time is printed instead, marked as such. With ``--pyelastica-bound-only``
   the search stops at the first stable step of its doubling: every stable step is below
   the last unstable one, so a run takes more steps than that one had, and their number
   times the cost per step is a measured lower bound of PyElastica's cost at any tolerance
   (a run of the doubling longer than ``--pyelastica-budget`` seconds is not made).
3. The difference of the two references: their tip trajectories (over the largest
   deflection; over many periods this is mostly the phase that a small difference of the two
   space discretizations' frequencies accumulates), the mean tip drop and the period of the
   tip's oscillation.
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
import math
import time
import warnings

import numpy as np
from scipy.interpolate import CubicSpline  # (a dependency of JAX)

from msvi import Grid, NewtonError
from msvi.lie import lie_time_stepping
from msvi.models.beam import Beam, CrossSection, Material, advance, straight

try:
    import elastica as ea
except ImportError:  # pragma: no cover - depends on the environment
    ea = None

GRAVITY = 9.81
K_SHEAR = 27.0 / 28.0          # PyElastica 1.0.0's alpha_c
HORIZONTAL = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
TOLERANCES = (1e-2, 1e-3)


@dataclasses.dataclass(frozen=True)
class Rod:
    name: str
    L: float
    radius: float
    material: Material
    periods: float | None = None     # T as a number of first bending periods, else 2 s

    @property
    def section(self) -> CrossSection:
        circle = CrossSection.circle(self.radius, nu=self.material.nu)
        return dataclasses.replace(circle, k1=K_SHEAR, k2=K_SHEAR)

    @property
    def omega1(self) -> float:
        """The first bending frequency of the Euler–Bernoulli cantilever [rad/s]."""
        s, m = self.section, self.material
        return 1.875104**2 * math.sqrt(m.E * s.I1 / (m.rho * s.A * self.L**4))

    @property
    def timoshenko_drop(self) -> float:
        """The static tip deflection under gravity, ``qL⁴/(8EI) + qL²/(2kGA)`` [m]: the
        mean about which a cantilever released from rest oscillates."""
        s, m = self.section, self.material
        q = m.rho * s.A * GRAVITY
        return q * self.L**4 / (8 * m.E * s.I1) + q * self.L**2 / (2 * K_SHEAR * m.G * s.A)

    @property
    def T(self) -> float:
        return 2.0 if self.periods is None else self.periods * 2 * math.pi / self.omega1

    @property
    def energy_scale(self) -> float:
        return self.material.rho * self.section.A * self.L * GRAVITY * self.L


def _g_from_e(E, rho, name):
    return Material(E=E, G=E / 3, rho=rho, name=name)


RODS = {
    "steel": Rod("steel", 0.8, 0.005, Material(E=210e9, nu=0.3, rho=7850.0, name="steel")),
    "small-rod": Rod("small-rod", 3e-3, 3e-4, _g_from_e(14e6, 2300.0, "issue-310"), periods=10),
    "suture": Rod("suture", 0.1, 2e-4, _g_from_e(750e6, 1300.0, "suture")),
}


def compare(ta, a, tb, b, T, samples=2001):
    """The largest distance of two tip trajectories at ``samples`` times in ``[0, T]``, each
    interpolated by a cubic spline through its recorded times (linear interpolation between
    PyElastica's records, 1 ms apart, is off by 2.5% of the amplitude of the second bending
    mode of the steel beam, 446 rad/s; the spline by 1e-4)."""
    t = np.linspace(0.0, T, samples)
    pa = CubicSpline(ta, a, axis=0)(t)
    pb = CubicSpline(tb, b, axis=0)(t)
    return float(np.linalg.norm(pa - pb, axis=-1).max())


def deflection(tip):
    return float(np.linalg.norm(tip - tip[0], axis=-1).max())


def mean_and_period(t, tip):
    """The tip's mean vertical displacement over the run [m] and the period of its
    oscillation about that mean [s] (from its upward crossings)."""
    z = tip[:, 2] - tip[0, 2]
    mean = float(np.trapezoid(z, t) / (t[-1] - t[0]))
    up = np.flatnonzero((z[:-1] < mean) & (z[1:] >= mean))
    cross = t[up] + (mean - z[up]) / (z[up + 1] - z[up]) * (t[up + 1] - t[up])
    period = float((cross[-1] - cross[0]) / (len(cross) - 1)) if len(cross) > 1 else math.nan
    return mean, period


# -- msvi ---------------------------------------------------------------------------------

CELLS = ("time-midpoint", "triangle")


#: the time-midpoint march's cells: the beam's closed form (msvi.models.beam.midpoint_cells)
#: or the generic ones (automatic differentiation of the density); set from --midpoint-cells
MIDPOINT_CELLS = {"closed_form": True}


def msvi_march(rod: Rod, A: int, n: int, cell: str = "time-midpoint"):
    """The first two levels (the consistent start of benchmarks/pyelastica_cantilever.py) and
    the march from them on ``cell`` (``"time-midpoint"``: implicit in the stiffness, with the
    cells of :data:`MIDPOINT_CELLS`; ``"triangle"``: the paper's cell with the closed-form
    local solve, explicit in the stiffness), a function returning ``(times, tip)``."""
    beam = Beam(rod.material, rod.section, gravity=(0.0, 0.0, -GRAVITY), quadrature=cell)
    grid = Grid(N=n, A=A, dt=rod.T / n, ds=rod.L / A)
    g0 = np.einsum("ij,ajk->aik", HORIZONTAL, straight(grid))
    twist = np.zeros((A + 1, 6))
    twist[1:, 3:] = 0.5 * grid.dt * np.einsum("aji,j->ai", g0[1:, :3, :3],
                                              np.array([0.0, 0.0, -GRAVITY]))
    g1 = advance(g0, twist, grid.dt)

    def run():
        sol = lie_time_stepping(beam.lagrangian, grid, g0, g1, left=g0[0], right="natural",
                                closed_form=cell == "triangle"
                                or MIDPOINT_CELLS["closed_form"])
        return grid.times, np.asarray(sol.phi[:, -1, :3, 3])

    return run


def timed(run, repeat):
    out = run()                                  # compiles
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        out = run()
        best = min(best, time.perf_counter() - start)
    return out, best


def msvi_study(rod: Rod, A: int, repeat: int, cell: str = "time-midpoint",
               steps=(250, 500, 1000, 2000, 4000, 8000, 16000, 32000)):
    print(f"  msvi {cell}, {A} elements:", flush=True)
    if cell == "triangle":
        # the explicit bounds of the triangle, dt <= ds/c (c = sqrt(E/rho), the axial waves)
        # and 2/sqrt(kGA/(rho I)) (the rotary-shear oscillation): larger steps are not tried
        bound = min(rod.L / A / math.sqrt(rod.material.E / rod.material.rho),
                    2.0 / math.sqrt(K_SHEAR * rod.material.G * rod.section.A
                                    / (rod.material.rho * rod.section.I1)))
        steps = tuple(n for n in steps if rod.T / n <= bound)
        print(f"    the explicit bound dt <= {bound:.3e} s leaves {len(steps)} of the steps",
              flush=True)
        if not steps:
            return None, {tol: None for tol in TOLERANCES}
    runs = {}
    for n in steps:
        try:
            (t, tip), wall = timed(msvi_march(rod, A, n, cell), repeat)
        except NewtonError as err:
            print(f"    dt = {rod.T / n:.3e} ({n} steps): {str(err)[:90]}", flush=True)
            continue
        if not np.all(np.isfinite(tip)):
            print(f"    dt = {rod.T / n:.3e} ({n} steps): not finite", flush=True)
            continue
        runs[n] = (t, tip, wall)
        print(f"    dt = {rod.T / n:.3e} ({n} steps): {wall:.3f} s", flush=True)
    ref_n = 2 * max(steps)
    try:
        (t_ref, tip_ref), _ = timed(msvi_march(rod, A, ref_n, cell), 0)
    except NewtonError as err:
        print(f"    reference dt = {rod.T / ref_n:.3e}: {str(err)[:90]}: no converged "
              f"reference", flush=True)
        return None, {tol: None for tol in TOLERANCES}
    amp = deflection(tip_ref)
    errors = {n: compare(t, tip, t_ref, tip_ref, rod.T) / amp for n, (t, tip, _) in runs.items()}
    for n in runs:
        print(f"    error at dt = {rod.T / n:.3e}: {errors[n]:.3e} of the deflection "
              f"{amp:.3e} m", flush=True)
    cost = {}
    for tol in TOLERANCES:
        ok = [n for n in runs if errors[n] <= tol]
        if not ok:
            cost[tol] = None
            continue
        # the largest step reaching the tolerance, by bisection on n to 2% (as PyElastica's
        # largest stable step) between the ladder's last step that misses it and its first
        # that reaches it
        hi = min(ok)
        lo = max((n for n in steps if n < hi), default=None)
        while lo is not None and hi - lo > 0.02 * hi:
            mid = (lo + hi) // 2
            if mid not in runs:
                try:
                    (t, tip), wall = timed(msvi_march(rod, A, mid, cell), repeat)
                except NewtonError as err:
                    print(f"    dt = {rod.T / mid:.3e} ({mid} steps): {str(err)[:90]}",
                          flush=True)
                    lo = mid
                    continue
                runs[mid] = (t, tip, wall)
                errors[mid] = (compare(t, tip, t_ref, tip_ref, rod.T) / amp
                               if np.all(np.isfinite(tip)) else math.inf)
                print(f"    dt = {rod.T / mid:.3e} ({mid} steps): {wall:.3f} s, error "
                      f"{errors[mid]:.3e}", flush=True)
            lo, hi = (lo, mid) if errors[mid] <= tol else (mid, hi)
        # the cheapest run that reaches it: a larger step is not always cheaper (its level
        # solves take more iterations, and more new Jacobians)
        n = min((n for n in runs if errors[n] <= tol), key=lambda n: runs[n][2])
        cost[tol] = (n, runs[n][2], cell)
    return (t_ref, tip_ref), cost


# -- PyElastica ---------------------------------------------------------------------------

if ea is not None:
    class _Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing):
        pass


def pyelastica_system(rod: Rod, A: int):
    sim = _Simulator()
    m = rod.material
    r = ea.CosseratRod.straight_rod(A, np.zeros(3), np.array([0.0, -1.0, 0.0]),
                                    np.array([1.0, 0.0, 0.0]), rod.L, rod.radius, m.rho,
                                    youngs_modulus=m.E, shear_modulus=m.G)
    sim.append(r)
    sim.constrain(r).using(ea.OneEndFixedBC, constrained_position_idx=(0,),
                           constrained_director_idx=(0,))
    sim.add_forcing_to(r).using(ea.GravityForces, acc_gravity=np.array([0.0, 0.0, -GRAVITY]))
    sim.finalize()
    return sim, r


def pyelastica_energy(r) -> float:
    potential = -float(np.sum(r.mass * (np.array([0.0, 0.0, -GRAVITY]) @ r.position_collection)))
    return float(r.compute_translational_energy() + r.compute_rotational_energy()
                 + r.compute_bending_energy() + r.compute_shear_energy()) + potential


def pyelastica_run(rod: Rod, A: int, n: int, record: int = 2000, check_every: int = 200):
    """``(times, tip, wall, why)``: ``n`` steps over ``T``, the tip kept at about ``record``
    times, the stability checked every ``check_every`` steps (inside the timed loop: a small
    part of it)."""
    sim, r = pyelastica_system(rod, A)
    stepper = ea.PositionVerlet()
    dt, t = np.float64(rod.T / n), np.float64(0.0)
    every = max(1, n // record)
    times, tips = [0.0], [r.position_collection[:, -1].copy()]
    base, e0 = r.position_collection[:, 0].copy(), pyelastica_energy(r)
    start = time.perf_counter()
    for i in range(1, n + 1):
        t = stepper.step(sim, t, dt)
        if i % every == 0 or i == n:
            times.append(float(t))
            tips.append(r.position_collection[:, -1].copy())
        if i % check_every == 0 or i == n:
            if not np.all(np.isfinite(r.position_collection)):
                return None, None, None, f"not finite at t = {float(t):.3g} s"
            if np.linalg.norm(r.position_collection[:, -1] - base) > 1.5 * rod.L:
                return None, None, None, f"tip beyond 1.5 L at t = {float(t):.3g} s"
            if not abs(pyelastica_energy(r) - e0) <= 0.05 * rod.energy_scale:
                return None, None, None, f"energy off by more than 5% m g L at t = {float(t):.3g} s"
    wall = time.perf_counter() - start
    return np.asarray(times), np.asarray(tips), wall, None


def pyelastica_cost_per_step(rod: Rod, A: int, dt: float, steps: int = 2000) -> float:
    """Wall seconds per step of ``steps`` steps of ``dt`` (no checks, nothing recorded),
    measured on a second system after a first has compiled PyElastica's kernels."""
    best = math.inf
    for _ in range(2):
        sim, _ = pyelastica_system(rod, A)
        stepper = ea.PositionVerlet()
        t, h = np.float64(0.0), np.float64(dt)
        start = time.perf_counter()
        for _ in range(steps):
            t = stepper.step(sim, t, h)
        best = min(best, (time.perf_counter() - start) / steps)
    return best


def pyelastica_study(rod: Rod, A: int, budget: float, bound_only: bool = False):
    print(f"  PyElastica 1.0.0, {A} elements:", flush=True)
    ds = rod.L / A
    c = math.sqrt(rod.material.E / rod.material.rho)
    omega_c = math.sqrt(K_SHEAR * rod.material.G * rod.section.A
                        / (rod.material.rho * rod.section.I1))
    guess = min(ds / c, 2.0 / omega_c)
    n_guess = max(100, int(rod.T / guess))
    per_step = pyelastica_cost_per_step(rod, A, 0.5 * guess)
    print(f"    cost per step {per_step * 1e6:.1f} us; the explicit bounds dt <= ds/c = "
          f"{ds / c:.2e} s and 2/omega_c = {2 / omega_c:.2e} s: about {n_guess} steps",
          flush=True)
    if not bound_only and n_guess * per_step > budget / 8:
        print(f"    not run: about {n_guess} steps, an estimated {n_guess * per_step:.0f} s per "
              f"run (budget {budget:g} s for the search and its runs)", flush=True)
        return None, {tol: ("estimated", n_guess, n_guess * per_step) for tol in TOLERANCES}
    stable, unstable = None, None
    n = max(100, n_guess // 4)
    while stable is None:
        if bound_only and unstable is not None and n * per_step > budget:
            print(f"    dt = {rod.T / n:.3e} ({n} steps) not run: about {n * per_step:.0f} s, "
                  f"over the budget {budget:g} s", flush=True)
            break
        *_, wall, why = pyelastica_run(rod, A, n)
        print(f"    dt = {rod.T / n:.3e} ({n} steps): {why or f'stable, {wall:.1f} s'}",
              flush=True)
        if why is None:
            stable = n
        else:
            unstable, n = n, 2 * n
    if bound_only and unstable is not None:
        # every stable step is below the unstable one: a stable run takes more than
        # `unstable` steps, each at the measured cost per step
        bound = unstable * per_step
        print(f"    unstable at dt = {rod.T / unstable:.3e}: a stable run takes more than "
              f"{unstable} steps, at least {bound:.1f} s at {per_step * 1e6:.1f} us per step "
              f"(--pyelastica-bound-only: no bisection, no reference)", flush=True)
        return None, {tol: ("at least", unstable, bound) for tol in TOLERANCES}
    while unstable is not None and stable - unstable > max(1, stable // 50):
        mid = (stable + unstable) // 2
        *_, why = pyelastica_run(rod, A, mid)
        print(f"    dt = {rod.T / mid:.3e} ({mid} steps): {why or 'stable'}", flush=True)
        if why is None:
            stable = mid
        else:
            unstable = mid
    t, tip, wall, _ = pyelastica_run(rod, A, stable)
    t_ref, tip_ref, _, why = pyelastica_run(rod, A, 4 * stable)
    err = compare(t, tip, t_ref, tip_ref, rod.T) / deflection(tip_ref)
    print(f"    largest stable dt = {rod.T / stable:.3e} ({stable} steps): {wall:.2f} s, error "
          f"{err:.2e} of the deflection against dt/4", flush=True)
    cost = {tol: (stable, wall) if err <= tol else None for tol in TOLERANCES}
    return (t_ref, tip_ref), cost


# -- main ---------------------------------------------------------------------------------

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problems", nargs="+", default=list(RODS), choices=list(RODS))
    parser.add_argument("--elements", type=int, default=40)
    parser.add_argument("--cells", nargs="+", default=list(CELLS), choices=list(CELLS),
                        help="msvi's cells (the table takes the fastest to each tolerance)")
    parser.add_argument("--midpoint-cells", choices=("closed-form", "generic"),
                        default="closed-form",
                        help="the time-midpoint cells of the banded level solve: the beam's "
                             "closed form or automatic differentiation of the density")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--pyelastica-budget", type=float, default=600.0)
    parser.add_argument("--pyelastica-bound-only", action="store_true",
                        help="PyElastica's cost bounded from below by its steps that are "
                             "unstable (the doubling search only: no bisection, no reference)")
    parser.add_argument("--no-pin", action="store_true")
    parser.add_argument("--core", type=int, default=None)
    args = parser.parse_args()
    MIDPOINT_CELLS["closed_form"] = args.midpoint_cells == "closed-form"
    if not args.no_pin and hasattr(os, "sched_setaffinity"):
        core = args.core if args.core is not None else sorted(os.sched_getaffinity(0))[-1]
        os.sched_setaffinity(0, {core})
    warnings.filterwarnings("ignore")
    rows = []
    for name in args.problems:
        rod = RODS[name]
        print(f"{name}: L = {rod.L:g} m, radius {rod.radius:g} m, E = {rod.material.E:.3g} Pa, "
              f"G = {rod.material.G:.3g} Pa, rho = {rod.material.rho:g}, T = {rod.T:.4g} s, "
              f"omega_1 = {rod.omega1:.4g} rad/s", flush=True)
        ms_ref, ms_cost = None, {tol: None for tol in TOLERANCES}
        for cell in args.cells:
            ref, cost = msvi_study(rod, args.elements, args.repeat, cell)
            ms_ref = ms_ref if ms_ref is not None else ref
            for tol, c in cost.items():
                if c is not None and (ms_cost[tol] is None or c[1] < ms_cost[tol][1]):
                    ms_cost[tol] = c
        pe_ref, pe_cost = (pyelastica_study(rod, args.elements, args.pyelastica_budget,
                                            args.pyelastica_bound_only)
                           if ea is not None else (None, None))
        between = None
        print(f"  continuum: static tip drop qL^4/(8EI) + qL^2/(2kGA) = "
              f"{rod.timoshenko_drop:.4e} m, Euler-Bernoulli period 2 pi/omega_1 = "
              f"{2 * math.pi / rod.omega1:.5e} s", flush=True)
        if ms_ref is not None:
            mm, mp = mean_and_period(*ms_ref)
            print(f"  msvi reference: mean tip drop {-mm:.4e} m, period {mp:.5e} s", flush=True)
        if pe_ref is not None and ms_ref is None:
            pm, pp = mean_and_period(*pe_ref)
            print(f"  PyElastica reference: mean tip drop {-pm:.4e} m, period {pp:.5e} s",
                  flush=True)
        elif pe_ref is not None:
            between = compare(*ms_ref, *pe_ref, rod.T) / deflection(ms_ref[1])
            pm, pp = mean_and_period(*pe_ref)
            print(f"  PyElastica reference: mean tip drop {-pm:.4e} m, period {pp:.5e} s; "
                  f"msvi/PyElastica - 1: mean {mm / pm - 1:+.3e}, period {mp / pp - 1:+.3e}; "
                  f"trajectories {between:.3e} of the deflection apart (mostly the phase of "
                  f"the period difference over the run)", flush=True)
        rows.append((name, ms_cost, pe_cost, between))
    print("\nwall seconds to reach a tip error (of the largest deflection, against each code's "
          "own reference):")
    print(f"{'problem':10s} {'tolerance':>9s} {'msvi':>36s} {'PyElastica':>30s} {'ratio':>8s}")
    for name, ms_cost, pe_cost, between in rows:
        for tol in TOLERANCES:
            m = ms_cost.get(tol)
            p = None if pe_cost is None else pe_cost.get(tol)
            ms_text = f"{m[1]:.3f} s ({m[0]} steps, {m[2]})" if m else "not reached"
            if p is None:
                pe_text, ratio = "-", "-"
            elif p[0] == "at least":
                pe_text, ratio = f">= {p[2]:.1f} s (> {p[1]} steps)", (
                    f">= {p[2] / m[1]:.1f}" if m else "-")
            elif p[0] == "estimated":
                pe_text, ratio = f"~{p[2]:.0f} s est. ({p[1]} steps)", (
                    f"~{p[2] / m[1]:.0f}" if m else "-")
            else:
                pe_text, ratio = f"{p[1]:.3f} s ({p[0]} steps)", (f"{p[1] / m[1]:.1f}" if m
                                                                  else "-")
            print(f"{name:10s} {tol:9.0e} {ms_text:>36s} {pe_text:>30s} {ratio:>8s}")
        if between is not None:
            print(f"{name:10s} the two references differ by {between:.3e} of the deflection")


if __name__ == "__main__":
    main()
