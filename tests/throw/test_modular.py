"""systems/learners/modular.py: modular learning, first on analytic robots whose modules are known
(a ThrowModel with another link and release angle, read by perfect encoders), then one short
session on the simulated robot and analysis/modular in --quick mode."""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from systems.learners.memo import FixedModelLearner
from systems.learners.modular import ModularLearner, flight_height
from systems.learners.protocols import Outcome
from systems.learners.sessions import run_session
from systems.models.ballistic_model import ThrowModel
from tests.helpers import each_throw_simulated_once

PLATE_X, P_D = 5.75, -0.9


@pytest.fixture(scope="module", autouse=True)
def throws_simulated_once():
    """analysis.local_model and analysis.modular run the same study (two_models) on the
    same two quick scenarios and seeds, both with fixed- and refined-model learning, and all
    their sessions start from c0 (on the 0.40 m model three alike throws): each throw is
    simulated once for the module (after local_model's 25, modular's 20 throws need 6
    simulations), while each script still scores and logs every throw it makes."""
    with each_throw_simulated_once() as done:
        yield done
PLATE = (-4.0, 4.0)  # the analytic robots' plate: a hit outside it is a miss seen above/below


def analytic_robot(truth: ThrowModel, learner, *, sigma=0.0, seed=0):
    """S(c) of a robot that IS the memo's physics with the truth's link and release angle:
    its encoders read θ = truth's release angle and θ̇ = −k/c at release (the quintic's peak),
    its camera p + σν. Returns (S, the true misses)."""
    rng = np.random.default_rng(seed)
    true_misses = []

    def S(c):
        p = float(truth.S_hat(c)[0])
        learner_release = getattr(learner, "observe_release", None)
        if learner_release is not None:
            learner_release(c, math.radians(truth.release_angle_deg),
                            -truth.speed_factor() / float(c[0]))
        true_misses.append(p - P_D)
        if not PLATE[0] <= p <= PLATE[1]:
            above = p > PLATE[1]
            return Outcome(None, "missed_plate", np.array([PLATE[1] if above else PLATE[0]]),
                           np.array([1.0 if above else -1.0]))
        return np.array([p + sigma * rng.standard_normal()])
    return S, true_misses


def test_the_flight_module_at_the_models_beliefs_is_the_memos_model():
    model = ThrowModel(0.164, PLATE_X)
    c = np.array([0.12, 0.138, 0.16])
    p = flight_height(np.radians(135.0), -model.speed_factor() / c, 0.164, 0.0, plate_x=PLATE_X)
    assert_allclose(p, model.S_hat(c), rtol=0, atol=1e-12)


def test_before_any_data_the_composed_model_is_the_memos_model():
    model = ThrowModel(0.164, PLATE_X)
    learner = ModularLearner(model, [P_D])
    assert_allclose(learner.first_command(), model.S_hat_inv(np.array([P_D])), rtol=1e-15)
    for c in (0.1, 0.138, 0.2):
        assert learner.composed.S_hat([c])[0] == pytest.approx(model.S_hat([c])[0], abs=1e-12)
    # ... and inverting it gives Ŝ⁻¹(p_d) back, to the bisection's tolerance
    assert learner.next_command()[0] == pytest.approx(0.13793553, abs=1e-6)


def test_a_release_that_never_happened_teaches_nothing():
    learner = ModularLearner(ThrowModel(0.164, PLATE_X), [P_D])
    learner.observe_release([0.3], None, None)
    assert learner.parameters(0.138)["release_angle_deg"] == pytest.approx(135.0)


def test_recovers_another_link_and_release_angle_without_noise():
    """Truth: a 0.20 m link releasing at 130° (c* = 169.59 ms, by the truth's own Ŝ⁻¹); the
    model believes 0.164 m and 135°. The arm module reads 130° and −k/c from the encoders,
    the flight module fits r = 0.20 through the first hit, and the next command is c*."""
    model, truth = ThrowModel(0.164, PLATE_X), ThrowModel(0.20, PLATE_X, release_angle_deg=130)
    c_star = float(truth.S_hat_inv(np.array([P_D]))[0])
    assert c_star == pytest.approx(0.16959, abs=1e-5)
    learner = ModularLearner(model, [P_D])
    S, true = analytic_robot(truth, learner)
    result = run_session(S, learner, tolerance=1e-4, max_attempts=6)
    assert result.converged_at == 2  # c0, one modular step near c*, then within 0.1 mm
    assert abs(true[1]) < abs(true[0]) / 20
    fit = learner.parameters()
    assert fit["release_angle_deg"] == pytest.approx(130.0, abs=1e-3)
    assert fit["swing_factor_rad"] == pytest.approx(15 / 8 * math.pi, rel=1e-6)
    assert fit["r_m"] == pytest.approx(0.20, abs=1e-5)
    assert result.history[-1].c[0] == pytest.approx(c_star, abs=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_the_link_through_camera_noise(seed):
    """σ = 1 cm: r from 12 noisy hits to within 1 mm, and the last true miss within 2 cm."""
    model, truth = ThrowModel(0.164, PLATE_X), ThrowModel(0.20, PLATE_X, release_angle_deg=130)
    learner = ModularLearner(model, [P_D])
    S, true = analytic_robot(truth, learner, sigma=0.01, seed=seed)
    run_session(S, learner, tolerance=0.0, max_attempts=12, divergence_window=0)
    assert learner.parameters()["r_m"] == pytest.approx(0.20, abs=1e-3)
    assert all(abs(t) <= 0.02 for t in true[2:])


def test_the_040_m_model_fixed_model_learning_fails_and_modular_learning_converges():
    """The memo's physics with the real 0.164 m link, a model believing 0.40 m: c0 = 335 ms
    throws 34 m short (a miss below the plate). Fixed-model learning (Ĵ/J ≈ (0.164/0.40)²,
    λ = 1 − J/Ĵ ≈ −5) overshoots to an aim the model cannot reach; modular learning, given
    the same bound steps to the first hit, fits r = 0.164 from it and is within 2 cm on the
    next throw."""
    truth, model = ThrowModel(0.164, PLATE_X), ThrowModel(0.40, PLATE_X)
    fixed = FixedModelLearner(model, [P_D])
    S, true_fixed = analytic_robot(truth, fixed, sigma=0.01)
    res_fixed = run_session(S, fixed, tolerance=0.02, max_attempts=12)
    assert res_fixed.converged_at is None
    assert not any(abs(t) <= 0.02 for t in true_fixed)

    modular = ModularLearner(model, [P_D])
    S, true_mod = analytic_robot(truth, modular, sigma=0.01)
    res = run_session(S, modular, tolerance=0.0, max_attempts=8, divergence_window=0)
    hits = [r.n for r in res.history if r.e is not None]
    first_hit = hits[0]
    assert [r.rule for r in res.history[:first_hit + 1]][1:] == ["bound"] * first_hit
    assert all(abs(t) <= 0.02 for t in true_mod[first_hit + 1:])
    assert modular.parameters()["r_m"] == pytest.approx(0.164, abs=1e-3)


def test_on_the_robot_it_learns_the_arm_and_the_flight(task):
    """Six throws on the default robot (σ = 1 cm): within 2 cm (true) by the fifth; the arm
    module reads the encoders' release angle at the last command within 1.5° (the angle
    jitters about 0.5° from throw to throw), and the flight's r lies between the real link
    (0.164 m) and the ball's effective radius (about 0.198 m: it leaves faster than the link
    point; drag, which the flight module lacks, pulls the fit below that)."""
    from diagrams.learn import learn
    learner = ModularLearner(task.model, [task.scenario.target.height])
    session = learn(task, learner, max_attempts=6, tolerance=0.0, divergence_window=0)
    true = [t.hit_height_true - t.target_height for t in session.attempts]
    assert min(n for n, e in enumerate(true) if abs(e) <= 0.02) <= 4
    last = session.attempts[-1]
    fit = learner.parameters(last.command)
    assert fit["release_angle_deg"] == pytest.approx(math.degrees(last.release_angle), abs=1.5)
    assert fit["release_rate_rad_s"] == pytest.approx(last.release_rate, rel=0.03)
    assert 0.164 < fit["r_m"] < last.release_speed / abs(last.release_rate)


def _strict_json(text):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


def _run_two_model_study(script, name, tmp_path):
    """Runs analysis.modular or analysis.local_model in --quick mode and checks that its
    JSON is its sessions', and the sessions' throws the logged ones; returns the JSON."""
    from matplotlib.image import imread

    from analysis.shared import two_models
    from diagrams.logs import attempt_log_lines
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = script.main(["--quick", "--out", str(tmp_path), "--workers", "1"])
    assert code == 0
    from analysis.shared.runner import read_figure_json
    assert not (tmp_path / f"{name}.json").exists()  # written xz-compressed (runner.XZ_JSON)
    data = read_figure_json(tmp_path, name)
    image = imread(tmp_path / f"{name}.png")
    width, height = (x * two_models.DPI for x in two_models.FIGSIZE)
    assert abs(image.shape[0] - height) <= 1 and abs(image.shape[1] - width) <= 1
    assert len(data["sessions"]) == 2 * len(script.LEARNERS)
    assert data["models"]["model-0.40"]["link_length_m"] == 0.40
    log = [_strict_json(x) for x in attempt_log_lines(tmp_path / f"{name}.throws.jsonl.xz")]
    for r in data["sessions"]:
        assert len(r["command_ms"]) == data["throw_budget"] == script.QUICK_THROWS
        for n, (c, e, t) in enumerate(zip(r["command_ms"], r["error_cm"], r["true_error_cm"])):
            match = [x for x in log if x["command_ms"] == pytest.approx(c, abs=1e-9)
                     and x["seed"] == r["seed"] + n]
            assert match, (r["model"], r["learner"], n)
            if t is not None:
                true = (match[0]["hit_height_true_m"] - match[0]["target_height_m"]) * 100
                assert true == pytest.approx(t, abs=1e-9)
                assert match[0]["error_m"] * 100 == pytest.approx(e, abs=1e-9)
        # the summary's throws to a true 2 cm are the session's own
        first = next((n + 1 for n, t in enumerate(r["true_error_cm"])
                      if t is not None and abs(t) <= 2.0), None)
        assert r["throws_to_true"] == first
        settled = r["throws_to_settled"]
        if settled is not None:
            assert all(abs(t) <= 2.0 for t in r["true_error_cm"][settled - 1:])
            assert settled == 1 or r["true_error_cm"][settled - 2] is None \
                or abs(r["true_error_cm"][settled - 2]) > 2.0
    lo, hi = data["rms_throws"]
    for mkey, per in data["summary"].items():
        for key, s in per.items():
            tail = [t for r in data["sessions"] if r["model"] == mkey and r["learner"] == key
                    for t in r["true_error_cm"][lo - 1:hi] if t is not None]
            assert s["rms_true_miss_cm"] == pytest.approx(math.sqrt(np.mean(np.square(tail))))
    return data


def test_the_local_model_script_in_quick_mode(tmp_path):
    from analysis import local_model as script
    data = _run_two_model_study(script, "local_model", tmp_path)
    assert set(data["learners"]) == set(script.LEARNERS)
    assert data["learners"]["local_model_basis"]["options"]["basis"] == "model"


def test_the_script_in_quick_mode(tmp_path):
    from analysis import modular as script
    data = _run_two_model_study(script, "modular", tmp_path)
    mod = data["summary"]["scenario"]["modular"]
    assert mod["median_throws_to_true"] is not None  # 4 of the 5 throws (seed 0)
    fitted = mod["modules"]
    assert fitted["median_fitted_release_angle_deg"] == pytest.approx(
        fitted["median_real_release_angle_deg"], abs=1.5)
