"""The task registry: one ``TaskSpec`` per task, found without a list kept here.

A task is a package that exports ``TASK``, a ``TaskSpec``: every subpackage of ``diagrams``
that does is found by ``tasks()`` (as dm_control's suite finds its domains), and a task that
lives elsewhere (a package of one's own) is added by ``register(spec)`` or named by its module
(``spec_of("my_pkg.my_task")``), which is how a batch's worker process finds it again. Shared
code asks the registry (``spec_of``, ``family_of``) and never names a task.

A spec's callables import their task lazily, so finding the tasks costs nothing until one
is built.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import pathlib
import pkgutil
from typing import Any, Callable, Mapping, Optional

from diagrams.scenario_files import ScenarioError, scenario_path


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """What shared code needs to know of a task.

    ``name``: the task's name (also its scenario family's); ``module``: the dotted path of the
    package that exports this spec as ``TASK`` (a worker process imports it to find the task
    again); ``program``: its program's ``python -m`` module; ``default_scenario``: the name of
    its default file in diagrams/scenarios/ (or a path of its own); ``load_scenario(filename=
    None, *, data=None)``: its family's loader (the scenario-file policy of
    ``diagrams.scenario_files``); ``is_scenario(obj)``: whether obj is a scenario of its family;
    ``make_task(scenario)``: the task object (``systems.learners.protocols.Task``);
    ``learners``: the learner factories it offers beyond ``diagrams.learn.METHODS``, each
    ``factory(task, **options) -> Learner``; ``learner_commands``: the m's (commands) a learner
    of its own learns, for those that do not learn every m (the throw's modular learner: m = 1);
    ``session_defaults``: ``learn()``'s defaults for its sessions
    (the juggle's run their whole budget: ``stop_rule="never"``, no stall or divergence rule);
    ``check(scenario)``: its up-front checks from the model alone (raises ValueError);
    ``quick_budget``: the attempts of a quick session; ``attempt``: the word for one attempt
    and its plural at its programs' edge (``("throw", "throws")``); ``commands(scenario)``: its
    m, the number of commands of an attempt, from the scenario alone (None: the built task's
    ``m``); ``quick_scenario(scenario)``: coarsens a scenario in place for a study's quick smoke
    run (None: a quick run keeps the scenario's numerics); ``command_bounds(scenario)``: the
    commands it accepts, ``(low, high)`` arrays of length m in its own units (a command outside
    them is its "out_of_range" outcome; None: it states none); ``context_bounds(scenario)``:
    ``(low, high)`` arrays bounding the context its ``begin`` and attempts give (None: it gives
    no context). ``diagrams.gym_env`` builds its spaces from these two.
    """

    name: str
    module: str
    program: str
    default_scenario: str
    load_scenario: Callable[..., Any]
    is_scenario: Callable[[Any], bool]
    make_task: Callable[[Any], Any]
    learners: Mapping[str, Callable[..., Any]] = dataclasses.field(default_factory=dict)
    learner_commands: Mapping[str, tuple[int, ...]] = dataclasses.field(default_factory=dict)
    session_defaults: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    check: Optional[Callable[[Any], None]] = None
    quick_budget: int = 3
    attempt: tuple[str, str] = ("attempt", "attempts")
    commands: Optional[Callable[[Any], int]] = None
    quick_scenario: Optional[Callable[[Any], None]] = None
    command_bounds: Optional[Callable[[Any], tuple[Any, Any]]] = None
    context_bounds: Optional[Callable[[Any], tuple[Any, Any]]] = None

    def default_scenario_path(self) -> pathlib.Path:
        return scenario_path(self.default_scenario)


_REGISTERED: dict[str, TaskSpec] = {}


def register(spec: TaskSpec) -> TaskSpec:
    """Adds a task of one's own (a spec whose ``module`` exports it as ``TASK``); returns it."""
    if not isinstance(spec, TaskSpec):
        raise TypeError(f"register takes a TaskSpec, got {type(spec).__name__}")
    known = _found().get(spec.name) or _REGISTERED.get(spec.name)
    if known is not None and known is not spec:
        raise ValueError(f"a task named {spec.name!r} is already registered (from {known.module})")
    _REGISTERED[spec.name] = spec
    return spec


def _load(module: str) -> TaskSpec:
    spec = getattr(importlib.import_module(module), "TASK", None)
    if not isinstance(spec, TaskSpec):
        raise ValueError(f"module {module} exports no TASK (a diagrams.registry.TaskSpec)")
    return spec


@functools.lru_cache(maxsize=None)
def _found() -> dict[str, TaskSpec]:
    """The subpackages of diagrams that export TASK, by name."""
    import diagrams

    found = {}
    for info in sorted(pkgutil.iter_modules(diagrams.__path__), key=lambda i: i.name):
        if not info.ispkg:
            continue
        module = importlib.import_module(f"diagrams.{info.name}")
        spec = getattr(module, "TASK", None)
        if isinstance(spec, TaskSpec):
            found[spec.name] = spec
    return found


def tasks() -> dict[str, TaskSpec]:
    """Every task: diagrams' own, then the registered ones, by name."""
    return {**_found(), **_REGISTERED}


def spec_of(task: str) -> TaskSpec:
    """The spec of a task named ``task``, or of the module (``pkg.mod``) that exports it."""
    known = tasks()
    if task in known:
        return known[task]
    if "." in task:
        spec = _load(task)
        _REGISTERED.setdefault(spec.name, spec)
        return spec
    raise ValueError(f"unknown task {task!r}; the tasks are {', '.join(sorted(known))}")


def spec_for(task_object) -> TaskSpec:
    """The spec of a task object (its class's ``task_name``), for shared code given a task."""
    name = getattr(task_object, "task_name", None)
    if name is None:
        raise ValueError(f"{type(task_object).__name__} is not a registered task (no task_name)")
    return spec_of(name)


def family_of(scenario) -> Optional[TaskSpec]:
    """The task whose scenario family a loaded scenario belongs to (None: no task's)."""
    for spec in tasks().values():
        if spec.is_scenario(scenario):
            return spec
    return None


def families_loading(filename) -> list[str]:
    """The tasks whose family's loader accepts the scenario file (each file should load
    under exactly one)."""
    return [spec.name for spec in tasks().values() if _loads(spec, filename)]


def load_for(spec: TaskSpec, filename=None, *, data=None):
    """The task's scenario from a file or text (its default if neither), refusing with one
    ScenarioError line a file of another task's family."""
    try:
        return spec.load_scenario(filename, data=data)
    except ScenarioError:
        if filename is None:
            raise
        others = [s.name for s in tasks().values() if s is not spec and _loads(s, filename)]
        if others:
            raise ScenarioError(f"scenario {scenario_path(filename)} is a {others[0]} scenario, "
                                f"not a {spec.name} scenario") from None
        raise


def _loads(spec: TaskSpec, filename) -> bool:
    try:
        spec.load_scenario(filename)
    except ScenarioError:
        return False
    return True
