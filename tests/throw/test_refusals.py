"""Every refusal up front, in one line (issue 18): what a run's arguments and scenario decide
is refused before the first throw (no robot is built or thrown: the ``no_robot`` fixture),
an analysis that made no throw is refused and writes nothing, and a pool's workers end when
their parent dies, even by SIGKILL."""

from __future__ import annotations

import contextlib
import importlib
import os
import pathlib
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import psutil
import pytest

import diagrams.throw.program
import diagrams.throw.task
from analysis.shared import runner
from diagrams.batch import LearnJob, learn_many
from diagrams.learn import learner_names, make_learner
from diagrams.seeds import MAX_SEED
from diagrams.throw import TASK as THROW
from diagrams.throw.checks import check_learner, first_command
from diagrams.throw.scenario import load_scenario
from diagrams.throw.task import model_of
from tests.helpers import refused

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Every analysis script that hands its measuring to run_figure, and what it studies.
FIGURES = ["figure5", "figure6", "figure7", "figure8", "model_family", "noise_study",
           "noise_filtering", "local_model", "modular", "transfer", "numerics"]
# The ones whose sessions start at the scenario's Ŝ⁻¹(p_d), and the m = 2 one.
STARTS_AT_C0 = ["figure5", "figure7", "figure8", "noise_study", "noise_filtering",
                "local_model", "modular", "transfer", "aim_2d"]
# A 100° release throws 10° upward: the model cannot rise to 3 m at the plate.
UNREACHABLE = "model:\n  release_angle_deg: 100.0\ntarget:\n  height: 3.0\n"
M2 = "target:\n  commands: 2\n  lateral: 0.3\n"


def scenario_file(tmp_path, text: str, name: str = "s.yaml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def script(name: str):
    return importlib.import_module(f"analysis.{name}").main


# ---------------------------------------------------------------------------------------
# A learner that does not fit the task's m
# ---------------------------------------------------------------------------------------
def test_the_m1_only_learners_are_the_ones_that_refuse_an_m2_model():
    """The throw spec's learner_commands are what the learners themselves say: built on the
    m = 2 model, exactly the learners it gives m = 1 only refuse (and every learner accepts the
    m = 1 model)."""
    m1_only = {name for name, ms in THROW.learner_commands.items() if 2 not in ms}
    assert m1_only == {"modular"}

    class Task:
        task_name = "throw"
        sigma = 0.01

    for m, lateral in ((1, 0.0), (2, 0.3)):
        scenario = load_scenario(None)
        scenario.target.commands, scenario.target.lateral = m, lateral
        task = Task()
        task.model = model_of(scenario)
        task.p_d = np.array([scenario.target.height, lateral][:m])
        for method in learner_names(THROW):
            if m == 2 and method in m1_only:
                with pytest.raises(ValueError):
                    make_learner(task, method)
                with pytest.raises(ValueError, match="m = 1 task only"):
                    check_learner(method, m)
            else:
                make_learner(task, method)
                check_learner(method, m)


@pytest.mark.parametrize("argv, says", [
    (["--learn", "modular", "--target-lateral-m", "0.3"], "modular learner learns the m = 1 task only"),
    (["--learn", "refined", "--bracket", "--target-lateral-m", "0.3"], "bracketing is an m = 1"),
    (["--learn", "modular", "--target-lateral-m", "0.3", "--meshcat"], "m = 1 task only"),
])
def test_throw_refuses_a_learner_that_does_not_fit_the_task(capsys, no_robot, argv, says):
    assert says in refused(capsys, diagrams.throw.program.main, argv)


def test_throw_refuses_a_learner_of_an_m2_scenario_file(capsys, no_robot, tmp_path):
    s = scenario_file(tmp_path, M2)
    assert "m = 2" in refused(capsys, diagrams.throw.program.main, ["--scenario", s, "--learn", "modular"])


def test_learn_many_raises_the_same_words_before_any_throw(no_robot):
    scenario = load_scenario(None)
    scenario.target.commands, scenario.target.lateral = 2, 0.3
    with pytest.raises(ValueError, match="the modular learner learns the m = 1 task only"):
        learn_many(scenario, [LearnJob("fixed"), LearnJob("modular")], workers=1)
    with pytest.raises(ValueError, match="bracketing"):
        learn_many(scenario, [LearnJob("refined", options=dict(bracket=True))], workers=1)


# ---------------------------------------------------------------------------------------
# A target the model cannot reach
# ---------------------------------------------------------------------------------------
def test_first_command_says_out_of_reach(tmp_path):
    with pytest.raises(ValueError, match="target out of reach"):
        first_command(load_scenario(scenario_file(tmp_path, UNREACHABLE)))
    assert 0.13 < first_command(load_scenario(None)) < 0.15  # the memo's c0 ≈ 138 ms


@pytest.mark.parametrize("argv", [[], ["--meshcat"], ["--learn", "fixed"], ["--html", "x.html"],
                                  ["--duration-ms", "150"]])
def test_throw_refuses_an_unreachable_target_before_building_or_showing(capsys, no_robot, tmp_path,
                                                                        monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    s = scenario_file(tmp_path, UNREACHABLE)
    assert "target out of reach" in refused(capsys, diagrams.throw.program.main, ["--scenario", s, *argv])
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize("name", STARTS_AT_C0)
def test_an_analysis_refuses_an_unreachable_target_up_front(capsys, no_robot, tmp_path, name):
    s = scenario_file(tmp_path, UNREACHABLE)
    out = tmp_path / "out"
    argv = ["--scenario", s, "--out", str(out), "--quick"]
    if name not in ("figure5", "figure7", "figure8", "aim_2d"):
        argv += ["--workers", "2"]
    assert "target out of reach" in refused(capsys, script(name), argv)
    assert not out.exists()


# ---------------------------------------------------------------------------------------
# A study of the m = 1 task on an m = 2 scenario
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", FIGURES)
def test_an_m1_study_refuses_an_m2_scenario_up_front(capsys, no_robot, tmp_path, name):
    s = scenario_file(tmp_path, M2)
    out = tmp_path / "out"
    line = refused(capsys, script(name), ["--scenario", s, "--out", str(out), "--quick"])
    assert "studies the m = 1 task" in line and "m = 2" in line
    assert not out.exists()


# ---------------------------------------------------------------------------------------
# Seeds that would pass 2³² − 1
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["figure5", "figure7", "figure8", "model_family", "noise_study",
                                  "noise_filtering", "local_model", "modular", "transfer"])
def test_seeds_past_the_last_are_refused_before_the_first_throw(capsys, no_robot, tmp_path, name):
    out = tmp_path / "out"
    line = refused(capsys, script(name), ["--seed", str(MAX_SEED - 1), "--out", str(out), "--quick"])
    assert f"seeds end at {MAX_SEED}" in line
    assert not out.exists() or not list(out.iterdir())  # no PNG, no JSON (plain or .xz), no log


# ---------------------------------------------------------------------------------------
# An analysis that made no throw writes nothing
# ---------------------------------------------------------------------------------------
def test_a_run_of_no_throw_is_refused_and_writes_no_figure(capsys, tmp_path):
    plotted = []

    def measure(args, scenario, log):
        return dict(n=[])  # a "figure" of nothing: no throw went through the log

    def plot(data, path):
        plotted.append(path)
        pathlib.Path(path).write_bytes(b"png")

    out = tmp_path / "out"
    out.mkdir()
    old = {"empty.png": b"old png", "empty.json": b"{}\n", "empty.throws.jsonl.xz": b"old log"}
    for name, data in old.items():
        (out / name).write_bytes(data)
    parser = runner.figure_parser("prog", "a figure of nothing")
    line = refused(capsys, lambda argv: runner.run_figure(
        argv, task="throw", commands=(1,), prog="prog", parser=parser, name="empty", measure=measure,
        plot=plot,
        summary=lambda data: "nothing"), ["--out", str(out)])
    assert "made no throw" in line
    assert plotted == []  # and the old figure, and its log, are as they were
    assert {p.name: p.read_bytes() for p in out.iterdir()} == old


# ---------------------------------------------------------------------------------------
# A pool's workers end with their parent
# ---------------------------------------------------------------------------------------
CHILD = """
import sys, time
sys.path.insert(0, {root!r})
sys.path.insert(0, {here!r})
import pool_job
from diagrams.batch import Workers
from diagrams.throw.scenario import load_scenario
scenario = load_scenario(None)
with Workers(2) as pool:
    pool.run(pool_job.sleep, [(scenario, 600.0), (scenario, 600.0)])
"""
JOB = """
import os, time
def sleep(task, seconds):
    open(os.path.join({here!r}, f"started.{{os.getpid()}}"), "w").close()
    time.sleep(seconds)
"""


def test_the_workers_of_a_pool_end_when_their_parent_is_killed(tmp_path):
    (tmp_path / "pool_job.py").write_text(textwrap.dedent(JOB.format(here=str(tmp_path))))
    child = subprocess.Popen([sys.executable, "-c", CHILD.format(root=str(ROOT), here=str(tmp_path))],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 240  # two spawned workers import pydrake and build a task
        while len(list(tmp_path.glob("started.*"))) < 2:
            assert child.poll() is None, "the child ended before its workers started"
            assert time.monotonic() < deadline, "the workers never started their jobs"
            time.sleep(0.2)
        pids = {int(p.suffix[1:]) for p in tmp_path.glob("started.*")}
        workers = [psutil.Process(pid) for pid in pids]
        assert all(w.ppid() == child.pid for w in workers)
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
        gone, alive = psutil.wait_procs(workers, timeout=10)
        alive = [w for w in alive if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
        assert alive == [], f"workers {[w.pid for w in alive]} outlived their parent"
    finally:
        if child.poll() is None:
            child.kill()
        for w in workers:
            with contextlib.suppress(psutil.Error):
                w.kill()


# ---------------------------------------------------------------------------------------
# The programs that do not draw a figure
# ---------------------------------------------------------------------------------------
def _not_measured(monkeypatch):
    from analysis import calibrate, paper_table

    def refuse(*args, **kwargs):
        raise AssertionError("measured before the refusal")
    monkeypatch.setattr(paper_table, "_measure_job", refuse)
    monkeypatch.setattr(calibrate, "calibrate", refuse)


@pytest.mark.parametrize("text, says", [(UNREACHABLE, "target out of reach"),
                                        (M2, "studies the m = 1 task")])
@pytest.mark.parametrize("name, argv", [
    ("paper_table", ["--quick", "--scenario"]),
    ("calibrate", ["--target", "paper", "--quick", "--out", "fit.yaml", "--start"]),
])
def test_the_table_and_the_calibration_refuse_up_front(capsys, no_robot, monkeypatch, tmp_path,
                                                      name, argv, text, says):
    _not_measured(monkeypatch)
    monkeypatch.chdir(tmp_path)
    s = scenario_file(tmp_path, text)
    assert says in refused(capsys, script(name), [*argv, s])
    assert not (tmp_path / "fit.yaml").exists()


@pytest.mark.parametrize("text, argv, says", [
    (UNREACHABLE, [], "target out of reach"),
    (M2, [], "studies the m = 1 task"),
    (M2, ["--duration-ms", "150"], "studies the m = 1 task"),
])
def test_the_benchmark_refuses_up_front(capsys, no_robot, tmp_path, text, argv, says):
    s = scenario_file(tmp_path, text)
    assert says in refused(capsys, script("benchmark"), ["--scenario", s, *argv])


@pytest.mark.parametrize("argv, says", [
    (["--seeds", "3"], "needs --camera-noise-cm above 0"),  # does nothing without noise
    (["--seeds", "3", "--camera-noise-cm", "1", "--seed", str(MAX_SEED - 2000)], "seeds end at"),
    (["--seed", str(MAX_SEED - 1)], "seeds end at"),
])
def test_aim_2d_refuses_a_seed_study_of_nothing_or_past_the_seeds(capsys, no_robot, tmp_path, argv,
                                                                 says):
    out = tmp_path / "out"
    assert says in refused(capsys, script("aim_2d"), ["--quick", "--out", str(out), *argv])
    assert not out.exists()


def test_model_family_from_each_model_refuses_an_unreachable_target(capsys, no_robot, tmp_path):
    s = scenario_file(tmp_path, UNREACHABLE)
    out = tmp_path / "out"
    argv = ["--scenario", s, "--out", str(out), "--quick", "--start", "model", "--workers", "1"]
    assert "target out of reach" in refused(capsys, script("model_family"), argv)
    assert not out.exists()
