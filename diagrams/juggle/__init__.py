"""The juggle: a paddle bats a ball upward, hit after hit (Aboaf, Drucker and Atkeson, 1989).

Its modules: ``scenario``, ``diagram`` (the paddle robot and ball, and its simulator), ``task``
(``JuggleTask``: one hit an attempt), ``results`` (``JuggleResult``), ``replay`` and ``program``
(``python -m diagrams.juggle``).
"""

from diagrams.registry import TaskSpec


def _load_scenario(filename=None, *, data=None):
    from diagrams.juggle.scenario import load_juggle_scenario

    return load_juggle_scenario(filename, data=data)


def _is_scenario(obj) -> bool:
    from diagrams.juggle.scenario import JuggleScenario

    return isinstance(obj, JuggleScenario)


def _make_task(scenario):
    from diagrams.juggle.task import JuggleTask

    return JuggleTask(scenario)


def _surface(task, **options):
    from systems.learners.context_surface import ContextSurfaceLearner

    options.setdefault("sigma", task.sigma)
    return ContextSurfaceLearner(task.model, task.p_d, **options)


def _model_only(task, **options):
    from diagrams.juggle.task import ModelOnly

    return ModelOnly(task.model, task.p_d, **options)


def _commands(scenario) -> int:
    from diagrams.juggle.task import JuggleTask

    return JuggleTask.m


def _command_bounds(scenario):
    from diagrams.juggle.task import COMMAND_LIMITS

    return -COMMAND_LIMITS.copy(), COMMAND_LIMITS.copy()


def _context_bounds(scenario):
    """The incoming ball (x, y, z − z_c, v_x, v_y, v_z) is a fit to noisy frames: unbounded."""
    import numpy as np

    return np.full(6, -np.inf), np.full(6, np.inf)


# A juggle runs its whole budget: the count of hits kept is its result.
SESSION_DEFAULTS = {"stop_rule": "never", "stall_window": 0, "divergence_window": 0}

TASK = TaskSpec(name="juggle", module="diagrams.juggle", program="diagrams.juggle",
                default_scenario="juggle", load_scenario=_load_scenario, is_scenario=_is_scenario,
                make_task=_make_task, learners={"surface": _surface, "none": _model_only},
                session_defaults=SESSION_DEFAULTS, quick_budget=20, attempt=("hit", "hits"),
                commands=_commands, command_bounds=_command_bounds,
                context_bounds=_context_bounds)
