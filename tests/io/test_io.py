"""Results datasets, NetCDF round trip, atomic writes, ParaView export and figures."""

from __future__ import annotations

import dataclasses
import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import msvi
from msvi import Grid
from msvi.io import (
    atomic_open,
    atomic_write,
    beam_dataset,
    dataset_config,
    read_netcdf,
    scalar_dataset,
    write_netcdf,
    write_paraview,
)
from msvi.io.paraview import exported_levels
from msvi.lie import strains
from msvi.models import kink, sine_gordon, sine_gordon_energy
from msvi.models.beam.scenarios import SCENARIOS

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CONFIG = {"scenario": "free-beam", "grid": {"N": 50, "A": 10}, "rtol": 1e-12,
          "sides": ["natural", "natural"], "note": "ünïcode"}


@pytest.fixture(scope="module")
def beam_run():
    scenario = SCENARIOS["free-beam"]
    assert dataclasses.is_dataclass(scenario)
    scenario = dataclasses.replace(scenario, grid=Grid(N=50, A=10, dt=1e-4, ds=0.08))
    solution = scenario.run()
    return scenario, solution, beam_dataset(scenario.beam, solution, CONFIG)


@pytest.fixture(scope="module")
def beam_ds(beam_run):
    return beam_run[2]


@pytest.fixture(scope="module")
def scalar_ds():
    exact = kink(velocity=0.5)
    g = Grid(N=60, A=40, dt=0.05, ds=0.25, s0=-5.0)
    sol = msvi.time_stepping(sine_gordon(), g, exact(0.0, g.positions), exact(g.dt, g.positions),
                             left=lambda t: exact(t, -5.0), right=lambda t: exact(t, 5.0))
    return scalar_dataset(sol, sine_gordon_energy(sol.phi, g), {"model": "sine-gordon"})


def _no_temporaries(folder: Path) -> bool:
    return not [p for p in folder.iterdir() if p.name.endswith(".tmp")]


# --------------------------------------------------------------------------------------------
# dataset contents


def test_beam_dataset_layout(beam_run):
    scenario, sol, ds = beam_run
    g = scenario.grid
    N, A = g.N, g.A
    assert dict(ds.sizes) == {"time": N + 1, "cell_time": N, "node": A + 1, "segment": A,
                              "component": 3, "frame": 3, "twist": 6, "step": N - 1}
    np.testing.assert_array_equal(ds["time"].values, g.times)
    np.testing.assert_array_equal(ds["cell_time"].values, g.times[:-1])
    np.testing.assert_array_equal(ds["arclength"].values, g.positions)
    np.testing.assert_array_equal(ds["segment_arclength"].values, g.positions[:-1])
    assert list(ds["twist"].values) == ["omega1", "omega2", "omega3", "v1", "v2", "v3"]
    assert list(ds["frame"].values) == ["d1", "d2", "d3"]
    assert ds["position"].dims == ("time", "node", "component")
    assert ds["rotation"].dims == ("time", "node", "component", "frame")
    assert ds["xi"].dims == ("cell_time", "node", "twist")
    assert ds["eta"].dims == ("time", "segment", "twist")
    for name in ("mu", "lam"):
        assert ds[name].dims == ("cell_time", "segment", "twist")
    assert ds["E_L"].dims == ("cell_time",) and ds["E_N"].dims == ("segment",)
    assert ds["J_L"].dims == ("cell_time", "twist") and ds["J_N"].dims == ("segment", "twist")
    for name, var in ds.data_vars.items():
        assert "units" in var.attrs, name
        assert var.dtype in (np.float64, np.int64), name
    # the blocks of g, exactly
    np.testing.assert_array_equal(ds["position"].values, sol.phi[..., :3, 3])
    np.testing.assert_array_equal(ds["rotation"].values, sol.phi[..., :3, :3])
    # the rates the march solved for are kept, not recomputed
    np.testing.assert_array_equal(ds["xi"].values[:, :A], sol.info["xi"])
    np.testing.assert_array_equal(ds["newton_residual"].values, sol.residual)
    assert ds.attrs["msvi_version"] == msvi.__version__
    assert ds.attrs["method"] == sol.method and ds.attrs["direction"] == "time"
    assert dataset_config(ds) == CONFIG
    beam = json.loads(ds.attrs["beam"])
    assert beam["material"]["E"] == scenario.beam.material.E


def test_beam_dataset_is_consistent_with_the_mathematics(beam_run):
    scenario, _, ds = beam_run
    beam, g = scenario.beam, scenario.grid
    R = ds["rotation"].values
    # the section frames are orthonormal and right-handed
    np.testing.assert_allclose(np.einsum("...ki,...kj->...ij", R, R), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)
    # mu = dcay^{-1}(dt xi)^T D_xi l_d with D_xi l_d = dt ds J xi (DESIGN closed form of dcay^{-1})
    xi = ds["xi"].values[:, :-1]
    w, v = g.dt * xi[..., :3], g.dt * xi[..., 3:]

    def hat(x):
        z = np.zeros(x.shape[:-1])
        return np.stack([np.stack([z, -x[..., 2], x[..., 1]], -1),
                         np.stack([x[..., 2], z, -x[..., 0]], -1),
                         np.stack([-x[..., 1], x[..., 0], z], -1)], -2)

    eye = np.eye(3)
    top = eye - hat(w) / 2 + np.einsum("...i,...j->...ij", w, w) / 4
    low = -0.5 * (eye - hat(w) / 2) @ hat(v)
    M = np.zeros((*xi.shape[:-1], 6, 6))
    M[..., :3, :3], M[..., 3:, :3], M[..., 3:, 3:] = top, low, eye - hat(w) / 2
    d_xi = g.dt * g.ds * beam.inertia * xi
    mu = np.einsum("...ji,...j->...i", M, d_xi)
    np.testing.assert_allclose(ds["mu"].values, mu, rtol=1e-12, atol=1e-12 * np.abs(mu).max())
    # (5.4) from the stored rates: E_L = ds sum_a [1/2 <J xi, xi> + 1/2 <C(eta - E6), eta - E6>]
    eta = ds["eta"].values[:-1] - np.array([0, 0, 0, 0, 0, 1.0])
    E = g.ds * np.sum(0.5 * np.sum(beam.inertia * xi**2, -1)
                      + 0.5 * np.sum(beam.stiffness * eta**2, -1), axis=1)
    np.testing.assert_allclose(ds["E_L"].values, E, rtol=1e-10)
    # a free beam conserves J_L (the spatial momentum) to round-off of its terms
    JL, scale = ds["J_L"].values, ds["J_L_scale"].values
    assert np.all(np.abs(JL - JL[0]) <= 1e-12 * scale.max(axis=0))


def test_space_march_strains_are_kept(beam_run):
    """A space march's ``info["eta"]`` goes into ``eta[:N]`` (here: a perturbed copy, so that
    taking it is visible), and the dataset is marked as space stepping."""
    scenario, sol, _ = beam_run
    N = scenario.grid.N
    eta = np.asarray(strains(scenario.beam.lagrangian, scenario.grid, sol.phi))[:N]
    eta = eta * (1 + 1e-9)
    fake = dataclasses.replace(sol, method="lie space stepping", info={"eta": eta})
    ds = beam_dataset(scenario.beam, fake)
    np.testing.assert_array_equal(ds["eta"].values[:N], eta)
    assert ds.attrs["direction"] == "space" and dataset_config(ds) is None
    with pytest.raises(ValueError, match="info\\['eta'\\]"):
        beam_dataset(scenario.beam, dataclasses.replace(fake, info={"eta": eta[:-1]}))


def test_scalar_dataset(scalar_ds):
    N, A = scalar_ds.attrs["grid_N"], scalar_ds.attrs["grid_A"]
    assert scalar_ds["phi"].dims == ("time", "node")
    assert scalar_ds["phi"].shape == (N + 1, A + 1)
    assert scalar_ds["energy"].dims == ("cell_time",)
    assert scalar_ds.attrs["msvi_kind"] == "scalar field"
    assert dataset_config(scalar_ds) == {"model": "sine-gordon"}


def test_bad_inputs(beam_run, scalar_ds):
    scenario, sol, ds = beam_run
    with pytest.raises(ValueError, match=r"\(N\+1, A\+1, 4, 4\)"):
        beam_dataset(scenario.beam, dataclasses.replace(sol, phi=sol.phi[..., :3, :3]))
    bad = sol.phi.copy()
    bad[3, 2, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"\(3, 2, 0, 0\)"):
        beam_dataset(scenario.beam, dataclasses.replace(sol, phi=bad))
    with pytest.raises(TypeError, match="config must be a dict"):
        beam_dataset(scenario.beam, sol, config=["not", "a", "dict"])
    with pytest.raises(TypeError, match="object"):
        beam_dataset(scenario.beam, sol, config={"x": object()})
    with pytest.raises(ValueError, match="scalar-field"):
        scalar_dataset(sol)
    scalar = dataclasses.replace(sol, phi=np.zeros(sol.grid.shape))
    with pytest.raises(ValueError, match="energy must have N = 50"):
        scalar_dataset(scalar, energy=np.zeros(7))
    with pytest.raises(ValueError, match="stride"):
        write_paraview(ds, "/nonexistent-never-created", stride=0)
    with pytest.raises(ValueError, match="beam dataset"):
        write_paraview(scalar_ds, "/nonexistent-never-created")
    with pytest.raises(FileNotFoundError):
        read_netcdf("/nonexistent/solution.nc")


# --------------------------------------------------------------------------------------------
# files


@pytest.mark.parametrize("which", ["beam", "scalar"])
def test_netcdf_round_trip_is_exact(tmp_path, which, beam_ds, scalar_ds):
    ds = beam_ds if which == "beam" else scalar_ds
    path = write_netcdf(ds, tmp_path / "solution.nc")
    back = read_netcdf(path)
    assert back.identical(ds)
    assert back.attrs == ds.attrs
    for name, var in ds.variables.items():
        if var.dtype.kind == "f":
            assert back[name].dtype == np.float64
        np.testing.assert_array_equal(back[name].values, var.values, err_msg=name)
    assert _no_temporaries(tmp_path)
    os.remove(path)  # the file is closed: nothing keeps it open


def test_atomic_write_success_and_failure(tmp_path):
    target = tmp_path / "result.txt"
    atomic_write(target, lambda tmp: tmp.write_text("old"))
    assert target.read_text() == "old"
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask

    def failing(tmp):
        tmp.write_text("half written")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError, match="disk on fire"):
        atomic_write(target, failing)
    assert target.read_text() == "old"
    assert _no_temporaries(tmp_path)
    with pytest.raises(KeyError):
        with atomic_open(target, "w") as fh:
            fh.write("new but interrupted")
            raise KeyError("interrupted")
    assert target.read_text() == "old"
    with atomic_open(target, "w") as fh:
        fh.write("new")
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.txt"]


def test_write_netcdf_failure_keeps_the_old_file(tmp_path, beam_ds):
    path = write_netcdf(beam_ds, tmp_path / "solution.nc")
    before = path.read_bytes()
    broken = beam_ds.copy()
    broken.attrs["config"] = {"a dict": "not storable"}
    with pytest.raises(TypeError, match="dict"):
        write_netcdf(broken, path)
    broken = beam_ds.copy()
    broken["bad"] = ("time", [object()] * beam_ds.sizes["time"])
    with pytest.raises(Exception):
        write_netcdf(broken, path)
    assert path.read_bytes() == before
    assert _no_temporaries(tmp_path)


def test_paraview_files_parse_with_the_right_sizes(tmp_path, beam_ds):
    stride = 7
    pvd = write_paraview(beam_ds, tmp_path / "pv", stride=stride)
    N, A = beam_ds.attrs["grid_N"], beam_ds.attrs["grid_A"]
    levels = exported_levels(N + 1, stride)
    assert levels[0] == 0 and levels[-1] == N and np.all(np.diff(levels)[:-1] == stride)
    datasets = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    assert len(datasets) == len(levels)
    times = beam_ds["time"].values
    eta = beam_ds["eta"].values
    for entry, j in zip(datasets, levels, strict=True):
        assert float(entry.get("timestep")) == times[j]
        root = ET.parse(pvd.parent / entry.get("file")).getroot()
        assert root.get("type") == "PolyData"
        piece = root.find("PolyData/Piece")
        n = int(piece.get("NumberOfPoints"))
        assert n == A + 1 and piece.get("NumberOfLines") == "1"
        points = np.array(piece.find("Points/DataArray").text.split(), float).reshape(n, 3)
        np.testing.assert_array_equal(points, beam_ds["position"].values[j])
        arrays = {}
        for arr in piece.find("PointData").findall("DataArray"):
            comps = int(arr.get("NumberOfComponents"))
            values = np.array(arr.text.split(), float)
            assert values.size == n * comps, arr.get("Name")
            arrays[arr.get("Name")] = values.reshape(n, comps)
        assert set(arrays) >= {"arclength", "d1", "d2", "d3", "curvature", "shear_stretch",
                               "angular_velocity", "linear_velocity", "velocity"}
        for k in ("d1", "d2", "d3"):
            np.testing.assert_allclose(np.linalg.norm(arrays[k], axis=1), 1.0, atol=1e-13)
        np.testing.assert_allclose(np.cross(arrays["d1"], arrays["d2"]), arrays["d3"], atol=1e-13)
        np.testing.assert_array_equal(arrays["arclength"][:, 0], beam_ds["arclength"].values)
        # node a takes segment a; the last node repeats segment A-1
        np.testing.assert_array_equal(arrays["curvature"][:A], eta[j, :, :3])
        np.testing.assert_array_equal(arrays["curvature"][A], eta[j, A - 1, :3])
        lines = piece.find("Lines")
        conn = {a.get("Name"): np.array(a.text.split(), int) for a in lines.findall("DataArray")}
        np.testing.assert_array_equal(conn["connectivity"], np.arange(n))
        np.testing.assert_array_equal(conn["offsets"], [n])
    assert _no_temporaries(pvd.parent)


def test_paraview_files_read_back_with_the_vtk_reader(tmp_path, beam_ds):
    """The files are valid VTK XML for VTK's own reader, which gets the points, the
    polyline and the section frames back exactly."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    pvd = write_paraview(beam_ds, tmp_path / "pv", stride=10)
    N, A = beam_ds.attrs["grid_N"], beam_ds.attrs["grid_A"]
    entries = ET.parse(pvd).getroot().find("Collection").findall("DataSet")
    assert len(entries) == len(exported_levels(N + 1, 10))
    for entry in entries:
        j = int(np.argmin(np.abs(beam_ds["time"].values - float(entry.get("timestep")))))
        reader = vtkXMLPolyDataReader()
        reader.SetFileName(str(pvd.parent / entry.get("file")))
        reader.Update()
        assert reader.GetErrorCode() == 0
        poly = reader.GetOutput()
        assert poly.GetNumberOfPoints() == A + 1 and poly.GetNumberOfLines() == 1
        np.testing.assert_array_equal(vtk_to_numpy(poly.GetPoints().GetData()),
                                      beam_ds["position"].values[j])
        frames = [vtk_to_numpy(poly.GetPointData().GetArray(k)) for k in ("d1", "d2", "d3")]
        np.testing.assert_array_equal(np.stack(frames, axis=-1), beam_ds["rotation"].values[j])
        cell = poly.GetCell(0)
        assert [cell.GetPointId(i) for i in range(cell.GetNumberOfPoints())] == list(range(A + 1))


# --------------------------------------------------------------------------------------------
# figures


def _is_png(path: Path) -> bool:
    data = Path(path).read_bytes()
    return data[:8] == PNG_SIGNATURE and len(data) > 10_000


def test_beam_figures(tmp_path, beam_ds):
    from msvi import plots

    written = [
        plots.plot_node_trajectories(beam_ds, tmp_path / "a.png", nodes=[0, 5, 10]),
        plots.plot_snapshots(beam_ds, tmp_path / "b.png", times=[0.0, 0.0025, 0.005]),
        plots.plot_energy_error(beam_ds, tmp_path / "c.png", direction="space", reference=3),
    ]
    for path in written:
        assert _is_png(path), path
    folder = tmp_path / "all"
    paths = plots.plot_all(beam_ds, folder)  # also plot_space/time_momentum, plot_energy_error
    assert [p.name for p in paths] == ["trajectories.png", "snapshots.png",
                                       "space_energy_momentum.png", "time_energy_momentum.png",
                                       "energy_error.png"]
    assert all(_is_png(p) for p in paths)
    assert _no_temporaries(tmp_path) and _no_temporaries(folder)
    with pytest.raises(ValueError, match="scalar field"):
        plots.plot_spacetime(beam_ds, tmp_path / "x.png")
    with pytest.raises(ValueError, match="node index 11"):
        plots.plot_node_trajectories(beam_ds, tmp_path / "x.png", nodes=[11])
    assert not (tmp_path / "x.png").exists()


def test_scalar_figures_from_the_file(tmp_path, scalar_ds):
    from msvi import plots

    back = read_netcdf(write_netcdf(scalar_ds, tmp_path / "solution.nc"))
    assert _is_png(plots.plot_spacetime(back, tmp_path / "phi.png"))
    assert _is_png(plots.plot_energy_error(back, tmp_path / "energy.png"))
    paths = plots.plot_all(back, tmp_path / "all")
    assert [p.name for p in paths] == ["spacetime.png", "energy_error.png"]
    assert all(_is_png(p) for p in paths)
    with pytest.raises(ValueError, match="beam"):
        plots.plot_snapshots(back, tmp_path / "x.png")
