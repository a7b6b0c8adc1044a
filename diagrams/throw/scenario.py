"""A throwing scenario: the simulated robot's truth apart from the model's beliefs.

Scenarios are dataclasses that Drake's ``yaml_load_typed`` reads. The fields have no
defaults in Python: the default scenario is the file ``scenarios/paper.yaml``, which
``analysis.calibrate`` writes (the fitted servo gain, true link inertia and back-EMF live
there and nowhere else). A scenario file, or inline YAML text (``load_scenario(data=...)``),
gives only what it changes; every other field keeps paper.yaml's value. Units are SI.

Every scenario passes ``validate``: each number finite and inside the range that
``RANGES`` states, so that a scenario that loads simulates to an outcome in bounded time.

The numerics are Drake's own configs: ``simulation.plant`` a ``MultibodyPlantConfig``
(``diagrams.throw.plant`` applies it with ``AddMultibodyPlant``), ``simulation.flight`` a
``SimulatorConfig`` (the fast path's flight applies it with ``ApplySimulatorConfig``). The
short keys ``simulation.time_step`` and ``simulation.contact_approximation`` still load,
into ``simulation.plant``, and read and set it as properties.
"""


import copy
import dataclasses
import functools
import math
import pathlib

import yaml
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from diagrams.scenario_files import (
    SCENARIO_DIR,
    ScenarioError,
    Yaml12Loader,
    check_name,
    load_default,
    load_typed,
    number_in,
)

DEFAULT_SCENARIO = "paper"
QUICK_TIME_STEP = 1e-4  # a quick smoke run's coarse plant step (studies' --quick) [s]


@dataclasses.dataclass
class Truth:
    """The simulated robot: what really happens."""

    link_inertia: float  # the link and rotor about the joint [kg m²]
    torque_limit: float  # the motor's stall torque, its saturation [N m]
    motor_no_load_speed: float  # back-EMF: no torque at this speed [rad/s] (.inf: none)
    ball_mass: float  # [kg]
    grip_friction: float  # ball–rim Coulomb friction
    grip_stiffness: float  # ball–rim point-contact stiffness [N/m]
    grip_dissipation: float  # ball–rim Hunt–Crossley dissipation [s/m]
    drag: bool  # quadratic air drag on the ball
    drag_coefficient: float  # Cd; 0.47 is a smooth sphere
    air_density: float  # [kg/m³]
    camera_noise_sigma: float  # σ of the camera's reading of the hit height (and, m = 2, lateral) [m]
    wind_y: float  # a steady cross-wind along +y; the drag acts on the velocity relative to it [m/s]
    # The base's yaw joint (the m = 2 robot only, target.commands: 2):
    yaw_inertia: float  # the turntable about the vertical axis, the arm's link aside [kg m²]
    yaw_torque_limit: float  # the yaw motor's saturation [N m]
    yaw_encoder_offset: float  # δ: the encoder reads k(ψ − δ), so the arm stands at δ + ψ_cmd/k [rad]
    yaw_encoder_scale: float  # k, the encoder's scale (1: true)


@dataclasses.dataclass
class Model:
    """The model's beliefs (the inverse model Ŝ⁻¹ and the feedforward Î)."""

    link_inertia: float  # Î of Eq. 5 [kg m²]
    link_length: float  # shoulder to the ball [m]
    release_angle_deg: float  # assumed link angle at release [deg]


@dataclasses.dataclass
class Servo:
    """The PD + feedforward servo of Eq. 5."""

    kp: float  # [N m/rad]
    kv: float  # [N m s/rad]
    period: float  # servo sample period [s]
    yaw_kp: float  # the yaw servo's PD (m = 2) [N m/rad]
    yaw_kv: float  # [N m s/rad]
    yaw_move_time: float  # the yaw's move from 0 to ψ, after the settle [s]
    yaw_hold_time: float  # the yaw held at ψ before the swing starts [s]


@dataclasses.dataclass
class Target:
    plate_x: float  # shoulder to the plate's face, horizontally [m]
    height: float  # p_d: target height relative to the shoulder [m]
    # m, the number of commands: 1 is the memo's task (c → height, the arm of sdf/arm.sdf);
    # 2 aims at (height, lateral) with (c, ψ), on the yawing arm of sdf/arm_yaw.sdf.
    commands: int
    lateral: float  # the target's lateral position on the plate's face, +y (m = 2) [m]


def config_values(config) -> dict:
    """A Drake config struct's fields as a dict (pydrake's configs compare by identity)."""
    return {f.name: getattr(config, f.name) for f in type(config).__fields__}


def _with(config, **changes):
    """A copy of a Drake config struct with some fields changed."""
    return type(config)(**{**config_values(config), **changes})


@dataclasses.dataclass(eq=False)
class Simulation:
    # The throw plant: Drake's MultibodyPlantConfig (its time_step, the discrete step [s],
    # and discrete_contact_approximation are the robot's numerics; the flight's plant is the
    # same config at time_step 0, continuous).
    plant: MultibodyPlantConfig
    # The fast path's flight: Drake's SimulatorConfig (an error-controlled integrator; its
    # start_time is the hand-off's, set by the flight).
    flight: SimulatorConfig
    sample_period: float  # the monitor's and release detector's sampling [s]
    settle_time: float  # the ball settles in the hole before the throw starts [s]
    max_flight_time: float  # after the swing; a throw still flying then is a miss [s]
    # The fast path's plant step through the m = 2 robot's yaw move and hold, while the ball
    # sits in its seat and only the base turns [s]: the same diagram with its plant at this
    # step (at most the servos' period), handed back to the plant's time_step for the swing. The
    # reference path steps the whole throw at time_step; tests/throw/test_yaw_arm.py proves one
    # against the other. Equal to time_step: no separate phase. m = 1 ignores it.
    yaw_time_step: float
    # "reference": one diagram stepped at time_step through the whole flight. "fast": the
    # same diagram from a settle computed once, until the release is final and the swing
    # over; then the ball alone (ball, plate, drag, monitor) on a continuous plant with an
    # error-controlled integrator. tests/throw/test_fast_path.py proves one against the other.
    path: str
    # The flight's drag and plate sensors. "sampled" (diagrams/scenarios/sampled.yaml): the
    # drag held for sample_period, the force sensor and camera sampled every sample_period
    # (the camera's last free frame carried to the plate's plane). "continuous" (the
    # default): the drag a Drake block the plant evaluates at every step (every plant step on
    # the reference path, every integrator stage on the fast path's flight); the hit read
    # where the ball reaches the plate, by a witness function on the ball–plate distance on
    # the fast path's flight, by the monitor sampled every plant step on the reference path.
    # paper.yaml gives it with a flight config that lets RK3 take the steps the smooth flight
    # allows; tests/throw/test_continuous_flight.py proves it.
    flight_model: str

    @property
    def time_step(self) -> float:
        """The throw plant's discrete step [s] (``plant.time_step``)."""
        return self.plant.time_step

    @time_step.setter
    def time_step(self, value: float) -> None:
        self.plant = _with(self.plant, time_step=value)

    @property
    def contact_approximation(self) -> str:
        """``plant.discrete_contact_approximation``."""
        return self.plant.discrete_contact_approximation

    @contact_approximation.setter
    def contact_approximation(self, value: str) -> None:
        self.plant = _with(self.plant, discrete_contact_approximation=value)

    def _key(self):
        return (config_values(self.plant), config_values(self.flight), self.sample_period,
                self.settle_time, self.max_flight_time, self.yaw_time_step, self.path,
                self.flight_model)

    def __eq__(self, other):
        return isinstance(other, Simulation) and self._key() == other._key()

    def __deepcopy__(self, memo):
        return Simulation(plant=_with(self.plant), flight=_with(self.flight),
                          sample_period=self.sample_period, settle_time=self.settle_time,
                          max_flight_time=self.max_flight_time,
                          yaw_time_step=self.yaw_time_step, path=self.path,
                          flight_model=self.flight_model)


@dataclasses.dataclass
class Scenario:
    name: str
    truth: Truth
    model: Model
    servo: Servo
    target: Target
    simulation: Simulation




# The ranges a scenario's numbers must lie in: (low, high, what the bounds mean). Both bounds
# are inclusive unless the text says "above"/"below". They keep every throw physical and its
# cost bounded: the simulated time of a throw is at most settle + c + flight
# (0.5 + 5 + 5 s; the m = 2 robot's yaw move and hold add at most 1.5 s), its step count at
# most that over the smallest step (1.05e6 steps; 1.2e6 for m = 2).
RANGES = {
    "truth.link_inertia": (1e-4, 1.0, "kg m²"),
    "truth.torque_limit": (0.01, 1000.0, "N m"),
    "truth.motor_no_load_speed": (1.0, math.inf, "rad/s (.inf: no back-EMF)"),
    "truth.ball_mass": (1e-3, 1.0, "kg"),
    "truth.grip_friction": (0.0, 2.0, ""),
    "truth.grip_stiffness": (100.0, 1e7, "N/m"),
    "truth.grip_dissipation": (0.0, 100.0, "s/m"),
    "truth.drag_coefficient": (0.0, 2.0, ""),
    "truth.air_density": (0.0, 5.0, "kg/m³"),
    "truth.camera_noise_sigma": (0.0, 1.0, "m"),
    "truth.wind_y": (-10.0, 10.0, "m/s"),
    "truth.yaw_inertia": (1e-4, 1.0, "kg m²"),
    "truth.yaw_torque_limit": (0.01, 1000.0, "N m"),
    "truth.yaw_encoder_offset": (-0.2, 0.2, "rad"),
    "truth.yaw_encoder_scale": (0.2, 5.0, ""),
    "model.link_inertia": (1e-4, 1.0, "kg m²"),
    "model.link_length": (0.01, 2.0, "m"),
    "model.release_angle_deg": (91.0, 179.0, "deg (a throw upward, toward the plate)"),
    "servo.kp": (0.0, 1e4, "N m/rad"),
    "servo.kv": (0.0, 1e3, "N m s/rad"),
    "servo.period": (1e-4, 1e-2, "s"),
    "servo.yaw_kp": (0.0, 1e4, "N m/rad"),
    "servo.yaw_kv": (0.0, 1e3, "N m s/rad"),
    "servo.yaw_move_time": (0.01, 1.0, "s"),
    "servo.yaw_hold_time": (0.0, 0.5, "s"),
    "target.plate_x": (0.5, 20.0, "m"),
    "target.height": (-3.9, 3.9, "m (on the 8 m plate, centred at the shoulder's height)"),
    "target.lateral": (-1.4, 1.4, "m (on the 3 m wide plate, centred on the shoulder)"),
    "simulation.plant.time_step": (1e-5, 1e-3, "s"),
    "simulation.plant.penetration_allowance": (1e-6, 0.1, "m"),
    "simulation.plant.stiction_tolerance": (1e-7, 0.1, "m/s"),
    "simulation.plant.sap_near_rigid_threshold": (0.0, 1.0, ""),
    "simulation.flight.max_step_size": (1e-5, 1e-2, "s"),
    "simulation.flight.accuracy": (1e-10, 1e-2, ""),
    "simulation.sample_period": (1e-4, 1e-2, "s"),
    "simulation.settle_time": (0.0, 0.5, "s"),
    "simulation.max_flight_time": (0.1, 5.0, "s"),
    "simulation.yaw_time_step": (1e-5, 1e-3, "s"),
}
CONTACT_APPROXIMATIONS = ("sap", "similar", "lagged")  # TAMSI is deprecated in Drake 1.51
PATHS = ("fast", "reference")
FLIGHT_MODELS = ("sampled", "continuous")
# The other words of the Drake configs (the SDF models have no hydroelastic properties: a
# strict "hydroelastic" model could not simulate them).
CHOICES = {
    "simulation.plant.discrete_contact_approximation": CONTACT_APPROXIMATIONS,
    "simulation.plant.contact_model": ("point", "hydroelastic_with_fallback"),
    "simulation.plant.contact_surface_representation": ("triangle", "polygon"),
    "simulation.flight.integration_scheme": tuple(GetIntegrationSchemes()),
    "simulation.path": PATHS,
    "simulation.flight_model": FLIGHT_MODELS,
}
FLAGS = ("simulation.plant.use_sampled_output_ports",
         "simulation.plant.adjacent_bodies_collision_filters",
         "simulation.flight.use_error_control", "simulation.flight.publish_every_time_step")


def _field(scenario, name: str):
    value = scenario
    for part in name.split("."):
        value = getattr(value, part)
    return value


def _number(name: str, value) -> float:
    low, high, units = RANGES[name]
    return number_in(name, value, low, high, units)


def validate(scenario: Scenario) -> Scenario:
    """Checks every field of scenario (ranges in RANGES); returns it, or raises ScenarioError."""
    check_name(scenario.name)
    sim = scenario.simulation
    if not isinstance(sim.plant, MultibodyPlantConfig) or not isinstance(sim.flight, SimulatorConfig):
        raise ScenarioError("simulation.plant and simulation.flight must be mappings of "
                            "MultibodyPlantConfig and SimulatorConfig fields")
    for name in RANGES:
        _number(name, _field(scenario, name))
    for name, choices in CHOICES.items():
        if _field(scenario, name) not in choices:
            raise ScenarioError(f"{name} must be one of {', '.join(choices)}, "
                                f"got {_field(scenario, name)!r}")
    for name in FLAGS:
        if not isinstance(_field(scenario, name), bool):
            raise ScenarioError(f"{name} must be true or false, got {_field(scenario, name)!r}")
    # The throw's own clock: the flight starts at the hand-off, and no throw waits for the wall.
    if sim.flight.start_time != 0.0 or sim.flight.target_realtime_rate != 0.0:
        raise ScenarioError("simulation.flight.start_time and target_realtime_rate must be 0 "
                            "(the hand-off sets the flight's start; throws run as fast as they can)")
    commands = scenario.target.commands
    if isinstance(commands, bool) or commands not in (1, 2):
        raise ScenarioError(f"target.commands must be 1 or 2, got {commands!r}")
    if commands == 1 and scenario.target.lateral != 0.0:
        raise ScenarioError(f"target.lateral ({scenario.target.lateral:g} m) needs "
                            f"target.commands: 2 (the m = 1 robot throws straight ahead)")
    if not isinstance(scenario.truth.drag, bool):
        raise ScenarioError(f"truth.drag must be true or false, got {scenario.truth.drag!r}")
    # The yaw phase's step only where there is a yaw (m = 1 ignores it).
    for name, period in [("servo.period", scenario.servo.period),
                         ("simulation.sample_period", sim.sample_period)] + (
            [("simulation.yaw_time_step", sim.yaw_time_step)] if commands == 2 else []):
        if period < sim.time_step:
            raise ScenarioError(f"{name} ({period:g} s) must not be shorter than "
                                f"simulation.plant.time_step ({sim.time_step:g} s)")
    if commands == 2 and sim.yaw_time_step > scenario.servo.period:
        raise ScenarioError(f"simulation.yaw_time_step ({sim.yaw_time_step:g} s) must not be longer "
                            f"than servo.period ({scenario.servo.period:g} s): the m = 2 yaw "
                            f"phase would step past the servos' samples")
    return scenario






def _from_dict(d: dict) -> Scenario:
    """A complete scenario from a plain dict (every field present)."""
    sections = {f.name: f.type for f in dataclasses.fields(Scenario)}
    types = dict(truth=Truth, model=Model, servo=Servo, target=Target, simulation=Simulation)
    sim = d["simulation"]
    d = dict(d, simulation=dict(sim, plant=MultibodyPlantConfig(**sim["plant"]),
                                flight=SimulatorConfig(**sim["flight"])))
    return Scenario(name=d["name"], **{k: types[k](**d[k]) for k in sections if k != "name"})


# The short spellings of the plant's two numerics, which scenario files may keep using.
ALIASES = {"time_step": "time_step", "contact_approximation": "discrete_contact_approximation"}






def _mapped(text: str) -> str:
    """The YAML text with simulation.time_step and simulation.contact_approximation moved to
    simulation.plant's time_step and discrete_contact_approximation, and with the m = 2 yaw
    phase's step derived from the user's plant step when only that is given: the default's
    0.5 ms, or the plant's step if longer (the text itself when it needs neither)."""
    data = yaml.load(text, Loader=Yaml12Loader)
    sim = data.get("simulation") if isinstance(data, dict) else None
    if not isinstance(sim, dict):
        return text
    plant = sim.get("plant", {}) if "plant" in sim else {}
    if not isinstance(plant, dict):
        raise ScenarioError("simulation.plant must be a mapping of MultibodyPlantConfig fields")
    aliased = any(key in sim for key in ALIASES)
    for short, full in ALIASES.items():
        if short in sim:
            if full in plant:
                raise ScenarioError(f"simulation.{short} and simulation.plant.{full} are one "
                                    f"field: give one")
            plant[full] = sim.pop(short)
    if aliased:
        sim["plant"] = plant
    step = plant.get("time_step")
    derived = "yaw_time_step" not in sim and isinstance(step, (int, float)) and not isinstance(step, bool) \
        and step > _default().simulation.yaw_time_step
    if derived:
        sim["yaw_time_step"] = float(step)
    if not (aliased or derived):
        return text
    return yaml.safe_dump(data, sort_keys=False)


@functools.lru_cache(maxsize=None)
def _default() -> Scenario:
    return load_default(SCENARIO_DIR / f"{DEFAULT_SCENARIO}.yaml", family="throw",
                        from_dict=_from_dict, validate=validate)


def default_scenario() -> Scenario:
    """The default scenario: a fresh copy of scenarios/paper.yaml."""
    return copy.deepcopy(_default())






def load_scenario(filename: str | pathlib.Path | None = None, *, data: str | None = None) -> Scenario:
    """The scenario in a YAML file (or NAME in diagrams/scenarios/), in YAML text, or the default.

    Fields the YAML leaves out keep the default scenario's values.
    """
    return load_typed(filename, data=data, default=default_scenario, family="throw", kind=Scenario,
                      validate=validate, mapped=_mapped)




