"""The seed's Sec. 5 end to end (docs/beam.md, "Reconstruction from one end"): the default
``msvi run`` (a driven steel beam, its truth by time stepping, the reconstruction by space
stepping from the measured end), the replay of its measurements, the amplification of
measurement noise against the stability prediction, and bad measurement files."""

import json
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from click.testing import CliRunner

from msvi.cli import main
from msvi.io.results import read_netcdf
from msvi.models.beam.reconstruction import Measurements, add_noise, reconstruct
from msvi.models.beam.scenarios import measurements_from_file, scenario


def command(args, env):
    """``msvi ARGS`` in a process of its own with the environment ``env``: ``exit_code`` and
    ``output`` (stdout and stderr)."""
    done = subprocess.run([sys.executable, "-c", "from msvi.cli import main; main()", *args],
                          env=env, capture_output=True, text=True, check=False)
    return SimpleNamespace(exit_code=done.returncode, output=done.stdout + done.stderr)


@pytest.fixture(scope="module")
def seed_run(tmp_path_factory, default_compiler_environment):
    """The README's main command, ``msvi run`` with no argument, run once for the module: in a
    process of its own compiled at XLA's defaults (its marches are run-time bound,
    tests/conftest.py)."""
    out = tmp_path_factory.mktemp("seed") / "seed-beam"
    return command(["run", "--out", str(out)], default_compiler_environment), out


def test_the_main_command_completes_the_seed_problem(seed_run):
    """Exit 0, all 41 slices s = 0 .. 0.8 m at the 51 times 0 .. 2 s; J_N constant along the
    beam to 1e-12 and the covariant Noether sums below 1e-10; the reconstruction
    follows the truth; the figures of the seed's Figs. 4, 6, 7 are written."""
    result, out = seed_run
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"] == "seed-beam" and summary["status"] == "ok"
    assert summary["steps_computed"] == 39 and summary["stability"]["verdict"] == "stable"
    ds = read_netcdf(out / "solution.nc")
    assert ds.sizes["node"] == 41 and ds.sizes["time"] == 51
    assert float(ds["time"][-1]) == pytest.approx(2.0)
    # (must-show 1) J_N along the beam to 1e-12 of its terms and the covariant Noether sum
    # below 1e-10: the march carries the strain as its deviation η - E6 (an axial strain of
    # 1e-8, held as η_3 = 1 + ε, would carry E A 2^-53 of rounding in every axial force and
    # leave J_N at 1e-8)
    assert summary["momentum_map_drift"] <= 1e-12
    assert summary["noether_residual"] <= 1e-10
    truth = summary["truth"]
    assert truth["dt"] <= truth["explicit_bound_dt"] and truth["steps"] % 50 == 0
    error = summary["reconstruction_error"]
    assert error["slices_compared"] == 40
    assert error["largest_position_m"] < 1e-6 and error["largest_rotation_rad"] < 1e-5
    for name in ("trajectories.png", "snapshots.png", "space_energy_momentum.png",
                 "reconstruction_error.png", "truth.nc", "measurements.csv"):
        assert (out / name).exists(), name
    assert read_netcdf(out / "truth.nc").sizes["node"] == 41


def test_the_written_measurements_replay_the_run(seed_run, tmp_path,
                                                 default_compiler_environment):
    """``msvi reconstruct --data measurements.csv`` marches from the written measurements (17
    digits): the same slices, bit for bit (compiled as the run was, at XLA's defaults)."""
    _, out = seed_run
    again = tmp_path / "again"
    result = command(["reconstruct", "--data", str(out / "measurements.csv"), "--out",
                      str(again)], default_compiler_environment)
    assert result.exit_code == 0, result.output
    assert "predicted stability" in result.output and "growth factor G" in result.output
    first = read_netcdf(out / "solution.nc")
    second = read_netcdf(again / "solution.nc")
    assert np.array_equal(first["position"].values, second["position"].values)
    assert np.array_equal(first["rotation"].values, second["rotation"].values)
    assert "reconstruction_error" not in json.loads((again / "summary.json").read_text())


def test_measurement_noise_grows_as_the_stability_prediction_says(seed_run):
    """Position noise of σ = 1e-10, 1e-9, 1e-8 m (10 seeds each) on the measured end: the
    largest free-end error, averaged over the seeds, is linear in σ (the march is linear in
    so small a perturbation) and within a factor of 10 of σ G, G the growth factor that the
    stability prediction of the grid gives (docs/stability.md)."""
    _, out = seed_run
    summary = json.loads((out / "summary.json").read_text())
    G = summary["stability"]["amplification"]
    sc = scenario("seed-beam")
    data = measurements_from_file(str(out / "measurements.csv"), sc.grid)
    truth = read_netcdf(out / "truth.nc")["position"].values[:, -1]        # the free end
    mean = {}
    for sigma in (1e-10, 1e-9, 1e-8):
        errors = []
        for seed in range(10):
            noisy = add_noise(data, sc.grid.ds, position=sigma, seed=seed)
            rec = reconstruct(sc.beam, sc.grid, noisy)
            assert rec.completed, rec.failure
            errors.append(np.linalg.norm(rec.g[:, -1, :3, 3] - truth, axis=-1).max())
        mean[sigma] = float(np.mean(errors))
        assert 0.1 <= mean[sigma] / (sigma * G) <= 10, (sigma, mean[sigma], G)
    assert mean[1e-9] / mean[1e-10] == pytest.approx(10, rel=0.05)
    assert mean[1e-8] / mean[1e-9] == pytest.approx(10, rel=0.05)


def _write(path, text):
    path.write_text(text)
    return path


@pytest.fixture()
def good_csv(tmp_path):
    """Measurements on the seed's grid: the end and the section at s = Δs at rest, straight."""
    sc = scenario("seed-beam")
    t = sc.grid.t0 + sc.grid.dt * np.arange(sc.grid.N + 1)
    g = np.tile(np.eye(4), (t.size, 2, 1, 1))
    g[:, 1, 2, 3] = sc.grid.ds
    from msvi.io.measurements import write_poses

    return write_poses(tmp_path / "m.csv", t, g)


@pytest.mark.parametrize("edit, message", [
    (lambda h, rows: (h[:-1], [r[:-1] for r in rows]), "missing column R1_33"),
    (lambda h, rows: (h, rows[:5] + [[rows[4][0]] + rows[5][1:]] + rows[6:]),
     "row 6, column t: the times must increase"),
    (lambda h, rows: (h, rows[:7] + [rows[7][:3] + ["NaN"] + rows[7][4:]] + rows[8:]),
     "row 8, column z0: not a finite number"),
    (lambda h, rows: (h, rows[:2] + [rows[2][:17] + ["2.0"] + rows[2][18:]] + rows[3:]),
     "row 3: R1 is not a rotation"),
    (lambda h, rows: (h, [[f"{0.05 * k!r}"] + r[1:] for k, r in enumerate(rows)]),
     r"row 2, column t: t = 0.05 but the grid's time t_1 = t0 \+ 1 dt = 0.04"),
    (lambda h, rows: (h, rows[:-1]), "50 rows of times; the grid .* needs N \\+ 1 = 51"),
])
def test_bad_measurement_files_exit_2_naming_the_row_and_the_column(tmp_path, good_csv, edit,
                                                                     message):
    lines = good_csv.read_text().splitlines()
    header, rows = edit(lines[0].split(","), [line.split(",") for line in lines[1:]])
    bad = _write(tmp_path / "bad.csv", "\n".join(",".join(r) for r in [header, *rows]) + "\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["reconstruct", "--data", str(bad), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "bad.csv" in result.output
    import re

    assert re.search(message, result.output), result.output
    assert not out.exists()
    assert "Traceback" not in result.output


def test_the_good_file_is_read_as_it_was_written(good_csv):
    sc = scenario("seed-beam")
    data = measurements_from_file(str(good_csv), sc.grid)
    assert isinstance(data, Measurements) and data.g0.shape == (51, 4, 4)
    assert np.array_equal(data.g1[:, 2, 3], np.full(51, sc.grid.ds))
