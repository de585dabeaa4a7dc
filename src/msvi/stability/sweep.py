"""Stability maps: predicted and observed verdicts over a grid of ``(Δt, Δs)`` (and of one
more parameter), computed cell by cell on Dask.

A map is a :class:`MapSpec`: a template :class:`~msvi.stability.problems.Problem`, the steps
``dts`` and ``dss``, optionally one more field of the problem (``param``, e.g. ``"material"``
or ``"direction"``) with its ``values``, and whether the length ``L = A Δs`` and duration
``T = N Δt`` are kept (then ``A = round(L/Δs)``, ``N = round(T/Δt)``) or the counts ``N, A``.
Each cell runs :func:`~msvi.stability.predict.predict` and
:func:`~msvi.stability.observe.observe` (seed ``seed + flat index``).

:func:`sweep` keeps a results folder::

    folder/spec.json                 the map (a second run must have the same one)
    folder/cells/<p>_<i>_<k>.json    one file per finished cell, written atomically
    folder/map.nc                    the merged map (xarray Dataset, NetCDF), when complete

so an interrupted sweep keeps its finished cells and ``resume=True`` computes only the others.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import xarray as xr

from ..io.atomic import atomic_write
from ..io.results import write_netcdf
from .observe import observe
from .predict import DEFAULT_THRESHOLD, predict
from .problems import Problem

__all__ = ["MapSpec", "SweepResult", "run_cell", "sweep", "merge", "agreement"]


@dataclasses.dataclass(frozen=True)
class MapSpec:
    """A stability map; see the module docstring."""

    base: Problem
    dts: tuple
    dss: tuple
    param: str | None = None
    values: tuple = (None,)
    length: float | None = None
    duration: float | None = None
    eps: float = 1e-10
    seed: int = 0
    threshold: float = DEFAULT_THRESHOLD
    name: str = "map"

    def __post_init__(self) -> None:
        for key in ("dts", "dss"):
            vals = tuple(float(x) for x in getattr(self, key))
            if not vals or any(not (math.isfinite(x) and x > 0) for x in vals):
                raise ValueError(f"{key} must be positive steps, got {getattr(self, key)!r}")
            object.__setattr__(self, key, vals)
        if self.param is not None:
            fields = {f.name for f in dataclasses.fields(Problem)}
            if self.param not in fields:
                raise ValueError(f"param {self.param!r} is not a field of Problem "
                                 f"({', '.join(sorted(fields))})")
            if not self.values:
                raise ValueError(f"param {self.param!r} needs values")
        object.__setattr__(self, "values", tuple(self.values))
        if isinstance(self.base, dict):
            object.__setattr__(self, "base", Problem.from_dict(self.base))

    @property
    def shape(self) -> tuple[int, int, int]:
        return len(self.values), len(self.dts), len(self.dss)

    def cells(self) -> list[tuple[int, int, int]]:
        P, I, K = self.shape
        return [(p, i, k) for p in range(P) for i in range(I) for k in range(K)]

    def flat_index(self, cell) -> int:
        P, I, K = self.shape
        p, i, k = cell
        return (p * I + i) * K + k

    def problem(self, cell) -> Problem:
        p, i, k = cell
        dt, ds = self.dts[i], self.dss[k]
        changes = {"dt": dt, "ds": ds}
        if self.length is not None:
            changes["A"] = max(2, int(round(self.length / ds)))
        if self.duration is not None:
            changes["N"] = max(2, int(round(self.duration / dt)))
        if self.param is not None:
            changes[self.param] = self.values[p]
        return self.base.replace(**changes)

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["base"] = self.base.to_dict()
        return json.loads(json.dumps(out))

    @classmethod
    def from_dict(cls, data: dict) -> MapSpec:
        data = dict(data)
        data["base"] = Problem.from_dict(data["base"])
        for key in ("dts", "dss", "values"):
            data[key] = tuple(data[key])
        return cls(**data)


_CELLS_RUN = [0]
#: every this many cells a process clears JAX's compilation caches: each cell compiles its own
#: marches (the steps are static in them), and hundreds of kept executables exhaust the memory
#: of a long-lived worker ("LLVM compilation error: Cannot allocate memory")
CLEAR_CACHES_EVERY = 16


def run_cell(spec: dict | MapSpec, cell) -> dict:
    """Predict and observe one cell; a JSON-ready dict (no timings: results are reproducible)."""
    import jax

    _CELLS_RUN[0] += 1
    if _CELLS_RUN[0] % CLEAR_CACHES_EVERY == 0:
        jax.clear_caches()
    spec = spec if isinstance(spec, MapSpec) else MapSpec.from_dict(spec)
    cell = tuple(int(c) for c in cell)
    problem = spec.problem(cell)
    pred = predict(problem, spec.threshold)
    obs = observe(problem, spec.eps, spec.seed + spec.flat_index(cell), spec.threshold)
    return {
        "cell": list(cell),
        "dt": problem.dt, "ds": problem.ds, "N": problem.N, "A": problem.A,
        "value": None if spec.param is None else spec.values[cell[0]],
        "predicted": {"log10_amplification": pred.log10_amplification,
                      "symbol_radius": pred.symbol_radius, "radius": pred.radius,
                      "peak_step": pred.peak_step, "mode": pred.mode,
                      "verdict": pred.verdict, "margin": pred.margin},
        "observed": obs.to_dict(),
    }


@dataclasses.dataclass
class SweepResult:
    """``dataset``: the merged map (all cells done so far); ``computed``: the cells this call
    computed; ``skipped``: the cells found done in the folder; ``complete``: all cells done."""

    dataset: xr.Dataset
    computed: list
    skipped: list
    complete: bool


def _cell_path(folder: Path, cell) -> Path:
    return folder / "cells" / ("_".join(str(int(c)) for c in cell) + ".json")


def _write_cell(folder: Path, result: dict) -> None:
    text = json.dumps(result, allow_nan=True, sort_keys=True)
    atomic_write(_cell_path(folder, result["cell"]), lambda tmp: tmp.write_text(text))


def _prepare(spec: MapSpec, folder: Path, resume: bool) -> None:
    spec_path = folder / "spec.json"
    done = list((folder / "cells").glob("*.json")) if (folder / "cells").is_dir() else []
    if spec_path.exists():
        old = json.loads(spec_path.read_text())
        if old != spec.to_dict():
            raise ValueError(f"{spec_path} holds a different map; use another folder")
        if done and not resume:
            raise FileExistsError(f"{folder} already holds {len(done)} finished cells of this "
                                  f"map; pass resume=True (--resume) to continue it")
    elif done:
        raise FileExistsError(f"{folder}/cells holds results but no spec.json")
    text = json.dumps(spec.to_dict(), indent=1, sort_keys=True)
    atomic_write(spec_path, lambda tmp: tmp.write_text(text))


def sweep(spec: MapSpec, folder, *, scheduler: str | None = None, n_workers: int = 2,
          serial: bool = False, resume: bool = False, max_cells: int | None = None,
          progress: bool = True) -> SweepResult:
    """Compute the cells of ``spec`` not yet in ``folder`` and merge the map.

    Args:
        scheduler: address of a running Dask scheduler; default: a ``LocalCluster`` of
            ``n_workers`` single-threaded worker processes, closed at the end.
        serial: compute in this process, in order, without Dask.
        resume: continue a map whose folder already holds finished cells.
        max_cells: compute at most this many cells now (the rest is left for ``resume``).
        progress: show a tqdm progress bar.

    Finished cells are written as they arrive; on an interruption (``KeyboardInterrupt``, an
    error in a cell) the pending cells are cancelled and the finished ones kept.
    """
    from tqdm.auto import tqdm

    folder = Path(folder)
    _prepare(spec, folder, resume)
    skipped = [c for c in spec.cells() if _cell_path(folder, c).exists()]
    todo = [c for c in spec.cells() if not _cell_path(folder, c).exists()]
    if max_cells is not None:
        if int(max_cells) < 0:
            raise ValueError(f"max_cells must be >= 0, got max_cells={max_cells!r}")
        todo = todo[: int(max_cells)]
    computed: list = []
    payload = spec.to_dict()
    bar = tqdm(total=len(todo), desc=spec.name, disable=not progress, unit="cell")
    try:
        if serial or not todo:
            for cell in todo:
                _write_cell(folder, run_cell(payload, cell))
                computed.append(cell)
                bar.update()
        else:
            _dask_cells(payload, todo, folder, scheduler, n_workers, computed, bar)
    finally:
        bar.close()
    dataset = merge(spec, folder)
    complete = bool(dataset.attrs["cells_done"] == dataset.attrs["cells"])
    if complete:
        write_netcdf(dataset, folder / "map.nc")
    return SweepResult(dataset, computed, skipped, complete)


def _dask_cells(payload, todo, folder, scheduler, n_workers, computed, bar) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=int(n_workers), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    futures = []
    try:
        futures = client.map(run_cell, [payload] * len(todo), todo, pure=False)
        for future in as_completed(futures):
            result = future.result()
            _write_cell(folder, result)
            computed.append(tuple(result["cell"]))
            bar.update()
            # drop the result from the cluster: a finished cell held by a worker that dies
            # would otherwise be recomputed
            future.release()
    finally:
        for f in futures:
            if not f.done():
                f.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def merge(spec: MapSpec, folder) -> xr.Dataset:
    """The map of the finished cells in ``folder``: dims ``(param, dt, ds)``; verdicts as
    ``1`` (unstable), ``0`` (stable), ``-1`` (not computed)."""
    folder = Path(folder)
    shape = spec.shape
    pred_g = np.full(shape, np.nan)
    obs_g = np.full(shape, np.nan)
    pred_u = np.full(shape, -1, dtype=np.int8)
    obs_u = np.full(shape, -1, dtype=np.int8)
    failed = np.full(shape, -1, dtype=np.int8)
    sym = np.full(shape, np.nan)
    rad = np.full(shape, np.nan)
    N = np.zeros(shape, dtype=np.int64)
    A = np.zeros(shape, dtype=np.int64)
    done = 0
    for cell in spec.cells():
        path = _cell_path(folder, cell)
        if not path.exists():
            continue
        r = json.loads(path.read_text())
        done += 1
        pred_g[cell] = r["predicted"]["log10_amplification"]
        obs_g[cell] = r["observed"]["log10_amplification"]
        pred_u[cell] = r["predicted"]["verdict"] == "unstable"
        obs_u[cell] = r["observed"]["verdict"] == "unstable"
        failed[cell] = bool(r["observed"]["failed"])
        sym[cell] = r["predicted"]["symbol_radius"]
        rad[cell] = r["predicted"]["radius"]
        N[cell], A[cell] = r["N"], r["A"]
    dims = ("param", "dt", "ds")
    values = [str(v) for v in spec.values]
    ds = xr.Dataset(
        {
            "predicted_log10_amplification": (dims, pred_g, {"long_name": "log10 max_k ||M^k||_2"}),
            "observed_log10_amplification": (dims, obs_g, {"long_name": "log10 max_k |Δ_k|/|Δ_0|"}),
            "predicted_unstable": (dims, pred_u, {"flag_values": "1 unstable, 0 stable, -1 not computed"}),
            "observed_unstable": (dims, obs_u, {"flag_values": "1 unstable, 0 stable, -1 not computed"}),
            "observed_failed": (dims, failed, {"long_name": "Newton failure or non-finite field"}),
            "symbol_radius": (dims, sym, {"long_name": "max_theta spectral radius of the symbol"}),
            "radius": (dims, rad, {"long_name": "spectral radius of the finite one-step matrix"}),
            "N": (dims, N), "A": (dims, A),
        },
        coords={"param": values, "dt": np.asarray(spec.dts), "ds": np.asarray(spec.dss)},
        attrs={"spec": json.dumps(spec.to_dict()), "param_name": spec.param or "",
               "threshold": spec.threshold, "eps": spec.eps, "cells": int(np.prod(shape)),
               "cells_done": done, "name": spec.name},
    )
    ds.attrs["agreement"] = agreement(ds)
    return ds


def agreement(dataset: xr.Dataset) -> float:
    """The fraction of computed cells whose predicted and observed verdicts agree."""
    p = np.asarray(dataset["predicted_unstable"])
    o = np.asarray(dataset["observed_unstable"])
    mask = (p >= 0) & (o >= 0)
    return float(np.mean(p[mask] == o[mask])) if np.any(mask) else float("nan")
