"""A run killed (SIGKILL) while it writes its outputs into a folder that holds an older complete
run: afterwards every file there opens and is either the old run's or the new run's, and the
next run removes the temporaries of the killed writes (issue 20, docs/safety.md).

The child process is ``msvi.runner.run`` with a hook that kills it at one point of the
writer: in the middle of the HDF5 writes that make ``solution.nc`` (in memory, then written
to its temporary), before or after the ``fsync`` of a temporary, before or after the
``os.replace`` of one output. A handful of points run by
default; ``-m slow`` runs every point of each kind."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from msvi.config import as_dict, builtin_config, load_config
from msvi.io.results import read_netcdf
from msvi.runner import run

CHILD = textwrap.dedent("""
    import os, signal, sys
    point, count, config, out = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    calls = [0]

    def die():
        os.kill(os.getpid(), signal.SIGKILL)

    def hook(name, real, before):
        def wrapped(*args, **kwargs):
            calls[0] += 1
            if before and calls[0] == count:
                die()
            result = real(*args, **kwargs)
            if not before and calls[0] == count:
                die()
            return result
        return wrapped

    kind, _, when = point.partition("-")
    if kind == "replace":
        os.replace = hook("replace", os.replace, when == "before")
    elif kind == "fsync":
        os.fsync = hook("fsync", os.fsync, when == "before")
    elif kind == "hdf5":
        import h5py
        h5py.Dataset.__setitem__ = hook("hdf5", h5py.Dataset.__setitem__, False)
    from msvi.config import load_config
    from msvi.runner import run
    run(load_config(config), out)
    print("completed")
""")

OUTPUTS = ("solution.nc", "summary.json", "spacetime.png", "energy_error.png")


def spec(centre: float) -> dict:
    data = as_dict(builtin_config("wave"))
    data["grid"].update(N=40, A=20, dt=0.05, ds=0.05)
    data["initial"]["centre"] = centre
    return data


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The configs of the old and the new run, and a complete folder of each."""
    tmp = tmp_path_factory.mktemp("kill")
    made = {}
    for which, centre in (("old", 0.5), ("new", 0.6)):
        config = tmp / f"{which}.toml"
        config.write_text(tomli_w.dumps({**spec(centre), "name": "wave"}))
        folder = tmp / which
        assert run(load_config(config), folder).status == "ok"
        made[which] = (config, folder)
    return tmp, made


def contents(folder: Path) -> dict:
    """What each output holds, in a form that compares equal between equal runs."""
    import matplotlib.image

    out = {}
    ds = read_netcdf(folder / "solution.nc")
    out["solution.nc"] = (ds.attrs["config_toml"], ds["phi"].values.tobytes())
    summary = json.loads((folder / "summary.json").read_text())
    summary.pop("wall_time_s")
    out["summary.json"] = json.dumps(summary, sort_keys=True)
    for name in OUTPUTS[2:]:
        out[name] = matplotlib.image.imread(folder / name).tobytes()
    return out


def kill_at(runs, point: str, count: int, tmp_path: Path) -> Path:
    tmp, made = runs
    folder = tmp_path / "run"
    shutil.copytree(made["old"][1], folder)
    child = subprocess.run([sys.executable, "-c", CHILD, point, str(count),
                            str(made["new"][0]), str(folder)],
                           capture_output=True, text=True, timeout=300)
    assert child.returncode == -signal.SIGKILL, (child.returncode, child.stdout, child.stderr)
    return folder


def check_old_or_new(runs, folder: Path):
    _, made = runs
    old, new = contents(made["old"][1]), contents(made["new"][1])
    assert old["solution.nc"] != new["solution.nc"]
    now = contents(folder)          # every output opens (read_netcdf, json, imread)
    versions = {name: ("old" if now[name] == old[name] else
                       "new" if now[name] == new[name] else "neither") for name in OUTPUTS}
    assert "neither" not in versions.values(), versions
    return versions


def check_next_run_cleans(runs, folder: Path):
    _, made = runs
    assert run(load_config(made["new"][0]), folder).status == "ok"
    assert not list(folder.rglob(".*.tmp"))
    assert check_old_or_new(runs, folder) == dict.fromkeys(OUTPUTS, "new")


# the outputs are replaced in the order solution.nc, spacetime.png, energy_error.png,
# summary.json; each atomic write fsyncs its temporary, then its folder after the rename
DEFAULT_POINTS = [("hdf5", 1), ("fsync-before", 1), ("replace-before", 1), ("replace-after", 1),
                  ("replace-after", 3)]
ALL_POINTS = ([("hdf5", k) for k in (1, 2, 3)] + [("fsync-before", k) for k in range(1, 9)]
              + [(f"replace-{w}", k) for w in ("before", "after") for k in range(1, 5)])


def _kill_case(runs, point, count, tmp_path):
    folder = kill_at(runs, point, count, tmp_path)
    versions = check_old_or_new(runs, folder)
    if point == "hdf5":      # killed while the new solution.nc is made (in memory)
        assert versions == dict.fromkeys(OUTPUTS, "old")
    if point == "fsync-before" and count == 1:
        # killed with the new solution.nc written to its temporary, before its fsync: the
        # old one is intact and the temporary is left for the next run to remove
        assert versions == dict.fromkeys(OUTPUTS, "old")
        assert list(folder.glob(".solution.nc.*.tmp"))
    if point == "replace-after" and count == 1:
        assert versions["solution.nc"] == "new" and versions["summary.json"] == "old"
    check_next_run_cleans(runs, folder)


@pytest.mark.parametrize("point, count", DEFAULT_POINTS)
def test_a_kill_during_the_writes_leaves_old_or_new_files(runs, point, count, tmp_path):
    _kill_case(runs, point, count, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("point, count", [p for p in ALL_POINTS if p not in DEFAULT_POINTS])
def test_a_kill_at_every_point_of_the_writes_leaves_old_or_new_files(runs, point, count,
                                                                     tmp_path):
    _kill_case(runs, point, count, tmp_path)


def test_the_kill_points_are_reached_in_the_order_described(runs, tmp_path):
    """Past the last replace (4 outputs) the child completes: the points above are inside."""
    tmp, made = runs
    folder = tmp_path / "run"
    shutil.copytree(made["old"][1], folder)
    child = subprocess.run([sys.executable, "-c", CHILD, "replace-before", "5",
                            str(made["new"][0]), str(folder)],
                           capture_output=True, text=True, timeout=300)
    assert child.returncode == 0 and "completed" in child.stdout, child.stderr
    assert check_old_or_new(runs, folder) == dict.fromkeys(OUTPUTS, "new")
    assert np.array_equal(read_netcdf(folder / "solution.nc")["phi"].values,
                          read_netcdf(made["new"][1] / "solution.nc")["phi"].values)
