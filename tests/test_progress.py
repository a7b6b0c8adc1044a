"""Long runs show progress on a terminal's stderr; never under --quiet, never off a terminal,
never on stdout."""

from __future__ import annotations

import json
import os
import pathlib
import pty
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent


def _run_with_a_terminal_for_stderr(*argv, cwd):
    """Runs a program with stderr on a pseudo-terminal; returns (code, stdout, terminal text)."""
    master, slave = pty.openpty()
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT), COLUMNS="100")
    proc = subprocess.Popen([sys.executable, *argv], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the program closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    out = proc.stdout.read().decode()
    code = proc.wait(timeout=300)
    os.close(master)
    return code, out, b"".join(chunks).decode(errors="replace")


@pytest.mark.parametrize("quiet", [False, True])
def test_figure6_shows_throws_done_and_time_left_unless_quiet(tmp_path, quiet):
    argv = ["-m", "analysis.figure6", "--quick", "--workers", "1", "--out", str(tmp_path)]
    code, out, terminal = _run_with_a_terminal_for_stderr(*argv, *(["--quiet"] if quiet else []),
                                                          cwd=tmp_path)
    assert code == 0, terminal
    assert "throw/s" not in out and "%|" not in out  # stdout keeps only what it printed
    if quiet:
        assert "throw/s" not in terminal and "%|" not in terminal
    else:
        assert "figure6" in terminal and "3/3" in terminal and "throw/s" in terminal, terminal
        assert "<" in terminal  # tqdm's [elapsed<remaining]: the time left


def test_no_bar_when_stderr_is_not_a_terminal(tmp_path):
    run = subprocess.run([sys.executable, "-m", "analysis.figure6", "--quick", "--workers", "1",
                          "--out", str(tmp_path)], cwd=tmp_path, capture_output=True, text=True,
                         env=dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT)),
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert "throw/s" not in run.stderr and "%|" not in run.stderr


def test_paper_table_json_stays_clean_with_a_bar(tmp_path):
    code, out, terminal = _run_with_a_terminal_for_stderr(
        "-m", "analysis.paper_table", "--quick", "--json", "--workers", "1", "--max-throws", "2",
        cwd=tmp_path)
    assert code == 0, terminal
    rows = json.loads(out)  # one strict JSON document, no bar in it
    assert isinstance(rows, list) and rows
    assert "throw/s" in terminal
