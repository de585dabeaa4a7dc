"""Time series of poses of beam sections: measured end motions and their strains, as CSV or
NetCDF files.

**CSV** (one header row, comma separated, ``#`` starts a comment line): the column ``t``
[s], then for each section ``k`` (``0``: the end ``s = 0``; ``1``: the section at ``s = Δs``)
its position ``x{k}, y{k}, z{k}`` [m] and its rotation matrix ``R{k}_11, R{k}_12, ..., R{k}_33``
[1], row by row (the columns of ``R`` are the directors ``d_1, d_2, d_3``). A file of an end
motion needs section 0 only.

**Twist CSV** (an end motion given by its velocities): the column ``t`` [s] and the body
twist ``ξ = g^{-1} ġ`` of the end, ``omega1, omega2, omega3`` [1/s] and ``v1, v2, v3`` [m/s]
(:class:`~msvi.models.beam.end_motion.TwistTable` integrates it).

**NetCDF**: the layout of msvi's ``solution.nc`` (``docs/outputs.md``): the coordinate
``time`` [s] and the variables ``position`` (time, node, component) [m] and ``rotation``
(time, node, component, frame) [1]; the nodes ``0`` and ``1`` are read. A ``solution.nc``
written by ``msvi run`` is therefore a measurement file of its own run.

Every problem is a :class:`MeasurementError` (a ``ValueError``) naming the file, the row
(the data row, counted from 1, of a CSV; the time index of a NetCDF) and the column.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .tables import read_columns

__all__ = ["MeasurementError", "read_poses", "write_poses", "pose_columns", "read_twists",
           "is_twist_file", "TWIST_COLUMNS", "ROTATION_TOL"]

#: the largest ``|R^T R - I|`` and ``|det R - 1|`` of a rotation read from a file
ROTATION_TOL = 1e-6


class MeasurementError(ValueError):
    """A measurement file that cannot be used; the message names the row and the column."""


def pose_columns(k: int) -> list[str]:
    """The CSV columns of section ``k``."""
    return [f"{c}{k}" for c in "xyz"] + [f"R{k}_{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]


#: the columns of a twist CSV and their units
TWIST_COLUMNS = {"omega1": "1/s", "omega2": "1/s", "omega3": "1/s",
                 "v1": "m/s", "v2": "m/s", "v3": "m/s"}


def _check_rotations(path, times_name, g, sections, row_offset: int) -> None:
    R = g[..., :3, :3]
    ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(R)
    bad = (ortho > ROTATION_TOL) | (np.abs(det - 1) > ROTATION_TOL)
    if bad.any():
        row, k = map(int, np.argwhere(bad)[0])
        raise MeasurementError(
            f"{path}: {times_name} {row + row_offset}: R{sections[k]} is not a rotation "
            f"(|R^T R - I| = {ortho[row, k]:.3g}, det R = {det[row, k]:.6g}; columns "
            f"R{sections[k]}_11..R{sections[k]}_33)")


def _check_times(path, t, row_name, row_offset: int) -> None:
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise MeasurementError(f"{path}: {row_name} {k + row_offset}, column t: the times must "
                               f"increase, got t = {float(t[k])!r} after {float(t[k - 1])!r}")


def _read_csv(path: Path, sections: tuple[int, ...]):
    wanted = ["t"] + [c for k in sections for c in pose_columns(k)]
    units = {"t": "s", **{c: ("m" if c[0] in "xyz" else None) for c in wanted[1:]}}
    data = read_columns(path, units, MeasurementError,
                        hint=f"t, {', '.join(pose_columns(0))}, ...")
    if data.shape[0] < 2:
        raise MeasurementError(f"{path}: {data.shape[0]} data rows; at least 2 are needed")
    t = data[:, 0]
    g = np.zeros((t.size, len(sections), 4, 4))
    for n in range(len(sections)):
        block = data[:, 1 + 12 * n: 13 + 12 * n]
        g[:, n, :3, 3] = block[:, :3]
        g[:, n, :3, :3] = block[:, 3:].reshape(-1, 3, 3)
        g[:, n, 3, 3] = 1.0
    _check_times(path, t, "row", 1)
    _check_rotations(path, "row", g, sections, 1)
    return t, g


def _read_netcdf(path: Path, sections: tuple[int, ...]):
    import xarray as xr

    try:
        ds = xr.open_dataset(path, engine="h5netcdf")
    except Exception as exc:    # OSError, ValueError of h5py for a damaged or foreign file
        raise MeasurementError(f"{path}: unreadable as NetCDF: {type(exc).__name__}: "
                               f"{exc}") from None
    with ds:
        for name in ("time", "position", "rotation"):
            if name not in ds.variables:
                raise MeasurementError(f"{path}: missing variable {name!r} (time [s], position "
                                       f"(time, node, component) [m], rotation (time, node, "
                                       f"component, frame))")
        if ds.sizes.get("node", 0) <= max(sections):
            raise MeasurementError(f"{path}: the variables have {ds.sizes.get('node', 0)} "
                                   f"nodes; nodes {', '.join(map(str, sections))} are needed")
        t = np.asarray(ds["time"].values, float)
        r = ds["position"].transpose("time", "node", "component").values[:, list(sections)]
        R = ds["rotation"].transpose("time", "node", "component", "frame").values[:, list(sections)]
    if t.size < 2:
        raise MeasurementError(f"{path}: {t.size} times; at least 2 are needed")
    for name, values in (("time", t), ("position", r), ("rotation", R)):
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.argwhere(bad)[0][0])
            raise MeasurementError(f"{path}: time index {row}, variable {name}: not a finite "
                                   f"number")
    g = np.zeros((t.size, len(sections), 4, 4))
    g[..., :3, :3], g[..., :3, 3], g[..., 3, 3] = R, r, 1.0
    _check_times(path, t, "time index", 0)
    _check_rotations(path, "time index", g, sections, 0)
    return t, g


def read_poses(path, sections: tuple[int, ...] = (0, 1)):
    """``(t, g)``: the times ``(K,)`` [s] and the poses ``(K, len(sections), 4, 4)`` of the
    sections ``sections`` in the CSV or NetCDF file ``path`` (by its suffix: ``.csv``, or
    ``.nc``/``.nc4``/``.netcdf``). Raises :class:`MeasurementError`."""
    path = Path(path)
    if not path.is_file():
        raise MeasurementError(f"{path}: no such file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _read_csv(path, tuple(sections))
    if suffix in (".nc", ".nc4", ".netcdf", ".h5"):
        return _read_netcdf(path, tuple(sections))
    raise MeasurementError(f"{path}: unknown format {suffix!r}: use .csv or .nc")


def write_poses(path, t, g) -> Path:
    """Write times ``t`` ``(K,)`` and poses ``g`` ``(K, n, 4, 4)`` of the sections ``0..n-1`` as
    a CSV file (atomically) that :func:`read_poses` reads back exactly (17 digits)."""
    from .atomic import atomic_write

    t, g = np.asarray(t, float), np.asarray(g, float)
    header = ["t"] + [c for k in range(g.shape[1]) for c in pose_columns(k)]
    lines = [",".join(header)]
    for j in range(t.size):
        values = [t[j]]
        for k in range(g.shape[1]):
            values += list(g[j, k, :3, 3]) + list(g[j, k, :3, :3].ravel())
        lines.append(",".join(repr(float(v)) for v in values))
    text = "\n".join(lines) + "\n"
    return atomic_write(Path(path), lambda tmp: Path(tmp).write_text(text))


def is_twist_file(path) -> bool:
    """Whether ``path`` is a CSV file whose header names a twist column (``omega1``): an end
    motion given by its body twists rather than its poses."""
    path = Path(path)
    if path.suffix.lower() != ".csv" or not path.is_file():
        return False
    try:
        with open(path, newline="") as f:
            for line in f:
                if line.strip() and not line.lstrip().startswith("#"):
                    names = [cell.split("[")[0].strip() for cell in line.split(",")]
                    return "omega1" in names
    except (OSError, UnicodeDecodeError):
        return False
    return False


def read_twists(path):
    """``(t, ξ)``: the times ``(K,)`` [s] and body twists ``(K, 6)`` (``ω`` [1/s], ``v``
    [m/s]) of the twist CSV file ``path`` (module docstring), at least 2 rows at increasing
    times. Raises :class:`MeasurementError`."""
    path = Path(path)
    if not path.is_file():
        raise MeasurementError(f"{path}: no such file")
    data = read_columns(path, {"t": "s", **TWIST_COLUMNS}, MeasurementError,
                        hint="t [s], omega1 [1/s], omega2, omega3, v1 [m/s], v2, v3")
    if data.shape[0] < 2:
        raise MeasurementError(f"{path}: {data.shape[0]} data rows; at least 2 are needed")
    _check_times(path, data[:, 0], "row", 1)
    return data[:, 0], data[:, 1:]
