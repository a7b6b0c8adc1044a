"""The proof that a new task is a folder: the toy of tests/toy_task (a point mass launched to a
height), added from files of its own only, runs through the registry and the shared learners."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from diagrams import registry
from diagrams.learn import learn
from diagrams.logs import read_attempt_log
from tests.toy_task.task import ToyTask, true_apex


@pytest.fixture(scope="module")
def toy():
    return registry.spec_of("tests.toy_task").make_task(registry.spec_of("toy").load_scenario())


def test_drakes_flight_is_the_closed_form_apex(toy):
    # linear drag: z_max = v0/b − g/b² ln(1 + b v0/g), worked here at v0 = 0.9 · 6 m/s
    g, b, v0 = 9.81, 0.05, 0.9 * 6.0
    by_hand = v0 / b - g / b**2 * math.log(1 + b * v0 / g)
    assert by_hand == pytest.approx(1.4595189, abs=1e-6)
    assert toy.simulate(6.0) == pytest.approx(by_hand, abs=1e-9)
    assert true_apex(toy.scenario, 6.0) == pytest.approx(by_hand, abs=1e-12)


def test_fixed_model_learning_contracts_at_the_rate_the_eigenvalue_predicts(toy):
    # Ŝ = c²/2g believes in a perfect launcher: J/Ĵ ≈ 0.81 · (drag's share) near the root, so
    # the fixed-model error ratio is 1 − J/Ĵ, about 0.2: four attempts to 2 cm from −0.41 m.
    noiseless = ToyTask(registry.spec_of("toy").load_scenario(data="truth: {camera_noise_sigma: 0.0}"))
    session = learn(noiseless, "fixed", max_attempts=8, seed=0, tolerance=1e-3, stop_rule="first")
    e = np.array(session.errors, dtype=float)
    c_root = np.sqrt(2 * 9.81 * 2.0)  # near the root, for J and Ĵ
    J = (true_apex(noiseless.scenario, c_root * 1.001) - true_apex(noiseless.scenario, c_root * 0.999)) / (
        0.002 * c_root)
    J_hat = float(noiseless.model.J_hat([c_root])[0, 0])
    ratios = e[1:4] / e[:3]
    np.testing.assert_allclose(ratios[-1], 1 - J / J_hat, atol=0.03)
    assert session.result.stop_reason == "converged" and abs(e[-1]) < 1e-3


def test_an_out_of_range_command_is_an_outcome_not_a_crash(toy):
    result = toy.attempt([50.0], seed=0)
    assert result.status == "out_of_range" and result.p is None
    with pytest.raises(ValueError, match="one launch speed"):
        toy.attempt([1.0, 2.0], seed=0)


def test_a_study_of_the_toy_runs_through_run_figure_with_its_own_family(tmp_path, capsys):
    from matplotlib.figure import Figure

    from analysis.shared.runner import run_figure, save_png, study_parser
    from diagrams.learn import learn

    def measure(args, scenario, log):
        task = ToyTask(scenario)
        original = task.attempt

        def logged(c, *, seed):  # the study's attempts reach run_figure's log as they land
            result = original(c, seed=seed)
            log.write(result.to_json())
            return result

        task.attempt = logged
        session = learn(task, "fixed", max_attempts=4, seed=0)
        return dict(errors=[a.error for a in session.attempts])

    def plot(data, path):
        fig = Figure(figsize=(3, 2))
        fig.add_subplot().plot(data["errors"], "o-")
        save_png(fig, path, dpi=50)

    def main(argv):
        return run_figure(argv, prog="toy_study", parser=study_parser("toy_study", "a toy study", task="toy"),
                          name="toy_study", measure=measure, plot=plot, summary=lambda d: "done",
                          task="toy")

    assert main(["--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "toy_study.json").read_text())
    assert len(data["errors"]) >= 2 and abs(data["errors"][-1]) < abs(data["errors"][0])
    assert len(read_attempt_log(tmp_path / "toy_study.launches.jsonl.xz")) == len(data["errors"])
    # a scenario of another family is refused in one line, before any attempt
    assert main(["--out", str(tmp_path / "other"), "--scenario", "paper"]) == 2
    assert "is a throw scenario, not a toy scenario" in capsys.readouterr().err
    assert not (tmp_path / "other").exists()
