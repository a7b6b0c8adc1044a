"""The throw: one arm link throws a ball at a plate 5.75 m away (MIT AI Memo 1006).

Its modules: ``scenario`` (the truth apart from the model's beliefs), ``plant`` (the arm, ball
and plate), ``diagram`` (the block diagram), ``paths`` (how a throw is simulated), ``sensor_loop``
(the fast path's swing without Python LeafSystems in the plant's loop), ``records``
(what a simulated throw leaves: ``RunRecord``), ``carry`` (a throw's state carried across
diagrams), ``noise`` (the camera's draws of a seed), ``settle_cache`` (the settles kept by
scenario), ``task`` (``ThrowTask``, S(c)), ``results`` (``ThrowResult``), ``checks`` (what the
model decides before the first throw), ``replay`` (the replay's scene) and ``program``
(``python -m diagrams.throw``).
"""

from diagrams.registry import TaskSpec


def _load_scenario(filename=None, *, data=None):
    from diagrams.throw.scenario import load_scenario

    return load_scenario(filename, data=data)


def _is_scenario(obj) -> bool:
    from diagrams.throw.scenario import Scenario

    return isinstance(obj, Scenario)


def _make_task(scenario):
    from diagrams.throw.task import ThrowTask

    return ThrowTask(scenario)


def _modular(task, **options):
    import numpy as np

    from systems.learners.modular import ModularLearner

    return ModularLearner(task.model, np.asarray(task.p_d, dtype=float), **options)


def _check(scenario) -> None:
    from diagrams.throw.checks import check_reach

    check_reach(scenario)


def _commands(scenario) -> int:
    return scenario.target.commands


def _command_bounds(scenario):
    import numpy as np

    from diagrams.throw.task import COMMAND_RANGE, MAX_AZIMUTH

    low, high = [COMMAND_RANGE[0]], [COMMAND_RANGE[1]]
    if scenario.target.commands == 2:  # (c [s], ψ [rad])
        low, high = low + [-MAX_AZIMUTH], high + [MAX_AZIMUTH]
    return np.array(low, dtype=float), np.array(high, dtype=float)


def _quick(scenario) -> None:
    from diagrams.throw.scenario import QUICK_TIME_STEP

    scenario.simulation.time_step = QUICK_TIME_STEP


TASK = TaskSpec(name="throw", module="diagrams.throw", program="diagrams.throw",
                default_scenario="paper", load_scenario=_load_scenario, is_scenario=_is_scenario,
                make_task=_make_task, learners={"modular": _modular},
                learner_commands={"modular": (1,)}, check=_check,
                quick_budget=3, attempt=("throw", "throws"), commands=_commands,
                quick_scenario=_quick, command_bounds=_command_bounds)
