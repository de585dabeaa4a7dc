"""A run killed during time stepping and resumed with --resume ends where an uninterrupted
run ends (to 1e-12; in fact bit for bit: the resumed march repeats the same operations)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import tomli_w
from click.testing import CliRunner

from msvi.cli import main
from msvi.config import as_dict, builtin_config
from msvi.io.results import read_netcdf

COMMAND = [sys.executable, "-c", "from msvi.cli import main; main()"]


def config_file(tmp_path):
    data = as_dict(builtin_config("free-beam"))
    data["name"] = "long-free-beam"
    data["grid"].update(N=3000, A=6, ds=0.12)
    data["march"]["chunk"] = 50
    path = tmp_path / "long.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_killed_run_resumes_to_the_uninterrupted_final_state(tmp_path, monkeypatch):
    path = config_file(tmp_path)
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    # the figures of this beam are drawn and checked by test_config.py and test_cli.py; here
    # only the solution files are compared
    monkeypatch.setattr("msvi.plots.plot_all", lambda dataset, folder: [])
    runner = CliRunner()
    # the uninterrupted run first: the march it compiles is in the run's compilation cache
    # when the subprocess below starts, so that its first checkpoint comes sooner
    uninterrupted = runner.invoke(main, ["run", str(path), "--out", str(whole), "--quiet"])
    assert uninterrupted.exit_code == 0, uninterrupted.output

    proc = subprocess.Popen([*COMMAND, "run", str(path), "--out", str(killed), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    checkpoint = killed / "checkpoint.npz"
    deadline = time.monotonic() + 300
    while not checkpoint.exists():
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "no checkpoint written in 300 s"
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)           # killed mid-march, without any clean-up
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "solution.nc").exists()
    level = int(np.load(checkpoint)["level"])
    assert 1 < level < 3000

    resumed = runner.invoke(main, ["run", str(path), "--out", str(killed), "--resume", "-v"])
    assert resumed.exit_code == 0, resumed.output
    assert "resuming from" in resumed.output
    assert not checkpoint.exists()              # removed once the run completed

    a, b = read_netcdf(killed / "solution.nc"), read_netcdf(whole / "solution.nc")
    for name in ("position", "rotation", "xi"):
        scale = np.abs(b[name].values).max()
        assert np.abs(a[name].values - b[name].values).max() <= 1e-12 * scale, name
    summary = json.loads((killed / "summary.json").read_text())
    assert summary["resumed_from_level"] >= level and summary["status"] == "ok"


def test_resume_refuses_a_checkpoint_of_another_config(tmp_path):
    from msvi.config import build, load_config, to_toml
    from msvi.io.checkpoint import write_checkpoint

    path = config_file(tmp_path)
    config = load_config(path)
    scenario = build(config.model_copy(update={"grid": config.grid.model_copy(update={"N": 30})}))
    states = []
    scenario.run(chunk=10, on_chunk=states.append)
    out = tmp_path / "out"
    write_checkpoint(out / "checkpoint.npz", states[0], to_toml(config), "0")
    path.write_text(path.read_text().replace("dt = 0.0001", "dt = 0.0002"))
    result = CliRunner().invoke(main, ["run", str(path), "--out", str(out), "--resume"])
    assert result.exit_code == 2 and "written by another configuration" in result.output
    assert not (out / "solution.nc").exists()
