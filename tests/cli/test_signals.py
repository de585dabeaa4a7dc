"""``msvi run`` as a separate process, interrupted or short of room (issue 20): Ctrl-C
(SIGINT) during the march exits 130 with one line and no traceback, never a segmentation
fault (it did in 4 of 8 tries); a file system that refuses the outputs half written exits 1,
says so, and leaves no temporary file. Real processes, real signals and a real limit on the
size of the files written (``RLIMIT_FSIZE``: the writes fail with ``EFBIG``, as on a full
disk with ``ENOSPC``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

from msvi.config import as_dict, builtin_config

MSVI = [sys.executable, "-c", "import sys; from msvi.cli import main; sys.exit(main())"]


def long_wave(tmp_path: Path, N: int = 100_000) -> Path:
    """The wave on 200 elements over ``N`` steps (stable: c Δt/Δs = 0.5), in chunks of 64
    (about 0.01 s each: 100 000 steps take some 15 s)."""
    data = as_dict(builtin_config("wave"))
    data["grid"].update({"N": N, "A": 200, "dt": 0.0025, "ds": 0.005})
    data["march"]["chunk"] = 64
    path = tmp_path / "wave.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def interrupted_run(tmp_path: Path, k: int) -> tuple[int, str]:
    """Start a run, wait for its ``k``-th chunk report, send SIGINT: ``(status, stderr)``."""
    out = tmp_path / f"out{k}"
    child = subprocess.Popen([*MSVI, "run", str(long_wave(tmp_path)), "--out", str(out), "-v"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines, reports = [], 0
    for line in child.stderr:
        lines.append(line)
        reports += line.startswith("msvi: steps ")
        if reports >= k:
            child.send_signal(signal.SIGINT)
            break
    stdout, rest = child.communicate(timeout=120)
    return child.returncode, "".join(lines) + rest + stdout


@pytest.mark.parametrize("k", [2])
def test_ctrl_c_during_the_march_exits_130_without_traceback(tmp_path, k):
    status, output = interrupted_run(tmp_path, k)
    assert status == 130, (status, output[-2000:])
    assert "interrupted" in output and "Traceback" not in output
    assert "internal error" not in output
    # a scalar run writes no checkpoint: the line does not offer --resume
    assert "this run writes no checkpoint" in output and "--resume" not in output


@pytest.mark.slow
def test_ctrl_c_never_ends_in_a_segmentation_fault(tmp_path):
    """Eight interrupts after 1..8 chunks: every one exits 130."""
    statuses = [interrupted_run(tmp_path, k)[0] for k in range(1, 9)]
    assert statuses == [130] * 8, statuses


#: the command with files limited to 200 KiB (set in the child itself: no ``preexec_fn``, which
#: would fork the multithreaded test process); SIGXFSZ ignored, so that a write beyond the
#: limit fails instead of killing the process
LIMITED = [sys.executable, "-c",
           "import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
           "resource.setrlimit(resource.RLIMIT_FSIZE, (200 * 1024, 200 * 1024)); "
           "from msvi.cli import main; sys.exit(main())"]


def test_outputs_that_do_not_fit_exit_1_saying_so_and_leave_no_temporary(tmp_path):
    """Files limited to 200 KiB: solution.nc (about 650 KiB) fails half written. Exit 1 with
    the path and the reason; no traceback, no segmentation fault, no ``.tmp`` file left."""
    out = tmp_path / "out"
    child = subprocess.run([*LIMITED, "run", str(long_wave(tmp_path, N=400)), "--out",
                            str(out), "-q"], capture_output=True, text=True, timeout=300)
    output = child.stdout + child.stderr
    assert child.returncode == 1, (child.returncode, output[-2000:])
    assert "writing the outputs into" in output and "File too large" in output
    assert "Traceback" not in output and "internal error" not in output
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")], os.listdir(out)


def test_an_interrupt_that_comes_back_as_a_library_error_exits_130(capsys):
    """A Ctrl-C inside jaxlib's comparison of pytree definitions (every cache lookup of a
    compiled program makes one) comes back as a ValueError raised from the KeyboardInterrupt
    (seen once in a run of the test above, which then exited 2): msvi.errors.from_interrupt
    finds the interrupt in the chain, and the command exits 130 with its line; an error that
    was not raised from an interrupt keeps its status."""
    import dataclasses

    import jax

    from msvi.cli import _run_failed
    from msvi.errors import from_interrupt

    class Interrupting:
        def __eq__(self, other):
            raise KeyboardInterrupt

        def __hash__(self):
            return 0

    @jax.tree_util.register_dataclass
    @dataclasses.dataclass
    class Plan:
        x: float
        tag: Interrupting = dataclasses.field(metadata={"static": True})

    first, second = (jax.tree_util.tree_structure(Plan(1.0, Interrupting())) for _ in range(2))
    with pytest.raises(ValueError) as caught:
        first == second     # noqa: B015 (the comparison is what raises)
    assert "metadata fields of pytree" in str(caught.value)
    assert from_interrupt(caught.value) and from_interrupt(KeyboardInterrupt())
    assert not from_interrupt(ValueError("dt must be positive"))
    with pytest.raises(SystemExit) as status:
        _run_failed(caught.value, False, "interrupted; run it again")
    assert status.value.code == 130
    assert "interrupted; run it again" in capsys.readouterr().err
    with pytest.raises(SystemExit) as status:
        _run_failed(ValueError("dt must be positive"), False, "interrupted")
    assert status.value.code == 2
