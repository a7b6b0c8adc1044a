"""A third task, from files of its own only: a point mass launched straight up to a height.

The proof that a new task is a folder: nothing shared names it. The command c is the launch
speed [m/s]; p is the apex height the camera reads [m] (seeded Gaussian noise); the model
believes in a drag-free flight and a perfect launcher, Ŝ(c) = c²/2g, while the truth's
launcher gives ``truth.launch_gain`` · c and the air a linear drag ``truth.drag_rate`` v, which
Drake integrates (an ``AffineSystem`` of the state (z, v); a Simulator monitor stops at the
step where v turns negative, and the apex is taken back along that step).
"""

from diagrams.registry import TaskSpec, register


def _load_scenario(filename=None, *, data=None):
    from tests.toy_task.scenario import load_toy_scenario

    return load_toy_scenario(filename, data=data)


def _is_scenario(obj) -> bool:
    from tests.toy_task.scenario import ToyScenario

    return isinstance(obj, ToyScenario)


def _make_task(scenario):
    from tests.toy_task.task import ToyTask

    return ToyTask(scenario)


def _command_bounds(scenario):
    from tests.toy_task.task import COMMAND_LIMITS

    return [COMMAND_LIMITS[0]], [COMMAND_LIMITS[1]]


def _default_path() -> str:
    import pathlib

    return str(pathlib.Path(__file__).with_name("toy.yaml"))


TASK = register(TaskSpec(name="toy", module="tests.toy_task", program="tests.toy_task",
                         default_scenario=_default_path(), load_scenario=_load_scenario,
                         is_scenario=_is_scenario, make_task=_make_task, quick_budget=4,
                         attempt=("launch", "launches"), command_bounds=_command_bounds))
