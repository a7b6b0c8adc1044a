"""Long runs show progress on a terminal's stderr; never under --quiet, never off a terminal,
never on stdout."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest
from conftest import run_with_a_terminal_for_stderr

ROOT = pathlib.Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("quiet", [False, True])
def test_figure6_shows_throws_done_and_time_left_unless_quiet(tmp_path, quiet):
    argv = ["-m", "analysis.figure6", "--quick", "--workers", "1", "--out", str(tmp_path)]
    code, out, terminal = run_with_a_terminal_for_stderr(*argv, *(["--quiet"] if quiet else []),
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


def test_paper_table_json_stays_clean_with_a_bar(paper_table_run):
    """The session's quick paper_table run (conftest.paper_table_run), stderr on a terminal."""
    code, out, terminal = (paper_table_run[k] for k in ("code", "out", "terminal"))
    assert code == 0, terminal
    rows = json.loads(out)  # one strict JSON document, no bar in it
    assert isinstance(rows, list) and rows
    assert "throw/s" in terminal
