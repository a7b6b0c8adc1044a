"""The juggle end to end: a short juggle, the learners' protocol on it, a ball sent
out of reach, and the program's output and refusals."""

from __future__ import annotations

import json
import lzma

import numpy as np
import pytest

import diagrams.juggle.task
from diagrams.juggle.program import main
from diagrams.juggle.task import JuggleTask, ModelOnly
from diagrams.learn import learn, make_learner
from diagrams.logs import read_json_file
from systems.learners.protocols import ContextObserver, Learner

PROG_ERROR = "python -m diagrams.juggle: error:"


@pytest.fixture(scope="module")
def juggle_task() -> JuggleTask:
    return JuggleTask()


def test_a_short_juggle_hits_every_ball_and_the_camera_sees_what_happened(juggle_task):
    task = juggle_task
    s = task.begin(seed=1)
    # The dropped ball comes in at sqrt(2 g 0.7) = 3.71 m/s, at the drop point, on the plane.
    assert s[5] == pytest.approx(-np.sqrt(2 * 9.81 * 0.7), abs=0.05)
    np.testing.assert_allclose(s[:3], [0.02, -0.01, 0.0], atol=0.01)
    results = []
    for n in range(5):
        task.model.set_context(s)
        r = task.attempt(task.model.S_hat_inv(task.p_d), seed=10 + n)
        results.append(r)
        assert r.status == "hit" and not r.final and r.hits == n + 1, r.message
        # The camera's fit of the flight finds the apex the monitor saw, within its noise.
        assert r.p[0] == pytest.approx(r.apex_true, abs=0.01)
        s = r.context
        json.dumps(r.to_json(), allow_nan=False)
    # Where each ball truly came down is where the camera said it would, within 2 cm.
    for earlier, later in zip(results, results[1:]):
        np.testing.assert_allclose(later.incoming_landing_true, earlier.p[1:], atol=0.02)
    # Without learning, the model's errors show: the true restitution is below the assumed 0.8,
    # so every apex falls short of 0.5 m, and the encoder offsets push the landing off centre.
    assert all(r.p[0] < 0.47 for r in results[1:])
    assert all(np.hypot(*r.p[1:]) > 0.04 for r in results[1:])


def test_a_ball_sent_out_of_reach_ends_the_juggle_and_a_bad_command_is_refused(juggle_task):
    task = juggle_task
    task.begin(seed=2)
    hit = task.attempt([0.3, 0.0, 0.3], seed=3)  # 17° about y: the ball flies off sideways
    assert hit.status == "hit" and hit.p[1] > 0.5  # the camera sees it will land far away
    gone = task.attempt([0.3, 0.0, 0.0], seed=4)
    assert gone.status == "dropped" and gone.final and gone.p is None
    with pytest.raises(RuntimeError, match="begin"):
        task.attempt([0.3, 0.0, 0.0], seed=5)
    task.begin(seed=2)
    refused = task.attempt([0.3, 0.5, 0.0], seed=3)
    assert refused.status == "out_of_range" and refused.final


def test_the_learners_drive_the_juggle_unchanged(juggle_task):
    task = juggle_task
    assert task.m == 3 and task.p_d.shape == (3,) and task.sigma > 0
    assert isinstance(ModelOnly(task.model, task.p_d), Learner)
    assert isinstance(make_learner(task, "surface"), Learner)
    assert isinstance(make_learner(task, "surface"), ContextObserver)
    none = learn(task, ModelOnly(task.model, task.p_d), max_attempts=12, seed=5, stop_rule="never",
                 divergence_window=0, stall_window=0)
    fixed = learn(task, "fixed", max_attempts=12, seed=5, stop_rule="never", divergence_window=0,
                  stall_window=0)
    assert none.result.stop_reason == fixed.result.stop_reason == "budget"
    assert all(r.status == "hit" for r in fixed.attempts)
    # Each command was the model's for the context the session passed on: the last one is
    # Ŝ⁻¹(p_d + Δ; s) for the incoming ball of the hit before it.
    last = fixed.result.history[-1]
    np.testing.assert_allclose(task.model.context, fixed.attempts[-2].context)
    np.testing.assert_allclose(task.model.S_hat(last.c), task.p_d + last.delta, atol=1e-9)
    # Fixed-model learning removes the apex's bias that the model alone keeps.
    bias_none = np.mean([r.e[0] for r in none.attempts[6:]])
    bias_fixed = np.mean([r.e[0] for r in fixed.attempts[6:]])
    assert bias_none < -0.05 and abs(bias_fixed) < 0.02
    # The 1989 surface of the errors over (s, c), through the same session.
    surface = learn(task, "surface", max_attempts=12, seed=5)  # the juggle's session defaults
    assert all(r.status == "hit" for r in surface.attempts)
    assert abs(np.mean([r.e[0] for r in surface.attempts[6:]])) < 0.02


def run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_the_program_prints_a_juggle_as_json_and_logs_each_hit(capsys, tmp_path):
    log = tmp_path / "hits.jsonl"
    code, out, err = run(capsys, ["--hits", "3", "--learn", "fixed", "--json", "--log", str(log),
                                  "--seed", "7"])
    assert code == 0, err
    summary = json.loads(out)
    assert summary["consecutive_hits"] == 3 and summary["stop_reason"] == "budget"
    assert [row["n"] for row in summary["hits"]] == [0, 1, 2]
    assert {"c", "incoming", "p", "e", "status"} <= set(summary["hits"][0])
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    assert [x["p"] for x in lines] == [row["p"] for row in summary["hits"]]
    code, out, _ = run(capsys, ["--hits", "2"])
    assert code == 0 and "consecutive hits: 2 of 2" in out


@pytest.mark.parametrize("argv", [
    ["--hits", "0"], ["--hits", "1001"], ["--hits", "2.5"], ["--seed", "-1"],
    ["--seed", str(2**32 - 1), "--hits", "2"], ["--learn", "modular"], ["--learn", "nonsense"],
    ["--hit", "3"], ["--duration-ms", "140"], ["--scenario", "no-such-file"], ["--scenario", "paper"],
])
def test_bad_input_is_one_line_and_exit_2_before_anything_is_simulated(capsys, monkeypatch, argv):
    def refuse(self, *args, **kwargs):
        raise AssertionError("simulated before refusing")
    monkeypatch.setattr(diagrams.juggle.task.JuggleTask, "begin", refuse)
    code, out, err = run(capsys, argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith(PROG_ERROR) and not out, (argv, err)


def test_outputs_that_cannot_be_written_are_refused(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(diagrams.juggle.task.JuggleTask, "begin", lambda *a, **k: 1 / 0)
    for option in ("--log", "--graphviz"):
        code, _, err = run(capsys, [option, str(tmp_path)])
        assert code == 2 and "is a folder" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: {restitution: 1.5}\n")
    code, _, err = run(capsys, ["--scenario", str(bad)])
    assert code == 2 and "model.restitution" in err


def test_the_hits_study_writes_its_figure_json_and_log(tmp_path, capsys):
    from analysis import juggle_hits

    code = juggle_hits.main(["--out", str(tmp_path), "--seeds", "1", "--hits", "4",
                             "--methods", "none,fixed"])
    assert code == 0
    stored = read_json_file(tmp_path / "juggle_hits.json")
    assert not any(set(juggle_hits.PER_HIT) & set(r) for r in stored["runs"])  # they are the log's
    data = juggle_hits.read_figure(tmp_path)
    assert juggle_hits.stored(data) == stored
    assert [r["method"] for r in data["runs"]] == ["none", "fixed"]
    assert all(r["consecutive_hits"] == 4 for r in data["runs"])
    # The true errors pair each hit's apex with where its ball came down, read at the next hit.
    assert len(data["runs"][0]["apex_true_error"]) == 4 and data["runs"][0]["landing_true"][3] is None
    lines = lzma.decompress((tmp_path / "juggle_hits.hits.jsonl.xz").read_bytes()).decode().splitlines()
    assert len(lines) == 8 and (tmp_path / "juggle_hits.png").stat().st_size > 0
    # each line lean (no e, which is p − p_d), each record whole again as read_hits gives it
    records = juggle_hits.read_hits(tmp_path / "juggle_hits.hits.jsonl.xz")
    assert not any("e" in json.loads(x) for x in lines) and [r["hits"] for r in records] == [1, 2, 3, 4] * 2
    assert all(r["e"] == [p - d for p, d in zip(r["p"], data["p_d"])] for r in records)
    assert all(b["incoming"] == a["context"] for a, b in zip(records, records[1:]) if b["n"])
    assert juggle_hits.main(["--out", str(tmp_path), "--methods", "modular"]) == 2
    assert "unknown modular" in capsys.readouterr().err


def test_a_study_of_another_scenario_keeps_the_default_studys_files(tmp_path):
    from analysis import juggle_hits

    # The default study in the folder (as docs/figures holds the committed one): a study of
    # another scenario writes its own NAME, juggle_hits-STEM, and leaves these as they were.
    default = {f"juggle_hits.{ext}": f"the default study's {ext}\n"
               for ext in ("json", "png", "hits.jsonl.xz")}
    for name, text in default.items():
        (tmp_path / name).write_text(text)
    other = tmp_path / "tilted.yaml"
    other.write_text("name: tilted\ntruth: {tilt_encoder_offset_x: 0.0}\n")
    assert juggle_hits.main(["--out", str(tmp_path), "--scenario", str(other), "--seeds", "1",
                             "--hits", "2", "--methods", "none"]) == 0
    assert {name: (tmp_path / name).read_text() for name in default} == default
    data = json.loads((tmp_path / "juggle_hits-tilted.json").read_text())
    assert data["scenario"] == "tilted" and data["runs"][0]["consecutive_hits"] == 2
    assert (tmp_path / "juggle_hits-tilted.png").stat().st_size > 0
    assert (tmp_path / "juggle_hits-tilted.hits.jsonl.xz").exists()
    # The default scenario by its name or its file is the default study.
    assert juggle_hits.study_name("juggle") == juggle_hits.study_name(None) == "juggle_hits"


def test_the_bounce_map_is_the_issues_analysis_and_the_stability_study_runs(tmp_path):
    from analysis import juggle_stability as js

    # det M = e², and the trace leaves (−(1 + e²), 1 + e²) exactly at a = −2g(1+e²)/(1+e)² and 0.
    e = 0.8
    M = js.bounce_map(e, -3.0)
    assert np.linalg.det(M) == pytest.approx(e**2)
    a_star = js.boundary(e)
    assert a_star == pytest.approx(-2 * 9.81 * 1.64 / 3.24)
    assert js.predicted_rate(e, a_star) == pytest.approx(1.0)
    assert js.predicted_rate(e, a_star * 0.9) < 1.0 < js.predicted_rate(e, a_star * 1.1)
    assert js.main(["--out", str(tmp_path), "--quick"]) == 0
    data = json.loads((tmp_path / "juggle_stability.json").read_text())
    assert 0.6 < data["restitution"] < 0.9
    # A gently decelerating paddle keeps the bounce; one far past the boundary loses the ball.
    assert data["runs"][0]["kept"] and not data["runs"][-1]["kept"]


def test_the_best_learner_is_the_one_that_keeps_the_ball_most_often():
    from analysis.juggle_hits import best_learner

    # Both have a median of 200 hits; 6 of 20 dropped by the first outweighs its smaller landing error.
    summary = dict(surface=dict(median_hits=200.0, budget_reached=14, median_landing_rms_after_m=0.011),
                   stochastic=dict(median_hits=200.0, budget_reached=20, median_landing_rms_after_m=0.014),
                   local=dict(median_hits=6.0, budget_reached=4, median_landing_rms_after_m=0.012))
    assert best_learner(summary, ["surface", "stochastic", "local"]) == "stochastic"
    summary["surface"]["budget_reached"] = 20
    assert best_learner(summary, ["surface", "stochastic", "local"]) == "surface"


def test_the_local_model_takes_a_negative_tilt(juggle_task):
    # The local model's Newton step used to refuse any command with a component ≤ 0 (a throw
    # duration's rule): the juggle's second command has a negative tilt in every seed, so the
    # juggle ended "unreachable" at hit 1 with the ball in play. Now it goes on.
    session = learn(juggle_task, "local", max_attempts=4, seed=0, stop_rule="never",
                    divergence_window=0, stall_window=0)
    assert session.result.stop_reason == "budget", session.result.message
    assert all(r.status == "hit" for r in session.attempts)
    assert min(float(np.min(r.command[1:])) for r in session.attempts[1:]) < 0.0


def test_a_juggle_is_a_function_of_its_seed_not_of_the_juggles_before_it():
    # The juggle's integrator controls its error, so it carries its next step's size from one
    # step to the next, also across Simulator.Initialize: a juggle begun on a used task stepped
    # otherwise than on a new one (the first incoming ball 2.7e-15 m/s apart after a refined
    # session from 14000; a local juggle from 1000, which on a new task loses its ball at hit 5,
    # kept it for 200 hits in one peers run's worker). begin() gives it a new integrator.
    def juggle(task, seed, hits=3):
        s = learn(task, "local", seed=seed, max_attempts=hits, stop_rule="never",
                  stall_window=0, divergence_window=0)
        return [(tuple(a.command), a.apex_true, tuple(a.p)) for a in s.attempts]

    fresh = juggle(JuggleTask(), 1000)
    used = JuggleTask()
    learn(used, "refined", seed=14000, max_attempts=12, stop_rule="never", stall_window=0,
          divergence_window=0)
    first = used.begin(seed=1000)
    np.testing.assert_array_equal(first, JuggleTask().begin(seed=1000))
    assert juggle(used, 1000) == fresh  # bit for bit
