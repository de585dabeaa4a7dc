"""The progress bar: drawn with rate and time left when stderr is a terminal, absent with
--quiet and when stderr is not a terminal."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios

import pytest
import tomli_w

from msvi.config import as_dict, builtin_config

COMMAND = [sys.executable, "-c", "from msvi.cli import main; main()"]


def run_on_terminal(args) -> tuple[int, str]:
    """Run the command with stderr on a pseudo-terminal of 120 columns; what it drew there."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 120, 0, 0))
    proc = subprocess.Popen([*COMMAND, *args], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    drawn = b""
    while True:
        ready, _, _ = select.select([master], [], [], 0.2)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:      # the child closed the terminal
                break
            if not data:
                break
            drawn += data
        elif proc.poll() is not None:
            break
    os.close(master)
    return proc.wait(), drawn.decode(errors="replace")


@pytest.mark.slow
def test_progress_bar_on_a_terminal_only(tmp_path):
    data = as_dict(builtin_config("free-beam"))
    data["grid"].update(N=1500, A=6, ds=0.12)
    data["march"]["chunk"] = 50
    path = tmp_path / "run.toml"
    path.write_text(tomli_w.dumps(data))
    status, drawn = run_on_terminal(["run", str(path), "--out", str(tmp_path / "a")])
    assert status == 0, drawn
    # steps done of 1499, elapsed<left, rate: e.g. "50/2999 [00:15<15:22,  3.20step/s]"
    assert re.search(r"\d+/1499 \[\d\d:\d\d<\d\d:\d\d, +[\d.]+step/s\]", drawn), drawn
    status, drawn = run_on_terminal(["run", str(path), "--out", str(tmp_path / "b"), "--quiet"])
    assert status == 0 and "step/s" not in drawn


@pytest.mark.slow
def test_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path):
    from click.testing import CliRunner

    from msvi.cli import main

    data = as_dict(builtin_config("free-beam"))
    data["grid"].update(N=300, A=6, ds=0.12)
    path = tmp_path / "run.toml"
    path.write_text(tomli_w.dumps(data))
    result = CliRunner().invoke(main, ["run", str(path), "--out", str(tmp_path / "c")])
    assert result.exit_code == 0 and "step/s" not in result.output
