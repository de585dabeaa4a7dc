"""Never silently wrong (issue 20), the command line: refusals before any computation (exit 2,
one line naming the key or path, no folder created, in well under 5 s), the stability check
of ``msvi run`` and ``--force``, non-finite results, the output folder's lock and stale
temporaries, damaged checkpoints, and bad input to ``msvi show``, ``plot``, ``verify`` and
``stability predict`` (docs/safety.md)."""

from __future__ import annotations

import fcntl
import json
import math
import os
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from msvi.cli import main
from msvi.config import as_dict, builtin_config
from msvi.io.results import read_netcdf

#: every refusal of bad input comes back within this many seconds (issue 20)
REFUSAL_S = 5.0


def wave_spec(**grid) -> dict:
    """The wave scenario on a small grid, c dt/ds = 1 (stable), exact sides."""
    data = as_dict(builtin_config("wave"))
    data["grid"].update({"N": 40, "A": 20, "dt": 0.05, "ds": 0.05, **grid})
    return data


def beam_spec(**grid) -> dict:
    """The free rubber beam on a tiny grid (4 elements, 12 steps, chunks of 4)."""
    data = as_dict(builtin_config("free-beam"))
    data["grid"].update({"N": 12, "A": 4, "ds": 0.2, **grid})
    data["march"]["chunk"] = 4
    return data


def write(tmp_path: Path, data: dict, name: str = "c.toml") -> Path:
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def invoke(*args) -> tuple:
    """``(result, seconds)`` of ``msvi ARGS`` in this process."""
    clock = time.perf_counter()
    result = CliRunner().invoke(main, [str(a) for a in args])
    return result, time.perf_counter() - clock


def assert_refused(result, seconds, *fragments):
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    for fragment in fragments:
        assert fragment in result.output, result.output
    assert seconds < REFUSAL_S


def no_nonfinite_written(folder: Path):
    """summary.json is strict JSON (no NaN/Infinity) and solution.nc holds finite floats."""
    json.loads((folder / "summary.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"summary.json holds {c}"))
    if (folder / "solution.nc").exists():
        ds = read_netcdf(folder / "solution.nc")
        for name, var in ds.data_vars.items():
            if np.issubdtype(var.dtype, np.floating):
                assert np.isfinite(var.values).all(), name


# -- refusals of msvi run -------------------------------------------------------------------


@pytest.mark.parametrize("edit, fragments", [
    (lambda d: d.update(name="../escaped"), ["name: must be a plain folder name", "'../escaped'"]),
    (lambda d: d.update(name="/tmp/absolute"), ["name: must be a plain folder name"]),
    (lambda d: d["grid"].update(t0=1.7e308), ["grid: t0 + N dt", "overflow"]),
    (lambda d: d["grid"].update(ds=1e308), ["grid: s0 + A ds", "overflow"]),
    (lambda d: d["grid"].update(t0=1e15, dt=1e-3), ["grid: dt = 0.001 is below the resolution"]),
    (lambda d: d["grid"].update(dt="0.1"), ["grid.dt: Input should be a valid number", "'0.1'"]),
    (lambda d: d["field"].update(c="2"), ["field.c: Input should be a valid number"]),
])
def test_bad_scalar_configs_are_refused_before_anything_is_made(tmp_path, monkeypatch, edit,
                                                                fragments):
    monkeypatch.chdir(tmp_path)            # no --out: the name decides the folder
    data = wave_spec()
    edit(data)
    result, seconds = invoke("run", write(tmp_path, data))
    assert_refused(result, seconds, *fragments)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]   # no folder created
    assert not Path("/tmp/absolute").exists()
    assert "RuntimeWarning" not in result.output and "overflow encountered" not in result.output


@pytest.mark.parametrize("edit, fragments", [
    (lambda d: d["initial"].update(strain=[0, 0, 0, 0, 0, -1.0]),
     ["Gamma3 = strain[5] must be > 0", "-1.0"]),
    (lambda d: d["initial"].update(strain=[0, 0, 0, 0, 0, 0.0]), ["Gamma3"]),
    (lambda d: d["initial"].update(strain=[20.0, 0, 0, 0, 0, 1.0]),
     ["ds |Omega| = 4 rad per element"]),
    (lambda d: d["initial"].update(velocity=[4e4, 0, 0, 0, 0, 0]), ["dt |omega| = 4 rad per step"]),
    (lambda d: d["section"].update(side=1e-300), ["side must lie in", "1e-300"]),
    (lambda d: d["section"].update(side=1e308), ["side must lie in"]),
    (lambda d: d["material"].update(nu="0.3"), ["material.nu"]),
    (lambda d: d.update(gravity=["0", 0, 0]), ["gravity.0"]),
])
def test_inadmissible_beam_input_is_refused(tmp_path, edit, fragments):
    data = beam_spec()
    edit(data)
    out = tmp_path / "out"
    result, seconds = invoke("run", write(tmp_path, data), "--out", out)
    assert_refused(result, seconds, *fragments)
    assert not out.exists()


def test_deeply_nested_or_huge_toml_is_refused(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 30000 + "]" * 30000 + "\n")
    result, seconds = invoke("run", deep, "--out", tmp_path / "o")
    assert_refused(result, seconds, "deep.toml: nested")
    huge = tmp_path / "huge.toml"
    huge.write_text("# " + "x" * (1 << 21) + "\n")
    result, seconds = invoke("run", huge, "--out", tmp_path / "o")
    assert_refused(result, seconds, "a configuration has at most 1048576 bytes")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("grid, key", [({"N": 10**9}, "grid.N"), ({"A": 10**8, "ds": 1e-6}, "grid.A")])
def test_a_run_that_needs_more_memory_than_there_is_is_refused_at_once(tmp_path, grid, key):
    out = tmp_path / "out"
    result, seconds = invoke("run", write(tmp_path, wave_spec(**grid)), "--out", out)
    assert_refused(result, seconds, "the run needs about", "of memory", "are available",
                   "reduce grid.N (a shorter run)", key)
    assert not out.exists()


def test_memory_estimate_counts_every_kept_node():
    from msvi.config import parse_config
    from msvi.safety import BASE_MEMORY, InputError, check_memory, memory_estimate

    config = parse_config(wave_spec(N=999, A=99))
    estimate = memory_estimate(config)
    assert estimate["nodes"] == 1000 * 100
    assert estimate["memory"] == BASE_MEMORY + 1000 * 100 * estimate["bytes_per_node"]
    with pytest.raises(InputError, match=r"needs about 1\.0\d GiB .*1000 x 100 nodes"):
        check_memory(config, available=BASE_MEMORY)
    assert check_memory(config, available=2 * estimate["memory"]) == estimate


@pytest.mark.parametrize("out, fragment", [
    ("/dev/null/x", "/dev/null is not a folder"),
    ("/proc/msvi-out", ""),    # refused for its 0 bytes free, or as not creatable
])
def test_unusable_output_folders_are_refused_before_computing(tmp_path, out, fragment):
    result, seconds = invoke("run", write(tmp_path, wave_spec()), "--out", out)
    assert_refused(result, seconds, f"output folder {out}", fragment)


def test_an_output_path_that_is_a_file_or_has_no_room_is_refused(tmp_path):
    from msvi.safety import InputError, OutputFolder

    afile = tmp_path / "afile"
    afile.write_text("x")
    result, seconds = invoke("run", write(tmp_path, wave_spec()), "--out", afile)
    assert_refused(result, seconds, "is a file")
    with pytest.raises(InputError, match="needs about 1 PiB|needs about 1.02e\\+03 TiB"):
        OutputFolder(tmp_path / "new", disk=1 << 50).open()
    assert not (tmp_path / "new").exists()


# -- stability before the run ---------------------------------------------------------------


def test_an_unstable_time_march_is_refused_with_the_prediction(tmp_path):
    """The wave at c dt/ds = 2 (its time march's Courant bound is 1): refused, with the
    amplification, the bound and a step predicted stable; no folder."""
    out = tmp_path / "out"
    data = wave_spec(dt=0.1)
    result, seconds = invoke("run", write(tmp_path, data), "--out", out)
    assert_refused(result, seconds, "predicted unstable", "bound K = 1e+06", "Courant numbers c 2",
                   "grid.dt = 0.05 and N = 80 for the same duration is predicted stable",
                   "--force")
    assert not out.exists()


@pytest.mark.parametrize("ratio", [1.05, 3.0])
def test_time_marches_beyond_the_courant_bound_are_refused(tmp_path, ratio):
    result, seconds = invoke("run", write(tmp_path, wave_spec(dt=0.05 * ratio)),
                             "--out", tmp_path / "out")
    assert_refused(result, seconds, "predicted unstable", f"Courant numbers c {ratio:.4g}")


def test_an_unstable_space_march_is_refused(tmp_path):
    """Space stepping at c dt/ds = 0.5 (stable only for c dt >= ds)."""
    data = wave_spec(dt=0.025, N=20, A=40)
    data["march"]["direction"] = "space"
    data["sides"] = {"initial": "exact", "final": "exact"}
    result, seconds = invoke("run", write(tmp_path, data), "--out", tmp_path / "out")
    assert_refused(result, seconds, "predicted unstable", "space steps")


def test_force_runs_it_and_records_the_prediction(tmp_path):
    """c dt/ds = 1.05 on 40 steps: predicted unstable; forced, it runs (and stays within the
    growth bound of its data: tests/cli/test_run_checks.py) and records the prediction."""
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, wave_spec(dt=0.0525)), "--out", out, "--force")
    assert result.exit_code == 0, result.output
    assert "--force: ran a march predicted unstable (G = " in result.output
    summary = json.loads((out / "summary.json").read_text())
    stability = summary["stability"]
    assert stability["verdict"] == "unstable" and stability["forced"] is True
    assert stability["courant"] == {"c": pytest.approx(1.05)}
    assert stability["log10_amplification"] > 6
    no_nonfinite_written(out)


def test_a_stable_run_records_its_prediction(tmp_path):
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, wave_spec()), "--out", out, "-q")
    assert result.exit_code == 0, result.output
    stability = json.loads((out / "summary.json").read_text())["stability"]
    assert stability["verdict"] == "stable" and stability["forced"] is False
    assert stability["log10_amplification"] <= 6 and stability["method"] == "sampled"


def test_the_library_check_on_a_users_own_grid():
    from msvi.stability import Problem, predict, stability_check

    for r, verdict in ((0.999, "stable"), (1.05, "unstable"), (2.0, "unstable")):
        p = Problem("wave", "time", dt=0.05 * r, ds=0.05, N=100, A=40)
        quick = stability_check(p)
        assert quick.verdict == verdict == predict(p).verdict
        assert quick.log10_amplification == pytest.approx(predict(p).log10_amplification,
                                                          rel=1e-9)
    clock = time.perf_counter()     # 10^9 steps or 2 x 10^5 nodes: powers by squaring, symbol
    big = stability_check(Problem("wave", "time", dt=0.1, ds=0.05, N=10**9, A=40))
    wide = stability_check(Problem("wave", "time", dt=0.1, ds=0.05, N=100, A=200_000))
    assert time.perf_counter() - clock < REFUSAL_S
    assert big.verdict == wide.verdict == "unstable" and wide.method == "symbol"
    # the symbol's radius at c dt/ds = 2: exp(arccosh(2 r^2 - 1)) = 7 + 4 sqrt(3)
    assert wide.symbol_radius == pytest.approx(7 + 4 * math.sqrt(3), rel=1e-9)


# -- the output folder ----------------------------------------------------------------------


def test_a_second_run_into_a_locked_folder_exits_2_naming_the_lock(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    lock = out / ".msvi.lock"
    with open(lock, "w") as fh:       # another run holds it
        fh.write("pid 12345\n")
        fh.flush()
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        result, seconds = invoke("run", write(tmp_path, wave_spec()), "--out", out)
        assert_refused(result, seconds, f"another msvi run holds its lock {lock}", "pid 12345")
        assert sorted(p.name for p in out.iterdir()) == [".msvi.lock"]
    result, _ = invoke("run", write(tmp_path, wave_spec()), "--out", out, "-q")
    assert result.exit_code == 0, result.output      # released: the folder is usable again


def test_temporaries_of_killed_writes_are_removed_by_the_next_run(tmp_path):
    out = tmp_path / "out"
    (out / "paraview").mkdir(parents=True)
    stale = [out / ".solution.nc.k1l2d.tmp", out / ".checkpoint.npz.x9.tmp",
             out / "paraview" / ".beam_0000.vtp.q.tmp"]
    for path in stale:
        path.write_bytes(b"half a file")
    keep = out / "notes.txt"
    keep.write_text("mine")
    result, _ = invoke("run", write(tmp_path, wave_spec()), "--out", out, "-q")
    assert result.exit_code == 0, result.output
    assert not any(p.exists() for p in stale) and keep.read_text() == "mine"
    assert not list(out.rglob(".*.tmp"))


def test_a_write_that_fails_exits_1_and_says_so(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("msvi.io.results.write_netcdf", full)
    result, _ = invoke("run", write(tmp_path, wave_spec()), "--out", tmp_path / "out")
    assert result.exit_code == 1
    assert "writing the outputs into" in result.output
    assert "No space left on device" in result.output and "internal error" not in result.output


# -- checkpoints ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A run of the tiny free beam stopped (as by Ctrl-C) right after its first checkpoint
    (level 5 of 12): its config file, folder and checkpoint bytes."""
    import msvi.io.checkpoint

    tmp = tmp_path_factory.mktemp("checkpoint")
    config, out = write(tmp, beam_spec()), tmp / "out"
    original = msvi.io.checkpoint.write_checkpoint

    def interrupted(*args, **kwargs):
        original(*args, **kwargs)
        raise KeyboardInterrupt

    msvi.io.checkpoint.write_checkpoint = interrupted
    try:
        result, _ = invoke("run", config, "--out", out, "-q")
    finally:
        msvi.io.checkpoint.write_checkpoint = original
    assert result.exit_code == 130, result.output
    assert f"`msvi run {config} --resume` continues the run from its last checkpoint" \
        in result.output
    return config, out, (out / "checkpoint.npz").read_bytes()


def _damaged(data: bytes, how: str) -> bytes:
    if how == "empty":
        return b""
    if how == "truncated":
        return data[: len(data) // 2]
    if how == "random":
        return np.random.default_rng(0).bytes(len(data))
    fraction = float(how.removeprefix("flip@"))
    position = min(int(fraction * len(data)), len(data) - 1)
    flipped = bytearray(data)
    flipped[position] ^= 0x01
    return bytes(flipped)


@pytest.mark.parametrize("how", ["empty", "truncated", "random", "flip@0.0", "flip@0.2",
                                 "flip@0.5", "flip@0.8", "flip@0.999"])
def test_a_damaged_checkpoint_on_resume_exits_2_unreadable(checkpoint, how):
    config, out, data = checkpoint
    path = out / "checkpoint.npz"
    path.write_bytes(_damaged(data, how))
    try:
        result, seconds = invoke("run", config, "--out", out, "--resume")
    finally:
        path.write_bytes(data)
    assert_refused(result, seconds, f"checkpoint {path} unreadable:",
                   "rerun without --resume")


def test_the_checksum_detects_an_altered_array(checkpoint, tmp_path):
    """A checkpoint rewritten as a valid .npz with one value changed: refused by its seal
    (the file's SHA-256), and, sealed anew, by the checksum of its arrays."""
    import io

    from msvi.io.checkpoint import _sealed

    config, out, data = checkpoint
    path = out / "checkpoint.npz"
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    arrays["g"] = arrays["g"].copy()
    arrays["g"].flat[5] += 1e-12
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    for content, fragment in ((buffer.getvalue(), "no msvi seal"),
                              (_sealed(buffer.getvalue()), "checksum of its arrays does not match")):
        path.write_bytes(content)
        try:
            result, seconds = invoke("run", config, "--out", out, "--resume")
        finally:
            path.write_bytes(data)
        assert_refused(result, seconds, "unreadable", fragment)


def test_a_sound_checkpoint_resumes(checkpoint):
    config, out, data = checkpoint
    result, _ = invoke("run", config, "--out", out, "--resume", "-q")
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["resumed_from_level"] == 5
    assert not (out / "checkpoint.npz").exists()
    (out / "checkpoint.npz").write_bytes(data)      # for the other tests of the fixture


def test_huge_gravity_exits_1_and_says_what_happened(tmp_path):
    """gravity = -1e308: the energies overflow. Exit 1, the summary says so, and nothing
    non-finite is written as a result."""
    data = beam_spec()
    data["gravity"] = [0.0, 0.0, -1e308]
    out = tmp_path / "out"
    result, _ = invoke("run", write(tmp_path, data), "--out", out)
    assert result.exit_code == 1, result.output
    assert "Traceback" not in result.output and "internal error" not in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    failure = summary["failure"]
    assert failure.get("kind") == "non-finite" or failure.get("non_finite")
    assert "not finite" in failure["message"] or "non-finite" in failure["message"]
    no_nonfinite_written(out)


# -- msvi show and msvi plot ----------------------------------------------------------------


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """The folder of a finished small wave run."""
    tmp = tmp_path_factory.mktemp("finished")
    out = tmp / "run"
    result, _ = invoke("run", write(tmp, wave_spec()), "--out", out, "-q")
    assert result.exit_code == 0, result.output
    return out


def copy_run(finished: Path, tmp_path: Path) -> Path:
    import shutil

    folder = tmp_path / "copy"
    shutil.copytree(finished, folder)
    return folder


@pytest.mark.parametrize("content, fragment", [
    (b"\x8f\x00\xffrandom", "summary.json is unreadable"),
    (b"[1, 2, 3]", "is not an msvi summary (a JSON list"),
    (b'{"status": ', "summary.json is unreadable: JSONDecodeError"),
])
def test_show_refuses_a_damaged_summary(finished, tmp_path, content, fragment):
    folder = copy_run(finished, tmp_path)
    (folder / "summary.json").write_bytes(content)
    result, seconds = invoke("show", folder)
    assert_refused(result, seconds, fragment)


def test_show_without_summary_but_with_a_solution(finished, tmp_path):
    folder = copy_run(finished, tmp_path)
    (folder / "summary.json").unlink()
    result, seconds = invoke("show", folder)
    assert_refused(result, seconds, "summary.json does not exist", "msvi plot")


def _foreign_netcdf(path: Path, drop: str | None = None, kind: str | None = None):
    import xarray as xr

    from msvi.io.results import write_netcdf

    ds = xr.Dataset({"position": (("time", "node", "component"), np.zeros((3, 2, 3))),
                     "rotation": (("time", "node", "component", "frame"),
                                  np.zeros((3, 2, 3, 3)))})
    if kind:
        ds.attrs["msvi_kind"] = kind
    if drop:
        ds = ds.drop_vars(drop)
    write_netcdf(ds, path)


@pytest.mark.parametrize("damage, fragment", [
    ("random", "solution.nc is unreadable"),
    ("truncated", "solution.nc is unreadable"),
    ("empty", "solution.nc is unreadable"),
    ("foreign", "is not an msvi solution (attribute msvi_kind = None)"),
    ("no-rotation", "lacks the variables rotation, E_L, E_N, J_L, J_N of a beam solution"),
    ("directory", "solution.nc is not a file"),
])
def test_plot_refuses_damaged_or_foreign_solutions(finished, tmp_path, damage, fragment):
    folder = copy_run(finished, tmp_path)
    path = folder / "solution.nc"
    data = path.read_bytes()
    if damage == "random":
        path.write_bytes(np.random.default_rng(1).bytes(len(data)))
    elif damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "foreign":
        _foreign_netcdf(path)
    elif damage == "no-rotation":
        _foreign_netcdf(path, drop="rotation", kind="beam")
    else:
        path.unlink()
        path.mkdir()
    result, seconds = invoke("plot", folder)
    assert_refused(result, seconds, fragment)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_plot_refuses_a_read_only_folder(finished, tmp_path):
    folder = copy_run(finished, tmp_path)
    folder.chmod(0o555)
    try:
        result, seconds = invoke("plot", folder)
    finally:
        folder.chmod(0o755)
    assert_refused(result, seconds, "is not writable")


# -- msvi verify ----------------------------------------------------------------------------


@pytest.fixture
def models(tmp_path, monkeypatch):
    (tmp_path / "raises_on_import.py").write_text("raise RuntimeError('broken at import')\n")
    (tmp_path / "bad_syntax.py").write_text("def f(:\n")
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(0)\n")
    (tmp_path / "odd_models.py").write_text(textwrap.dedent("""
        import jax.numpy as jnp
        import msvi

        def nan_density():
            return msvi.DiscreteLagrangian(lambda y0, y1, y2, dt, ds: jnp.nan * y0)

        def inf_density():
            return msvi.DiscreteLagrangian(lambda y0, y1, y2, dt, ds: jnp.inf + 0.0 * y0)

        not_callable = 3
    """))
    monkeypatch.syspath_prepend(str(tmp_path))


@pytest.mark.parametrize("args, fragment", [
    (["raises_on_import:f"], "RuntimeError: broken at import"),
    (["bad_syntax:f"], "SyntaxError"),
    (["exits:f"], "called sys.exit(0) on import"),
    ([".x:f"], "give an absolute package.module:factory"),
    (["odd_models:not_callable"], "not a factory"),
    (["odd_models:nan_density", "--direction", "space"], "the density is not finite"),
    (["odd_models:nan_density"], "the density is not finite"),
    (["odd_models:inf_density"], "the density is not finite"),
])
def test_verify_refuses_broken_models(models, args, fragment):
    result, seconds = invoke("verify", *args)
    assert_refused(result, seconds, fragment)
    assert " ok" not in result.output


# -- msvi stability predict -----------------------------------------------------------------


BASE = ["stability", "predict", "--model", "wave", "--dt", "0.05", "--ds", "0.05", "--N", "50",
        "--A", "20"]


@pytest.mark.parametrize("extra, fragment", [
    (["--dt", "-1"], "dt must be positive and finite, got dt=-1.0"),
    (["--dt", "nan"], "got dt=nan"),
    (["--dt", "inf"], "got dt=inf"),
    (["--N", "1"], "N must be an integer >= 2, got N=1"),
    (["--A", "0"], "A must be an integer >= 2, got A=0"),
    (["--c", "-1"], "c must be positive and finite, got c=-1.0"),
    (["--sides", "natural,sideways"], "sides must be two of 'natural', 'prescribed'"),
    (["--threshold", "nan"], "threshold must be finite and exceed 1, got threshold=nan"),
    (["--N", "1000000000"], "a march of 999999999 steps is beyond"),
    (["--A", "200000"], "has dimension 400002, beyond"),
])
def test_stability_predict_refuses_bad_input_with_status_2(extra, fragment):
    result, seconds = invoke(*BASE, *extra)
    assert_refused(result, seconds, fragment)


def test_stability_predict_quick_takes_huge_marches():
    result, seconds = invoke(*BASE, "--N", "1000000000", "--quick")
    assert result.exit_code == 0, result.output
    assert "sampled prediction" in result.output and "verdict:" in result.output
    assert seconds < REFUSAL_S


def test_two_concurrent_runs_into_one_folder_only_one_computes(tmp_path):
    """A run in another process holds the folder: a second run exits 2 at once naming the
    lock; the first completes, and every output is the first run's."""
    import subprocess
    import sys

    data = wave_spec(N=6000)         # a march of a few seconds
    first_config = write(tmp_path, {**data, "description": "first"}, "first.toml")
    second_config = write(tmp_path, {**data, "description": "second"}, "second.toml")
    out = tmp_path / "out"
    child = subprocess.Popen([sys.executable, "-c", "from msvi.cli import main; main()", "run",
                              str(first_config), "--out", str(out), "-q"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lock = out / ".msvi.lock"
    deadline = time.monotonic() + 120
    while not (lock.exists() and lock.read_text().startswith("pid")):
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, "the first run took no lock in 120 s"
        time.sleep(0.02)
    result, seconds = invoke("run", second_config, "--out", out)
    still_running = child.poll() is None
    assert_refused(result, seconds, f"another msvi run holds its lock {lock}",
                   f"pid {child.pid}")
    assert child.wait(timeout=300) == 0, child.communicate()
    assert still_running, "the first run ended before the second was refused: no overlap"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["description"] == "first"
    assert json.loads(read_netcdf(out / "solution.nc").attrs["config"])["description"] == "first"
