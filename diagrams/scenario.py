"""A throwing scenario: the simulated robot's truth apart from the model's beliefs.

Scenarios are dataclasses that Drake's ``yaml_load_typed`` reads; ``Scenario()`` is the
default and needs no file. Its values are those of diagrams/scenarios/paper.yaml, which
`analysis.calibrate` fitted to the memo's learning (the servo gains, the true link inertia
and the motor's back-EMF; tests/test_scenarios.py checks that the two agree). Units are SI.
"""


import dataclasses
import pathlib

from pydrake.common.yaml import yaml_load_typed

SCENARIO_DIR = pathlib.Path(__file__).with_name("scenarios")


@dataclasses.dataclass
class Truth:
    """The simulated robot: what really happens."""

    link_inertia: float = 0.0374806216535444  # the link and rotor about the joint [kg m²]
    torque_limit: float = 40.0  # the motor's stall torque, its saturation [N m]
    motor_no_load_speed: float = 57.18923602858479  # back-EMF: no torque at this speed [rad/s]
    ball_mass: float = 0.020  # [kg]
    grip_friction: float = 0.3  # ball–rim Coulomb friction
    grip_stiffness: float = 3.0e4  # ball–rim point-contact stiffness [N/m]
    grip_dissipation: float = 2.0  # ball–rim Hunt–Crossley dissipation [s/m]
    drag: bool = True  # quadratic air drag on the ball
    drag_coefficient: float = 0.47  # a smooth sphere
    air_density: float = 1.2  # [kg/m³]
    camera_noise_sigma: float = 0.01  # σ of the camera's reading of the hit height [m]


@dataclasses.dataclass
class Model:
    """The model's beliefs (the inverse model Ŝ⁻¹ and the feedforward Î)."""

    link_inertia: float = 0.020  # Î of Eq. 5 [kg m²]
    link_length: float = 0.164  # shoulder to the ball [m]
    release_angle_deg: float = 135.0  # assumed link angle at release [deg]


@dataclasses.dataclass
class Servo:
    """The PD + feedforward servo of Eq. 5."""

    kp: float = 15.32914495762032  # [N m/rad]
    kv: float = 1.0  # [N m s/rad]
    period: float = 1e-3  # servo sample period [s]


@dataclasses.dataclass
class Target:
    plate_x: float = 5.75  # shoulder to the plate's face, horizontally [m]
    height: float = -0.9  # target height relative to the shoulder [m]


@dataclasses.dataclass
class Simulation:
    time_step: float = 5e-5  # the plant's discrete step [s]
    contact_approximation: str = "lagged"  # MultibodyPlantConfig.discrete_contact_approximation
    sample_period: float = 1e-3  # the monitor's and release detector's sampling [s]
    settle_time: float = 0.05  # the ball settles in the hole before the throw starts [s]
    max_flight_time: float = 3.0  # after the swing; a throw still flying then is a miss [s]


@dataclasses.dataclass
class Scenario:
    name: str = "paper"
    truth: Truth = dataclasses.field(default_factory=Truth)
    model: Model = dataclasses.field(default_factory=Model)
    servo: Servo = dataclasses.field(default_factory=Servo)
    target: Target = dataclasses.field(default_factory=Target)
    simulation: Simulation = dataclasses.field(default_factory=Simulation)


class ScenarioError(ValueError):
    """A scenario file that cannot be read or holds invalid values."""


def validate(scenario: Scenario) -> Scenario:
    positive = {
        "truth.link_inertia": scenario.truth.link_inertia,
        "truth.torque_limit": scenario.truth.torque_limit,
        "truth.motor_no_load_speed": scenario.truth.motor_no_load_speed,
        "truth.ball_mass": scenario.truth.ball_mass,
        "truth.grip_stiffness": scenario.truth.grip_stiffness,
        "model.link_inertia": scenario.model.link_inertia,
        "model.link_length": scenario.model.link_length,
        "servo.period": scenario.servo.period,
        "target.plate_x": scenario.target.plate_x,
        "simulation.time_step": scenario.simulation.time_step,
        "simulation.sample_period": scenario.simulation.sample_period,
        "simulation.max_flight_time": scenario.simulation.max_flight_time,
    }
    non_negative = {
        "truth.grip_friction": scenario.truth.grip_friction,
        "truth.grip_dissipation": scenario.truth.grip_dissipation,
        "truth.drag_coefficient": scenario.truth.drag_coefficient,
        "truth.air_density": scenario.truth.air_density,
        "truth.camera_noise_sigma": scenario.truth.camera_noise_sigma,
        "servo.kp": scenario.servo.kp,
        "servo.kv": scenario.servo.kv,
        "simulation.settle_time": scenario.simulation.settle_time,
    }
    approximations = ("tamsi", "sap", "similar", "lagged")
    if scenario.simulation.contact_approximation not in approximations:
        raise ScenarioError(f"simulation.contact_approximation must be one of {approximations}, "
                            f"got {scenario.simulation.contact_approximation!r}")
    for name, value in positive.items():
        if not value > 0:
            raise ScenarioError(f"{name} must be positive, got {value}")
    for name, value in non_negative.items():
        if not value >= 0:
            raise ScenarioError(f"{name} must not be negative, got {value}")
    return scenario


def scenario_path(name_or_path: str | pathlib.Path) -> pathlib.Path:
    """The file a scenario name or path means: a path as given, or NAME in diagrams/scenarios/."""
    path = pathlib.Path(name_or_path)
    if not path.exists() and not path.suffix:
        path = SCENARIO_DIR / f"{path}.yaml"
    return path


def load_scenario(path: str | pathlib.Path | None = None) -> Scenario:
    """The scenario in a YAML file, a named file in diagrams/scenarios/, or the default."""
    if path is None:
        return Scenario()
    path = scenario_path(path)
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(path))
    except FileNotFoundError:
        raise ScenarioError(f"scenario file not found: {path}") from None
    except Exception as e:  # yaml_load_typed raises RuntimeError with a long message
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(f"invalid scenario file {path}: {first}") from None
    return validate(scenario)
