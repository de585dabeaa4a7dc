"""Loads, damping and prescribed end motions in configurations: a table file against the same
table in the config, a prescribed end read from the solution.nc of a run reproducing that run,
an end moved by a file of its twists, the work and energy balance in summary.json, and bad loads
refused (exit 2) by key and row."""

from __future__ import annotations

import json

import numpy as np
import pytest
import tomli_w
import xarray as xr
from click.testing import CliRunner

from msvi.cli import main
from msvi.config import as_dict, builtin_config
from msvi.io.measurements import write_poses
from msvi.models.beam.end_motion import WindowedTwist


@pytest.fixture
def runner():
    return CliRunner()


def small_cantilever(**extra) -> dict:
    """A rubber cantilever of 6 elements at rest, the closed-form triangle step."""
    data = as_dict(builtin_config("cantilever"))
    data.update(name="loaded", gravity=[0.0, 0.0, 0.0], **extra)
    data["grid"].update(N=120, A=6, ds=0.02)
    data["march"]["local_solve"] = "closed-form"
    return data


TIP = {"node": 6, "force": [0.0, 0.0, 0.004]}
RAMP = [[0.0, 0.0], [0.006, 1.0]]


def run(runner, tmp_path, data, name):
    path = tmp_path / f"{name}.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / name
    result = runner.invoke(main, ["run", str(path), "--out", str(out), "--quiet"])
    return result, out


def test_a_table_file_and_a_table_give_the_same_run(runner, tmp_path):
    """The tip force ramped by a CSV file (``t [s], value``) and by the same rows in the
    config: the same positions to 1e-13 m; summary.json reports the work of the load and of
    the damping, which balance the change of the energy E_L to 1e-2 of the load's work
    (measured 1.9e-3: the scheme's own energy error, tested against the undamped march in
    tests/beam/test_loads.py)."""
    (tmp_path / "ramp.csv").write_text("# a ramp\nt [s],value\n0.0,0.0\n0.006,1.0\n")
    damping = {"mass": 20.0, "stiffness": 1e-5}
    inline = small_cantilever(loads={"point": [{**TIP, "table": RAMP}]}, damping=damping)
    filed = small_cantilever(loads={"point": [{**TIP, "table_file":
                                               str(tmp_path / "ramp.csv")}]},
                             damping=damping)
    results = [run(runner, tmp_path, d, n) for d, n in ((inline, "inline"), (filed, "filed"))]
    for result, _ in results:
        assert result.exit_code == 0, result.output
    (_, a), (_, b) = results
    with xr.open_dataset(a / "solution.nc") as x, xr.open_dataset(b / "solution.nc") as y:
        assert np.abs(x["position"].values - y["position"].values).max() <= 1e-13
        assert np.abs(x["position"].values[-1, -1] - x["position"].values[0, -1]).max() >= 1e-6
    summary = json.loads((a / "summary.json").read_text())
    assert summary["status"] == "ok"
    assert summary["loads_work_J"] > 0 and summary["damping_work_J"] < 0
    assert summary["energy_balance_residual_J"] <= 1e-2 * summary["loads_work_J"]


def test_a_prescribed_end_read_from_a_solution_reproduces_its_run(runner, tmp_path):
    """A free beam (the free-beam scenario's shape and spin, 6 elements, 60 steps) writes
    solution.nc; the same beam with its end a = 0 prescribed by that file's first node
    (``sides.left = "prescribed"``) is the same run: every position to 1e-12 m."""
    free = as_dict(builtin_config("free-beam"))
    free["grid"].update(N=60, A=6, ds=0.05)
    free["march"]["local_solve"] = "closed-form"
    result, out = run(runner, tmp_path, free, "free")
    assert result.exit_code == 0, result.output
    driven = {**free, "sides": {"left": "prescribed",
                                "left_motion": str(out / "solution.nc"),
                                "right": "natural"}}
    result, again = run(runner, tmp_path, driven, "driven")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out / "solution.nc") as x, xr.open_dataset(again / "solution.nc") as y:
        difference = np.abs(x["position"].values - y["position"].values).max()
        motion = np.abs(x["position"].values[-1] - x["position"].values[0]).max()
    assert difference <= 1e-12 and motion >= 1e-3


def test_a_clamped_end_does_not_move_with_the_initial_velocity(runner, tmp_path):
    """The small cantilever released with a uniform initial velocity (0.01 m/s along d_2):
    its clamped node a = 0 stays at its pose of level 0 at every level, level 1 included
    (the velocity moves the other nodes), bit for bit."""
    data = small_cantilever()
    data["initial"]["velocity"] = [0.0, 0.0, 0.0, 0.0, 0.01, 0.0]
    result, out = run(runner, tmp_path, data, "moving")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out / "solution.nc") as ds:
        r = ds["position"].transpose("time", "node", "component").values
        R = ds["rotation"].transpose("time", "node", "component", "frame").values
    assert np.array_equal(r[:, 0], np.broadcast_to(r[0, 0], r[:, 0].shape))
    assert np.array_equal(R[:, 0], np.broadcast_to(R[0, 0], R[:, 0].shape))
    assert np.abs(r[1, -1] - r[0, -1]).max() >= 0.5 * 0.01 * data["grid"]["dt"]


def test_a_prescribed_end_given_by_its_twists_follows_their_integral(runner, tmp_path):
    """The free beam of the solution.nc test above with its end a = 0 moved by a twist CSV
    file of the constant body twist ξ (``t [s], omega1 [1/s], ..., v3 [m/s]``): the end node of
    solution.nc is g_0(0) exp(t ξ) at every level, to 1e-13 (the twist is integrated from the
    end's pose in the first level, and level 1 takes the end's pose from it). A bad unit in
    the file, and a file of poses that starts 1 cm from the beam's end, exit 2 naming the
    key."""
    free = as_dict(builtin_config("free-beam"))
    free["grid"].update(N=60, A=6, ds=0.05)
    free["march"]["local_solve"] = "closed-form"
    xi = np.array([0.0, 20.0, 0.0, 1.0, 0.0, 0.5])
    t = np.linspace(0.0, 0.01, 11)
    header = "t [s],omega1 [1/s],omega2 [1/s],omega3 [1/s],v1 [m/s],v2 [m/s],v3 [m/s]"
    rows = [",".join(repr(float(v)) for v in (tk, *xi)) for tk in t]
    (tmp_path / "twist.csv").write_text("\n".join([header, *rows]) + "\n")
    driven = {**free, "sides": {"left": "prescribed", "left_motion": str(tmp_path / "twist.csv"),
                                "right": "natural"}}
    result, out = run(runner, tmp_path, driven, "twisted")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out / "solution.nc") as ds:
        time = ds["time"].values
        g = np.zeros((time.size, 4, 4))
        g[:, :3, :3] = ds["rotation"].transpose("time", "node", "component", "frame").values[:, 0]
        g[:, :3, 3] = ds["position"].transpose("time", "node", "component").values[:, 0]
        g[:, 3, 3] = 1.0
    exact = g[0] @ WindowedTwist(tuple(xi), 1.0, "none").poses(time - time[0])
    assert np.abs(g - exact).max() <= 1e-13
    assert np.abs(g[-1, :3, 3] - g[0, :3, 3]).max() >= 5e-3           # the end moved
    (tmp_path / "deg.csv").write_text("\n".join([header.replace("[1/s]", "[deg/s]"), *rows]))
    driven["sides"]["left_motion"] = str(tmp_path / "deg.csv")
    result, out = run(runner, tmp_path, driven, "bad")
    assert result.exit_code == 2, result.output
    assert "sides.left_motion: " in result.output and \
        "column omega1 is in [deg/s]; give it in [1/s]" in result.output, result.output
    assert not out.exists()
    # a file of poses that does not start where the beam does: the end would jump
    shifted = exact.copy()
    shifted[:, 0, 3] += 0.01
    write_poses(tmp_path / "shifted.csv", time, shifted[:, None])
    driven["sides"]["left_motion"] = str(tmp_path / "shifted.csv")
    result, out = run(runner, tmp_path, driven, "bad")
    assert result.exit_code == 2, result.output
    assert "sides.left_motion: the motion starts 0.01 " in result.output, result.output
    assert not out.exists()


@pytest.mark.parametrize("edit, key, reason", [
    (lambda d: d.update(loads={"point": [{**TIP, "node": 7}]}), "loads.point.0.node",
     "node 7 is beyond the last node A = 6"),
    (lambda d: d.update(loads={"point": [{**TIP, "node": 0}]}), "loads.point.0.node",
     "node 0 is clamped"),
    (lambda d: d.update(loads={"point": [{**TIP, "table": [[0.0, 0.0], [0.1, 1.0],
                                                            [0.1, 2.0]]}]}),
     "loads.point.0.table", "row 2 (from 0): the times must increase strictly"),
    (lambda d: d.update(loads={"point": [{**TIP, "table": [[0.0, 0.0], [0.1, float("nan")]]}]}),
     "loads.point.0.table.1.1", "finite number"),
    (lambda d: d.update(loads={"distributed": [{"force": [0.0, 1.0]}]}),
     "loads.distributed.0.force", "at least 3"),
    (lambda d: d.update(damping={"mass": -1.0}), "damping.mass", "greater than or equal to 0"),
    (lambda d: d.update(loads={"point": [{**TIP, "frame": "lab"}]}), "loads.point.0.frame",
     "'spatial' or 'body'"),
])
def test_bad_loads_exit_2_naming_the_key_and_the_row(runner, tmp_path, edit, key, reason):
    data = small_cantilever()
    edit(data)
    result, out = run(runner, tmp_path, data, "bad")
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert "\n" not in line and "Traceback" not in result.output
    assert key in line and reason in line, line
    assert not out.exists()


@pytest.mark.parametrize("text, reason", [
    ("t [s],amplitude\n0,0\n1,1\n", "missing column value (the header has t, amplitude)"),
    ("t [ms],value\n0,0\n1,1\n", "column t is in [ms]; give it in [s]"),
    ("t,value\n0,0\n1,nan\n", "row 2, column value: not a finite number"),
    ("t,value\n0,0\n0,1\n", "row 2, column t: the times must increase"),
])
def test_bad_table_files_exit_2_naming_the_key_the_row_and_the_column(runner, tmp_path, text,
                                                                      reason):
    (tmp_path / "table.csv").write_text(text)
    data = small_cantilever(loads={"point": [{**TIP, "table_file":
                                              str(tmp_path / "table.csv")}]})
    result, _ = run(runner, tmp_path, data, "bad")
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert "loads.point.0.table_file: " in line and reason in line, line


def test_a_static_scenario_runs_and_writes_its_equilibrium(runner, tmp_path):
    """`msvi run static-cantilever` (steel, 80 elements, gravity and FL²/EI = 5 at the tip, 4
    load steps): exit 0, summary.json with the tip of the library's own solve to 1e-12 m,
    equilibrium.nc with the four load steps, and its figure, which `msvi plot` redraws."""
    from msvi.models.beam.scenarios import SCENARIOS

    out = tmp_path / "static"
    result = runner.invoke(main, ["run", "static-cantilever", "--out", str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["load_factors"] == [0.25, 0.5, 0.75, 1.0]
    direct = SCENARIOS["static-cantilever"].equilibrium()
    assert np.abs(np.asarray(summary["tip_position_m"]) - direct.tip).max() <= 1e-12
    assert summary["largest_newton_residual"] <= 1e-12
    assert summary["tip_displacement_m"][2] <= -0.3           # a large deflection, downwards
    with xr.open_dataset(out / "equilibrium.nc") as ds:
        assert ds.sizes["load_step"] == 4
        np.testing.assert_array_equal(ds["position"].values[-1], direct.g[:, :3, 3])
    assert (out / "equilibrium.png").stat().st_size > 10_000
    (out / "equilibrium.png").unlink()
    redrawn = runner.invoke(main, ["plot", str(out)])
    assert redrawn.exit_code == 0, redrawn.output
    assert (out / "equilibrium.png").stat().st_size > 10_000


@pytest.mark.parametrize("edit, reason", [
    (lambda d: d["loads"]["point"][0].update(table=RAMP),
     "loads.point.0: a static solve takes constant loads"),
    (lambda d: d.update(damping={"mass": 1.0}), "a static equilibrium does not depend on"),
    (lambda d: d["sides"].update(left="natural"), "a static solve is of a cantilever"),
    (lambda d: d["initial"].update(velocity=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
     "from the straight beam at rest"),
])
def test_bad_static_configs_exit_2(runner, tmp_path, edit, reason):
    data = as_dict(builtin_config("static-cantilever"))
    edit(data)
    result, out = run(runner, tmp_path, data, "bad")
    assert result.exit_code == 2, result.output
    assert reason in result.output and "Traceback" not in result.output, result.output
    assert not out.exists()
