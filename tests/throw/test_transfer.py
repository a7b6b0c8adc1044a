"""Carrying what a learner learned to a related task (issue 10, part 5): analytic cases."""

import numpy as np
import pytest

from systems.learners.filtering import GainLearner
from systems.learners.local_model import LocalModelLearner
from systems.learners.memo import FixedModelLearner, RefinedModelLearner
from systems.learners.model_adapters import LinearModel
from systems.learners.sessions import run_session
from tests.helpers import each_throw_simulated_once


def S(c):
    """The true task p = −3c − 0.3 (c* = (−0.3 − p_d)/3)."""
    return np.array([-3.0 * c[0] - 0.3])


def test_fixed_model_carries_its_delta():
    # Ŝ = −3c (the slope right, the offset 0.3 m wrong): fixed-model learning finds
    # Δ = −e summed = 0.3 … exactly after one throw (λ = 0), so at a new target p_d' = −0.6
    # the carried first command Ŝ⁻¹(p_d' + Δ) = (0.6 − 0.3)/3 = 0.1 is the answer.
    model = LinearModel([[-3.0]], [0.0])
    learner = FixedModelLearner(model, [-0.9])
    run_session(S, learner, tolerance=1e-12, max_attempts=4)
    assert learner.delta == pytest.approx([0.3])
    carried = learner.carry_to(model, [-0.6])
    assert carried.first_command() == pytest.approx([0.1])
    assert S(carried.first_command()) == pytest.approx([-0.6])
    cold = FixedModelLearner(model, [-0.6])
    assert cold.first_command() == pytest.approx([0.2])  # 0.3 m off
    assert learner.p_d == pytest.approx([-0.9])  # the original is unchanged


def test_a_subclass_keeps_its_options():
    learner = GainLearner(LinearModel([[-3.0]], [0.0]), [-0.9], gain=0.4)
    carried = learner.carry_to(learner.model, [-0.6])
    assert isinstance(carried, GainLearner) and carried.gain == 0.4


def test_the_local_model_carries_its_correction():
    # Ŝ = −10c + 0.5; the truth's residual p − Ŝ = 7c − 0.8 is affine, so after three throws
    # the correction is exact and a new target is hit on the first throw: c*' = (−0.3 + 0.6)/3.
    model = LinearModel([[-10.0]], [0.5])
    learner = LocalModelLearner(model, [-0.9])
    run_session(S, learner, tolerance=1e-12, max_attempts=3)
    carried = learner.carry_to(model, [-0.6])
    c = carried.first_command()
    assert c == pytest.approx([0.1], abs=1e-8)
    assert carried.last_rule == "local"
    result = run_session(S, carried, tolerance=1e-6, max_attempts=3)
    assert result.converged_at == 0


def test_nothing_to_carry_is_refused():
    with pytest.raises(ValueError):
        LocalModelLearner(LinearModel([[-3.0]], [0.0]), [-0.9]).carry_to(
            LinearModel([[-3.0]], [0.0]), [-0.6])
    assert not hasattr(RefinedModelLearner, "carry_to")  # its secant data do not carry


def test_modular_learning_carries_its_modules_to_another_plate():
    # The analytic robot of tests/throw/test_modular.py: a 0.20 m link releasing at 130°, read by
    # perfect encoders. After a session at 5.75 m the modules are exact (r = 0.20, θ_r = 130°,
    # s = 15/8·π), so at a 4 m plate and a 0.6 m higher target the carried learner's first
    # command is the truth's own c*' = S'⁻¹(p_d'), while a cold start is Ŝ'⁻¹(p_d').
    import math

    from systems.learners.modular import ModularLearner
    from systems.models.ballistic_model import ThrowModel

    def robot(truth, learner):
        def S(c):
            learner.observe_release(c, math.radians(truth.release_angle_deg),
                                    -truth.speed_factor() / float(c[0]))
            return truth.S_hat(c)
        return S

    model, truth = ThrowModel(0.164, 5.75), ThrowModel(0.20, 5.75, release_angle_deg=130.0)
    learner = ModularLearner(model, [-0.9])
    run_session(robot(truth, learner), learner, tolerance=1e-6, max_attempts=6)
    model_4, truth_4 = ThrowModel(0.164, 4.0), ThrowModel(0.20, 4.0, release_angle_deg=130.0)
    carried = learner.carry_to(model_4, [-0.3])
    c_star = float(truth_4.S_hat_inv(np.array([-0.3]))[0])
    # to 0.1 ms: 25 ms from the data the kernel-weighted fits feel their weak priors a little
    assert carried.first_command()[0] == pytest.approx(c_star, abs=1e-4)
    assert carried.last_rule == "modular"
    cold = ModularLearner(model_4, [-0.3]).first_command()[0]
    assert abs(cold - c_star) > 0.01  # the model alone is 10 ms or more off
    assert [h[2] for h in carried.hits] == [5.75] * len(learner.hits)
    assert [h[3] for h in carried.hits] == [0.1] * len(learner.hits)
    assert learner.model.plate_x == 5.75  # the original is unchanged


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """analysis/transfer in --quick mode, once: (exit code, its JSON, its throws log). Its
    learners' chains start alike (c0 on the start's seed, c0' on each target's for the cold
    starts), so the throws are simulated once each (tests/shared_throws.py: 27 of 33); the
    script still scores and logs every throw its sessions make."""
    import contextlib
    import io
    import json
    import os

    os.environ.setdefault("MPLBACKEND", "Agg")
    from analysis import transfer
    from diagrams.logs import attempt_log_lines
    out = tmp_path_factory.mktemp("transfer")
    with contextlib.redirect_stdout(io.StringIO()), each_throw_simulated_once():
        code = transfer.main(["--quick", "--out", str(out), "--workers", "1"])
    from analysis.shared.runner import read_figure_json
    data = read_figure_json(out, "transfer")  # transfer.json.xz
    log = [json.loads(x) for x in attempt_log_lines(out / "transfer.throws.jsonl.xz")]
    return code, data, log, out


def test_the_transfer_script_writes_what_its_sessions_threw(quick_run):
    from analysis import transfer
    code, data, log, out = quick_run
    assert code == 0 and (out / "transfer.png").stat().st_size > 0
    assert [(t["plate_x_m"], t["height_m"]) for t in data["targets"]] == list(
        transfer.TARGETS[:transfer.QUICK_TARGETS])
    assert len(data["sessions"]) == len(transfer.LEARNERS)
    made = 0
    for chain in data["sessions"]:
        assert len(chain["carried"]) == len(chain["cold"]) == len(data["targets"])
        for j, (carried, cold) in enumerate(zip(chain["carried"], chain["cold"])):
            assert carried["seeds"][0] == cold["seeds"][0]  # common random numbers
            height = data["targets"][j]["height_m"]
            for s in (carried, cold):
                for c, seed, t in zip(s["command_ms"], s["seeds"], s["true_error_cm"]):
                    match = [x for x in log if x["seed"] == seed and x["command_ms"] == c
                             and x["target_height_m"] == height]
                    assert match, (chain["learner"], j, seed)
                    if t is not None:
                        assert (match[0]["hit_height_true_m"] - height) * 100 == pytest.approx(t)
                within = next((n + 1 for n, t in enumerate(s["true_error_cm"])
                               if t is not None and abs(t) <= 2.0), None)
                assert s["true_within"] == within
        made += len(chain["start"]["command_ms"]) + sum(
            len(s["command_ms"]) for s in chain["carried"] + chain["cold"])
    assert made == data["throws_made"] == len(log)
    # the carried learners start from what they learned: not the cold start's first command
    for chain in data["sessions"]:
        assert chain["carried"][0]["command_ms"][0] != chain["cold"][0]["command_ms"][0]
