"""The output policy (diagrams/outputs.py) and the refusals around it: no output overwrites an
input or another output; a refused or failed run leaves every file as it was; symlinks are
written through; special files are refused without blocking; a figure's PNG and JSON appear
together; one run at a time writes a figure into a folder; a shared log keeps whole lines.
Also: repeated options, Meshcat hosts, start-up signals and a non-UTF-8 stdout.

Every refusal is checked to come before anything is simulated (the fixtures make a throw,
or building the robot, fail the test)."""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import io
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

import diagrams.throw.program
import diagrams.throw.task
from analysis import calibrate, figure5, figure6, figure8, paper_table
from analysis.shared import runner
from diagrams import outputs
from diagrams.cli import OneLineParser, UsageError, run_program
from diagrams.logs import AttemptLog, attempt_log_lines
from diagrams.scenario_files import SCENARIO_DIR
from diagrams.throw.program import main
from tests.helpers import refused

ROOT = pathlib.Path(__file__).resolve().parents[2]
EXAMPLE = (SCENARIO_DIR / "example.yaml").read_text()


class Hung(BaseException):
    """Raised by the alarm: something blocked (no program catches a BaseException)."""


@pytest.fixture
def alarm():
    """A test that blocks (open() of a FIFO) fails after 20 s instead of hanging."""
    def ring(signum, frame):
        raise Hung("blocked for 20 s")
    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def no_robot(no_robot, monkeypatch):
    """The shared no_robot (tests/conftest.py), and no paper table measured nor fit run."""
    def refuse(*args, **kwargs):
        raise AssertionError("measured before the refusal")
    monkeypatch.setattr(paper_table, "_measure_job", refuse)
    monkeypatch.setattr(calibrate, "calibrate", refuse)
    monkeypatch.setattr(paper_table, "_measure_job", refuse)
    monkeypatch.setattr(calibrate, "calibrate", refuse)


def snapshot(folder: pathlib.Path) -> dict:
    """Every entry under folder: a link's target, a file's bytes, a folder's mark."""
    seen = {}
    for path in sorted(folder.rglob("*")):
        key = str(path.relative_to(folder))
        if path.is_symlink():
            seen[key] = ("link", os.readlink(path))
        elif path.is_dir():
            seen[key] = ("dir",)
        elif path.is_file():
            seen[key] = ("file", path.read_bytes())
        else:
            seen[key] = ("special",)
    return seen


@pytest.fixture
def files(tmp_path, monkeypatch):
    """tmp_path as the working folder, holding a scenario in.yaml and a README R.md."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "in.yaml").write_text(EXAMPLE)
    (tmp_path / "R.md").write_text("# R\n\n<!-- paper-table:begin -->\nold\n"
                                   "<!-- paper-table:end -->\n\nthe rest\n")
    return tmp_path


# -- outputs that coincide with an input or with each other -------------------------------
THROW_CLASHES = [
    ["--scenario", "in.yaml", "--html", "in.yaml"],
    ["--scenario", "in.yaml", "--log", "in.yaml"],
    ["--scenario", "in.yaml", "--graphviz", "in.yaml"],
    ["--scenario", "in.yaml", "--log", "./sub/../in.yaml"],
    ["--scenario", "in.yaml", "--log", "link-to-in.yaml"],
    ["--scenario", "in.yaml", "--log", "hard-in.yaml"],
    ["--scenario", "link-to-in.yaml", "--html", "in.yaml"],
    ["--log", "x", "--html", "x"],
    ["--log", "x", "--graphviz", "x"],
    ["--html", "x.html", "--graphviz", "./x.html"],
    ["--log", "new/x.jsonl", "--html", "link-to-new/x.jsonl"],
    ["--learn", "fixed", "--log", "x", "--html", "x"],
]


@pytest.mark.parametrize("argv", THROW_CLASHES, ids=[" ".join(a) for a in THROW_CLASHES])
def test_an_output_on_an_input_or_another_output_is_refused(capsys, files, no_robot, argv):
    (files / "sub").mkdir()
    (files / "link-to-in.yaml").symlink_to("in.yaml")
    os.link(files / "in.yaml", files / "hard-in.yaml")
    (files / "link-to-new").symlink_to("new")
    before = snapshot(files)
    line = refused(capsys, main, argv)
    assert "same file" in line
    assert snapshot(files) == before


def test_the_default_scenario_is_an_input_too(capsys, no_robot, tmp_path):
    package_file = SCENARIO_DIR / "paper.yaml"
    text = package_file.read_bytes()
    link = tmp_path / "log.jsonl"
    link.symlink_to(package_file)
    assert "same file" in refused(capsys, main, ["--log", str(link)])
    assert "same file" in refused(capsys, main, ["--html", str(package_file)])
    assert package_file.read_bytes() == text


PAPER_TABLE_CLASHES = [
    ["--readme", "R.md", "--markdown", "R.md"],
    ["--readme", "R.md", "--log", "R.md"],
    ["--readme", "R.md", "--markdown", "./R.md"],
    ["--markdown", "m.md", "--log", "m.md"],
    ["--scenario", "in.yaml", "--markdown", "in.yaml"],
    ["--system-scenario", "in.yaml", "--log", "in.yaml"],
    ["--scenario", "in.yaml", "--readme", "in.yaml"],
]


@pytest.mark.parametrize("argv", PAPER_TABLE_CLASHES, ids=[" ".join(a) for a in PAPER_TABLE_CLASHES])
def test_paper_table_refuses_an_output_on_an_input_or_another_output(capsys, files, no_robot,
                                                                     argv):
    (files / "in.yaml").write_text(EXAMPLE + "\n<!-- paper-table:begin -->\n"
                                   "<!-- paper-table:end -->\n".replace("<", "# <"))
    before = snapshot(files)
    line = refused(capsys, paper_table.main, ["--quick", *argv])
    assert "same file" in line or "markers" in line
    assert snapshot(files) == before


def test_two_scenarios_may_be_one_file(capsys, files, monkeypatch):
    """Inputs may coincide: only an output clashes."""
    def measured(*args, **kwargs):
        raise ValueError("stop here")
    monkeypatch.setattr(paper_table, "run_many", measured)
    assert paper_table.main(["--quick", "--workers", "1", "--scenario", "in.yaml",
                             "--system-scenario", "in.yaml"]) == 2
    assert "error: stop here" in capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.parametrize("argv", [
    ["--start", "in.yaml", "--out", "in.yaml"],
    ["--start", "in.yaml", "--out", "link-to-in.yaml"],
])
def test_calibrate_refuses_to_write_over_its_start(capsys, files, no_robot, argv):
    (files / "link-to-in.yaml").symlink_to("in.yaml")
    before = snapshot(files)
    assert "same file" in refused(capsys, calibrate.main, ["--target", "paper", *argv])
    assert snapshot(files) == before


@pytest.mark.parametrize("argv", [
    ["--quick"],
    ["--quick", "--out", str(SCENARIO_DIR / "paper.yaml")],
    ["--quick", "--out", str(SCENARIO_DIR / "smoke.yaml")],
    ["--quick", "--target", "paper-system", "--out", str(SCENARIO_DIR / "paper-system.yaml")],
])
def test_calibrate_quick_never_writes_the_packages_scenarios(capsys, no_robot, argv):
    if "--target" not in argv:
        argv = ["--target", "paper", *argv]
    before = snapshot(SCENARIO_DIR)
    assert "--quick" in refused(capsys, calibrate.main, argv)
    assert snapshot(SCENARIO_DIR) == before


def test_calibrate_by_target_name_may_refit_the_packages_scenario(capsys, monkeypatch):
    """`--target paper` (no --start, no --quick) is the documented way to refit paper.yaml:
    it starts from that file and replaces it, when the fit is done."""
    def fit(*args, **kwargs):
        raise ValueError("stop here")
    monkeypatch.setattr(calibrate, "calibrate", fit)
    before = snapshot(SCENARIO_DIR)
    assert "stop here" in refused(capsys, calibrate.main, ["--target", "paper", "--workers", "1"])
    assert snapshot(SCENARIO_DIR) == before


def test_calibrate_quick_runs_the_evaluations_it_is_given(capsys, tmp_path, monkeypatch):
    asked = []

    def fit(base, target, *, max_evaluations, **kwargs):
        asked.append(max_evaluations)
        raise ValueError("stop here")
    monkeypatch.setattr(calibrate, "calibrate", fit)
    out = str(tmp_path / "fit.yaml")
    refused(capsys, calibrate.main, ["--target", "paper", "--quick", "--out", out, "--workers", "1",
                                     "--max-evaluations", "7"])
    refused(capsys, calibrate.main, ["--target", "paper", "--quick", "--out", out, "--workers", "1"])
    assert asked == [7, calibrate.QUICK_EVALUATIONS]
    assert not (tmp_path / "fit.yaml").exists()


FIGURE_CLASHES = [
    ["--log", "out/figure8.json"],
    ["--log", "out/figure8.png"],
    ["--scenario", "out/figure8.json"],
    ["--scenario", "in.yaml", "--log", "in.yaml"],
    ["--log", str(SCENARIO_DIR / "paper.yaml")],
]


@pytest.mark.parametrize("argv", FIGURE_CLASHES, ids=[" ".join(a) for a in FIGURE_CLASHES])
def test_a_figures_outputs_are_not_its_inputs(capsys, files, no_robot, argv):
    (files / "out").mkdir()
    (files / "out" / "figure8.json").write_text(EXAMPLE)  # a scenario, as it happens
    before = snapshot(files)
    assert "same file" in refused(capsys, figure8.main, ["--quick", "--out", "out", *argv])
    assert snapshot(files) == before


@pytest.mark.parametrize("name", ["figure8.png", "figure8.json", "figure8.throws.jsonl.xz"])
def test_a_folder_where_a_figure_goes_is_refused_before_simulating(capsys, files, no_robot, name):
    (files / "out" / name).mkdir(parents=True)
    before = snapshot(files)
    line = refused(capsys, figure8.main, ["--quick", "--out", "out"])
    assert name in line and "folder" in line
    assert snapshot(files) == before


# -- a refused or failed run leaves every file as it was ----------------------------------
def test_a_refused_run_keeps_a_dangling_log_link_and_creates_nothing(capsys, tmp_path):
    link = tmp_path / "log.jsonl"
    link.symlink_to(tmp_path / "logs" / "target.jsonl")
    for argv in (["--scenario", "/no/such.yaml"], ["--duration-ms", "1"]):
        refused(capsys, main, [*argv, "--log", str(link), "--html", str(tmp_path / "a" / "x.html")])
        assert link.is_symlink() and not (tmp_path / "logs").exists()
        assert sorted(p.name for p in tmp_path.iterdir()) == ["log.jsonl"]


def test_a_throw_appends_through_a_dangling_log_link(capsys, tmp_path):
    link, target = tmp_path / "log.jsonl", tmp_path / "logs" / "target.jsonl"
    link.symlink_to(target)
    for n in (1, 2):
        assert main(["--duration-ms", "400", "--seed", str(n), "--log", str(link)]) == 0
        assert link.is_symlink() and os.readlink(link) == str(target)
        assert [json.loads(x)["seed"] for x in target.read_text().splitlines()] == list(range(1, n + 1))
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["log.jsonl", "logs", "target.jsonl"]


def test_checking_an_output_creates_nothing(tmp_path):
    deep = tmp_path / "a" / "b" / "log.jsonl"
    assert outputs.check_output_file(deep, "--log") == deep
    assert outputs.check_output_folder(tmp_path / "c" / "d", "--out") == tmp_path / "c" / "d"
    assert list(tmp_path.iterdir()) == []


def test_concurrent_checks_of_one_new_log_all_pass_and_leave_nothing(tmp_path):
    """Two runs started together on a new --log both run (the old probe created and
    unlinked the file, so one could see the other's half-made file vanish)."""
    path, errors = tmp_path / "new" / "log.jsonl", []

    def check():
        for _ in range(200):
            try:
                outputs.check_output_file(path, "--log")
            except Exception as e:  # noqa: BLE001 (any failure is the test's)
                errors.append(e)
    threads = [threading.Thread(target=check) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and list(tmp_path.iterdir()) == []


def test_writing_renames_every_file_into_place_or_none(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.json"
    a.write_text("old a")
    os.chmod(a, 0o640)
    with pytest.raises(RuntimeError):
        with outputs.writing(a, b) as (ta, tb):
            ta.write_text("new a")
            tb.write_text("new b")
            raise RuntimeError("the plot failed")
    assert a.read_text() == "old a" and not b.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]  # no temporaries left
    with outputs.writing(a, b) as (ta, tb):
        assert ta.suffix == ".png" and ta.parent == tmp_path  # beside it, its kind kept
        ta.write_text("new a")
        tb.write_text("new b")
    assert a.read_text() == "new a" and b.read_text() == "new b"
    assert a.stat().st_mode & 0o777 == 0o640  # an existing file keeps its mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.json"]


def test_a_symlink_is_written_through_never_replaced(tmp_path):
    link, target = tmp_path / "page.html", tmp_path / "pages" / "real.html"
    link.symlink_to(target)  # dangling: its target's folder does not exist either
    outputs.write_text(link, "one")
    assert link.is_symlink() and target.read_text() == "one"
    outputs.write_text(link, "two")
    assert link.is_symlink() and target.read_text() == "two"


def test_throw_log_appends_through_a_link_and_replaces_only_at_close(tmp_path):
    link, target = tmp_path / "log.jsonl", tmp_path / "logs" / "t.jsonl"
    link.symlink_to(target)
    with AttemptLog(link) as log:
        log.write({"n": 1})
    with AttemptLog(link) as log:
        log.write({"n": 2})
    assert link.is_symlink() and [json.loads(x)["n"] for x in target.read_text().splitlines()] == [1, 2]
    own = tmp_path / "figure.throws.jsonl"
    own.write_text('{"n": 0}\n')
    log = AttemptLog(own, replace=True)
    log.write({"n": 9})
    assert own.read_text() == '{"n": 0}\n'  # the old log stands until the run ends
    log.close(keep=False)  # a run refused after throwing: the old log stays
    assert own.read_text() == '{"n": 0}\n'
    with pytest.raises(KeyboardInterrupt):
        with AttemptLog(own, replace=True) as log:
            log.write({"n": 7})
            raise KeyboardInterrupt  # Ctrl-C: the throws made are kept
    assert own.read_text() == '{"n": 7}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure.throws.jsonl", "log.jsonl", "logs"]


def _fake_figure(tmp_path, measure, plot):
    parser = runner.figure_parser("fake", "a fake figure")
    return lambda argv: runner.run_figure(argv, task="throw", commands=(1,), prog="fake", parser=parser,
                                          name="fake",
                                          measure=measure, plot=plot, summary=lambda d: "done")


def _old_figure(out: pathlib.Path):
    out.mkdir()
    for name, text in (("fake.png", "old png"), ("fake.json", "{}\n"),
                       ("fake.throws.jsonl.xz", '{"old": 1}\n')):
        (out / name).write_text(text)


def test_a_figure_that_fails_while_plotting_leaves_the_old_png_json_and_log(capsys, tmp_path):
    out = tmp_path / "out"
    _old_figure(out)
    before = snapshot(tmp_path)

    def measure(args, scenario, log):
        log.write({"n": 1})
        return {"x": 1.0}

    def plot(data, path):
        pathlib.Path(path).write_bytes(b"half a png")
        raise ValueError("the plot cannot be drawn")
    program = _fake_figure(tmp_path, measure, plot)
    with pytest.raises(ValueError):
        program(["--out", str(out)])
    assert snapshot(tmp_path) == before


def test_a_figure_refused_after_throwing_keeps_its_old_log(capsys, tmp_path):
    out = tmp_path / "out"
    _old_figure(out)
    before = snapshot(tmp_path)

    def measure(args, scenario, log):
        log.write({"n": 1})
        raise ValueError("the seeds would pass 2^32 - 1")
    program = _fake_figure(tmp_path, measure, lambda data, path: None)
    assert "2^32" in refused(capsys, program, ["--out", str(out)])
    assert snapshot(tmp_path) == before


def test_an_interrupted_figure_leaves_its_old_files_and_keeps_its_throws_beside(capsys, tmp_path):
    out = tmp_path / "out"
    _old_figure(out)
    before = snapshot(tmp_path)

    def measure(args, scenario, log):
        log.write({"n": 1})
        raise KeyboardInterrupt  # Ctrl-C after one throw
    program = _fake_figure(tmp_path, measure, lambda data, path: None)
    assert program(["--out", str(out)]) == 130
    kept = out / "fake.throws.interrupted.jsonl.xz"
    assert attempt_log_lines(kept) == ['{"n": 1}'] and kept.name in capsys.readouterr().err
    kept.unlink()
    assert snapshot(tmp_path) == before  # the PNG, JSON and log of the old figure, no temporaries


def test_a_figure_with_numbers_json_cannot_hold_writes_neither_file(capsys, tmp_path):
    out = tmp_path / "out"
    _old_figure(out)
    before = snapshot(tmp_path)
    drawn = []

    def measure(args, scenario, log):
        log.write({"n": 1})  # a throw (a run of none is refused before this check)
        return {"x": float("nan")}
    program = _fake_figure(tmp_path, measure, lambda data, path: drawn.append(path))
    with pytest.raises(ValueError):
        program(["--out", str(out)])
    assert drawn == [] and snapshot(tmp_path) == before


def test_a_figure_writes_png_and_json_together(capsys, tmp_path):
    out = tmp_path / "out"
    _old_figure(out)

    def measure(args, scenario, log):
        log.write({"n": 1})
        return {"x": 2.0}
    program = _fake_figure(tmp_path, measure, lambda data, path: pathlib.Path(path).write_text("png"))
    assert program(["--out", str(out)]) == 0
    assert (out / "fake.png").read_text() == "png"
    assert json.loads((out / "fake.json").read_text()) == {"x": 2.0}
    assert attempt_log_lines(out / "fake.throws.jsonl.xz") == ['{"n": 1}']
    assert sorted(p.name for p in out.iterdir()) == ["fake.json", "fake.png", "fake.throws.jsonl.xz"]


# -- special files: refused from stat, never opened ---------------------------------------
@pytest.fixture
def fifo(tmp_path, alarm):
    path = tmp_path / "fifo"
    os.mkfifo(path)
    return str(path)


@pytest.mark.parametrize("option", ["--scenario", "--log", "--html", "--graphviz"])
def test_a_fifo_is_refused_without_blocking(capsys, no_robot, fifo, option):
    start = time.monotonic()
    line = refused(capsys, main, [option, fifo])
    assert "FIFO" in line and time.monotonic() - start < 5


@pytest.mark.parametrize("argv", [
    ["--log", "/dev/full"], ["--html", "/dev/full"], ["--graphviz", "/dev/null"],
    ["--log", "/dev/null"], ["--scenario", "/dev/zero"], ["--scenario", "/dev/full"],
])
def test_a_device_is_refused_up_front(capsys, no_robot, argv):
    line = refused(capsys, main, argv)
    assert argv[1] in line and ("device" in line or "not a regular file" in line)


def test_a_socket_is_refused_as_an_output(capsys, no_robot, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a short path for AF_UNIX
    with socket.socket(socket.AF_UNIX) as s:
        s.bind("sock")
        assert "socket" in refused(capsys, main, ["--log", "sock"])


@pytest.mark.parametrize("program,argv", [
    (paper_table.main, ["--quick", "--markdown", "{fifo}"]),
    (paper_table.main, ["--quick", "--readme", "{fifo}"]),
    (paper_table.main, ["--quick", "--log", "/dev/full"]),
    (paper_table.main, ["--quick", "--scenario", "{fifo}"]),
    (figure5.main, ["--quick", "--out", "{tmp}", "--log", "{fifo}"]),
    (figure5.main, ["--quick", "--out", "{tmp}", "--scenario", "{fifo}"]),
    (calibrate.main, ["--target", "paper", "--out", "{fifo}"]),
    (calibrate.main, ["--target", "paper", "--out", "{tmp}/x.yaml", "--start", "{fifo}"]),
], ids=lambda x: " ".join(x) if isinstance(x, list) else x.__module__)
def test_the_scripts_refuse_special_files_without_blocking(capsys, no_robot, fifo, tmp_path,
                                                           program, argv):
    argv = [a.format(fifo=fifo, tmp=tmp_path / "o") for a in argv]
    line = refused(capsys, program, argv)
    assert "FIFO" in line or "device" in line or "not a regular file" in line


def test_a_fifo_where_a_figure_goes_is_refused(capsys, no_robot, tmp_path, alarm):
    (tmp_path / "out").mkdir()
    os.mkfifo(tmp_path / "out" / "figure8.json")
    assert "FIFO" in refused(capsys, figure8.main, ["--quick", "--out", str(tmp_path / "out")])


# -- concurrency --------------------------------------------------------------------------
def test_a_second_run_into_one_out_folder_is_refused(capsys, no_robot, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".figure8.lock", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        line = refused(capsys, figure8.main, ["--quick", "--out", str(out)])
    assert "another run" in line and "figure8" in line


def test_figures_of_different_names_share_a_folder(tmp_path):
    with outputs.folder_lock(tmp_path, "figure7"), outputs.folder_lock(tmp_path, "figure8"):
        with pytest.raises(UsageError, match="another run"):
            with outputs.folder_lock(tmp_path, "figure8"):
                pass


WRITER = """
import sys
from diagrams.logs import AttemptLog
with AttemptLog(sys.argv[1]) as log:
    for n in range(int(sys.argv[3])):
        log.write(dict(writer=sys.argv[2], n=n, pad="x" * 70000))
"""


def test_runs_sharing_one_log_never_break_a_line(tmp_path):
    """Three processes append 40 lines of 70 kB each to one log (more than a pipe's or a
    buffer's atomic write): every line is whole, and each writer's lines are in order."""
    path = tmp_path / "shared.jsonl"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(path), w, "40"], cwd=ROOT)
             for w in "abc"]
    assert [p.wait(timeout=60) for p in procs] == [0, 0, 0]
    records = [json.loads(line) for line in path.read_text().splitlines()]
    assert len(records) == 120
    for w in "abc":
        assert [r["n"] for r in records if r["writer"] == w] == list(range(40))


# -- repeated options ---------------------------------------------------------------------
REPEATS = [
    (main, ["--scenario", "/no/such.yaml", "--scenario", "paper"], "--scenario"),
    (main, ["--seed", "1", "--seed", "2"], "--seed"),
    (main, ["--seed=1", "--seed", "1"], "--seed"),
    (main, ["--json", "--json"], "--json"),
    (main, ["--learn", "fixed", "--learn", "refined"], "--learn"),
    (main, ["--log", "a.jsonl", "--log=b.jsonl"], "--log"),
    (main, ["--meshcat", "--meshcat-host", "*", "--meshcat-host", "localhost"], "--meshcat-host"),
    (figure5.main, ["--out", "a", "--out", "b"], "--out"),
    (figure8.main, ["--quick", "--quick"], "--quick"),
    (paper_table.main, ["--markdown", "a.md", "--markdown", "b.md"], "--markdown"),
    (calibrate.main, ["--target", "paper", "--target", "paper-system"], "--target"),
]


@pytest.mark.parametrize("program,argv,flag", REPEATS, ids=[" ".join(a) for _, a, _ in REPEATS])
def test_an_option_given_twice_is_refused(capsys, no_robot, tmp_path, monkeypatch, program,
                                          argv, flag):
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, program, argv)
    assert flag in line and "more than once" in line
    assert list(tmp_path.iterdir()) == []


def test_benchmark_refuses_a_repeated_option(capsys):
    from analysis import benchmark
    assert "more than once" in refused(capsys, benchmark.main, ["--repeats", "1", "--repeats", "2"])


def test_accumulating_options_may_repeat_and_values_are_not_options():
    p = OneLineParser(prog="p")
    p.add_argument("--tag", action="append")
    p.add_argument("-v", action="count")
    p.add_argument("--y", type=float)
    args = p.parse_args(["--tag", "a", "--tag", "b", "-v", "-v", "--y", "-0.3"])
    assert args.tag == ["a", "b"] and args.v == 2 and args.y == -0.3
    with pytest.raises(UsageError, match="more than once"):
        p.parse_args(["--y", "1", "--y", "2"])
    assert isinstance(p, argparse.ArgumentParser)


# -- Meshcat hosts ------------------------------------------------------------------------
BAD_HOSTS = [
    (["--meshcat-host", "localhost"], "--meshcat"),
    (["--meshcat-host", "127.0.0.1"], "--meshcat"),
    (["--html", "x.html", "--meshcat-host", "*"], "--meshcat"),
    (["--html", "x.html", "--meshcat-host", "localhost"], "--meshcat"),
    (["--meshcat", "--meshcat-host", ""], "hostname"),
    (["--meshcat", "--meshcat-host", " "], "hostname"),
    (["--meshcat", "--meshcat-host", "localhost "], "hostname"),
    (["--meshcat", "--meshcat-host", " localhost"], "hostname"),
    (["--meshcat", "--meshcat-host", "localhost:7000"], "hostname"),
    (["--meshcat", "--meshcat-host", "127.0.0.1:7000"], "hostname"),
    (["--meshcat", "--meshcat-host", "[::1]:7000"], "hostname"),
    (["--meshcat", "--meshcat-host", "http://localhost"], "hostname"),
    (["--meshcat", "--meshcat-host", "local host"], "hostname"),
    (["--meshcat", "--meshcat-host=-localhost"], "hostname"),
    (["--meshcat", "--meshcat-host", "a..b"], "hostname"),
    (["--meshcat", "--meshcat-host", "no-such-host.invalid"], "resolve"),
]


@pytest.mark.parametrize("argv,says", BAD_HOSTS, ids=[repr(a) for a, _ in BAD_HOSTS])
def test_a_bad_meshcat_host_is_refused_before_anything_starts(capsys, no_robot, tmp_path,
                                                              monkeypatch, argv, says):
    monkeypatch.chdir(tmp_path)
    assert says in refused(capsys, main, argv)
    assert list(tmp_path.iterdir()) == []


def test_a_host_that_does_not_resolve_in_time_is_refused(capsys, no_robot, monkeypatch):
    def hang(*args, **kwargs):
        time.sleep(5)
        return []
    monkeypatch.setattr(diagrams.throw.program.socket, "getaddrinfo", hang)
    monkeypatch.setattr(diagrams.throw.program, "RESOLVE_TIMEOUT", 0.3)
    start = time.monotonic()
    assert "not resolved within" in refused(capsys, main, ["--meshcat", "--meshcat-host",
                                                           "slow.example"])
    assert time.monotonic() - start < 2


@pytest.mark.parametrize("host", ["*", "localhost", "127.0.0.1", "::1", "0.0.0.0"])
def test_good_meshcat_hosts_pass(host):
    assert diagrams.throw.program.check_meshcat_host(host) == host


# -- start-up signals ---------------------------------------------------------------------
@pytest.mark.parametrize("program", ["diagrams.throw", "analysis.figure5"])
@pytest.mark.parametrize("signum,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_pydrake_loads_is_its_exit_code_without_a_traceback(tmp_path, program,
                                                                           signum, code):
    proc = subprocess.Popen([sys.executable, "-m", program, "--out", str(tmp_path)][
        :None if program.startswith("analysis") else 3], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait until the program catches SIGTERM (its first lines), at most 1 s: pydrake, which
    # takes longer than that to load, is then still loading.
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline and not _catches_sigterm(proc.pid):
        time.sleep(0.01)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, (proc.returncode, err)
    assert "Traceback" not in err


def _catches_sigterm(pid: int) -> bool:
    try:
        status = pathlib.Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next((line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), "0")
    return bool(int(caught, 16) & (1 << (signal.SIGTERM - 1)))


# -- a stdout that is not UTF-8 -----------------------------------------------------------
def test_a_non_utf8_stdout_gets_escapes_not_a_traceback(monkeypatch):
    raw = io.BytesIO()
    stream = io.TextIOWrapper(raw, encoding="ascii")
    monkeypatch.setattr(sys, "stdout", stream)
    assert run_program(lambda: print("Δ 3° ψ —") or 0, prog="p") == 0
    stream.flush()
    assert raw.getvalue() == b"\\u0394 3\\xb0 \\u03c8 \\u2014\n"


@pytest.mark.parametrize("argv", [["--learn", "fixed", "--throws", "1"],
                                  ["--learn", "fixed", "--throws", "1", "--target-lateral-m", "0.3"]])
def test_the_program_runs_on_an_ascii_stdout(argv):
    env = dict(os.environ, PYTHONIOENCODING="ascii", LC_ALL="C")
    done = subprocess.run([sys.executable, "-m", "diagrams.throw", *argv], cwd=ROOT, env=env,
                          capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr.decode()
    assert b"Traceback" not in done.stderr
    done.stdout.decode("ascii")  # every byte printable on it


# -- graphviz -----------------------------------------------------------------------------
@pytest.fixture
def fake_dot(tmp_path, monkeypatch):
    """A `dot` on PATH that writes a small SVG (the machine may have no Graphviz)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    dot = bin_dir / "dot"
    dot.write_text('#!/bin/sh\n# dot -Tsvg IN -o OUT\necho "<svg/>" > "$4"\n')
    dot.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    return dot


@pytest.mark.parametrize("argv,says", [
    (["--graphviz", "g.svg"], "name the .dot"),
    (["--graphviz", "G.dot", "--html", "G.svg"], "same file"),
    (["--graphviz", "folder.dot"], "folder"),
])
def test_the_svg_beside_the_dot_file_is_checked_up_front(capsys, no_robot, fake_dot, tmp_path,
                                                         monkeypatch, argv, says):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "folder.svg").mkdir()
    before = snapshot(tmp_path)
    assert says in refused(capsys, main, argv)
    assert snapshot(tmp_path) == before


def test_graphviz_writes_both_files_and_nothing_before_a_refusal(capsys, fake_dot, tmp_path):
    high = tmp_path / "high.yaml"  # a 100° release cannot rise to 3 m at the plate
    high.write_text("model:\n  release_angle_deg: 100.0\ntarget:\n  height: 3.0\n")
    dot = tmp_path / "g" / "g.dot"
    assert "out of reach" in refused(capsys, main, ["--scenario", str(high), "--graphviz", str(dot)])
    assert not (tmp_path / "g").exists()
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["--graphviz", str(dot), "--duration-ms", "400"]) == 0
    err = capsys.readouterr().err
    assert dot.read_text().startswith("digraph") and (tmp_path / "g" / "g.svg").read_text() == "<svg/>\n"
    assert err.count("wrote") == 2


# -- pools: refused in one line, before any Client or process ------------------------------
@pytest.mark.parametrize("argv,says", [
    (["--dask", "garbage"], "not a scheduler address"),
    (["--dask", ""], "not a scheduler address"),
    (["--dask", "tcp://127.0.0.1"], "not a scheduler address"),
    (["--dask", "tcp://127.0.0.1:99999"], "not a scheduler address"),
    (["--dask", "tcp://host:8786 "], "not a scheduler address"),
    (["--dask", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers"),
])
def test_a_malformed_dask_address_is_one_line_at_once(capfd, no_robot, tmp_path, monkeypatch,
                                                      argv, says):
    """No Client is made for it (one was, and its collection printed a 10-line traceback
    after a 10 s hang)."""
    import distributed

    def no_client(*args, **kwargs):
        raise AssertionError("a dask Client was made for a malformed address")
    monkeypatch.setattr(distributed, "Client", no_client)
    start = time.monotonic()
    code = figure6.main(["--quick", "--out", str(tmp_path / "o"), *argv])
    err = capfd.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and says in err, err
    assert time.monotonic() - start < 2


def test_benchmark_refuses_workers_without_a_batch(capsys, no_robot):
    from analysis import benchmark
    assert "--batch 0" in refused(capsys, benchmark.main, ["--batch", "0", "--workers", "2"])


def test_an_unwritable_home_adds_no_lines_to_a_refusal(tmp_path):
    """matplotlib warned in two lines (its config folder) before the one line of a refusal."""
    env = {k: v for k, v in os.environ.items() if k not in ("MPLCONFIGDIR", "XDG_CONFIG_HOME")}
    env["HOME"] = "/proc/no-home"
    done = subprocess.run([sys.executable, "-m", "analysis.figure5", "--seed", "x", "--out",
                           str(tmp_path)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
