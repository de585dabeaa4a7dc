"""Solutions as labelled :class:`xarray.Dataset` objects, and their NetCDF files.

A beam solution (Sec. 5) on the grid ``(N+1) x (A+1)`` lives on these dimensions:

========== ======= ==========================================================================
dimension  size    coordinate(s)
========== ======= ==========================================================================
time       N+1     ``time`` = ``t_j = t0 + j Δt`` [s]: the levels ``j = 0..N``
cell_time  N       ``cell_time`` = ``t_j``, ``j = 0..N-1``: the levels of the cells'
                   origins; a quantity of the time edge ``(j,a)-(j+1,a)`` or of the triangle
                   ``Δ_a^j`` lives here (velocities, momenta, ``E_L``, ``J_L``)
node       A+1     ``node`` = ``a`` and ``arclength`` = ``s_a = s0 + a Δs`` [m]
segment    A       ``segment`` = ``a`` and ``segment_arclength`` = ``s_a``, ``a = 0..A-1``: the
                   space edge ``(j,a)-(j,a+1)`` starting at node ``a`` (strains, ``E_N``,
                   ``J_N``)
component  3       ``x, y, z``: spatial (world) components
frame      3       ``d1, d2, d3``: the columns of the rotation, the section frame
twist      6       ``omega1, omega2, omega3, v1, v2, v3``: se(3) coordinates, angular first
step       N-1     ``step`` = the index ``j`` (time march) or ``a`` (space march) of the DCEL
                   level (slice) a march step solves; ``iteration`` for a global solve
edge       2       rectangle cells only: which of a cell's two parallel edges a momentum
                   belongs to (``μ``: the time edges at ``s_a``, ``s_{a+1}``; ``λ``: the space
                   edges at ``t_j``, ``t_{j+1}``)
========== ======= ==========================================================================

``docs/outputs.md`` lists every variable with its dimensions and units. NetCDF attributes
cannot hold dictionaries, so the run's configuration is stored as the JSON string attribute
``config`` (read it back with :func:`dataset_config`) and the beam's constants as the JSON
string attribute ``beam``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .atomic import atomic_write

__all__ = [
    "BEAM_KIND",
    "SCALAR_KIND",
    "STATIC_KIND",
    "COMPONENTS",
    "FRAME",
    "TWIST",
    "beam_dataset",
    "scalar_dataset",
    "static_dataset",
    "dataset_config",
    "dataset_kind",
    "march_direction",
    "write_netcdf",
    "read_netcdf",
]

BEAM_KIND = "beam"
STATIC_KIND = "beam equilibrium"
SCALAR_KIND = "scalar field"
COMPONENTS = ("x", "y", "z")
FRAME = ("d1", "d2", "d3")
TWIST = ("omega1", "omega2", "omega3", "v1", "v2", "v3")

ENGINE = "h5netcdf"


# --------------------------------------------------------------------------------------------
# helpers


def _json_default(obj: Any):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    raise TypeError(f"config value {obj!r} of type {type(obj).__name__} cannot be written as "
                    f"JSON; convert it to a number, string, list or dict")


def _config_json(config: dict | None) -> str:
    if config is not None and not isinstance(config, dict):
        raise TypeError(f"config must be a dict or None, got {type(config).__name__}")
    return json.dumps(config, default=_json_default)


def dataset_config(dataset: xr.Dataset) -> dict | None:
    """The run configuration stored in the ``config`` attribute (a JSON string)."""
    try:
        text = dataset.attrs["config"]
    except KeyError:
        raise KeyError("the dataset has no 'config' attribute; it was not written by "
                       "msvi.io") from None
    return json.loads(text)


def dataset_kind(dataset: xr.Dataset) -> str:
    """``"beam"``, ``"scalar field"`` or ``"beam equilibrium"``: the ``msvi_kind``
    attribute."""
    kind = dataset.attrs.get("msvi_kind")
    if kind not in (BEAM_KIND, SCALAR_KIND, STATIC_KIND):
        raise ValueError(f"not an msvi result dataset: msvi_kind={kind!r} (expected "
                         f"{BEAM_KIND!r}, {SCALAR_KIND!r} or {STATIC_KIND!r})")
    return kind


def march_direction(method: str) -> str:
    """``"time"``, ``"space"`` or ``"spacetime"`` from a :attr:`Solution.method` string."""
    if "space stepping" in method:
        return "space"
    if "time stepping" in method:
        return "time"
    return "spacetime"


def _version() -> str:
    from .. import __version__  # late: msvi/__init__ defines it after its imports

    return str(__version__)


def _grid_attrs(grid) -> dict:
    return {"grid_N": int(grid.N), "grid_A": int(grid.A), "grid_dt": float(grid.dt),
            "grid_ds": float(grid.ds), "grid_t0": float(grid.t0), "grid_s0": float(grid.s0)}


def _info_attrs(info: dict) -> dict:
    """Scalar entries of ``Solution.info`` (e.g. a condition estimate) as ``info_<key>``;
    arrays (the rates of a march) are stored as variables instead."""
    out = {}
    for key, value in info.items():
        if isinstance(value, (bool, np.bool_)):
            out[f"info_{key}"] = int(value)
        elif isinstance(value, (int, float, str, np.integer, np.floating)):
            out[f"info_{key}"] = value.item() if isinstance(value, np.generic) else value
    return out


def _step_variables(solution, direction: str) -> tuple[dict, dict]:
    residual = np.asarray(solution.residual, dtype=np.float64).reshape(-1)
    iterations = np.asarray(solution.iterations).reshape(-1)
    if direction == "spacetime":
        dim, coord = "iteration", np.arange(1, residual.size + 1)
        residual_doc = "largest relative residual after each global Newton iteration"
        coord_doc = "global Newton iteration"
    else:
        index = "j" if direction == "time" else "a"
        dim, coord = "step", np.arange(1, residual.size + 1)
        residual_doc = (f"largest relative residual of the equations of the march step that "
                        f"solves the DCEL at {index} = step")
        coord_doc = f"the index {index} of the DCEL {'level' if index == 'j' else 'slice'} solved"
    coords = {dim: (dim, coord, {"long_name": coord_doc})}
    data = {"newton_residual": ((dim,), residual, {"units": "1", "long_name": residual_doc})}
    if iterations.size == residual.size:
        data["newton_iterations"] = ((dim,), iterations.astype(np.int64),
                                     {"units": "1", "long_name": "Newton iterations"})
    else:  # a global solve reports its total number of iterations
        data["newton_iterations"] = ((), np.int64(iterations.sum()),
                                     {"units": "1", "long_name": "Newton iterations in total"})
    return coords, data


def _twist_units(angular: str, linear: str) -> dict:
    return {"units": f"angular: {angular}; linear: {linear}", "units_angular": angular,
            "units_linear": linear}


def _beam_json(beam) -> str:
    m, s = beam.material, beam.section
    return json.dumps({
        "material": {"name": m.name, "E": float(m.E), "nu": None if m.nu is None else float(m.nu),
                     "G": float(m.G), "rho": float(m.rho)},
        "section": {"name": s.name, "A": float(s.A), "I1": float(s.I1), "I2": float(s.I2),
                    "It": float(s.It), "k1": float(s.k1), "k2": float(s.k2)},
        "gravity": [float(x) for x in beam.gravity],
        "retraction": type(beam.retraction).__name__,
        "inertia": [float(x) for x in beam.inertia],
        "stiffness": [float(x) for x in beam.stiffness],
    })


def _check_rates(value, shape: tuple, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"solution.info[{name!r}] must have shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"solution.info[{name!r}] has a non-finite value at index {index}")
    return arr


# --------------------------------------------------------------------------------------------
# datasets


def beam_dataset(beam, solution, config: dict | None = None) -> xr.Dataset:
    """The beam ``solution`` (a :class:`~msvi.Solution` on SE(3)) as a labelled dataset.

    Variables (see the module docstring for the dimensions):

    * ``position`` ``r_a^j`` (time, node, component) [m] and ``rotation`` ``Λ_a^j`` (time, node,
      component, frame) [1], ``rotation[j, a, :, k] = d_k``: the blocks of ``g_a^j = (Λ, r)``;
    * ``xi`` ``ξ_a^j = τ^{-1}((g_a^j)^{-1} g_a^{j+1})/Δt`` (cell_time, node, twist) (4.2): the
      rates a time march solved for (``info["xi"]``) where it has them (``a < A``), else
      recomputed from ``g``;
    * ``eta`` ``η_a^j = τ^{-1}((g_a^j)^{-1} g_{a+1}^j)/Δs`` (time, segment, twist): likewise
      from ``info["eta"]`` of a space march (``j < N``);
    * ``mu``, ``lam``: the momenta ``μ = dτ^{-1}(Δt ξ)^T D_ξ l_d``, ``λ = dτ^{-1}(Δs η)^T D_η
      l_d`` of every triangle ``Δ_a^j`` (cell_time, segment, twist);
    * ``E_L`` (cell_time) (5.4) [J], ``E_N`` (segment) (5.5) [J s/m], as
      :mod:`msvi.models.beam.diagnostics` computes them;
    * ``J_L`` (cell_time, twist) and ``J_N`` (segment, twist), the momentum maps (4.16), and
      ``J_L_scale``, ``J_N_scale``, the sums of the magnitudes of their terms (the scale of
      their round-off);
    * ``newton_residual``, ``newton_iterations`` per march step;
    * ``substeps`` (cell_time), where the march retook failed steps in parts (the implicit
      rectangle cells, ``max_halvings``): the parts of each step.

    A beam on rectangle cells (``beam.quadrature`` ``"trapezoidal"``, ``"midpoint"`` or
    ``"time-midpoint"``, :mod:`msvi.lie.rectangle`) has the same variables on the same
    dimensions, except: ``xi`` is taken from ``info["xi"]`` ``(N, A+1, 6)`` on every time
    edge (the last node included), ``eta`` from ``info["eta"]`` ``(N+1, A, 6)`` on every
    space edge (the last level included); ``mu`` and ``lam`` are (cell_time, segment, edge,
    twist), the momenta of the two time edges ``μ_0, μ_1`` and of the two space edges
    ``λ_0, λ_1`` of each rectangle (:func:`msvi.lie.rectangle.rectangle_cell_terms`);
    ``E_L``, ``E_N``, ``J_L``, ``J_N`` are those of the strips of cells
    (:mod:`msvi.models.beam.diagnostics`).

    Attributes: ``msvi_kind = "beam"``, ``msvi_version``, ``method``, ``direction``,
    ``quadrature`` (``"triangle"``, ``"trapezoidal"``, ``"midpoint"`` or
    ``"time-midpoint"``), ``cell`` (``"triangle"`` or ``"rectangle"``), the grid (``grid_N``
    ...), ``beam`` (JSON: material, section, gravity) and ``config`` (JSON).
    """
    from ..lie.equations import cell_terms, strains, velocities
    from ..models.beam.diagnostics import momentum_maps, space_energy, time_energy

    grid = solution.grid
    N, A = grid.N, grid.A
    g = np.asarray(solution.phi, dtype=np.float64)
    if g.shape != (N + 1, A + 1, 4, 4):
        raise ValueError(f"a beam solution has phi of shape (N+1, A+1, 4, 4) = "
                         f"{(N + 1, A + 1, 4, 4)}, got {g.shape}")
    if not np.isfinite(g).all():
        index = tuple(int(i) for i in np.argwhere(~np.isfinite(g))[0])
        raise ValueError(f"solution.phi has a non-finite value at index {index}")
    config_text = _config_json(config)
    lag = beam.lagrangian
    direction = march_direction(solution.method)
    quadrature = getattr(beam, "quadrature", "triangle")
    rectangle = quadrature != "triangle"

    if rectangle:
        from ..lie.equations import strains as rectangle_strains
        from ..lie.rectangle import rectangle_cell_terms, rectangle_velocities

        if "xi" in solution.info:
            xi = _check_rates(solution.info["xi"], (N, A + 1, 6), "xi")
        else:
            xi = np.array(rectangle_velocities(lag, grid, g))
        if "eta" in solution.info:
            eta = _check_rates(solution.info["eta"], (N + 1, A, 6), "eta")
        else:
            eta = np.array(rectangle_strains(lag, grid, g))
        _, _, mu, lam = rectangle_cell_terms(lag, grid, g, xi, eta)   # (N, A, 2, 6) each
        JL, JN, sl, sn = momentum_maps(beam, grid, g, xi=xi, eta=eta)[:4]
        momentum_dims = ("cell_time", "segment", "edge", "twist")
        edge_of = " of the rectangle's time edge (edge 0: s_a, 1: s_a+1)"
        space_edge_of = " of the rectangle's space edge (edge 0: t_j, 1: t_j+1)"
    else:
        xi = np.array(velocities(lag, grid, g))  # (N, A+1, 6)
        if "xi" in solution.info:
            xi[:, :A] = _check_rates(solution.info["xi"], (N, A, 6), "xi")
        eta = np.array(strains(lag, grid, g))  # (N+1, A, 6)
        if "eta" in solution.info:
            eta[:N] = _check_rates(solution.info["eta"], (N, A, 6), "eta")
        cell_xi, cell_eta, deviations = xi[:, :A], eta[:N], False
        if "eta_deviation" in solution.info:   # the strains' digits a space march kept
            cell_xi = np.asarray(lag.deviation(cell_xi, 0))
            cell_eta = _check_rates(solution.info["eta_deviation"], (N, A, 6), "eta_deviation")
            deviations = True
        _, mu, lam, _, _ = cell_terms(lag, grid, g, cell_xi, cell_eta, deviations)
        JL, JN, sl, sn = momentum_maps(beam, grid, g, xi=cell_xi, eta=cell_eta,
                                       deviations=deviations)[:4]
        momentum_dims = ("cell_time", "segment", "twist")
        edge_of = space_edge_of = " of the triangle"
    E_L = time_energy(beam, grid, g)
    E_N = space_energy(beam, grid, g)

    times, positions = grid.times, grid.positions
    coords = {
        "time": ("time", times, {"units": "s", "long_name": "time t_j of the level j"}),
        "cell_time": ("cell_time", times[:-1],
                      {"units": "s", "long_name": "time t_j of the cells' origin level j"}),
        "node": ("node", np.arange(A + 1), {"long_name": "node index a"}),
        "arclength": ("node", positions, {"units": "m", "long_name": "arclength s_a of node a"}),
        "segment": ("segment", np.arange(A), {"long_name": "segment a, from node a to a+1"}),
        "segment_arclength": ("segment", positions[:-1],
                              {"units": "m", "long_name": "arclength s_a of the segment's first node"}),
        "component": ("component", list(COMPONENTS), {"long_name": "spatial component"}),
        "frame": ("frame", list(FRAME), {"long_name": "section frame vector d_k = Λ E_k"}),
        "twist": ("twist", list(TWIST),
                  {"long_name": "se(3) coordinate, angular first: (ω, v) for velocities, "
                                "(Ω, Γ) for strains"}),
    }
    if rectangle:
        coords["edge"] = ("edge", np.arange(2),
                          {"long_name": "which of the rectangle's two parallel edges: mu of the "
                                        "time edges at s_a (0), s_a+1 (1); lam of the space "
                                        "edges at t_j (0), t_j+1 (1)"})
    step_coords, step_data = _step_variables(solution, direction)
    coords.update(step_coords)

    data = {
        "position": (("time", "node", "component"), g[..., :3, 3],
                     {"units": "m", "long_name": "centroid position r_a^j"}),
        "rotation": (("time", "node", "component", "frame"), g[..., :3, :3],
                     {"units": "1", "long_name": "rotation Λ_a^j; column k is d_k"}),
        "xi": (("cell_time", "node", "twist"), xi,
               {**_twist_units("1/s", "m/s"),
                "long_name": "body velocity ξ_a^j = τ^-1(g_a^j^-1 g_a^j+1)/Δt (4.2)"}),
        "eta": (("time", "segment", "twist"), eta,
                {**_twist_units("1/m", "1"),
                 "long_name": "strain η_a^j = τ^-1(g_a^j^-1 g_a+1^j)/Δs (4.2): (Ω, Γ)"}),
        "mu": (momentum_dims, np.asarray(mu),
               {**_twist_units("kg m2", "kg m"),
                "long_name": "time momentum μ_a^j = dτ^-1(Δt ξ)^T D_ξ l_d" + edge_of}),
        "lam": (momentum_dims, np.asarray(lam),
                {**_twist_units("N m2 s", "N m s"),
                 "long_name": "space momentum λ_a^j = dτ^-1(Δs η)^T D_η l_d" + space_edge_of}),
        "E_L": (("cell_time",), np.asarray(E_L),
                {"units": "J", "long_name": "energy of the time evolution E_L (5.4)"}),
        "E_N": (("segment",), np.asarray(E_N),
                {"units": "J s/m", "long_name": "energy of the space evolution E_N (5.5)"}),
        "J_L": (("cell_time", "twist"), np.asarray(JL),
                {**_twist_units("kg m2/s", "kg m/s"),
                 "long_name": "time momentum map J_L^+ (3.28), (4.16): spatial angular and "
                              "linear momentum"}),
        "J_N": (("segment", "twist"), np.asarray(JN),
                {**_twist_units("N m s", "N s"),
                 "long_name": "space momentum map J_N^+ (3.28), (4.16): time integral of the "
                              "moment and force through the section"}),
        "J_L_scale": (("cell_time", "twist"), np.asarray(sl),
                      {**_twist_units("kg m2/s", "kg m/s"),
                       "long_name": "sum of the magnitudes of the terms of J_L"}),
        "J_N_scale": (("segment", "twist"), np.asarray(sn),
                      {**_twist_units("N m s", "N s"),
                       "long_name": "sum of the magnitudes of the terms of J_N"}),
        **step_data,
    }
    if "substeps" in solution.info:
        data["substeps"] = (("cell_time",), np.asarray(solution.info["substeps"], np.int64),
                            {"units": "1", "long_name": "parts the step from t_j to t_j+1 was "
                             "taken in: 1, or more where its level solve failed at the full "
                             "step and was retaken in parts (E_L, J_L of such a strip are "
                             "evaluated at the full step, which the march did not take)"})
    attrs = {
        "title": f"msvi beam solution ({solution.method})",
        "msvi_kind": BEAM_KIND,
        "msvi_version": _version(),
        "method": str(solution.method),
        "direction": direction,
        "quadrature": str(quadrature),
        "cell": "rectangle" if rectangle else "triangle",
        **_grid_attrs(grid),
        "beam": _beam_json(beam),
        "config": config_text,
        **_info_attrs(solution.info),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def scalar_dataset(solution, energy=None, config: dict | None = None, *,
                   units: dict | None = None) -> xr.Dataset:
    """A scalar-field solution (``phi`` of shape ``(N+1, A+1)``) as a labelled dataset.

    Variables: ``phi`` (time, node); ``energy`` when given, on ``cell_time`` (length ``N``,
    e.g. :func:`msvi.models.sine_gordon_energy`, one value per level of triangles) or on
    ``time`` (length ``N+1``); ``newton_residual``, ``newton_iterations`` per step.

    ``units``: the units of ``"time"``, ``"space"``, ``"phi"`` and ``"energy"``; each defaults
    to ``"1"`` (the built-in scalar models are non-dimensional).
    """
    units = dict(units or {})
    unknown = set(units) - {"time", "space", "phi", "energy"}
    if unknown:
        raise ValueError(f"unknown units keys {sorted(unknown)}; use time, space, phi, energy")
    u = {"time": "1", "space": "1", "phi": "1", "energy": "1", **units}
    grid = solution.grid
    N, A = grid.N, grid.A
    phi = np.asarray(solution.phi)
    if phi.shape != (N + 1, A + 1):
        raise ValueError(f"a scalar-field solution has phi of shape (N+1, A+1) = {(N + 1, A + 1)}"
                         f", got {phi.shape} (use beam_dataset for beam solutions)")
    phi = phi.astype(np.float64)
    config_text = _config_json(config)
    direction = march_direction(solution.method)
    times, positions = grid.times, grid.positions
    coords = {
        "time": ("time", times, {"units": u["time"], "long_name": "time t_j of the level j"}),
        "cell_time": ("cell_time", times[:-1],
                      {"units": u["time"], "long_name": "time t_j of the cells' origin level j"}),
        "node": ("node", np.arange(A + 1), {"long_name": "node index a"}),
        "arclength": ("node", positions, {"units": u["space"], "long_name": "position s_a"}),
    }
    step_coords, step_data = _step_variables(solution, direction)
    coords.update(step_coords)
    data = {"phi": (("time", "node"), phi, {"units": u["phi"], "long_name": "field φ_a^j"}),
            **step_data}
    if energy is not None:
        e = np.asarray(energy, dtype=np.float64).reshape(-1)
        if e.size == N:
            dim = "cell_time"
        elif e.size == N + 1:
            dim = "time"
        else:
            raise ValueError(f"energy must have N = {N} values (one per level of triangles) or "
                             f"N+1 = {N + 1} (one per level), got {e.size}")
        data["energy"] = ((dim,), e, {"units": u["energy"], "long_name": "discrete energy"})
    attrs = {
        "title": f"msvi scalar-field solution ({solution.method})",
        "msvi_kind": SCALAR_KIND,
        "msvi_version": _version(),
        "method": str(solution.method),
        "direction": direction,
        **_grid_attrs(grid),
        "config": config_text,
        **_info_attrs(solution.info),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


# --------------------------------------------------------------------------------------------
# files


def write_netcdf(dataset: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``dataset`` to the NetCDF-4 file ``path`` (engine h5netcdf), atomically.

    Values are stored as they are (float64 stays float64, no packing), so
    :func:`read_netcdf` gives back an identical dataset. The file is made in memory and
    written as bytes, so that a write that fails (disk full) raises a plain ``OSError``.
    Returns ``Path(path)``.
    """
    if not isinstance(dataset, xr.Dataset):
        raise TypeError(f"write_netcdf needs an xarray.Dataset, got {type(dataset).__name__}")
    for name, value in dataset.attrs.items():
        if isinstance(value, dict):
            raise TypeError(f"attribute {name!r} is a dict, which NetCDF cannot store; "
                            f"serialize it (e.g. json.dumps)")
    # the file is made in memory, then written as bytes: a failing write (a full disk) is
    # then a plain OSError, not an HDF5 library left in a broken state (which crashed the
    # interpreter at exit)
    data = dataset.to_netcdf(engine=ENGINE, format="NETCDF4")

    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()

    return atomic_write(path, write)


def read_netcdf(path: str | os.PathLike) -> xr.Dataset:
    """Read a NetCDF file written by :func:`write_netcdf`: fully loaded, the file closed.

    Times are kept as floats (``decode_times=False``, ``decode_timedelta=False``): the
    coordinates are seconds as numbers, not calendar dates.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no NetCDF file at {path}")
    with xr.open_dataset(path, engine=ENGINE, decode_times=False,
                         decode_timedelta=False) as ds:
        return ds.load()


def static_dataset(beam, grid, solution, config: dict | None = None) -> xr.Dataset:
    """A static equilibrium (:class:`msvi.models.beam.statics.StaticSolution`) with every load
    step: ``position`` (load_step, node, component) [m], ``rotation`` (load_step, node,
    component, frame) [1], ``eta`` (segment, twist) the strains ``η_a = E6 + e_a`` of the
    equilibrium under the full loads, ``load_factor``, ``newton_iterations`` and
    ``newton_residual`` (load_step). ``msvi_kind = "beam equilibrium"``."""
    from ..models.beam.density import E6

    path = np.asarray(solution.path, dtype=np.float64)
    positions = grid.s0 + grid.ds * np.arange(grid.A + 1)
    data = {
        "position": (("load_step", "node", "component"), path[..., :3, 3],
                     {"units": "m", "long_name": "centroid position r_a at each load step"}),
        "rotation": (("load_step", "node", "component", "frame"), path[..., :3, :3],
                     {"units": "1", "long_name": "rotation Λ_a; column k is d_k"}),
        "eta": (("segment", "twist"), np.asarray(solution.strain) + np.asarray(E6),
                {**_twist_units("1/m", "1"),
                 "long_name": "strain η_a of the equilibrium under the full loads"}),
        "load_factor": (("load_step",), np.asarray(solution.load_factors, float),
                        {"units": "1", "long_name": "fraction λ of the loads applied"}),
        "newton_iterations": (("load_step",), np.asarray(solution.iterations, np.int64),
                              {"units": "1", "long_name": "Newton iterations of the step"}),
        "newton_residual": (("load_step",), np.asarray(solution.residual, float),
                            {"units": "1", "long_name": "final relative residual"}),
    }
    coords = {
        "load_step": ("load_step", np.arange(path.shape[0]), {"long_name": "load step"}),
        "node": ("node", np.arange(grid.A + 1), {"long_name": "node index a"}),
        "arclength": ("node", positions, {"units": "m", "long_name": "arclength s_a"}),
        "segment": ("segment", np.arange(grid.A), {"long_name": "segment a, node a to a+1"}),
        "component": ("component", list(COMPONENTS), {"long_name": "spatial component"}),
        "frame": ("frame", list(FRAME), {"long_name": "section frame vector d_k = Λ E_k"}),
        "twist": ("twist", list(TWIST), {"long_name": "se(3) coordinate, angular first"}),
    }
    attrs = {"title": "msvi beam static equilibrium", "msvi_kind": STATIC_KIND,
             "msvi_version": _version(), "quadrature": str(beam.quadrature),
             "grid_A": int(grid.A), "grid_ds": float(grid.ds), "grid_s0": float(grid.s0),
             "beam": _beam_json(beam), "config": _config_json(config)}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def truth_dataset(truth, description: str = "") -> xr.Dataset:
    """The driven truth of a reconstruction (:class:`msvi.models.beam.reconstruction.Truth`)
    at the coarse times: ``position`` (time, node, component) [m] and ``rotation`` (time,
    node, component, frame), the layout :func:`msvi.io.measurements.read_poses` reads (so a
    ``truth.nc`` is a measurement file of its own end). ``msvi_kind = "beam truth"``."""
    g = np.asarray(truth.g)
    s = truth.ds * np.arange(g.shape[1])
    ds = xr.Dataset(
        {"position": (("time", "node", "component"), g[..., :3, 3], {"units": "m"}),
         "rotation": (("time", "node", "component", "frame"), g[..., :3, :3], {"units": "1"})},
        coords={"time": ("time", np.asarray(truth.times), {"units": "s"}),
                "node": np.arange(g.shape[1]),
                "arclength": ("node", s, {"units": "m"}),
                "component": ["x", "y", "z"], "frame": ["d1", "d2", "d3"]})
    ds.attrs.update(msvi_kind="beam truth", description=description,
                    truth_dt=float(truth.dt), truth_steps=int(truth.steps),
                    truth_ds=float(truth.ds))
    return ds
