"""analysis/peers on the juggle: a quick run (one juggle a method, 25 hits; the SAC agent a few
episodes where stable-baselines3 is installed): its JSON against its log, the same seeds for
every method, and the refusals."""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import subprocess
import sys

import pytest

pytest.importorskip("bayes_opt")
pytest.importorskip("cma")

from analysis import peers  # noqa: E402
from analysis.shared.measures import first_within  # noqa: E402
from diagrams.logs import read_attempt_log, read_json_file  # noqa: E402
from tests.helpers import ROOT  # noqa: E402

try:
    import stable_baselines3  # noqa: F401
    RL_EPISODES = 6
except ImportError:  # the rl extra (stable-baselines3, torch) is not installed: no agent
    RL_EPISODES = 0


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("peers")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = peers.main(["--case", "juggle", "--quick", "--seeds", "1", "--workers", "1",
                           "--quiet", "--rl-episodes", str(RL_EPISODES), "--out", str(out)])
    js = out / "peers-juggle.json"
    return code, stdout.getvalue(), out, read_json_file(js) if js.exists() else None


def test_writes_its_figure_json_and_log(quick):
    code, stdout, out, data = quick
    assert code == 0, stdout
    assert (out / "peers-juggle.png").exists() and "peers juggle" in stdout
    log = read_attempt_log(out / "peers-juggle.hits.jsonl.xz")
    assert len(log) == data["attempts_made"] > 0
    assert data["quick"] is True and data["budget"] == peers.CASES["juggle"]["quick_budget"]
    expected = peers.LEARNERS + ["hybr", "bo", "cma"] + (["sac"] if RL_EPISODES else [])
    assert list(data["summary"]) == expected


def test_each_sessions_row_is_a_recount_of_its_log_lines(quick):
    _, _, out, data = quick
    log = read_attempt_log(out / "peers-juggle.hits.jsonl.xz")
    for row in data["sessions"]:
        mine = [r for r in log if r["method"] == row["method"] and r["seed0"] == row["seed"]]
        assert [r["n"] for r in mine] == list(range(row["attempts"]))
        assert [r["seed"] for r in mine] == [row["seed"] + r["n"] for r in mine]  # s + n
        hits = [r for r in mine if r["status"] == "hit"]
        assert row["hits"] == len(hits)
        apex = []
        for r in mine:
            if r["status"] != "hit":
                break
            apex.append(None if r["apex_true_m"] is None else abs(r["apex_true_m"] - r["p_d"][0]))
        assert row["true_miss_cm"] == pytest.approx([None if a is None else 100 * a for a in apex])
        assert row["first_true_success"] == first_within(apex, 0.02)
    # every method saw the same seeds and its first context from the same drop (to the juggle
    # simulator's repeatability across begins on one task, about 1e-8: docs/gym.md)
    firsts = [r["incoming"] for r in log if r["n"] == 0 and r["method"] != "sac-training"]
    assert len(firsts) == len(data["summary"])
    for incoming in firsts[1:]:
        assert incoming == pytest.approx(firsts[0], abs=1e-8)


def test_the_rl_agents_training_episodes_are_logged_attempts(quick):
    if not RL_EPISODES:
        pytest.skip("stable-baselines3 is not installed (the rl extra): no RL agent trained")
    _, _, out, data = quick
    log = read_attempt_log(out / "peers-juggle.hits.jsonl.xz")
    training = [r for r in log if r["method"] == "sac-training"]
    assert data["rl_training"]["episodes"] == RL_EPISODES
    assert [r["n"] for r in training] == list(range(RL_EPISODES))
    errors = data["rl_training"]["apex_true_error_m"]
    assert [e is not None for e in errors] == [r["status"] == "hit" and r["apex_true_m"] is not None
                                               for r in training]
    # a juggle's hits in turn: each episode the next hit of its juggle (seeded as a session's),
    # or the first of a new one where the last lost the ball or reached the budget
    k = [r["session_attempt"] for r in training]
    assert k[0] == 0 and all(b == 0 or b == a + 1 for a, b in zip(k, k[1:]))
    assert all(r["seed"] == r["session_seed"] + r["session_attempt"] for r in training)
    assert all(b == 0 for a, b, r in zip(k, k[1:], training) if r["status"] != "hit")
    assert data["rl_training"]["juggles_begun"] == k.count(0)
    assert data["rl_training"]["longest_juggle"] == 1 + max(k)


@pytest.mark.parametrize("argv,message", [
    (["--case", "throw", "--rl-episodes", "5"], "the juggle only"),
    (["--case", "juggle", "--scenario", "paper"], "juggle"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, tmp_path):
    run = subprocess.run([sys.executable, "-m", "analysis.peers", *argv, "--out", str(tmp_path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run.returncode == 2, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and message in run.stderr
    assert not list(tmp_path.iterdir())


def test_a_peer_whose_library_is_missing_is_refused_before_any_attempt(tmp_path):
    code = ("import sys; sys.modules['cma'] = None\n"
            "from analysis.peers import main\n"
            f"sys.exit(main(['--case', 'juggle', '--out', {str(tmp_path)!r}]))\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=120, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().splitlines() == [
        "python -m analysis.peers: error: the peer needs 'cma': pip install '.[peers]'"]
    assert not list(tmp_path.iterdir())
