"""The juggling scenario: the simulated paddle robot's truth apart from its model's beliefs.

The same machinery as the throw's (``diagrams.scenario``): dataclasses read by Drake's
``yaml_load_typed``, no Python defaults (the default is the file ``scenarios/juggle.yaml``),
a file or inline text giving only what it changes, the same file policy (UTF-8, at most 1 MB,
no repeated key), and every number inside the range ``JUGGLE_RANGES`` states. Units are SI.

The model believes in an ideal instantaneous impact with the restitution ``model.restitution``,
a paddle exactly at its commanded tilt and velocity, and no drag. The truth: the ball's point
contact (its compliance and Hunt–Crossley dissipation give the bounce), the tilt encoders'
offsets, a servo whose feedforward believes in ``model.stroke_mass`` (so it lags its stroke),
and air drag.
"""


import copy
import dataclasses
import functools
import math

from diagrams.scenario_files import (
    SCENARIO_DIR,
    ScenarioError,
    check_name,
    load_default,
    load_typed,
    number_in,
)
from systems.models.juggle_model import GRAVITY

DEFAULT_JUGGLE_SCENARIO = "juggle"


@dataclasses.dataclass
class Truth:
    """The simulated robot: what really happens."""

    ball_mass: float  # [kg] (a tennis ball: 0.057)
    ball_stiffness: float  # the ball's point-contact stiffness [N/m]; the paddle is near rigid
    ball_dissipation: float  # the ball's Hunt–Crossley dissipation [s/m]: the restitution comes from it
    ball_friction: float  # ball–paddle Coulomb friction
    tilt_encoder_offset_x: float  # the tilt_x encoder reads θ − δ: the paddle stands at command + δ [rad]
    tilt_encoder_offset_y: float  # the same for tilt_y [rad]
    stroke_force_limit: float  # the stroke's actuator saturation [N]
    tilt_torque_limit: float  # each tilt's actuator saturation [N m]
    drag: bool  # quadratic air drag on the ball
    drag_coefficient: float  # Cd (a tennis ball: about 0.55)
    air_density: float  # [kg/m³]
    camera_noise_sigma: float  # σ of each camera coordinate's reading of the ball [m]


@dataclasses.dataclass
class Model:
    """The model's beliefs: Ŝ (an ideal impact) and the servo's feedforward."""

    restitution: float  # the assumed coefficient of restitution of the ideal impact
    stroke_mass: float  # the stroke's feedforward m̂ (the true moving mass is the SDF's 3.0 kg) [kg]
    tilt_inertia: float  # the tilts' feedforward Î [kg m²]


@dataclasses.dataclass
class Servo:
    """PD + feedforward on each joint, along the planned stroke (continuous, Drake's PidController)."""

    stroke_kp: float  # [N/m]
    stroke_kv: float  # [N s/m]
    tilt_kp: float  # [N m/rad]
    tilt_kv: float  # [N m s/rad]


@dataclasses.dataclass
class Planner:
    """The stroke planned for each hit from the estimated incoming ball, and the task's target."""

    apex_height: float  # p_d: the desired apex of the ball's centre above the impact plane [m]
    impact_acceleration: float  # the paddle's acceleration at impact (< 0: decelerating) [m/s²]
    return_time: float  # from impact back to rest at home [s]
    tilt_lead: float  # the tilts reach the command this long before impact [s]
    fit_window: float  # after a hit, the camera's frames over this long estimate the flight [s]
    min_stroke_time: float  # the shortest stroke the planner plans [s]


@dataclasses.dataclass
class Simulation:
    integration_scheme: str  # SimulatorConfig.integration_scheme (a continuous plant)
    accuracy: float  # SimulatorConfig.accuracy
    max_step_size: float  # SimulatorConfig.max_step_size [s]; 0.1 steps the ball through the paddle
    stiction_tolerance: float  # MultibodyPlantConfig.stiction_tolerance [m/s]
    camera_rate: float  # the camera's frames per second [Hz]
    drag_period: float  # the drag force is recomputed and held this long [s]
    drop_height: float  # the ball is dropped from rest this high above the impact plane [m]
    drop_x: float  # and this far from the paddle's centre [m]
    drop_y: float  # [m]
    reach: float  # the ball has left when it is this far below the impact plane [m]


@dataclasses.dataclass
class JuggleScenario:
    name: str
    truth: Truth
    model: Model
    servo: Servo
    planner: Planner
    simulation: Simulation


# The fewest camera frames: in the fit window after a hit (fit_window × camera_rate), and of the
# drop before ``JuggleTask.begin`` plans the first hit. The camera's log holds a frame one period
# after it is taken, and the window's end can fall just before a frame, so a window of 5 frames
# leaves at least 3 in the first fit of the flight (``systems.models.ball_flight`` needs 2; 3 give
# one to spare against the noise). At 3 (0.05 s at 60 Hz) the fit had 1 frame.
MIN_FIT_FRAMES = 5
MIN_DROP_FRAMES = 5

# (low, high, units and why): both bounds inclusive. They keep every juggle physical and its
# cost bounded: a hit is at most a flight to a 3 m apex (about 1.6 s), on an error-controlled
# integrator (INTEGRATION_SCHEMES) whose max step stays short of the contact's. The cost of a
# hit, measured (2 shared cores, the default juggle's first 3 hits, one field at its bound, the
# rest juggle.yaml's): 0.14 s at the defaults; the lowest stiction_tolerance 2e-4 m/s: 0.3-0.55 s
# (1e-4: 1.3 s; 1e-5: about 15 s); the lowest accuracy 1e-6: 0.31 s (1e-7: 1.5 s); the shortest
# max_step_size 2e-4 s: 0.73 s (1e-4: 1.4 s; 1e-5: 13 s); camera_rate 1000 Hz: 0.38 s; radau3
# 0.66 s, implicit_euler 1.4 s; an apex of 3 m: 0.2 s. All of them at once, the worst case
# (stiction 2e-4, accuracy 1e-6, max step 2e-4, 1000 Hz): 1.9 s a hit on runge_kutta3, 5.9 s on
# implicit_euler; a juggle of the program's 1000 hits at most about 100 minutes.
JUGGLE_RANGES = {
    "truth.ball_mass": (1e-3, 1.0, "kg"),
    "truth.ball_stiffness": (1e3, 1e6, "N/m"),
    "truth.ball_dissipation": (0.0, 2.0, "s/m"),
    "truth.ball_friction": (0.0, 2.0, ""),
    "truth.tilt_encoder_offset_x": (-0.1, 0.1, "rad"),
    "truth.tilt_encoder_offset_y": (-0.1, 0.1, "rad"),
    "truth.stroke_force_limit": (1.0, 1e4, "N"),
    "truth.tilt_torque_limit": (0.1, 1e3, "N m"),
    "truth.drag_coefficient": (0.0, 2.0, ""),
    "truth.air_density": (0.0, 5.0, "kg/m³"),
    "truth.camera_noise_sigma": (0.0, 0.1, "m"),
    "model.restitution": (0.05, 1.0, ""),
    "model.stroke_mass": (0.0, 30.0, "kg"),
    "model.tilt_inertia": (0.0, 1.0, "kg m²"),
    "servo.stroke_kp": (0.0, 1e6, "N/m"),
    "servo.stroke_kv": (0.0, 1e4, "N s/m"),
    "servo.tilt_kp": (0.0, 1e4, "N m/rad"),
    "servo.tilt_kv": (0.0, 1e3, "N m s/rad"),
    "planner.apex_height": (0.05, 3.0, "m"),
    "planner.impact_acceleration": (-30.0, 30.0, "m/s²"),
    "planner.return_time": (0.05, 1.0, "s"),
    "planner.tilt_lead": (0.0, 0.5, "s"),
    "planner.fit_window": (0.05, 1.0, f"s (and at least {MIN_FIT_FRAMES} camera frames)"),
    "planner.min_stroke_time": (0.02, 1.0, "s"),
    "simulation.accuracy": (1e-6, 1e-2, "(finer costs over 1 s a hit)"),
    "simulation.max_step_size": (2e-4, 1e-2, "s (longer steps the ball through the paddle; "
                                             "shorter costs over 1 s a hit)"),
    "simulation.stiction_tolerance": (2e-4, 1e-1, "m/s (lower costs over 1 s a hit)"),
    "simulation.camera_rate": (40.0, 1000.0, "Hz (slower lets a 3 m apex's 7.7 m/s rebound leave "
                                             "the hit monitor's 0.2 m zone between two frames)"),
    "simulation.drag_period": (1e-4, 0.05, "s"),
    "simulation.drop_height": (0.05, 3.0, f"m (and {MIN_DROP_FRAMES} camera frames of the fall)"),
    "simulation.drop_x": (-0.1, 0.1, "m (on the 0.30 m paddle)"),
    "simulation.drop_y": (-0.1, 0.1, "m"),
    "simulation.reach": (0.01, 0.5, "m"),
}
# The error-controlled integrators (SimulatorConfig's use_error_control): Drake's runge_kutta2 is
# fixed-step, and at a 10 ms step it gains energy in the 1 ms contact (a 3.7 m apex from a hit
# planned for 0.5 m); a fixed step short enough for the contact costs over 10 s a hit.
INTEGRATION_SCHEMES = ("runge_kutta3", "runge_kutta5", "radau3", "implicit_euler", "bogacki_shampine3")


def _number(name: str, value) -> float:
    low, high, units = JUGGLE_RANGES[name]
    return number_in(name, value, low, high, units)


def validate_juggle(scenario: JuggleScenario) -> JuggleScenario:
    """Checks every field (ranges in JUGGLE_RANGES); returns the scenario or raises ScenarioError."""
    check_name(scenario.name)
    for name in JUGGLE_RANGES:
        section, field = name.split(".")
        _number(name, getattr(getattr(scenario, section), field))
    if not isinstance(scenario.truth.drag, bool):
        raise ScenarioError(f"truth.drag must be true or false, got {scenario.truth.drag!r}")
    scheme = scenario.simulation.integration_scheme
    if scheme not in INTEGRATION_SCHEMES:
        raise ScenarioError(f"simulation.integration_scheme must be one of "
                            f"{', '.join(INTEGRATION_SCHEMES)}, got {scheme!r}")
    sim, planner = scenario.simulation, scenario.planner
    if planner.fit_window * sim.camera_rate < MIN_FIT_FRAMES - 1e-9:
        raise ScenarioError(f"planner.fit_window × simulation.camera_rate must give the flight's fit "
                            f"at least {MIN_FIT_FRAMES} frames, got {planner.fit_window:g} s × "
                            f"{sim.camera_rate:g} Hz = {planner.fit_window * sim.camera_rate:g}")
    fall = math.sqrt(2 * sim.drop_height / GRAVITY)
    if MIN_DROP_FRAMES / sim.camera_rate >= fall:
        raise ScenarioError(f"simulation.camera_rate must take {MIN_DROP_FRAMES} frames of the drop "
                            f"before the ball reaches the paddle ({fall:.3f} s from "
                            f"simulation.drop_height {sim.drop_height:g} m), got {sim.camera_rate:g} Hz")
    return scenario


def _from_dict(d: dict) -> JuggleScenario:
    types = dict(truth=Truth, model=Model, servo=Servo, planner=Planner,
                 simulation=Simulation)
    return JuggleScenario(name=d["name"], **{k: t(**d[k]) for k, t in types.items()})


@functools.lru_cache(maxsize=None)
def _default() -> JuggleScenario:
    return load_default(SCENARIO_DIR / f"{DEFAULT_JUGGLE_SCENARIO}.yaml", family="juggle",
                        from_dict=_from_dict, validate=validate_juggle)


def default_juggle_scenario() -> JuggleScenario:
    """The default juggling scenario: a fresh copy of scenarios/juggle.yaml."""
    return copy.deepcopy(_default())


def load_juggle_scenario(filename=None, *, data=None) -> JuggleScenario:
    """The juggling scenario in a YAML file (or NAME in diagrams/scenarios/), in YAML text, or
    the default; fields the YAML leaves out keep the default's values."""
    return load_typed(filename, data=data, default=default_juggle_scenario, family="juggle",
                      kind=JuggleScenario, validate=validate_juggle)
