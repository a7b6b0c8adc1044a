"""The calibrated scenarios: the default is the `paper` file, and both files load."""

import dataclasses
import math

import pytest
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from diagrams.scenario_files import SCENARIO_DIR, ScenarioError
from diagrams.throw.scenario import config_values, default_scenario, load_scenario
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
                x, y = getattr(a, field.name), getattr(b, field.name)
                if hasattr(type(x), "__fields__"):  # a Drake config: compared field by field
                    x, y = config_values(x), config_values(y)
                assert x == y, (section, field.name)


def test_the_fitted_parameters_are_physical_and_the_model_keeps_the_memos_beliefs():
    for name in ("paper", "paper-system"):
        s = load_scenario(name)
        # The feedforward's Î (the model's belief) underestimates the true inertia.
        assert s.model.link_inertia == 0.020 < s.truth.link_inertia < 0.08
        assert 5 < s.servo.kp < 200 and s.servo.kv > 0
        assert 30 < s.truth.motor_no_load_speed < math.inf
        assert s.model.release_angle_deg == 135.0 and s.model.link_length == LINK_LENGTH
        assert s.target.plate_x == 5.75 and s.target.height == -0.9


def test_the_plant_and_the_flight_are_drakes_configs_in_the_scenario():
    sim = default_scenario().simulation
    assert isinstance(sim.plant, MultibodyPlantConfig) and isinstance(sim.flight, SimulatorConfig)
    assert sim.plant.time_step == 5e-5 and sim.plant.discrete_contact_approximation == "lagged"
    # RK3 by its accuracy, at most 10 ms a step (the continuous flight model's: no 1 kHz event
    # bounds it; the sampled robot's 1e-6 and 1 ms are diagrams/scenarios/sampled.yaml's).
    assert sim.flight.integration_scheme == "runge_kutta3" and sim.flight.accuracy == 1e-3
    assert sim.flight.max_step_size == 1e-2 and sim.flight.use_error_control


def test_the_short_yaml_keys_still_load_into_the_plant_config():
    s = load_scenario(data="simulation:\n  time_step: 1e-4\n  contact_approximation: similar\n")
    assert s.simulation.plant.time_step == 1e-4 and s.simulation.time_step == 1e-4
    assert s.simulation.plant.discrete_contact_approximation == "similar"
    s.simulation.time_step, s.simulation.contact_approximation = 5e-5, "lagged"
    assert s == default_scenario()
    with pytest.raises(ScenarioError, match="one field"):
        load_scenario(data="simulation:\n  time_step: 1.0e-4\n  plant: {time_step: 1.0e-4}\n")


@pytest.mark.parametrize("text,words", [
    ("simulation:\n  plant: {time_step: 1.0e-9}\n", "simulation.plant.time_step"),
    ("simulation:\n  plant: {discrete_contact_approximation: tamsi}\n", "discrete_contact"),
    ("simulation:\n  plant: {contact_model: hydroelastic}\n", "contact_model"),
    ("simulation:\n  flight: {integration_scheme: magic}\n", "integration_scheme"),
    ("simulation:\n  flight: {accuracy: 0.5}\n", "simulation.flight.accuracy"),
    ("simulation:\n  flight: {max_step_size: 1.0}\n", "max_step_size"),
    ("simulation:\n  flight: {target_realtime_rate: 1.0}\n", "target_realtime_rate"),
    ("simulation:\n  flight: {start_time: 2.0}\n", "start_time"),
])
def test_the_configs_keep_their_ranges(text, words):
    with pytest.raises(ScenarioError, match=words):
        load_scenario(data=text)
