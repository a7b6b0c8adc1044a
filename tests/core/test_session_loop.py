"""The programs' session loop (diagrams.session_loop) on a task worked by hand (no Drake):
a row per attempt, logged and printed as it lands, and a session stopped by Ctrl-C or SIGTERM
after the attempt that was under way, its rows kept and its log whole."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from diagrams import cli
from diagrams.session_loop import run_rows
from systems.learners.model_adapters import LinearModel


@dataclasses.dataclass
class Reading:
    p: np.ndarray
    status: str
    seed: int


class LinearTask:
    """S(c) = c − 0.1 read exactly, Ŝ(c) = slope·c, p_d = 0: at slope 1 fixed-model learning
    hits at attempt 1, at slope 2 each error is half the one before (−0.1, −0.05, ...).
    ``stop_at``: the attempt at which Ctrl-C lands (inside it, before it returns)."""

    m, sigma = 1, 0.0
    p_d = np.array([0.0])

    def __init__(self, stop_at=None, slope=1.0):
        self.model = LinearModel([[slope]], [0.0])
        self.stop_at, self.seeds = stop_at, []

    def begin(self, *, seed):
        return None

    def attempt(self, c, *, seed):
        if len(self.seeds) == self.stop_at:
            raise KeyboardInterrupt
        self.seeds.append(seed)
        return Reading(np.array([float(c[0]) - 0.1]), "hit", seed)


def row(record, result):
    return dict(n=record.n, c=float(record.c[0]), e=float(record.e[0]), seed=result.seed)


def line(r):
    return f"{r['n']} {r['e']:+.3f}"


def read(path):
    return [json.loads(x) for x in path.read_text().splitlines()]


def test_each_row_is_logged_and_printed_and_the_session_returned(tmp_path, capsys):
    log = tmp_path / "run.jsonl"
    run = run_rows(LinearTask(), "fixed", row=row, line=line, log=log, log_fields=dict(method="fixed"),
                   max_attempts=5, seed=7, stop_rule="first")
    assert not run.interrupted and run.stop_reason == "converged" and run.converged_at == 1
    assert [r["seed"] for r in run.rows] == [7, 8]
    assert run.rows[1]["e"] == pytest.approx(0.0, abs=1e-12)
    assert read(log) == [dict(method="fixed", **r) for r in run.rows]
    assert capsys.readouterr().out == "0 -0.100\n1 +0.000\n"
    assert run.session.result.stop_reason == "converged" and run.message == ""


def test_no_line_prints_nothing_and_no_log_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run = run_rows(LinearTask(), "fixed", row=row, max_attempts=3, stop_rule="first")
    assert len(run.rows) == 2 and capsys.readouterr().out == "" and list(tmp_path.iterdir()) == []


def test_ctrl_c_inside_an_attempt_keeps_the_rows_made_and_closes_the_log(tmp_path):
    log = tmp_path / "run.jsonl"
    task = LinearTask(stop_at=2, slope=2.0)
    run = run_rows(task, "fixed", row=row, log=log, max_attempts=6, stop_rule="first")
    assert run.interrupted and run.stop_reason == "interrupted" and run.session is None
    assert run.converged_at is None and run.message == ""
    assert [r["n"] for r in run.rows] == [0, 1] and read(log) == run.rows


def test_a_sigterm_stops_the_session_after_the_attempt_it_came_in(tmp_path, monkeypatch, capsys):
    log = tmp_path / "run.jsonl"
    task = LinearTask(slope=2.0)

    def line_then_sigterm(r):
        if r["n"] == 1:
            monkeypatch.setattr(cli, "_terminated", [15])  # what run_program's handler records
        return line(r)

    run = run_rows(task, "fixed", row=row, line=line_then_sigterm, log=log, max_attempts=6,
                   stop_rule="first")
    assert run.interrupted and run.stop_reason == "interrupted"
    assert task.seeds == [0, 1] and read(log) == run.rows and len(run.rows) == 2
    assert capsys.readouterr().out.splitlines() == ["0 -0.100", "1 -0.050"]  # printed, then stopped
