"""The calibrated scenarios: the default is the `paper` file, and both files load."""

import dataclasses
import math

from diagrams.scenario import SCENARIO_DIR, default_scenario, load_scenario
from sdf.make_arm import LINK_LENGTH

FITTED = {("servo", "kp"), ("servo", "kv"), ("truth", "link_inertia"),
          ("truth", "motor_no_load_speed")}


def test_the_default_scenario_is_the_paper_file():
    assert load_scenario("paper") == default_scenario()
    assert load_scenario(None) == default_scenario()
    assert load_scenario(SCENARIO_DIR / "paper.yaml") == default_scenario()


def test_the_default_is_a_fresh_copy_each_time():
    a = default_scenario()
    a.servo.kp = 1.0
    assert default_scenario().servo.kp != 1.0


def test_inline_yaml_changes_only_what_it_gives():
    s = load_scenario(data="target:\n  height: -0.5\n")
    assert s.target.height == -0.5
    s.target.height = default_scenario().target.height
    assert s == default_scenario()


def test_paper_system_differs_from_paper_only_in_fitted_parameters():
    paper, system = load_scenario("paper"), load_scenario("paper-system")
    assert system.name == "paper-system"
    for section in ("truth", "model", "servo", "target", "simulation"):
        a, b = getattr(paper, section), getattr(system, section)
        for field in dataclasses.fields(a):
            if (section, field.name) not in FITTED:
                assert getattr(a, field.name) == getattr(b, field.name), (section, field.name)


def test_the_fitted_parameters_are_physical_and_the_model_keeps_the_memos_beliefs():
    for name in ("paper", "paper-system"):
        s = load_scenario(name)
        # The feedforward's Î (the model's belief) underestimates the true inertia.
        assert s.model.link_inertia == 0.020 < s.truth.link_inertia < 0.08
        assert 5 < s.servo.kp < 200 and s.servo.kv > 0
        assert 30 < s.truth.motor_no_load_speed < math.inf
        assert s.model.release_angle_deg == 135.0 and s.model.link_length == LINK_LENGTH
        assert s.target.plate_x == 5.75 and s.target.height == -0.9
