"""The toy task's scenario: its truth apart from its model's beliefs, under the shared
scenario-file policy (``diagrams.scenario_files.load_typed``)."""

import copy
import dataclasses
import pathlib

from pydrake.common.yaml import yaml_load_typed

from diagrams.scenario_files import check_name, number_in, task_line

DEFAULT = pathlib.Path(__file__).with_name("toy.yaml")
RANGES = {"truth.launch_gain": (0.1, 2.0), "truth.drag_rate": (0.0, 1.0), "truth.gravity": (1.0, 30.0),
          "truth.camera_noise_sigma": (0.0, 0.1), "model.gravity": (1.0, 30.0), "target.height": (0.1, 10.0)}


@dataclasses.dataclass
class Truth:
    launch_gain: float = 0.0  # the launcher gives this times the commanded speed
    drag_rate: float = 0.0  # linear drag, dv/dt = −g − b v [1/s]
    gravity: float = 0.0  # [m/s²]
    camera_noise_sigma: float = 0.0  # [m]


@dataclasses.dataclass
class Model:
    gravity: float = 0.0  # what Ŝ(c) = c²/2g assumes [m/s²]


@dataclasses.dataclass
class Target:
    height: float = 0.0  # p_d [m]


@dataclasses.dataclass
class ToyScenario:
    name: str = ""
    truth: Truth = dataclasses.field(default_factory=Truth)
    model: Model = dataclasses.field(default_factory=Model)
    target: Target = dataclasses.field(default_factory=Target)


def validate(scenario: ToyScenario) -> ToyScenario:
    check_name(scenario.name)
    for name, (low, high) in RANGES.items():
        section, field = name.split(".")
        number_in(name, getattr(getattr(scenario, section), field), low, high)
    return scenario


def default_toy_scenario() -> ToyScenario:
    text = task_line(DEFAULT.read_text(encoding="utf-8"), "toy", str(DEFAULT))
    return validate(yaml_load_typed(schema=ToyScenario, data=text))


def load_toy_scenario(filename=None, *, data=None) -> ToyScenario:
    from diagrams.scenario_files import load_typed

    return load_typed(filename, data=data, default=lambda: copy.deepcopy(default_toy_scenario()),
                      family="toy", kind=ToyScenario, validate=validate)
