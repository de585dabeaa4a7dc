"""A run: a validated configuration in, every output of ``msvi run`` out.

:func:`run` builds the scenario of a configuration (:mod:`msvi.config`), marches it, and
writes into the output folder, each file atomically: ``solution.nc`` (the labelled dataset,
with the full configuration and the msvi version as attributes), ``summary.json`` (the
figures of merit, ``docs/outputs.md``), the figures and, for the beam, the ParaView files.
A numerical failure still writes everything computed up to the failing step. Long time
marches of the beam write ``checkpoint.npz`` after every ``march.chunk`` steps; ``resume``
continues from it and ends bit for bit where an uninterrupted run ends.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .config import BeamConfig, ScalarConfig, as_dict, build, to_toml
from .errors import NewtonError
from .safety import (GROWTH_FACTOR, InputError, MarchGuard, MarchStopped, OutputError,
                     OutputFolder, check_initial_beam,
                     check_memory, check_stability, first_growth, first_inadmissible,
                     first_nonfinite)

__all__ = ["RunResult", "InputError", "OutputError", "run", "CHECKPOINT"]

CHECKPOINT = "checkpoint.npz"


@dataclasses.dataclass
class RunResult:
    """``status``: ``"ok"`` or ``"failed"``; ``summary``: what ``summary.json`` holds;
    ``files``: what was written."""

    status: str
    summary: dict
    files: list[Path]


def _version() -> str:
    from . import __version__

    return str(__version__)


def _write_json(path: Path, data: dict) -> Path:
    from .io.atomic import atomic_write

    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    return atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def _finite_summary(summary: dict) -> list[str]:
    """Replace the non-finite numbers of ``summary`` (at any depth, in tables and lists) by
    ``None``; returns their keys (``failure.then.residual``)."""
    bad = []

    def clean(value, key: str):
        if isinstance(value, float) and not np.isfinite(value):
            bad.append(key)
            return None
        if isinstance(value, dict):
            return {k: clean(v, f"{key}.{k}" if key else k) for k, v in value.items()}
        if isinstance(value, list):
            return [clean(v, f"{key}[{i}]") for i, v in enumerate(value)]
        return value

    summary.update(clean(dict(summary), ""))
    return bad


def _nonfinite_variables(dataset) -> list[str]:
    return [name for name, var in dataset.data_vars.items()
            if np.issubdtype(var.dtype, np.floating) and not np.isfinite(var.values).all()]


def _kept(k: int, level: str) -> str:
    """What the outputs of a march cut before the level (slice) ``k`` hold."""
    unit = level.split()[0]
    if k <= 2:
        return ("only the initial data precede it: no solution.nc, figures or ParaView files "
                "are written")
    return f"the outputs hold the {k} {unit}s before it"


def _stop_at_nonfinite(summary: dict, solution, grid, direction: str, method: str, what: str):
    """The solution up to the first level (slice) with a value that is not finite, and the
    failure recorded in ``summary``; ``solution`` itself where every value is finite."""
    if solution is None:
        return None
    axis = 1 if direction == "space" else 0
    k = first_nonfinite(solution.phi, axis)
    if k is None:
        return solution
    level = "slice a" if direction == "space" else "level j"
    message = (f"the march produced a value of {what} that is not finite at {level} = {k} "
               f"(the data or the steps are outside the range the scheme resolves); "
               f"{_kept(k, level)}")
    summary.update(status="failed", failure={"kind": "non-finite", "quantity": what,
                                             "node": [k, 0] if axis == 0 else [0, k],
                                             "message": message})
    phi = solution.phi[:, :k] if axis == 1 else solution.phi[:k]
    return _partial(grid, phi, direction, method, {})


def _cut(summary: dict, solution, grid, direction: str, method: str, failure: dict):
    """The solution before the level (slice) ``failure["level"]``, the failure recorded in
    ``summary`` (a failure found later in the march, a Newton failure, is kept under
    ``failure.then``)."""
    k = failure.pop("level")
    previous = summary.get("failure")
    if previous is not None:
        failure["then"] = previous
    summary.update(status="failed", failure=failure)
    phi = solution.phi[:, :k] if direction == "space" else solution.phi[:k]
    return _partial(grid, phi, direction, method, {})


def _stop_at_inadmissible(summary: dict, solution, grid, beam, direction: str, method: str):
    """The beam's solution before the first level (slice) whose strains or rates leave the
    admissible range (:data:`msvi.safety.BEAM_RANGES`, docs/safety.md)."""
    if solution is None:
        return None
    found = first_inadmissible(beam, solution.grid, solution.phi, direction)
    if found is None:
        return solution
    level = "slice a" if direction == "space" else "level j"
    k = found["level"]
    found.update(kind="inadmissible", message=(
        f"the march left the admissible range of the beam at {level} = {k}: the "
        f"{found['quantity']} is {found['value']:.6g} at node {tuple(found['node'])}, "
        f"admissible {found['bound']} (docs/safety.md); {_kept(k, level)}"))
    return _cut(summary, solution, grid, direction, method, found)


def _stop_at_growth(summary: dict, solution, grid, direction: str, method: str,
                    prescribed: tuple[bool, bool], c: float):
    """The scalar solution before the first level (slice) where ``|φ|`` exceeds the growth
    bound of its data (:func:`msvi.safety.growth_bound`, docs/safety.md)."""
    if solution is None:
        return None
    found = first_growth(solution.phi, solution.grid, direction, prescribed, c)
    if found is None:
        return solution
    level = "slice a" if direction == "space" else "level j"
    k = found["level"]
    found.update(kind="growth", quantity="|phi|", message=(
        f"the field grew beyond the bound of its initial and side data at {level} = {k}: "
        f"|phi| = {found['value']:.6g} at node {tuple(found['node'])}, bound "
        f"{found['bound']:.6g} = {GROWTH_FACTOR:g} (M + R D) (docs/safety.md; an unstable "
        f"march: `msvi stability predict`); {_kept(k, level)}"))
    return _cut(summary, solution, grid, direction, method, found)


def _stopped_unexplained(summary: dict) -> None:
    """A march the guard stopped is a failure even if the checks after it, on the levels
    kept, found nothing to say (they make the same checks: this is not expected)."""
    if "stopped_after_level" in summary and summary["status"] == "ok":
        k = summary["stopped_after_level"]
        summary.update(status="failed", failure={
            "kind": "stopped", "message": f"the march was stopped after level (slice) {k} by "
                                          f"the checks of what it computed (docs/safety.md)"})


def _refuse_nonfinite(summary: dict, dataset) -> bool:
    """Record in ``summary`` the variables (and summary figures) that are not finite; True
    when there are some: then no result file is written, only ``summary.json``."""
    variables = _nonfinite_variables(dataset) if dataset is not None else []
    figures = _finite_summary(summary)
    if not variables and not figures:
        return False
    names = ", ".join(variables + figures)
    message = (f"non-finite values in {names} (an overflow: the data, gravity or the steps "
               f"are beyond what float64 holds)")
    if variables:
        message += "; no solution.nc, figures or ParaView files written"
    failure = summary.get("failure")
    if failure is None:
        summary.update(status="failed", failure={"kind": "non-finite",
                                                 "quantity": variables + figures,
                                                 "message": message})
    else:      # a Newton failure whose residual (or diagnostics) overflowed: keep its node
        failure.update(non_finite=variables + figures,
                       message=f"{failure.get('message', '')}; {message}")
        summary["status"] = "failed"
    return bool(variables)


def _write(out: Path, write):
    """Run the writes of the outputs; an OSError (disk full, ...) becomes an OutputError."""
    try:
        return write()
    except OSError as exc:
        raise OutputError(f"writing the outputs into {out} failed: "
                          f"{exc.strerror or exc}" + (f" ({exc.filename})" if exc.filename
                                                      else "")
                          + "; the files there are the complete ones written before") from None


def _partial(solution_grid, g, direction: str, method: str, info: dict):
    """What a failed march computed, as a Solution on the shorter grid (or None)."""
    from .solvers.solution import Solution

    done = (g.shape[1] if direction == "space" else g.shape[0]) - 1
    if done < 2:
        return None
    key = "A" if direction == "space" else "N"
    short = dataclasses.replace(solution_grid, **{key: done})
    return Solution(g, short, f"{method} (stopped)", np.zeros(0), np.zeros(0, dtype=int), info)


def _beam_figures(beam, solution) -> dict:
    from .grid import RECTANGLE, TRIANGLE
    from .lie import lie_momentum_maps
    from .lie.rectangle import rectangle_momentum_maps
    from .models.beam import energy_and_scale, strain_range
    from .structure.evolution import space_momenta, time_momenta
    from .structure.momentum import rectangle_sum

    grid, g = solution.grid, solution.phi
    xi, eta = solution.info.get("xi"), solution.info.get("eta")
    if beam.quadrature == "triangle":
        cell, maps = TRIANGLE, lie_momentum_maps
    else:   # rectangle cells: the momentum maps of msvi.lie.rectangle, (3.15) on rectangles
        cell, maps = RECTANGLE, rectangle_momentum_maps
    extra = {}
    if cell == TRIANGLE and "eta_deviation" in solution.info:   # the strains' own digits
        lag = beam.lagrangian
        xi = None if xi is None else np.asarray(lag.deviation(np.asarray(xi), 0))
        eta, extra = solution.info["eta_deviation"], {"deviations": True}
    cells = maps(beam.lagrangian, grid, g, xi=xi, eta=eta, **extra)   # once for the three below
    value, scale = rectangle_sum(cells, cell, grid)
    _, JL, sl = time_momenta(cells, cell)
    _, JN, sn = space_momenta(cells, cell)
    JL, JN, sl, sn = (np.asarray(x) for x in (JL, JN, sl, sn))
    space = solution.method.startswith("lie space")
    J, Js = (JN, sn) if space else (JL, sl)
    # the energy's variation relative to the magnitudes of its terms (the energy itself can
    # be zero: a cantilever released from rest at the height of zero potential)
    E, E_scale = energy_and_scale(beam, grid, g, space=space)
    split = {}
    parts = solution.info.get("substeps")
    if parts is not None and not space:
        # a strip taken in parts is evaluated at the full step, which the march did not take:
        # its J_L^+ and E_L are left out of the figures (the parts are reported instead)
        whole = np.asarray(parts) == 1
        if whole.any():
            J, E = J[whole[: len(J)]], np.asarray(E)[whole[: len(E)]]
        split = {"steps_taken_in_parts": int((~whole).sum()),
                 "most_parts_of_a_step": int(np.max(parts))}
    return {
        "momentum_map": "J_N" if space else "J_L",
        "momentum_map_drift": float(np.abs(J - J[0]).max() / np.abs(Js).max()),
        "energy": "E_N" if space else "E_L",
        "energy_relative_variation": float(np.ptp(E) / max(float(np.max(E_scale)), 1e-300)),
        "noether_residual": float(np.abs(np.asarray(value)).max()
                                  / np.abs(np.asarray(scale)).max()),
        "largest_strain": strain_range(beam, grid, g),
        **split,
    }


def _forced_figures(beam, solution, forcing, sides) -> dict:
    """The work of the loads and of the damping of a forced time march [J], the change of
    its energy ``E_L`` and the balance of the two; for a ``G``-invariant density (no gravity)
    with both ``sides`` natural (no reaction of a held end) also the balance of ``J_L`` with
    the impulse of the forces (msvi.lie.forcing), relative to the magnitudes of its
    terms."""
    import jax.numpy as jnp

    from .lie.forcing import level_forces, spatial_impulse
    from .models.beam import energy_and_scale, momentum_maps
    from .models.beam.loads import cell, work

    grid, g = solution.grid, solution.phi
    lag = beam.lagrangian
    loads = float(np.sum(work(lag, grid, forcing.without_damping(), g)))
    damping = float(np.sum(work(lag, grid, forcing.damping_only(), g)))
    E, _ = energy_and_scale(beam, grid, g)
    change = float(E[-1] - E[0])
    out = {"loads_work_J": loads, "damping_work_J": damping, "energy_change_J": change,
           "energy_balance_residual_J": abs(change - loads - damping)}
    free = all(side == "natural" for side in sides)
    if lag.invariant and free and grid.N > 2:
        JL, _, scale, _ = momentum_maps(beam, grid, g, xi=solution.info.get("xi"))
        f = level_forces(forcing, lag, grid, g, cell(lag))
        impulse = np.asarray(spatial_impulse(lag, grid, jnp.asarray(g)[1:-1], f))
        out["momentum_balance_residual"] = float(np.abs(np.diff(JL, axis=0) - impulse).max()
                                                 / np.abs(scale).max())
    return out


class _Chunks:
    """Called after every chunk of a march: progress, solver details, checkpoints."""

    def __init__(self, total: int, first: int, progress: bool, log: Callable[[str], None] | None,
                 checkpoint: Callable | None, unit: str, guard: MarchGuard | None = None):
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=first, unit=unit, disable=not progress, delay=1.0,
                        dynamic_ncols=True, leave=False)
        self.done, self.log, self.checkpoint, self.guard = first, log, checkpoint, guard
        self.clock = time.perf_counter()

    def __call__(self, state) -> None:
        steps = state.level - 1
        if self.guard is not None:      # a bad level stops the march (before its checkpoint)
            self.guard(state)
        if self.checkpoint is not None:
            self.checkpoint(state)
        if self.log is not None:
            lo = self.done + 1
            res = state.residual[self.done:]
            its = state.iterations[self.done:]
            now = time.perf_counter()
            parts = getattr(state, "substeps", None)
            split = 0 if parts is None else int((np.asarray(parts)[lo:] > 1).sum())
            self.log(f"steps {lo}..{steps}: largest relative residual "
                     f"{res.max() if res.size else 0.0:.2e}, Newton iterations "
                     f"{its.max() if its.size else 0}"
                     + (f", {split} taken in parts" if split else "")
                     + f", {now - self.clock:.2f} s")
            self.clock = now
        self.bar.update(steps - self.done)
        self.done = steps

    def close(self) -> None:
        self.bar.close()


def _read_resume(path: Path, text: str):
    """The march state of the checkpoint ``path``, refused (:class:`InputError`) when it is
    unreadable or was written by another configuration than ``text``."""
    from .io.checkpoint import read_checkpoint

    try:
        state, saved = read_checkpoint(path)
    except ValueError as exc:
        raise InputError(f"checkpoint {path} unreadable: {exc}; rerun without --resume to "
                         f"start the run over") from None
    if saved != text:
        raise InputError(f"{path} was written by another configuration; remove it or run that "
                         f"configuration with --resume")
    return state


def _run_beam(config: BeamConfig, scenario, out: Path, resume: bool, progress: bool, log,
              extra: dict, truth=None):
    from .io.checkpoint import write_checkpoint
    from .io.paraview import write_paraview
    from .io.results import beam_dataset, write_netcdf
    from .plots import plot_all

    grid, time_march = scenario.grid, scenario.direction == "time"
    text = to_toml(config)
    checkpoint_path = out / CHECKPOINT
    options, start_level, files = {}, 1, []
    if resume and time_march and checkpoint_path.exists():
        state = _read_resume(checkpoint_path, text)
        options["resume"], start_level = state, state.level
        if log:
            log(f"resuming from {checkpoint_path} at level {state.level} of {grid.N}")
    elif resume and log:
        log(f"no checkpoint in {out}: starting from the beginning")

    def save(state):
        _write(out, lambda: write_checkpoint(checkpoint_path, state, text, _version()))

    total = (grid.N if time_march else grid.A) - 1
    guard = MarchGuard(grid, scenario.direction, start_level, beam=scenario.beam)
    chunks = _Chunks(total, start_level - 1, progress, log, save if time_march else None,
                     "step" if time_march else "slice", guard)
    summary = {"scenario": config.name, "description": config.description, "model": "beam",
               "msvi_version": _version(), "direction": scenario.direction, "status": "ok",
               "material": scenario.beam.material.name, "section": scenario.beam.section.name,
               "quadrature": scenario.beam.quadrature, "N": grid.N, "A": grid.A, "dt": grid.dt,
               "ds": grid.ds, **extra}
    if start_level > 1:
        summary["resumed_from_level"] = start_level
    clock = time.perf_counter()
    method = f"lie {scenario.direction} stepping"
    data = None
    try:
        if scenario.driven is not None:
            truth, data = _measurements(scenario, summary, out, files, truth, log)
            options["data"] = (data.g0, data.g1)
            clock = time.perf_counter()     # the march's time (the truth's is its own)
        with np.errstate(all="ignore"):     # what overflows is found and reported below
            solution = scenario.run(on_chunk=chunks, **options)
    except MarchStopped as stop:            # the levels are cut and reported below
        summary["stopped_after_level"] = int(guard.done)
        solution = _partial(grid, stop.levels, scenario.direction, method, {})
    except NewtonError as err:
        summary.update(status="failed", failure={"node": list(err.node), "residual": err.residual,
                                                 "iterations": err.iterations,
                                                 "message": str(err)})
        if data is None and scenario.driven is not None:   # the truth failed: no march ran
            summary["failure"]["stage"] = "truth"
            solution = None
        else:
            solution = _partial(grid, err.phi, scenario.direction, method, {})
    finally:
        chunks.close()
    summary["wall_time_s"] = time.perf_counter() - clock
    solution = _stop_at_nonfinite(summary, solution, grid, scenario.direction, method,
                                  "the configurations g")
    solution = _stop_at_inadmissible(summary, solution, grid, scenario.beam,
                                     scenario.direction, method)
    _stopped_unexplained(summary)
    dataset = None
    if solution is not None:
        summary["steps_computed"] = int((solution.grid.N if time_march else solution.grid.A) - 1)
        if solution.residual.size:
            summary["largest_newton_residual"] = float(solution.residual.max())
        with np.errstate(all="ignore"):
            summary.update(_beam_figures(scenario.beam, solution))
            forcing = scenario.options.get("forcing")
            if forcing is not None and time_march:
                summary.update(_forced_figures(scenario.beam, solution, forcing,
                                               scenario.sides))
            if truth is not None:
                summary["reconstruction_error"] = _errors_summary(solution.phi, truth, grid)
                _noise_amplification(summary)
            dataset = beam_dataset(scenario.beam, solution, config=as_dict(config))
        dataset.attrs["config_toml"] = text
        for key in ("nodes", "times"):
            value = getattr(config.output, key)
            if value is not None:
                dataset.attrs[f"figure_{key}"] = np.asarray(value)
    if not _refuse_nonfinite(summary, dataset) and dataset is not None:
        def write_results():
            files.append(write_netcdf(dataset, out / "solution.nc"))
            files.extend(plot_all(dataset, out))
            stride = config.output.paraview_stride or max(1, solution.grid.N // 50)
            files.append(write_paraview(dataset, out / "paraview", stride=stride))

        _write(out, write_results)
    if truth is not None:
        _write(out, lambda: files.extend(_write_truth(out, truth, solution, grid, config)))
    files.append(_write(out, lambda: _write_json(out / "summary.json", summary)))
    if summary["status"] == "ok" and checkpoint_path.exists():
        checkpoint_path.unlink()    # the run is complete: solution.nc holds it all
    return summary, files


def _measurements(scenario, summary: dict, out: Path, files: list, truth, log):
    """The measurements a space march starts from: the end of the ``truth`` (a
    ``driven-end``; computed by :func:`_truth_beside_stability`, or the
    :class:`~msvi.NewtonError` of its failure, raised here) with the scenario's noise, or the
    file of a ``measured-end``. They are written to ``measurements.csv`` (``initial.kind =
    "measured-end"`` replays the march from them)."""
    from .io.measurements import write_poses

    if isinstance(truth, NewtonError):
        raise truth
    if truth is not None:
        summary["truth"] = truth.summary()
        if log:
            t = summary["truth"]
            log(f"truth: {t['steps']} steps of dt = {t['dt']:.4g} s (explicit bound "
                f"{t['explicit_bound_dt']:.4g} s), {t['wall_time_s']:.1f} s")
    data = scenario.measurements(truth)
    if data.noise:
        summary["noise"] = data.noise
    files.append(_write(out, lambda: write_poses(out / "measurements.csv", data.times,
                                                 np.stack([data.g0, data.g1], axis=1))))
    return truth, data


class _Refused(Exception):
    """The stability check refused the run: the truth computed beside it stops."""


def _truth_beside_stability(config, scenario, force: bool, progress: bool, log):
    """``(stability, truth)``: the truth of a driven end (time stepping, the longest part of
    the run) computed while the stability prediction of the space march is made in a second
    thread (its compilation takes a core of its own), which then compiles the march and the
    diagnostics that follow the truth (:func:`_warm_up`). A refused prediction stops the truth
    at its next coarse level and raises the refusal (:class:`InputError`); a failed truth is
    returned as its :class:`~msvi.NewtonError`."""
    from concurrent.futures import ThreadPoolExecutor

    from tqdm import tqdm

    def prepare():
        prediction = check_stability(config, scenario, force=force)
        _warm_up(scenario)
        return prediction

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="msvi-stability") as pool:
        future = pool.submit(prepare)
        bar = tqdm(total=scenario.grid.N, unit="level", disable=not progress, delay=1.0,
                   dynamic_ncols=True, leave=False, desc="truth")

        def on_level(j: int, n: int) -> None:
            bar.update(1)
            if future.done() and future.exception() is not None:
                raise _Refused

        if log:
            log("computing the truth by time stepping the driven beam")
        try:
            truth = scenario.truth(on_level=on_level)
        except _Refused:
            truth = None
        except NewtonError as err:
            truth = err
        finally:
            bar.close()
        return future.result(), truth     # raises the refusal


def _run_static(config: BeamConfig, scenario, out: Path, log):
    """A static scenario: the equilibrium (msvi.models.beam.statics), written as
    ``equilibrium.nc`` (every load step), ``equilibrium.png`` and ``summary.json`` (the tip,
    the load steps and their Newton iterations and residuals); a load step that fails after
    its bisections is reported as ``status = "failed"`` with its node, residual and message
    (which lists the load factors reached), in ``summary.json`` alone."""
    from .io.results import static_dataset, write_netcdf
    from .plots import plot_equilibrium

    grid, beam = scenario.grid, scenario.beam
    summary = {"scenario": config.name, "description": config.description, "model": "beam",
               "msvi_version": _version(), "direction": "static", "status": "ok",
               "material": beam.material.name, "section": beam.section.name,
               "quadrature": beam.quadrature, "A": grid.A, "ds": grid.ds,
               "load_steps_asked": config.march.load_steps}
    clock = time.perf_counter()
    files: list = []
    solution = None
    try:
        solution = scenario.equilibrium()
    except NewtonError as err:
        summary.update(status="failed", failure={"node": list(err.node), "residual": err.residual,
                                                 "iterations": err.iterations,
                                                 "message": str(err)})
    summary["wall_time_s"] = time.perf_counter() - clock
    if solution is not None:
        g = solution.g
        tip, root = g[-1, :3, 3], g[0, :3, 3]
        straight_tip = root + grid.A * grid.ds * g[0, :3, 2]
        summary.update({
            "load_factors": [float(x) for x in solution.load_factors],
            "newton_iterations": [int(x) for x in solution.iterations],
            "largest_newton_residual": float(np.max(solution.residual)),
            "tip_position_m": [float(x) for x in tip],
            "tip_displacement_m": [float(x) for x in tip - straight_tip],
            "largest_strain": {"curvature": float(np.abs(solution.strain[:, :3]).max()),
                               "shear": float(np.abs(solution.strain[:, 3:5]).max()),
                               "axial": float(np.abs(solution.strain[:, 5]).max())}})
        dataset = static_dataset(beam, grid, solution, config=as_dict(config))
        dataset.attrs["config_toml"] = to_toml(config)

        def write_results():
            files.append(write_netcdf(dataset, out / "equilibrium.nc"))
            files.append(plot_equilibrium(dataset, out / "equilibrium.png"))

        _write(out, write_results)
    files.append(_write(out, lambda: _write_json(out / "summary.json", summary)))
    return summary, files


def _warm_up(scenario) -> None:
    """Compile, beside the truth, the programs that follow it: the space march of the
    scenario's grid and the diagnostics of its result, run once on the straight beam at rest
    (its end still, the section at ``s = Δs`` where the unstrained beam has it). The compiled
    programs (and JAX's per-operation caches) are those the run then uses: the same beam, grid,
    shapes and options. Nothing of it is kept; a failure here only means that the run
    compiles them itself."""
    try:
        from .lie import se3
        from .models.beam.density import E6

        grid = scenario.grid
        g0 = np.tile(np.eye(4), (grid.N + 1, 1, 1))
        g1 = g0 @ np.asarray(se3.exp(grid.ds * np.asarray(E6)))
        with np.errstate(all="ignore"):
            solution = scenario.run(data=(g0, g1))
            first_inadmissible(scenario.beam, solution.grid, solution.phi, scenario.direction)
            _beam_figures(scenario.beam, solution)
    except Exception:   # noqa: BLE001 (a warm-up: the run itself reports every failure)
        pass


def _write_truth(out: Path, truth, solution, grid, config) -> list[Path]:
    """``truth.nc`` and, where the march computed slices, ``reconstruction_error.png``."""
    from .io.results import truth_dataset, write_netcdf
    from .models.beam.reconstruction import errors
    from .plots import plot_reconstruction_error

    written = [write_netcdf(truth_dataset(truth, config.description), out / "truth.nc")]
    if solution is not None and solution.phi.shape[1] > 1:
        e = errors(np.asarray(solution.phi), truth, grid)
        written.append(plot_reconstruction_error(e, grid.ds, truth.times,
                                                 out / "reconstruction_error.png"))
    return written


def _noise_amplification(summary: dict) -> None:
    """The predicted growth of a measurement error (the RMS amplification ``G`` of the space
    march, docs/stability.md) and, with noise, the free-end error it predicts."""
    stability = summary.get("stability", {})
    G = stability.get("amplification")
    if not isinstance(G, float) or not np.isfinite(G):
        return
    entry = {"predicted_factor": G}
    noise = summary.get("noise")
    if noise:
        sigma = max(noise.get("position", 0.0), noise.get("rotation", 0.0),
                    noise.get("strain", 0.0))
        entry["predicted_free_end_error"] = sigma * G
        entry["measured_over_predicted"] = (summary["reconstruction_error"]["free_end_position_m"]
                                            / (sigma * G) if sigma else None)
    summary["noise_amplification"] = entry


def _errors_summary(g, truth, grid) -> dict:
    """The reconstruction's error against the truth: per slice and at the free end."""
    from .models.beam.reconstruction import errors

    e = errors(np.asarray(g), truth, grid)
    return {"free_end_position_m": e["free_end_position"],
            "free_end_rotation_rad": e["free_end_rotation"],
            "largest_position_m": float(e["position_per_slice"].max()),
            "largest_rotation_rad": float(e["rotation_per_slice"].max()),
            "slices_compared": e["slices"]}


def _run_scalar(config: ScalarConfig, scenario, out: Path, progress: bool, log, extra: dict):
    from .io.results import scalar_dataset, write_netcdf
    from .plots import plot_all

    grid, files = scenario.grid, []
    summary = {"scenario": config.name, "description": config.description,
               "model": config.model, "msvi_version": _version(),
               "direction": scenario.direction, "status": "ok",
               "N": grid.N, "A": grid.A, "dt": grid.dt, "ds": grid.ds, **extra}
    total = (grid.N if scenario.direction == "time" else grid.A) - 1
    prescribed = tuple(side != "natural" for side in scenario.sides)
    guard = MarchGuard(grid, scenario.direction, growth=(prescribed, float(config.field.c)))
    chunks = _Chunks(total, 0, progress, log, None,
                     "step" if scenario.direction == "time" else "slice", guard)
    clock = time.perf_counter()
    try:
        with np.errstate(all="ignore"):     # what overflows is found and reported below
            solution = scenario.run(on_chunk=chunks)
    except MarchStopped as stop:            # the levels are cut and reported below
        summary["stopped_after_level"] = int(guard.done)
        levels = stop.levels       # (the march's field has a trailing axis of length 1)
        levels = levels.reshape(levels.shape[:2]) if levels[0, 0].size == 1 else levels
        solution = _partial(grid, levels, scenario.direction,
                            f"{scenario.direction} stepping", {})
    except NewtonError as err:
        summary.update(status="failed", failure={"node": list(err.node), "residual": err.residual,
                                                 "iterations": err.iterations,
                                                 "message": str(err)})
        solution = _partial(grid, err.phi, scenario.direction, f"{scenario.direction} stepping",
                            {})
    finally:
        chunks.close()
    summary["wall_time_s"] = time.perf_counter() - clock
    solution = _stop_at_nonfinite(summary, solution, grid, scenario.direction,
                                  f"{scenario.direction} stepping", "the field phi")
    solution = _stop_at_growth(summary, solution, grid, scenario.direction,
                               f"{scenario.direction} stepping", prescribed,
                               float(config.field.c))
    _stopped_unexplained(summary)
    dataset = None
    if solution is not None:
        if solution.residual.size:
            summary["largest_newton_residual"] = float(solution.residual.max())
        with np.errstate(all="ignore"):
            summary.update(scenario.figures(solution))
            energy = scenario.energy(solution.phi, solution.grid)
            dataset = scalar_dataset(solution, energy=energy, config=as_dict(config))
        dataset.attrs["config_toml"] = to_toml(config)
    if not _refuse_nonfinite(summary, dataset) and dataset is not None:
        def write_results():
            files.append(write_netcdf(dataset, out / "solution.nc"))
            files.extend(plot_all(dataset, out))

        _write(out, write_results)
    files.append(_write(out, lambda: _write_json(out / "summary.json", summary)))
    return summary, files


def run(config: BeamConfig | ScalarConfig, out: str | Path, *, resume: bool = False,
        progress: bool = False, log: Callable[[str], None] | None = None,
        force: bool = False, on_stability: Callable[[dict], None] | None = None) -> RunResult:
    """Run ``config`` and write its outputs into ``out``.

    Before computing (msvi.safety, docs/safety.md): the memory the run needs, the predicted
    stability of the march (a predicted instability is refused unless ``force``; the
    prediction is recorded in the summary as ``stability``) and the output folder (creatable,
    writable, room for the outputs, locked against a second run). Each refusal raises
    :class:`InputError` (or the ``ValueError`` of a constructor) and creates no folder.

    A numerical failure is not raised but reported as ``status = "failed"`` with the node and
    the residual, after writing what was computed; so is a march that produced values that
    are not finite (``failure.kind = "non-finite"``, the outputs cut before the first bad
    level; no result file is written where the diagnostics themselves overflow). An output
    that cannot be written raises :class:`OutputError`. ``on_stability(prediction)`` is called
    with the stability prediction before anything is marched (``msvi reconstruct`` prints it).
    """
    out = Path(out)
    try:
        with np.errstate(over="raise", divide="raise", invalid="raise"):
            scenario = build(config)
    except (ValueError, TypeError, FloatingPointError, OverflowError, ZeroDivisionError) as exc:
        raise InputError(str(exc)) from None
    driven = getattr(scenario, "driven", None)
    if driven is not None and driven.motion is None:    # a measurement file: read it now
        try:
            scenario.measurements()
        except ValueError as exc:
            raise InputError(str(exc)) from None
    checkpoint = out / CHECKPOINT
    if (resume and isinstance(config, BeamConfig) and scenario.direction == "time"
            and checkpoint.exists()):
        _read_resume(checkpoint, to_toml(config))   # refused at once, before the checks below
    estimate = check_memory(config)
    if isinstance(config, BeamConfig) and scenario.direction == "static":
        with OutputFolder(out, disk=estimate["disk"]):
            summary, files = _run_static(config, scenario, out, log)
        return RunResult(summary["status"], summary, files)
    if isinstance(config, BeamConfig):
        with np.errstate(all="ignore"):
            check_initial_beam(scenario)
    truth = None
    if driven is not None and driven.motion is not None:
        OutputFolder(out, disk=estimate["disk"]).check()    # refused before any computing
        stability, truth = _truth_beside_stability(config, scenario, force, progress, log)
    else:
        stability = check_stability(config, scenario, force=force)
    extra = {"stability": stability}
    if extra["stability"].get("forced") and log is not None:
        log(f"--force: {extra['stability']['message']}")
    if on_stability is not None:
        on_stability(extra["stability"])
    with OutputFolder(out, disk=estimate["disk"]):
        if isinstance(config, BeamConfig):
            summary, files = _run_beam(config, scenario, out, resume, progress, log, extra,
                                       truth)
        else:
            summary, files = _run_scalar(config, scenario, out, progress, log, extra)
    return RunResult(summary["status"], summary, files)
