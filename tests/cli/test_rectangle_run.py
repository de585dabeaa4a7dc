"""A beam on rectangle cells through ``msvi run``: the NetCDF file has the documented
variables on the documented dimensions, the summary its figures of merit, and a run
interrupted after a checkpoint and continued with ``--resume`` ends bit for bit where the
uninterrupted run ends."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import tomli_w
import xarray as xr
from click.testing import CliRunner

from msvi.cli import main
from msvi.config import as_dict, builtin_config, load_config
from msvi.io.results import read_netcdf
from msvi.lie import Cayley, se3
from msvi.runner import CHECKPOINT, run

N, A, CHUNK = 30, 6, 10
VARIABLES = {
    "position": ("time", "node", "component"),
    "rotation": ("time", "node", "component", "frame"),
    "xi": ("cell_time", "node", "twist"),
    "eta": ("time", "segment", "twist"),
    "mu": ("cell_time", "segment", "edge", "twist"),
    "lam": ("cell_time", "segment", "edge", "twist"),
    "E_L": ("cell_time",),
    "E_N": ("segment",),
    "J_L": ("cell_time", "twist"),
    "J_N": ("segment", "twist"),
    "J_L_scale": ("cell_time", "twist"),
    "J_N_scale": ("segment", "twist"),
    "newton_residual": ("step",),
    "newton_iterations": ("step",),
}
SIZES = {"time": N + 1, "cell_time": N, "node": A + 1, "segment": A, "edge": 2, "twist": 6,
         "component": 3, "frame": 3, "step": N - 1}
FIGURES = ("trajectories.png", "snapshots.png", "space_energy_momentum.png",
           "time_energy_momentum.png", "energy_error.png")


def config_file(folder, quadrature):
    """The free rubber beam (free ends, no gravity, spinning) on a tiny grid, released from
    the gentle curvature that both rectangle rules march (docs/rectangle_lie.md)."""
    data = as_dict(builtin_config("free-beam"))
    data.update(name=f"rectangle-{quadrature}", quadrature=quadrature)
    data["grid"].update(N=N, A=A, ds=0.12)
    data["initial"]["strain"] = [0.3, 0.0, 0.1, 0.0, 0.0, 1.0]
    data["march"]["chunk"] = CHUNK
    path = folder / f"{quadrature}.toml"
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.fixture(scope="module", params=["trapezoidal",
                                        pytest.param("midpoint", marks=pytest.mark.slow)])
def whole(request, tmp_path_factory):
    """The uninterrupted run, through the command line."""
    folder = tmp_path_factory.mktemp(request.param)
    path = config_file(folder, request.param)
    out = folder / "whole"
    result = CliRunner().invoke(main, ["run", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    return request.param, path, out


def test_netcdf_summary_and_figures(whole):
    quadrature, _, out = whole
    assert not (out / CHECKPOINT).exists()
    for name in FIGURES:
        assert (out / name).stat().st_size > 0, name
    assert (out / "paraview" / "beam.pvd").exists()
    assert not list(out.glob(".*tmp"))

    with xr.open_dataset(out / "solution.nc", engine="h5netcdf") as ds:
        assert ds.attrs["quadrature"] == quadrature and ds.attrs["cell"] == "rectangle"
        assert ds.attrs["direction"] == "time"
        assert f"({quadrature} rectangles)" in ds.attrs["method"]
        for name, dims in VARIABLES.items():
            assert ds[name].dims == dims, name
            assert ds[name].shape == tuple(SIZES[d] for d in dims), name
        np.testing.assert_array_equal(ds["edge"].values, [0, 1])
        g = np.zeros((N + 1, A + 1, 4, 4))
        g[..., :3, :3] = ds["rotation"].values
        g[..., :3, 3] = ds["position"].values
        g[..., 3, 3] = 1.0
        xi, mu = ds["xi"].values, ds["mu"].values
        JL, JL_scale = ds["J_L"].values, ds["J_L_scale"].values
        residual = ds["newton_residual"].values
        inertia = np.asarray(json.loads(ds.attrs["beam"])["inertia"])

    # xi on every time edge, the last node a = A included, is (4.2) of the stored levels
    tau = Cayley(se3)
    rates = np.asarray(tau.tau_inv(se3.compose(se3.inverse(g[:-1]), g[1:]))) / 1e-4
    assert np.abs(xi - rates).max() <= 1e-9 * np.abs(xi).max()
    assert np.abs(xi[:, A]).max() > 0.1 * np.abs(xi).max()       # a genuine velocity at a = A
    # the trapezoidal time momentum of the edge at s_a: dτ^{-1}(Δt ξ)^T (Δt Δs/2) J ξ
    if quadrature == "trapezoidal":
        dt, ds_ = 1e-4, 0.12
        for q in (0, 1):
            x = xi[:, q:A + q]
            want = np.einsum("...ij,...i->...j", np.asarray(tau.dtau_inv(dt * x)),
                             0.5 * dt * ds_ * inertia * x)
            assert np.abs(mu[:, :, q] - want).max() <= 1e-12 * np.abs(want).max()
    # free ends, no gravity: J_L is conserved to round-off of its terms
    assert np.abs(JL - JL[0]).max() <= 1e-12 * JL_scale.max()
    assert residual.max() <= 1e-12

    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["quadrature"] == quadrature
    assert summary["steps_computed"] == N - 1
    assert summary["momentum_map"] == "J_L" and summary["momentum_map_drift"] <= 1e-12
    assert summary["noether_residual"] <= 1e-12


class Interrupt(Exception):
    """Stands for a run stopped from outside after its first checkpoint."""


def test_interrupted_run_resumes_bit_for_bit(whole, tmp_path, monkeypatch):
    quadrature, path, out_whole = whole
    out = tmp_path / "interrupted"

    def stop(line):
        if line.startswith("steps"):        # logged right after the checkpoint is written
            raise Interrupt(line)

    with pytest.raises(Interrupt):
        run(load_config(path), out, log=stop)
    checkpoint = np.load(out / CHECKPOINT)
    assert int(checkpoint["level"]) == CHUNK + 1
    assert str(checkpoint["cell"]) == "rectangle"
    assert str(checkpoint["quadrature"]) == quadrature
    assert checkpoint["xi"].shape == (CHUNK + 1, A + 1, 6)
    assert not (out / "solution.nc").exists()

    # a checkpoint of the other rule is refused: its configuration differs
    other = "midpoint" if quadrature == "trapezoidal" else "trapezoidal"
    refused = tmp_path / "refused"
    refused.mkdir()
    shutil.copy(out / CHECKPOINT, refused / CHECKPOINT)
    result = CliRunner().invoke(main, ["run", str(config_file(tmp_path, other)), "--out",
                                       str(refused), "--resume"])
    assert result.exit_code == 2 and "written by another configuration" in result.output
    assert not (refused / "solution.nc").exists()

    monkeypatch.setattr("msvi.plots.plot_all", lambda dataset, folder: [])  # drawn above
    result = CliRunner().invoke(main, ["run", str(path), "--out", str(out), "--resume", "-v"])
    assert result.exit_code == 0, result.output
    assert f"resuming from {out / CHECKPOINT} at level {CHUNK + 1}" in result.output
    assert not (out / CHECKPOINT).exists()

    a, b = read_netcdf(out / "solution.nc"), read_netcdf(out_whole / "solution.nc")
    for name in VARIABLES:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["resumed_from_level"] == CHUNK + 1
