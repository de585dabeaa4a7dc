"""The checks ``msvi run`` makes before it computes, and on what it computed (docs/safety.md).

Before any computation, in this order (each refusal is an :class:`InputError`: exit status 2,
and no output folder is created for it):

1. the configuration (:mod:`msvi.config`: types, ranges, coordinates that would overflow,
   admissible initial data of the beam), and the beam's two initial levels (slices) as built
   (:func:`check_initial_beam`: their strains and rates inside :data:`BEAM_RANGES`);
2. the memory the march and its outputs will hold (:func:`memory_estimate`) against the
   memory available (:func:`available_memory`);
3. the linear stability of the march (:func:`check_stability`, the fast predictor
   :func:`msvi.stability.stability_check`): a predicted instability is refused unless
   ``force``;
4. the output folder (:class:`OutputFolder`): it exists or can be created, is writable, has
   room for the outputs, and no other run holds its lock ``.msvi.lock``; temporary files left
   by killed writes (``.*.tmp``) are removed.

After the march, :func:`first_nonfinite` finds the first level (slice) holding a value that
is not finite, :func:`first_inadmissible` the first level of a beam whose strains or rates
leave the admissible range (:data:`BEAM_RANGES`), and :func:`first_growth` the first level of a
scalar field beyond the growth bound of its initial and side data (:func:`growth_bound`), so
that nothing non-finite, inadmissible or blown up is written as if it were a result. The
same checks run while the march runs, after each chunk of steps (:class:`MarchGuard`): a
march that produced a bad level stops at the end of that chunk instead of going on to ``N``.
"""

from __future__ import annotations

import errno
import math
import os
from pathlib import Path

import numpy as np

__all__ = ["InputError", "OutputError", "memory_estimate", "available_memory", "check_memory",
           "stability_problem", "check_stability", "OutputFolder", "first_nonfinite",
           "first_inadmissible", "check_initial_beam", "growth_bound", "first_growth",
           "MarchGuard", "MarchStopped", "BEAM_RANGES", "GROWTH_FACTOR", "LOCK",
           "BYTES_PER_NODE"]

LOCK = ".msvi.lock"

#: bytes held per node of the grid ``(j, a)`` by a run, march and outputs together: for the
#: beam the configurations ``g`` (16 float64), the rates ``ξ, η`` and momenta ``μ, λ`` (6
#: each), positions and rotations of the dataset (12), and their working copies; for a scalar
#: field ``φ``, the exact solution, the error and the dataset's copy
BYTES_PER_NODE = {"beam": 8 * 16 * 6, "scalar": 8 * 8}
#: bytes written per node: solution.nc (the dataset, float64) and, for the beam, the ASCII
#: ParaView frames of about 50 levels
DISK_BYTES_PER_NODE = {"beam": 8 * 60, "scalar": 8 * 2}
#: fixed costs: the interpreter, JAX and its compiled programs [bytes]; figures on disk
BASE_MEMORY = 1 << 30
BASE_DISK = 8 << 20


class InputError(ValueError):
    """The run cannot start: bad values, a checkpoint of another configuration, a predicted
    instability, too little memory, an output folder that cannot be used, ..."""


class OutputError(OSError):
    """An output could not be written (disk full, folder removed, ...): exit status 1."""


def memory_estimate(config) -> dict:
    """The memory and disk a run of ``config`` needs: ``{"memory": bytes, "disk": bytes,
    "nodes": (N+1)(A+1), "bytes_per_node": ...}`` (every level of the march is kept)."""
    from .config import BeamConfig

    kind = "beam" if isinstance(config, BeamConfig) else "scalar"
    g = config.grid
    nodes = (g.N + 1) * (g.A + 1)
    return {"memory": BASE_MEMORY + nodes * BYTES_PER_NODE[kind],
            "disk": BASE_DISK + nodes * DISK_BYTES_PER_NODE[kind],
            "nodes": nodes, "bytes_per_node": BYTES_PER_NODE[kind]}


def available_memory() -> int | None:
    """The memory this process may still use [bytes]: ``MemAvailable`` of ``/proc/meminfo``,
    bounded by a cgroup limit and ``RLIMIT_AS`` where there are; ``None`` where unknown."""
    limits = []
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(path).read_text().strip()
            if text.isdigit() and int(text) < 1 << 60:
                usage = 0
                for used in ("/sys/fs/cgroup/memory.current",
                             "/sys/fs/cgroup/memory/memory.usage_in_bytes"):
                    if Path(used).exists():
                        usage = int(Path(used).read_text().strip())
                        break
                limits.append(max(int(text) - usage, 0))
                break
        except (OSError, ValueError):
            pass
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            limits.append(soft)
    except (ImportError, OSError, ValueError):
        pass
    return min(limits) if limits else None


def _size(n: float) -> str:
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def check_memory(config, available: int | None = None) -> dict:
    """Refuse (:class:`InputError`) a run whose :func:`memory_estimate` exceeds the memory
    available; returns the estimate."""
    estimate = memory_estimate(config)
    available = available_memory() if available is None else available
    if available is not None and estimate["memory"] > available:
        g = config.grid
        long = "N" if config.march.direction == "time" else "A"
        raise InputError(
            f"the run needs about {_size(estimate['memory'])} of memory ((N+1)(A+1) = "
            f"{g.N + 1} x {g.A + 1} nodes kept, {estimate['bytes_per_node']} bytes each, and "
            f"{_size(BASE_MEMORY)} for the program), {_size(available)} are available: "
            f"reduce grid.{long} (a shorter run) or grid.{'A' if long == 'N' else 'N'} (a "
            f"coarser grid), or split the run into shorter ones")
    return estimate


def stability_problem(config, scenario):
    """``(Problem, lagrangian, wave_speeds)`` of the stability analysis of ``config``'s march,
    or a string saying why it is not analysed (beam rectangle cells)."""
    from .config import BeamConfig
    from .stability.problems import Problem

    g, march = config.grid, config.march
    common = {"direction": march.direction, "dt": g.dt, "ds": g.ds, "N": g.N, "A": g.A,
              "name": config.name}
    if isinstance(config, BeamConfig):
        if config.quadrature != "triangle":
            return f"the beam's stability is analysed on triangles, not {config.quadrature} cells"
        from .models.beam import Beam

        beam = scenario.beam
        plain = Beam(beam.material, beam.section, retraction=beam.retraction)   # no gravity
        sides = ("natural", "natural")
        extra = {}
        if march.direction == "time":
            sides = tuple("prescribed" if s in ("clamped", "prescribed") else "natural"
                          for s in (config.sides.left or "natural",
                                    config.sides.right or "natural"))
            extra = {"strain": tuple(config.initial.strain),
                     "velocity": tuple(config.initial.velocity)}
        side = math.sqrt(beam.section.A)
        problem = Problem(model="beam", sides=sides, section=side, **extra, **common)
        return problem, plain.lagrangian, beam.wave_speeds
    keys = ("left", "right") if march.direction == "time" else ("initial", "final")
    sides = tuple("natural" if getattr(config.sides, k) == "natural" else "prescribed"
                  for k in keys)
    problem = Problem(model=config.model, c=config.field.c, sides=sides,
                      quadrature=config.quadrature, **common)
    return problem, None, None


def check_stability(config, scenario, force: bool = False) -> dict:
    """The predicted stability of ``config``'s march as the ``stability`` entry of
    ``summary.json``; a predicted instability raises :class:`InputError` unless ``force``."""
    from .stability.predict import stability_check

    made = stability_problem(config, scenario)
    if isinstance(made, str):
        return {"checked": False, "reason": made}
    problem, lagrangian, speeds = made
    reference = "the initial data" if problem.is_lie else "the constant state 0"
    try:
        pred = stability_check(problem, lagrangian=lagrangian, wave_speeds=speeds)
    except ValueError as exc:   # a reference that is not a uniform solution of the scheme
        if not problem.is_lie:
            return {"checked": False, "reason": str(exc)}
        # the beam about the straight unstressed beam at rest, as msvi stability does for
        # the scenarios (docs/stability.md)
        problem = problem.replace(strain=(0.0, 0.0, 0.0, 0.0, 0.0, 1.0), velocity=(0.0,) * 6)
        reference = f"the straight beam at rest ({exc})"
        try:
            pred = stability_check(problem, lagrangian=lagrangian, wave_speeds=speeds)
        except ValueError as again:
            return {"checked": False, "reason": str(again)}
    record = {"checked": True, "verdict": pred.verdict,
              "amplification": _finite_or_str(pred.amplification),
              "log10_amplification": _finite_or_str(pred.log10_amplification),
              "threshold": pred.threshold, "per_step_radius": pred.symbol_radius,
              "courant": pred.courant, "method": pred.method, "reference": reference,
              "forced": False}
    if pred.unstable:
        advice = _stable_step(problem, lagrangian, speeds)
        message = (f"the march is predicted unstable: a perturbation of its data grows by "
                   f"G = {_g(pred)} over {pred.steps} {config.march.direction} steps (bound "
                   f"K = {pred.threshold:g}; per-step spectral radius "
                   f"{pred.symbol_radius:.6g}, Courant numbers "
                   + ", ".join(f"{k} {v:.4g}" for k, v in pred.courant.items())
                   + f"){advice}; `msvi stability predict` on the same scenario or file gives "
                   f"the full prediction, --force runs it anyway")
        if not force:
            raise InputError(message)
        record.update(forced=True, message=message)
    return record


def _finite_or_str(x: float):
    return x if math.isfinite(x) else str(x)


def _g(pred) -> str:
    if pred.log10_amplification > 300:
        return f"10^{pred.log10_amplification:.4g}"
    return f"{pred.amplification:.4g}"


def _stable_step(problem, lagrangian, speeds) -> str:
    """``"; dt = ... is predicted stable"``: the largest (time stepping) or smallest (space
    stepping) of a few steps ``dt`` by which the march is predicted stable, or ``""``."""
    from .stability.predict import stability_check

    time_march = problem.direction == "time"
    for factor in (0.9, 0.5, 0.25, 0.1) if time_march else (1.1, 2.0, 4.0, 10.0):
        dt = problem.dt * factor
        # a shorter (longer) step over the same duration in time, the same N in space
        n = max(2, math.ceil(problem.N * problem.dt / dt)) if time_march else problem.N
        if time_march and n > 10**7:
            break
        try:
            trial = stability_check(problem.replace(dt=dt, N=n), lagrangian=lagrangian,
                                    wave_speeds=speeds)
        except ValueError:
            break
        if not trial.unstable:
            extra = f" and N = {n} for the same duration" if time_march else ""
            return f"; grid.dt = {dt:.6g}{extra} is predicted stable"
    return ""


class OutputFolder:
    """The output folder of a run, checked and locked before the run computes.

    :meth:`open` checks that ``path`` is a folder or can be created, is writable and has at
    least ``disk`` bytes free, takes the exclusive lock ``path/.msvi.lock``
    (:func:`fcntl.flock`: released by the system when the process ends, however it ends) and
    removes the ``.*.tmp`` files that killed writes left (in the folder and in
    ``paraview/``). Each refusal is an :class:`InputError` naming the path and the reason.
    """

    def __init__(self, path: str | os.PathLike, disk: int = 0):
        self.path, self.disk, self._fd = Path(path), int(disk), None

    def _refuse(self, reason: str):
        raise InputError(f"output folder {self.path}: {reason}")

    def check(self) -> None:
        """The checks that create nothing: the path, its nearest existing ancestor."""
        path = self.path
        if path.exists() and not path.is_dir():
            self._refuse("exists and is not a folder")
        ancestor = path
        while not ancestor.exists():
            if ancestor.parent == ancestor:
                break
            ancestor = ancestor.parent
        if ancestor.exists() and not ancestor.is_dir():
            self._refuse(f"{ancestor} is not a folder")
        target = path if path.exists() else ancestor
        if not os.access(target, os.W_OK | os.X_OK):
            self._refuse(f"{target} is not writable")
        try:
            stat = os.statvfs(target)
            free = stat.f_bavail * stat.f_frsize
        except OSError:
            free = None
        if free is not None and free < self.disk:
            self._refuse(f"needs about {_size(self.disk)} for the outputs, {_size(free)} free "
                         f"on its file system")

    def open(self) -> OutputFolder:
        import fcntl
        import tempfile

        self.check()
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(dir=self.path, prefix=".msvi-probe.", suffix=".tmp")
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            self._refuse(f"cannot be created or written: {exc.strerror or exc}")
        lock = self.path / LOCK
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            self._refuse(f"cannot create the lock {lock}: {exc.strerror or exc}")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                holder = ""
                try:
                    holder = lock.read_text().strip()
                except OSError:
                    pass
                self._refuse(f"another msvi run holds its lock {lock}"
                             + (f" ({holder})" if holder else "")
                             + "; wait for it to finish or choose another --out")
            self._refuse(f"cannot lock {lock}: {exc.strerror or exc}")
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}\n".encode())
        self._fd = fd
        self.remove_stale()
        return self

    def remove_stale(self) -> list[Path]:
        """Remove the temporary files of killed writes (this run holds the lock, so no other
        run is writing them)."""
        removed = []
        for folder in (self.path, self.path / "paraview"):
            if folder.is_dir():
                for tmp in folder.glob(".*.tmp"):
                    try:
                        tmp.unlink()
                        removed.append(tmp)
                    except OSError:
                        pass
        return removed

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)     # releases the lock; the empty lock file stays
            self._fd = None

    def __enter__(self) -> OutputFolder:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()


def first_nonfinite(array, axis: int = 0) -> int | None:
    """The first index along ``axis`` whose slice holds a value that is not finite, or
    ``None`` where every value is finite."""
    a = np.asarray(array)
    if a.size == 0 or np.isfinite(a).all():
        return None
    bad = ~np.isfinite(a)
    other = tuple(i for i in range(a.ndim) if i != axis)
    return int(np.argmax(bad.any(axis=other)))


#: the admissible strains and rates of a beam during a run (docs/safety.md): the stretch
#: ``Γ3`` (``Γ3 <= 0``: the section turned inside out; above 10: ten times the rest length,
#: far outside the linear elastic law of (5.1)), the shear ``|(Γ1, Γ2)|``, and the rotation
#: of a section per element ``Δs |Ω|`` and per step ``Δt |ω|`` in the coordinates of the
#: retraction (below π, as for the initial data: inside the domain of its inverse)
BEAM_RANGES = {"stretch": (0.0, 10.0), "shear": 10.0, "turn_per_element": math.pi,
               "turn_per_step": math.pi}


def first_inadmissible(beam, grid, g, direction: str = "time") -> dict | None:
    """The first level (``direction = "time"``) or slice (``"space"``) of the beam field ``g``
    ``(N+1, A+1, 4, 4)`` whose strains or rates leave :data:`BEAM_RANGES`, as ``{"level",
    "node", "quantity", "value", "bound"}``, or ``None``. A strain ``η_a^j`` (the edge
    ``(j, a) - (j, a+1)``) belongs to level ``j`` and to slice ``a+1``; a rate ``ξ_a^j`` (the
    edge ``(j, a) - (j+1, a)``) to level ``j+1`` and to slice ``a``: the level whose
    computation produced it. The levels ``0, 1`` (slices ``0, 1``) are the initial data."""
    from .models.beam.diagnostics import rates

    with np.errstate(all="ignore"):
        xi, eta = rates(beam, grid, g)
        lo, hi = BEAM_RANGES["stretch"]
        checks = [  # (values over the edges, bound test, quantity, bound, rates?)
            (eta[..., 5], lambda v: (v > lo) & (v <= hi), "stretch Gamma3", f"({lo:g}, {hi:g}]",
             False),
            (np.linalg.norm(eta[..., 3:5], axis=-1), lambda v: v <= BEAM_RANGES["shear"],
             "shear |(Gamma1, Gamma2)|", f"<= {BEAM_RANGES['shear']:g}", False),
            (grid.ds * np.linalg.norm(eta[..., :3], axis=-1),
             lambda v: v < BEAM_RANGES["turn_per_element"],
             "section rotation per element ds |Omega|", "< pi", False),
            (grid.dt * np.linalg.norm(xi[..., :3], axis=-1),
             lambda v: v < BEAM_RANGES["turn_per_step"],
             "section rotation per step dt |omega|", "< pi", True),
        ]
        best = None
        space = direction == "space"
        for values, ok, quantity, bound, rate in checks:
            bad = ~(np.isfinite(values) & ok(values))
            if not bad.any():
                continue
            j, a = (np.argwhere(bad).T)
            # the level (slice) each edge belongs to
            level = (a + (0 if rate else 1)) if space else (j + (1 if rate else 0))
            k = int(np.argmin(level))
            found = {"level": int(level[k]), "node": [int(j[k]), int(a[k])],
                     "quantity": quantity, "value": float(values[j[k], a[k]]), "bound": bound}
            if best is None or found["level"] < best["level"]:
                best = found
        return best


def check_initial_beam(scenario) -> None:
    """Refuse (:class:`InputError`) a beam scenario whose initial data, the levels ``g^0,
    g^1`` (time stepping) or the slices ``g_0, g_1`` (space stepping) as built, have strains
    or a rate outside :data:`BEAM_RANGES`: a velocity of 1e8 m/s stretching the first step by
    a factor 10⁴, a stretch ``Γ3 <= 0`` of the first step. (The two are marched as three, the
    second repeated, so that the grid is a valid one: the repeated level adds a zero rate and
    the strains of the second.)"""
    import dataclasses

    grid, direction = scenario.grid, scenario.direction
    driven = getattr(scenario, "driven", None)
    if driven is not None and driven.motion is not None:
        return      # the end of a truth computed by time stepping: checked as that march runs
    if driven is not None:          # a measurement file
        measured = scenario.measurements()
        first, second, source = measured.g0, measured.g1, f"the file {driven.file}"
    else:
        try:        # with the prescribed and clamped ends where their motions put them
            first, second = scenario.first_levels()
        except ValueError as exc:
            raise InputError(str(exc)) from None
        source = "initial.strain and initial.velocity"
    first, second = (np.asarray(x, dtype=np.float64) for x in (first, second))
    axis = 1 if direction == "space" else 0
    g = np.stack([first, second, second], axis=axis)
    short = dataclasses.replace(grid, **({"A": 2} if axis else {"N": 2}))
    found = first_inadmissible(scenario.beam, short, g, direction)
    if found is None or found["level"] > 1:
        return
    where = "slices" if axis else "levels"
    node = tuple(found["node"])
    raise InputError(f"the initial data ({where} 0 and 1, from {source}) leave the "
                     f"admissible range of the beam: the "
                     f"{found['quantity']} is {found['value']:.6g} at node {node}, admissible "
                     f"{found['bound']} (docs/safety.md)")


#: the growth a scalar field may show over a run, relative to its initial and side data
#: (:func:`growth_bound`): the threshold ``K`` of the stability prediction
GROWTH_FACTOR = 1e6


def growth_bound(phi, grid, direction: str, prescribed: tuple[bool, bool], c: float = 1.0,
                 factor: float = GROWTH_FACTOR) -> float:
    """The largest ``|φ|`` a scalar run of ``grid`` may reach: ``K (M + R D)``, ``K =
    factor``, ``M`` the largest ``|φ|`` of the data (the two initial levels, or slices, and
    the prescribed sides), ``R`` the largest rate of the data (``|Δφ|/Δt`` and
    ``c |Δφ|/Δs`` for time stepping, ``|Δφ|/Δs`` and ``|Δφ|/(c Δt)`` for space stepping, over
    the same nodes), ``D`` the length of the march (``T = N Δt`` or ``L = A Δs``). A solution
    of the wave equation stays below ``M + R D`` (d'Alembert); ``K`` leaves room for any
    physical amplification of the built-in models and flags an instability long before
    float64 overflows."""
    phi = np.asarray(phi, dtype=np.float64)
    phi = phi.reshape(phi.shape[0], phi.shape[1], -1)
    if direction == "space":          # the transposed picture: march along axis 0
        phi = np.swapaxes(phi, 0, 1)
        step, across, D = grid.ds, c * grid.dt, grid.A * grid.ds
    else:
        step, across, D = grid.dt, grid.ds / c, grid.N * grid.dt
    data = [phi[:2]]
    for side, given in zip((0, -1), prescribed, strict=True):
        if given:
            data.append(phi[:, side][:, None])
    M = max(float(np.abs(d).max()) for d in data)
    R = float(np.abs(np.diff(phi[:2], axis=0)).max()) / step
    R = max(R, float(np.abs(np.diff(phi[:2], axis=1)).max()) / across)
    for d in data[1:]:
        R = max(R, float(np.abs(np.diff(d, axis=0)).max()) / step)
    return factor * (M + R * D)


def first_growth(phi, grid, direction: str, prescribed: tuple[bool, bool], c: float = 1.0,
                 factor: float = GROWTH_FACTOR) -> dict | None:
    """The first level (slice) where ``|φ|`` exceeds :func:`growth_bound`, as ``{"level",
    "node", "value", "bound"}``, or ``None``."""
    bound = growth_bound(phi, grid, direction, prescribed, c, factor)
    a = np.abs(np.asarray(phi, dtype=np.float64))
    a = a.reshape(a.shape[0], a.shape[1], -1).max(axis=-1)
    bad = ~(a <= max(bound, np.finfo(np.float64).tiny))
    if not bad.any():
        return None
    axis = 1 if direction == "space" else 0
    level = int(np.argmax(bad.any(axis=1 - axis)))
    row = a[:, level] if axis == 1 else a[level]
    other = int(np.argmax(np.where(np.isfinite(row), row, np.inf)))
    node = [other, level] if axis == 1 else [level, other]
    return {"level": level, "node": node, "value": float(a[node[0], node[1]]), "bound": bound}


# -- the same checks while the march runs --------------------------------------------------


class MarchStopped(Exception):
    """Raised by a :class:`MarchGuard` from the progress callback of a march: the levels
    (slices) computed so far, ``levels`` in the grid frame (``(k+1, A+1, ...)`` for time
    stepping, ``(N+1, k+1, ...)`` for space stepping), hold a bad one; the march stops at the
    end of the chunk that produced it instead of going on to ``N`` (``A``)."""

    def __init__(self, levels: np.ndarray, reason: str):
        super().__init__(reason)
        self.levels = levels


class MarchGuard:
    """Called after each chunk of a march with what the march reports (a
    :class:`~msvi.lie.march_state.MarchState`, or a
    :class:`~msvi.solvers.progress.Progress` with its ``field``): raises
    :class:`MarchStopped` when the levels of the chunk hold a value that is not finite, a
    beam's strain or rate outside :data:`BEAM_RANGES` (``beam`` given), or a scalar field
    beyond its growth bound (``growth = (prescribed, c)``). The checks are those made after
    the march (:func:`first_nonfinite`, :func:`first_inadmissible`, :func:`first_growth`),
    which then cut the outputs and say what was found: the guard only saves the steps that
    a run would compute past a blow-up.

    A beam's chunk is checked on a window of the last ``chunk + 2`` levels (one compiled
    program of the rates for the whole run); a scalar field's growth on all the levels so far,
    against the bound of the data so far (as the check after a march that stopped there)."""

    def __init__(self, grid, direction: str, first_level: int = 1, beam=None,
                 growth: tuple[tuple[bool, bool], float] | None = None):
        self.grid, self.direction, self.beam, self.growth = grid, direction, beam, growth
        self.done = first_level        # levels 0..done are checked (or are data)
        self.window = None

    def _field(self, report):
        field = getattr(report, "g", None)
        return getattr(report, "field", None) if field is None else field

    def __call__(self, report) -> None:
        field = self._field(report)
        level = int(report.level)
        if field is None or level <= self.done:
            return
        space = self.direction == "space"
        new = field[self.done + 1: level + 1]
        found = first_nonfinite(new) is not None
        if not found and self.beam is not None:
            found = self._beam_window(field, level, space)
        if not found and self.growth is not None:
            import dataclasses

            prescribed, c = self.growth
            so_far = np.swapaxes(field[: level + 1], 0, 1) if space else field[: level + 1]
            short = dataclasses.replace(self.grid, **{"A" if space else "N": level})
            found = first_growth(so_far, short, self.direction, prescribed, c) is not None
        self.done = level
        if found:
            levels = np.array(field[: level + 1])
            raise MarchStopped(np.swapaxes(levels, 0, 1) if space else levels,
                               f"a bad {'slice' if space else 'level'} before "
                               f"{'a' if space else 'j'} = {level}")

    def _beam_window(self, field, level: int, space: bool) -> bool:
        import dataclasses

        if self.window is None:
            self.window = level - self.done + 2    # the chunk's new levels, and two before
        total = (self.grid.A if space else self.grid.N) + 1
        if self.window >= total:    # one chunk for the whole march: the check after it
            return False
        w = min(self.window, level + 1)
        window = np.asarray(field[level + 1 - w: level + 1])
        g = np.swapaxes(window, 0, 1) if space else window
        short = dataclasses.replace(self.grid, **{"A" if space else "N": w - 1})
        return first_inadmissible(self.beam, short, g, self.direction) is not None
