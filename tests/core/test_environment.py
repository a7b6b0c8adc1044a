"""The environment a program starts in: a working folder that holds folders named like the
package's scenarios, a working folder that was deleted, a locale pydrake cannot read its files
in. Each is one line and exit 2, or a run that works, never a traceback."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

from diagrams.scenario_files import SCENARIO_DIR, ScenarioError, load_typed, scenario_path

ROOT = pathlib.Path(__file__).resolve().parents[2]


def run(argv, *, cwd, env=None, timeout=300):
    env = dict(os.environ if env is None else env, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, *argv], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_a_bare_name_means_the_packages_scenario_whatever_the_working_folder_holds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper").mkdir()
    (tmp_path / "juggle").write_text("not a scenario")
    assert scenario_path("paper") == SCENARIO_DIR / "paper.yaml"
    assert scenario_path("juggle") == SCENARIO_DIR / "juggle.yaml"
    assert scenario_path("./paper") == pathlib.Path("paper")  # a path is a path
    assert scenario_path("paper.yaml") == pathlib.Path("paper.yaml")


def test_the_default_runs_beside_folders_named_like_its_scenarios(tmp_path):
    for name in ("paper", "juggle"):
        (tmp_path / name).mkdir()
    throw = run(["-m", "diagrams.throw", "--json", "--duration-ms", "150"], cwd=tmp_path)
    assert throw.returncode == 0, throw.stderr
    assert json.loads(throw.stdout)["status"] == "hit"
    juggle = run(["-m", "diagrams.juggle", "--hits", "2", "--json"], cwd=tmp_path)
    assert juggle.returncode == 0, juggle.stderr
    assert json.loads(juggle.stdout)["budget"] == 2


def test_a_bare_name_that_is_only_a_local_file_says_how_to_name_the_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine").write_text("name: mine\n")
    with pytest.raises(ScenarioError, match=r"write \./mine"):
        load_typed("mine", data=None, default=lambda: None, kind=object, validate=lambda s: s)


def test_a_deleted_working_folder_is_one_line_and_exit_2(tmp_path):
    gone = tmp_path / "gone"
    gone.mkdir()
    # the child removes its own working folder before Python starts the program
    script = f'cd "{gone}" && rmdir "{gone}" && exec "{sys.executable}" -m diagrams.throw'
    proc = subprocess.run(["sh", "-c", script],
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        "python -m diagrams.throw: error: the working folder no longer exists; run from a folder that does"]


@pytest.mark.parametrize("program", ["diagrams.throw", "analysis.figure5"])
def test_a_locale_pydrake_cannot_read_its_files_in_is_one_line_that_says_what_to_set(tmp_path, program):
    env = {k: v for k, v in os.environ.items() if not k.startswith("LC_") and k != "LANG"}
    env.update(LC_ALL="C", PYTHONUTF8="0", PYTHONCOERCECLOCALE="0")
    proc = run(["-m", program], cwd=tmp_path, env=env)
    assert proc.returncode == 2 and proc.stdout == ""
    (line,) = proc.stderr.splitlines()
    assert line.startswith(f"python -m {program}: error: the locale's encoding is")
    assert "LC_ALL=C.UTF-8" in line
    # and with what it says to set, the same program starts (here: its --help)
    env["LC_ALL"] = "C.UTF-8"
    assert run(["-m", program, "--help"], cwd=tmp_path, env=env).returncode == 0
