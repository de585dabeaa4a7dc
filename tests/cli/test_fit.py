"""``msvi fit`` (issue 17, item 5): identify a beam's E, G or rho from measured positions.

On data made by ``msvi run`` itself (``-m slow``: a run and two fits of the small cantilever,
about a minute each on 2 cores), the fit recovers the parameter the run was made with from a
start 20% off, from ``solution.nc`` and from a CSV of the tip; bad input exits 2 at once
naming the value (the default run), and nothing is written for it."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from test_safety import REFUSAL_S, assert_refused, invoke, wave_spec, write  # noqa: E402

from msvi.config import as_dict, builtin_config  # noqa: E402


def cantilever_spec() -> dict:
    """The rubber cantilever on a small grid: 6 elements of 0.1 m, 60 steps of 1e-4 s, the
    closed-form local solve."""
    data = as_dict(builtin_config("cantilever"))
    data["grid"].update(N=60, A=6, ds=0.1)
    data["march"].update(chunk=16, local_solve="closed-form")
    return data


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """The config and the folder of a run of the small cantilever (E = 1e6 Pa, rho = 1100)."""
    tmp = tmp_path_factory.mktemp("fit")
    config = write(tmp, cantilever_spec(), "cantilever.toml")
    result, _ = invoke("run", config, "--out", tmp / "run", "-q")
    assert result.exit_code == 0, result.output
    return config, tmp / "run"


def no_temporaries(folder: Path):
    assert not list(folder.glob(".*.tmp"))


@pytest.mark.slow
def test_fit_recovers_E_from_the_solution_of_a_run(measured, tmp_path):
    config, run = measured
    out = tmp_path / "fit"
    result, _ = invoke("fit", config, "--data", run / "solution.nc", "--params", "E",
                       "--start", "E=8e5", "--out", out)
    assert result.exit_code == 0, result.output
    assert "E    = " in result.output and "(start 800000)" in result.output
    fit = json.loads((out / "fit.json").read_text())
    assert fit["status"] == "ok" and fit["converged"] is True
    assert fit["data_kind"] == "solution" and fit["times"]["count"] == 61
    assert fit["nodes"] == list(range(7))
    entry = fit["parameters"]["E"]
    assert entry["start"] == 8e5 and entry["unit"] == "Pa"
    assert entry["estimate"] == pytest.approx(1e6, rel=1e-8)
    assert fit["residual_norm"] < 1e-12
    assert (out / "fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    no_temporaries(out)


@pytest.mark.slow
def test_fit_recovers_rho_from_a_csv_of_the_tip(measured, tmp_path):
    from msvi.fitting import tip_measurements

    config, run = measured
    csv = tip_measurements(run / "solution.nc", every=2).to_csv(tmp_path / "tip.csv")
    assert csv.read_text().startswith("t,x,y,z\n")
    out = tmp_path / "fit"
    result, _ = invoke("fit", config, "--data", csv, "--params", "rho", "--start", "rho=1320",
                       "--out", out)
    assert result.exit_code == 0, result.output
    fit = json.loads((out / "fit.json").read_text())
    assert fit["data_kind"] == "tip" and fit["nodes"] == [6] and fit["times"]["count"] == 31
    assert fit["parameters"]["rho"]["estimate"] == pytest.approx(1100.0, rel=1e-8)
    no_temporaries(out)


# -- bad input: exit 2 at once, nothing written -------------------------------------------


@pytest.fixture
def files(tmp_path):
    """A cantilever config, CSV measurements and damaged files."""
    config = write(tmp_path, cantilever_spec(), "cantilever.toml")
    good = tmp_path / "tip.csv"
    good.write_text("t,x,y,z\n0.0,0.6,0,0\n0.0001,0.6,0,-1e-6\n")
    return {
        "config": config, "good": good,
        "wave": write(tmp_path, wave_spec(), "wave.toml"),
        "space": write(tmp_path, as_dict(builtin_config("seed-beam-gentle")), "space.toml"),
        "header": _text(tmp_path / "header.csv", "time,x,y,z\n0,0,0,0\n"),
        "word": _text(tmp_path / "word.csv", "t,x,y,z\n0,0,zero,0\n"),
        "nan": _text(tmp_path / "nan.csv", "t,x,y,z\n0,0,nan,0\n"),
        "short": _text(tmp_path / "short.csv", "t,x,y,z\n0,0,0\n"),
        "empty": _text(tmp_path / "empty.csv", ""),
        "offgrid": _text(tmp_path / "offgrid.csv", "t,x,y,z\n0.00005,0,0,0\n"),
        "late": _text(tmp_path / "late.csv", "t,x,y,z\n1.0,0,0,0\n"),
        "node": _text(tmp_path / "node.csv", "t,node,x,y,z\n0,7,0,0,0\n"),
        "twice": _text(tmp_path / "twice.csv", "t,x,y,z\n0,0,0,0\n0,0,0,0\n"),
        "random": _bytes(tmp_path / "random.nc", np.random.default_rng(0).bytes(4096)),
        "txt": _text(tmp_path / "data.txt", "t,x,y,z\n"),
    }


def _text(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("config, data, extra, fragment", [
    ("config", "missing", [], "no measurement file at"),
    ("config", "txt", [], "unknown format '.txt'"),
    ("config", "random", [], "random.nc is unreadable"),
    ("config", "header", [], "the header must be 't,x,y,z'"),
    ("config", "word", [], "a value is not a number"),
    ("config", "nan", [], "the table has a non-finite value at index (0, 2)"),
    ("config", "short", [], "every row must have 4 numbers"),
    ("config", "empty", [], "holds no rows"),
    ("config", "offgrid", [], "the measured time t = 5e-05 s is not a level"),
    ("config", "late", [], "the measured time t = 1.0 s is not a level"),
    ("config", "node", [], "the measured node a = 7 is not a node"),
    ("config", "twice", [], "the measured times hold one level twice"),
    ("config", "good", ["--params", "nu"], "unknown parameter 'nu'"),
    ("config", "good", ["--params", "E E"], "give each parameter once"),
    ("config", "good", ["--start", "E=abc"], "--start takes NAME=VALUE with a number"),
    ("config", "good", ["--start", "E"], "--start takes NAME=VALUE"),
    ("config", "good", ["--start", "E=-1"], "the start value of E must be a positive number"),
    ("config", "good", ["--start", "rho=1000"], "a start value for 'rho', which is not fitted"),
    ("wave", "good", [], "msvi fit identifies beam parameters"),
    ("space", "good", [], "msvi fit fits a time march"),
])
def test_fit_refuses_bad_input_with_exit_2(files, tmp_path, config, data, extra, fragment):
    out = tmp_path / "fitout"
    data_path = files.get(data, tmp_path / "missing.nc")
    result, seconds = invoke("fit", files[config], "--data", data_path, "--out", out, *extra)
    assert_refused(result, seconds, fragment)
    assert not out.exists()


def test_fit_refuses_an_unusable_output_folder(files):
    result, seconds = invoke("fit", files["config"], "--data", files["good"], "--out",
                             "/dev/null/fit")
    assert_refused(result, seconds, "output folder /dev/null/fit", "/dev/null is not a folder")


def test_fit_needs_data(files):
    clock = time.perf_counter()
    result, _ = invoke("fit", files["config"])
    assert result.exit_code == 2 and "--data" in result.output
    assert time.perf_counter() - clock < REFUSAL_S


def test_a_netcdf_without_positions_is_refused(tmp_path, files):
    import xarray as xr

    from msvi.io.results import write_netcdf

    path = tmp_path / "other.nc"
    write_netcdf(xr.Dataset({"speed": (("time",), np.zeros(3))}, coords={"time": [0.0, 1, 2]}),
                 path)
    out = tmp_path / "fitout"
    result, seconds = invoke("fit", files["config"], "--data", path, "--out", out)
    assert_refused(result, seconds, "has no variable 'position'", "speed")
    assert not out.exists()

