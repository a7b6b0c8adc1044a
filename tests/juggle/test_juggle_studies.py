"""The juggle studies (analysis/juggle_hits, juggle_context, juggle_stability) under the output
policy of ``analysis.shared.runner.run_figure``: a scenario of the throw's family, an output that is a
device, a FIFO, a folder or the scenario itself, and a second run into one folder are refused
up front, in one line with exit code 2, before any juggle; an interrupted rerun leaves the old
study whole; the options' seeds reach ``diagrams.cli.MAX_SEED`` and no further."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from analysis import figure5, juggle_context, juggle_hits, juggle_stability
from diagrams.cli import MAX_SEED
from diagrams.outputs import folder_lock
from diagrams.scenario_files import scenario_path
from tests.helpers import refused

ROOT = pathlib.Path(__file__).resolve().parents[2]
STUDIES = {"juggle_hits": juggle_hits, "juggle_context": juggle_context,
           "juggle_stability": juggle_stability}
# The fewest juggles each study can be asked for.
SMALL = {"juggle_hits": ["--seeds", "1", "--hits", "2", "--methods", "none"],
         "juggle_context": ["--quick"], "juggle_stability": ["--quick"]}


@pytest.fixture
def no_juggle(monkeypatch):
    """Fails the test if a study starts to measure."""
    def refuse(*args, **kwargs):
        raise AssertionError("the study measured before the refusal")
    for module in STUDIES.values():
        monkeypatch.setattr(module, "measure", refuse)


def _juggle_scenario(tmp_path) -> pathlib.Path:
    path = tmp_path / "mine.yaml"
    path.write_text(scenario_path("juggle").read_text())
    return path


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_a_throw_scenario_is_refused_by_the_juggle_studies(capsys, no_juggle, name):
    line = refused(capsys, STUDIES[name].main, ["--scenario", "paper"])
    assert "is a throw scenario, not a juggle scenario" in line


def test_a_juggle_scenario_is_refused_by_a_throw_figure(capsys, no_robot, tmp_path):
    line = refused(capsys, figure5.main, ["--quick", "--out", str(tmp_path), "--scenario", "juggle"])
    assert "is a juggle scenario, not a throw scenario" in line
    assert list(tmp_path.iterdir()) == []


def _outputs(name, scenario=None) -> str:
    """The outputs' NAME of a study of scenario (juggle_hits names its own by the scenario)."""
    return juggle_hits.study_name(scenario) if name == "juggle_hits" else name


@pytest.mark.parametrize("name", sorted(STUDIES))
@pytest.mark.parametrize("kind", ["device", "fifo", "folder png", "the scenario"])
def test_an_output_that_cannot_be_the_studys_is_refused_before_any_juggle(capsys, no_juggle,
                                                                          tmp_path, name, kind):
    out = tmp_path / "out"
    out.mkdir()
    argv = ["--out", str(out)] + SMALL[name]
    if kind == "device":
        (out / f"{name}.json").symlink_to("/dev/null")
        says = "character device"
    elif kind == "fifo":
        os.mkfifo(out / f"{name}.json")
        says = "FIFO"
    elif kind == "folder png":
        (out / f"{name}.png").mkdir()
        says = "is a folder"
    else:  # the study's JSON is (a link to) the scenario it reads
        scenario = _juggle_scenario(tmp_path)
        (out / f"{_outputs(name, str(scenario))}.json").symlink_to(scenario)
        argv += ["--scenario", str(scenario)]
        says = "is the same file as --scenario"
    before = sorted(p.name for p in out.iterdir())
    assert says in refused(capsys, STUDIES[name].main, argv)
    assert sorted(p.name for p in out.iterdir()) == before


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_a_second_study_into_one_folder_at_once_is_refused(capsys, no_juggle, tmp_path, name):
    with folder_lock(tmp_path, name):  # the first run, still writing
        line = refused(capsys, STUDIES[name].main, ["--out", str(tmp_path)] + SMALL[name])
    assert "another run is writing" in line


@pytest.mark.parametrize("name", ["juggle_context", "juggle_stability"])
def test_a_study_that_made_no_attempt_writes_nothing(capsys, monkeypatch, tmp_path, name):
    empty = dict(refined=dict(hits=[]), kalman=dict(hits=[]), local=dict(runs=[]), runs=[],
                 bisection=[])
    monkeypatch.setattr(STUDIES[name], "measure", lambda args, scenario, log: empty)
    assert "made no hit" in refused(capsys, STUDIES[name].main, ["--out", str(tmp_path)] + SMALL[name])
    assert list(tmp_path.iterdir()) == []


def test_a_method_named_twice_is_refused(capsys, no_juggle, tmp_path):
    line = refused(capsys, juggle_hits.main, ["--out", str(tmp_path), "--methods", "none,none"])
    assert "none given more than once" in line


def test_the_hits_study_takes_the_last_seed_and_refuses_one_past_it(capsys, tmp_path):
    # Two hits from MAX_SEED − 1 use the camera seeds MAX_SEED − 1 and MAX_SEED.
    argv = ["--out", str(tmp_path), "--seeds", "1", "--hits", "2", "--methods", "none"]
    assert juggle_hits.main(argv + ["--seed", str(MAX_SEED - 1)]) == 0
    data = juggle_hits.read_figure(tmp_path)
    assert data["runs"][0]["seed"] == MAX_SEED - 1 and data["runs"][0]["consecutive_hits"] == 2
    capsys.readouterr()
    line = refused(capsys, juggle_hits.main, argv + ["--seed", str(MAX_SEED)])
    assert str(MAX_SEED + 1) in line
    # The second seed's juggle starts 1000 seeds on.
    line = refused(capsys, juggle_hits.main, argv[:3] + ["2"] + argv[4:] + ["--seed", str(MAX_SEED - 1000)])
    assert str(MAX_SEED + 1) in line


def test_the_context_study_takes_the_last_seeds_its_local_juggles_may_use(capsys, monkeypatch,
                                                                         tmp_path):
    # Its local juggles may run from seed + 1000 (LOCAL_SEEDS − 1), 8 hits each (--quick).
    last = MAX_SEED - 1000 * (juggle_context.LOCAL_SEEDS - 1) - 8 + 1

    def measured(args, scenario, log):
        raise ValueError(f"measured from seed {args.seed}")
    monkeypatch.setattr(juggle_context, "measure", measured)
    argv = ["--out", str(tmp_path), "--quick", "--seed"]
    assert f"measured from seed {last}" in refused(capsys, juggle_context.main, argv + [str(last)])
    assert str(MAX_SEED + 1) in refused(capsys, juggle_context.main, argv + [str(last + 1)])


def _files(out: pathlib.Path) -> dict:
    return {p.name: p.read_bytes() for p in out.iterdir()}


def test_a_rerun_killed_midway_leaves_the_old_study_whole(tmp_path):
    out = tmp_path / "out"
    assert juggle_hits.main(["--out", str(out), "--seeds", "1", "--hits", "3", "--methods", "none"]) == 0
    old, before = juggle_hits.read_figure(out), _files(out)
    assert sorted(before) == ["juggle_hits.hits.jsonl.xz", "juggle_hits.json", "juggle_hits.png"]
    proc = subprocess.Popen([sys.executable, "-m", "analysis.juggle_hits", "--out", str(out),
                             "--seeds", "2", "--hits", "300", "--methods", "fixed"], cwd=ROOT,
                            env=dict(os.environ, MPLBACKEND="Agg"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        # The new run's hits land in a live temporary: stop it once some have.
        while time.monotonic() < deadline and not any(
                p.stat().st_size > 100 for p in out.glob(".*.live.gz")):
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    interrupted = out / "juggle_hits.hits.interrupted.jsonl.xz"
    after = _files(out)
    assert {k: v for k, v in after.items() if k != interrupted.name} == before  # no temporaries
    assert juggle_hits.read_figure(out) == old
    # nothing the interrupted run juggled is lost: its hits are kept beside the study
    kept = juggle_hits.read_hits(interrupted)
    assert kept and {r["method"] for r in kept} == {"fixed"} and interrupted.name in err
