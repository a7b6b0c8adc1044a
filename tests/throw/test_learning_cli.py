"""Learning from the program: python -m diagrams.throw --learn fixed|refined."""

import json

import pytest

import diagrams.throw.program as throw
from diagrams.throw.program import main
from tests.helpers import each_throw_simulated_once


@pytest.fixture(scope="module", autouse=True)
def throws_simulated_once():
    """The sessions below start alike (every learner's first command is c0 on seed 0, and
    most take a fixed-model step from it: 35 throws, 20 of them different), so each throw
    is simulated once for the module; each program run still scores and prints its own."""
    with each_throw_simulated_once() as done:
        yield done


def _learn(capsys, method, *extra):
    assert main(["--learn", method, "--throws", "15", "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_both_learners_reach_the_tolerance_and_refined_needs_fewer_throws(capsys, tmp_path):
    log = tmp_path / "session.jsonl"
    fixed = _learn(capsys, "fixed", "--log", str(log))
    refined = _learn(capsys, "refined")
    for session in (fixed, refined):
        assert session["tolerance_m"] == pytest.approx(0.02)
        assert session["converged_at"] is not None
        last = session["throws"][session["converged_at"]]
        assert abs(last["error_m"]) <= 0.02
        for row in session["throws"]:
            for field in ("n", "command_ms", "hit_height_m", "error_m", "status"):
                assert field in row
    assert fixed["method"] == "fixed" and refined["method"] == "refined"
    assert refined["converged_at"] < fixed["converged_at"]
    # The first throws are the same for both: the model's command, then a fixed-model step.
    assert fixed["throws"][0]["command_ms"] == pytest.approx(refined["throws"][0]["command_ms"])
    assert fixed["throws"][1]["command_ms"] == pytest.approx(refined["throws"][1]["command_ms"])
    # Eq. 6: Δ_{n+1} = Δ_n − e_n, logged as each throw finished.
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(lines) == len(fixed["throws"])
    for a, b in zip(lines, lines[1:]):
        assert b["delta_m"] == pytest.approx(a["delta_m"] - a["error_m"])


def test_text_mode_prints_a_row_per_throw_in_ms_and_cm(capsys):
    assert main(["--learn", "refined", "--throws", "3", "--tolerance-cm", "0.001"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = [line for line in out if line.strip()[:1].isdigit()]
    assert len(rows) == 3
    assert "c [ms]" in out[1] and "e [cm]" in out[1]
    assert "budget" in out[-1]


def test_ctrl_c_exits_cleanly_and_leaves_a_valid_log(capsys, tmp_path, monkeypatch):
    real_throw = throw.ThrowTask.throw
    calls = []

    def interrupted(self, c, *, seed=0):
        calls.append(c)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_throw(self, c, seed=seed)

    monkeypatch.setattr(throw.ThrowTask, "throw", interrupted)
    log = tmp_path / "cut.jsonl"
    assert main(["--learn", "fixed", "--throws", "8", "--log", str(log),
                 "--tolerance-cm", "0.001"]) == 130
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert [line["n"] for line in lines] == [0, 1]
    assert "interrupted" in capsys.readouterr().out


def test_a_bad_throw_budget_is_one_line_and_exit_2(capsys):
    assert main(["--learn", "fixed", "--throws", "0"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "throws" in err


def test_refined_model_safeguards_limit_the_extrapolation(capsys):
    session = _learn(capsys, "refined", "--max-step-ms", "2", "--bracket")
    rows = session["throws"]
    for a, b in zip(rows, rows[1:]):
        if b["rule"] == "secant":
            assert abs(b["command_ms"] - a["command_ms"]) <= 2.0 + 1e-9


def test_safeguards_are_refused_for_fixed_model_learning(capsys):
    assert main(["--learn", "fixed", "--bracket"]) == 2
    assert "refined-model" in capsys.readouterr().err


@pytest.mark.parametrize("method", ["fixed_gain", "stochastic", "kalman"])
def test_the_filtering_learners_run_from_the_program(capsys, method):
    assert main(["--learn", method, "--throws", "3", "--json"]) == 0
    session = json.loads(capsys.readouterr().out)
    assert session["method"] == method and 1 <= len(session["throws"]) <= 3
    assert all(row["command_ms"] > 0 for row in session["throws"])
    assert main(["--learn", method, "--bracket"]) == 2  # a refined-model safeguard


def test_learn_passes_stop_rules_and_the_scenarios_noise(monkeypatch):
    """learn() by name: the Kalman σ and the "filtered" rule's σ are the task's."""
    from diagrams.learn import learn
    from diagrams.throw.scenario import load_scenario
    from systems.learners.model_adapters import LinearModel

    seen = {}

    class Fake:  # a Task: a linear S read with no noise, the scenario's numbers
        scenario = load_scenario(None)
        m, sigma = 1, scenario.truth.camera_noise_sigma
        p_d = [scenario.target.height]
        model = LinearModel([[1.0]], [scenario.target.height - 0.30])

        def begin(self, *, seed=0):
            return None

        def attempt(self, c, *, seed=0):
            return float(c[0] if hasattr(c, "__len__") else c) - 0.31 + self.scenario.target.height

    import systems.learners.sessions as sessions
    real = sessions.declares_success

    def spy(rule, history, tolerance, learner=None):
        seen["rule"], seen["sigma"] = rule, getattr(learner, "sigma", None)
        return real(rule, history, tolerance, learner)
    monkeypatch.setattr(sessions, "declares_success", spy)
    session = learn(Fake(), "kalman", stop_rule="filtered", max_attempts=5)
    sigma = Fake.scenario.truth.camera_noise_sigma
    assert seen["rule"].kind == "filtered" and seen["rule"].sigma == sigma
    assert seen["sigma"] == sigma and session.method == "kalman"
    with pytest.raises(ValueError):
        learn(Fake(), "kalman", stop_rule="best")
