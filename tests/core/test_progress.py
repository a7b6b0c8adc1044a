"""Long runs show progress on a terminal's stderr; never under --quiet, never off a terminal,
never on stdout."""

from __future__ import annotations

import contextlib
import io
import json
import os
import pty
import sys
import threading

import pytest

from analysis import figure6
from tests.helpers import read_terminal

# figure6 --quick on two commands (the fewest its fits take), in this process.
FIGURE6 = ["--quick", "--commands", "2", "--workers", "1"]


def in_process_with_a_terminal_for_stderr(main, argv):
    """main(argv) in this process with sys.stderr on a new pseudo-terminal (as a program's
    stderr would be on one; conftest.run_with_a_terminal_for_stderr runs a subprocess so):
    (code, stdout, terminal text)."""
    master, slave = pty.openpty()
    chunks = []

    # the terminal's reader, so that a long bar never fills its buffer
    reader = threading.Thread(target=read_terminal, args=(master, chunks), daemon=True)
    reader.start()
    terminal, stderr, out = open(slave, "w", encoding="utf-8", buffering=1), sys.stderr, io.StringIO()
    sys.stderr = terminal
    try:
        assert sys.stderr.isatty()
        with contextlib.redirect_stdout(out):
            code = main(argv)
    finally:
        sys.stderr = stderr
        terminal.close()
        reader.join(timeout=30)
        os.close(master)
    return code, out.getvalue(), b"".join(chunks).decode(errors="replace")


@pytest.mark.parametrize("quiet", [False, True])
def test_figure6_shows_throws_done_and_time_left_unless_quiet(tmp_path, quiet):
    argv = [*FIGURE6, "--out", str(tmp_path), *(["--quiet"] if quiet else [])]
    code, out, terminal = in_process_with_a_terminal_for_stderr(figure6.main, argv)
    assert code == 0, terminal
    assert out.startswith("wrote ")  # it ran, and printed what it wrote
    assert "throw/s" not in out and "%|" not in out  # stdout keeps only what it printed
    if quiet:
        assert "throw/s" not in terminal and "%|" not in terminal
    else:
        assert "figure6" in terminal and "2/2" in terminal and "throw/s" in terminal, terminal
        assert "<" in terminal  # tqdm's [elapsed<remaining]: the time left


def test_no_bar_when_stderr_is_not_a_terminal(tmp_path, capsys):
    """main() in this process, its stderr pytest's capture (not a terminal)."""
    assert not sys.stderr.isatty()
    assert figure6.main([*FIGURE6, "--out", str(tmp_path)]) == 0, capsys.readouterr().err
    captured = capsys.readouterr()
    assert captured.out.startswith("wrote ")  # it ran, and printed what it wrote
    assert "throw/s" not in captured.err and "%|" not in captured.err


def test_paper_table_json_stays_clean_with_a_bar(paper_table_run):
    """The session's quick paper_table run (conftest.paper_table_run), stderr on a terminal."""
    code, out, terminal = (paper_table_run[k] for k in ("code", "out", "terminal"))
    assert code == 0, terminal
    rows = json.loads(out)  # one strict JSON document, no bar in it
    assert isinstance(rows, list) and rows
    assert "throw/s" in terminal
