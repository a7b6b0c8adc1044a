"""Many attempts, or many learning sessions, of any registered task at once: in this
process, a process pool or dask.

    results = attempt_many(scenario, commands, seeds, workers=2, log=log)
    sessions = learn_many(scenario, [LearnJob("fixed", seed=0), LearnJob("refined", seed=0)])

The scenario's family (``diagrams.registry.family_of``) picks the task; this module names
none. A batch is a list of jobs; each job is a function run on a task of its scenario,
``fn(task, payload)``, the task built by its spec (``spec.make_task(scenario)``). A job
carries its task as ``spec.module`` (the package that exports the spec as ``TASK``, which a
worker process imports to find the task again) and its scenario as YAML text
(``yaml_dump_typed``, read back by ``spec.load_scenario(data=...)``). An attempt, and a
session, is a deterministic function of its scenario, command(s) and seed(s), so where a job
runs changes nothing: the results come back in input order, value for value the same as the
serial run's.

- ``attempt_many``: one attempt per (command, seed), each the first attempt of a session
  begun at its seed: ``task.begin(seed=seed)``, then ``task.attempt(c, seed=seed)`` (as
  ``diagrams.learn.learn`` makes attempt 0). For a task whose attempts all start from one
  state (its ``begin`` prepares nothing) that is any attempt; for a task whose attempts follow
  each other (each from the state the one before left, as ``begin``'s context and each
  result's ``context`` say) it is the first attempt only, and a run of them is a session:
  batch those with ``learn_many``, one session a job. ``throw_many`` is attempt_many under
  the first task's word, for its callers.
- ``learn_many``: one ``diagrams.learn.learn`` session per ``LearnJob``, with the task's
  ``session_defaults``; a method of ``diagrams.learn.METHODS`` is built by learn(), one of
  the spec's own ``learners`` by its factory.

Each attempt's log line is ``dict(scenario=scenario.name, **result.to_json())``. A task with a
``log`` attribute (anything with ``write(record)``: the throw's, which logs every throw it
makes, also those a ``run_many`` job makes through its own methods) writes its lines itself,
and the batch points that log at the batch's log (in a worker, at a list it returns with
the result); the jobs of any other task get the task wrapped (``_Logged``) so that each
``attempt`` writes its line.

``Workers`` is where the jobs run:

- ``Workers(1)``: serially in this process, one task per scenario, whose log is the batch's
  log (each attempt is written as it lands).
- ``Workers(N)``, N > 1 (None: ``os.cpu_count()``): N processes started with the *spawn*
  method. Each worker builds its task once per scenario (in its initializer for the first
  batch's scenarios, else at its first job of that scenario) and keeps the last few. Never
  Meshcat in a worker. A worker keeps its job's log lines and returns them with the result;
  the parent writes them to the batch's log in input order, as soon as every earlier job has
  landed, so the log is the serial run's, line for line. Workers ignore Ctrl-C: on
  KeyboardInterrupt (or the SIGTERM that ``diagrams.cli.run_program`` turns into one) the
  parent writes what has landed, cancels what has not started, terminates the workers, waits
  for them and re-raises, so no process outlives the batch. A worker ends when its parent
  does, even by SIGKILL (``_end_with_parent``: PR_SET_PDEATHSIG on Linux, and a watch on
  getppid).
- ``Workers(dask=ADDRESS)`` or ``Workers(dask=client)``: the jobs go to a
  ``dask.distributed`` cluster (a scheduler address, connected with a short timeout, or a
  ``distributed.Client`` of one's own, which is left open). Each dask worker thread keeps its
  tasks per (task module, scenario YAML text), as a pool worker does. The workers must be
  able to import this project (and the task's module). dask is imported only here, so the
  package works without it; a script that starts a ``LocalCluster`` of processes does so
  under ``if __name__ == "__main__":``.

``attempt_many``, ``throw_many`` and ``learn_many`` take ``workers=`` as a count or a
``Workers`` (which a program keeps open across its batches); ``run_many`` runs any
module-level job function. Their arguments are checked before any job runs (ValueError
naming the argument): a scenario of no registered family, a command of another shape than
the task's m, a seed outside 0 … 2³² − 1, a LearnJob's budget, tolerance or seed.
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import importlib
import inspect
import logging
import math
import multiprocessing
import numbers
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from diagrams.learn import DEFAULT_ATTEMPTS, TOLERANCE, Session, check_learner, learn
from diagrams.registry import TaskSpec, family_of, spec_of, tasks
from diagrams.seeds import MAX_SEED

__all__ = ["LearnJob", "Workers", "attempt_many", "learn_many", "run_many", "throw_many", "unlogged"]

TASKS_KEPT = 4  # tasks a worker keeps, most recently used first
DASK_CONNECT_TIMEOUT = 5.0  # [s]
TERMINATE_WAIT = 5.0  # [s] for a terminated worker to end before it is killed


# ---------------------------------------------------------------------------------------
# A job's task: its spec's module and its scenario's YAML text
# ---------------------------------------------------------------------------------------
def _family(scenario) -> TaskSpec:
    """The spec of the scenario's family; ValueError naming ``scenario`` if it has none."""
    spec = family_of(scenario)
    if spec is None:
        raise ValueError(f"scenario: a {type(scenario).__name__} is not a scenario of any "
                         f"registered task (the tasks are {', '.join(sorted(tasks()))})")
    return spec


def _key(scenario) -> tuple[str, str]:
    """(the module of the scenario's task, the scenario as YAML text): what a job carries."""
    return _family(scenario).module, yaml_dump_typed(scenario)


class _Logged:
    """A task that keeps no log, its attempts written to ``log``: every attribute is the
    task's, but ``attempt`` also writes the attempt's line."""

    def __init__(self, task, log):
        self._task, self._log = task, log

    def __getattr__(self, name):
        return getattr(self._task, name)

    def attempt(self, c, **kwargs):
        result = self._task.attempt(c, **kwargs)
        self._log.write(dict(scenario=self._task.scenario.name, **result.to_json()))
        return result

    def unwrapped(self):
        """(the task, the log its attempts go to)."""
        return self._task, self._log


def _logging(task, log):
    """The task whose attempts go to ``log`` (None: no log): the task itself, its own log
    pointed at ``log``, if it keeps one, else the task wrapped in ``_Logged``."""
    if hasattr(task, "log"):
        task.log = log
        return task
    return task if log is None else _Logged(task, log)


def unlogged(task):
    """(the task without the batch's logging, the log its attempts would have gone to, or None):
    for a job function of ``run_many`` that writes log lines of its own (a study's records, with
    its method and session) through the batch's log, which writes them in input order as each
    job lands."""
    if isinstance(task, _Logged):
        return task.unwrapped()
    log = getattr(task, "log", None)
    if log is not None:
        task.log = None
    return task, log


def _unlog(task) -> None:
    if hasattr(task, "log"):
        task.log = None


# ---------------------------------------------------------------------------------------
# In every process that runs jobs
# ---------------------------------------------------------------------------------------
class _Lines:
    """A log stand-in in a worker: the job's log lines, returned with its result."""

    def __init__(self):
        self.lines: list[dict] = []

    def write(self, record: dict) -> None:
        self.lines.append(record)


_local = threading.local()  # per thread (a dask worker may run several): its tasks


def _task_for(module: str, text: str):
    """This thread's task of the scenario given as YAML text (of the task that ``module``
    exports), built at most once while it stays among the TASKS_KEPT most recently used."""
    tasks_here = getattr(_local, "tasks", None)
    if tasks_here is None:
        tasks_here = _local.tasks = collections.OrderedDict()
    key = (module, text)
    task = tasks_here.pop(key, None)
    if task is None:
        spec = spec_of(module)
        task = spec.make_task(spec.load_scenario(data=text))
    tasks_here[key] = task
    while len(tasks_here) > TASKS_KEPT:
        tasks_here.popitem(last=False)
    return task


PR_SET_PDEATHSIG = 1  # prctl(2): the signal this process gets when its parent dies (Linux)
PARENT_POLL = 0.5  # [s]: how often a worker looks whether its parent is still there


def _end_with_parent(parent: int, deathsig: bool) -> None:
    """This worker ends when the process that started it does, even by SIGKILL (which the
    parent cannot pass on): on Linux the kernel sends SIGTERM (prctl PR_SET_PDEATHSIG; only
    if ``deathsig``: the pool was started from the parent's main thread, since the kernel
    sends it when the starting *thread* ends); everywhere a daemon thread sees the parent
    gone (this process re-parented: getppid changes) and ends the process."""
    if deathsig and sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still ends it
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(2 * PARENT_POLL)
        os._exit(1)  # if SIGTERM was ignored or handled

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()


def _init_worker(parent: int, deathsig: bool, keys: Sequence[tuple[str, str]]) -> None:
    """A pool worker: it ends with its parent; Ctrl-C is the parent's to handle; Drake is
    quiet; tasks built once."""
    _end_with_parent(parent, deathsig)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("drake").setLevel(logging.WARNING)
    for module, text in list(keys)[-TASKS_KEPT:]:
        _task_for(module, text)


def _run_job(fn: Callable, key: tuple[str, str], payload: Any, logged: bool):
    """(fn(task, payload), the log lines of its attempts), on this process's task of key
    (``logged``: the batch has a log, which the task must then keep)."""
    task = _task_for(*key)
    lines = _Lines()
    try:
        return fn(_logging(task, lines if logged else None), payload), lines.lines
    finally:
        _unlog(task)


def _importable(fn: Callable) -> Callable:
    """fn itself, or, if it lives in the __main__ of ``python -m package.module``, the same
    function of package.module, which a worker can import by name."""
    if getattr(fn, "__module__", None) != "__main__":
        return fn
    spec = getattr(sys.modules["__main__"], "__spec__", None)
    if spec is None or not spec.name or spec.name == "__main__":
        return fn
    return getattr(importlib.import_module(spec.name), fn.__qualname__, fn)


def _probe_scheduler(address: str, timeout: float) -> None:
    """OSError at once if nothing listens at a tcp:// (or tls://) scheduler address.

    distributed.Client retries a refused connection until its timeout; one plain TCP
    connect tells the common case (no scheduler there) in a millisecond, and a malformed
    tcp address is refused before a Client exists (one left half-made waits 10 s at exit).
    Other schemes are left to distributed.Client.
    """
    import socket

    from distributed.comm.addressing import parse_address, parse_host_port
    try:
        scheme, location = parse_address(address)
        if scheme not in ("tcp", "tls"):
            return
        host, port = parse_host_port(location)
    except Exception as e:  # e.g. no port: bad input all the same
        raise OSError(f"cannot connect to the dask scheduler {address}: {e}") from None
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as e:
        raise OSError(f"cannot connect to the dask scheduler {address}: {e}") from None


# ---------------------------------------------------------------------------------------
# Where the jobs run
# ---------------------------------------------------------------------------------------
class Workers:
    """This process (1), N spawned processes (None: the machine's cores) or a dask cluster.

    Open it once and run many batches on it; close it (or use ``with``) to end the pool.
    The dask connection is made here, so a bad address fails (OSError) before any job.
    """

    def __init__(self, workers: Optional[int] = None, *, dask=None,
                 connect_timeout: float = DASK_CONNECT_TIMEOUT):
        self._pool: Optional[concurrent.futures.ProcessPoolExecutor] = None
        self._client, self._own_client = None, False
        self._serial: dict[tuple[str, str], Any] = {}
        if dask is not None:
            self.count = None
            self._connect(dask, connect_timeout)
            return
        n = (os.cpu_count() or 1) if workers is None else workers
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"workers must be a positive integer, not {workers!r}")
        self.count = n

    @property
    def kind(self) -> str:
        return "dask" if self._client is not None else "serial" if self.count == 1 else "processes"

    def __repr__(self):
        return f"Workers({self.kind}{'' if self.count is None else f', {self.count}'})"

    def _connect(self, dask, timeout: float) -> None:
        import distributed  # lazily: dask is optional
        if isinstance(dask, distributed.Client):
            self._client = dask
            return
        _probe_scheduler(str(dask), timeout)
        try:
            self._client = distributed.Client(str(dask), timeout=timeout, set_as_default=False)
        except OSError:
            raise
        except Exception as e:  # e.g. a malformed address: bad input all the same
            raise OSError(f"cannot connect to the dask scheduler {dask}: {e}") from None
        self._own_client = True

    # -- running -----------------------------------------------------------------------
    def run(self, fn: Callable, jobs: Sequence[tuple[Any, Any]], *, log=None) -> list:
        """[fn(task, payload) for (scenario, payload) in jobs], where task is the task of the
        scenario's family (``spec.make_task``) whose log goes to ``log``; in input order.
        ValueError naming ``scenario`` (before any job runs) for a scenario of no registered
        family."""
        jobs = list(jobs)
        if not jobs:
            return []
        keys = {}  # id(scenario) -> (its task's module, its YAML text), once per scenario object
        keyed = []
        for scenario, payload in jobs:
            if id(scenario) not in keys:
                keys[id(scenario)] = _key(scenario)
            keyed.append((keys[id(scenario)], payload))
        if self.kind == "serial":
            return [self._run_here(fn, scenario, key, payload, log)
                    for (scenario, _), (key, payload) in zip(jobs, keyed)]
        fn = _importable(fn)
        if self.kind == "dask":
            return self._run_dask(fn, keyed, log)
        return self._run_pool(fn, keyed, log)

    def _run_here(self, fn, scenario, key, payload, log):
        task = self._serial.get(key)
        if task is None:
            task = self._serial[key] = spec_of(key[0]).make_task(scenario)
            while len(self._serial) > TASKS_KEPT:
                self._serial.pop(next(iter(self._serial)))
        try:
            return fn(_logging(task, log), payload)
        finally:
            _unlog(task)

    def _run_pool(self, fn, keyed, log) -> list:
        if self._pool is None:
            unique = list(dict.fromkeys(key for key, _ in keyed))
            self._pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.count, mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(os.getpid(), threading.current_thread() is threading.main_thread(), unique))
        futures = []
        try:
            futures = [self._pool.submit(_run_job, fn, key, payload, log is not None)
                       for key, payload in keyed]
            return _collect(futures, concurrent.futures.as_completed(futures), log)
        except BaseException:
            for f in futures:
                f.cancel()
            self._terminate()
            raise

    def _run_dask(self, fn, keyed, log) -> list:
        import distributed  # lazily: dask is optional
        futures = []
        try:
            futures = [self._client.submit(_run_job, fn, key, payload, log is not None, pure=False)
                       for key, payload in keyed]
            with self._client.as_current():  # as_completed looks for a current client
                return _collect(futures, distributed.as_completed(futures), log)
        except BaseException:
            self._client.cancel(futures)
            raise

    # -- ending ------------------------------------------------------------------------
    def _terminate(self) -> None:
        """Ends the pool now: no queued job starts, every worker is terminated and reaped."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(TERMINATE_WAIT)
            if p.is_alive():
                p.kill()
                p.join()

    def close(self) -> None:
        if self._pool is not None:
            pool, self._pool = self._pool, None
            pool.shutdown(wait=True)
        if self._client is not None and self._own_client:
            self._client.close()
        self._client = None
        self._serial.clear()

    def __enter__(self):
        return self

    def __exit__(self, kind, *exc):
        if kind is not None and not issubclass(kind, Exception):
            self._terminate()  # interrupted outside a batch: do not wait for the workers
        self.close()


def _collect(futures: list, completed, log) -> list:
    """The futures' results in input order; their log lines written in input order as soon
    as every earlier job has landed (on an interruption, whatever has landed is written)."""
    index = {id(f): i for i, f in enumerate(futures)}
    results: list = [None] * len(futures)
    lines: dict[int, list] = {}
    written = 0

    def flush(upto_gaps: bool) -> None:
        nonlocal written
        while written < len(futures) and written in lines:
            for record in lines.pop(written):
                log.write(record)
            written += 1
        if upto_gaps:
            for i in sorted(lines):
                for record in lines.pop(i):
                    log.write(record)

    try:
        for f in completed:
            i = index[id(f)]
            results[i], lines[i] = f.result()
            if log is not None:
                flush(False)
    except BaseException:
        if log is not None:
            flush(True)
        raise
    return results


def _workers(workers, dask) -> tuple[Workers, bool]:
    """(a Workers, whether this call owns it and must close it)."""
    if isinstance(workers, Workers):
        if dask is not None:
            raise ValueError("give dask= to the Workers, not beside it")
        return workers, False
    return Workers(workers, dask=dask), True


def run_many(fn: Callable, jobs: Sequence[tuple[Any, Any]], *, workers=None,
             log=None, dask=None) -> list:
    """[fn(task, payload) for (scenario, payload) in jobs] on ``workers`` (a count, None for
    the machine's cores, or a Workers), in input order. fn must be a module-level function
    and its payloads and results picklable."""
    pool, own = _workers(workers, dask)
    try:
        return pool.run(fn, jobs, log=log)
    finally:
        if own:
            pool.close()


# ---------------------------------------------------------------------------------------
# Attempts and sessions
# ---------------------------------------------------------------------------------------
def _commands_of(spec: TaskSpec, scenario) -> int:
    """The task's m: its spec's ``commands(scenario)``, else its built task's ``m``."""
    if spec.commands is not None:
        return int(spec.commands(scenario))
    return int(spec.make_task(scenario).m)


def _command(c, m: int, i: int, task: str):
    """The i-th command as an attempt takes it: a float for m = 1, else m floats (an array)."""
    try:
        array = np.asarray(c, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"commands[{i}] must be {m} number{'s' if m > 1 else ''}, "
                         f"got {c!r}") from None
    if array.size != m or array.ndim > 1 or (m > 1 and array.ndim != 1):
        want = "a number" if m == 1 else f"{m} numbers"
        raise ValueError(f"commands[{i}] must be {want} (the {task} task has m = {m}), got {c!r}")
    return float(array.reshape(-1)[0]) if m == 1 else array.reshape(-1).copy()


def _seed(s, what: str) -> int:
    """A camera seed: an integer 0 … MAX_SEED (ValueError naming ``what`` otherwise)."""
    if isinstance(s, bool) or not isinstance(s, numbers.Integral):
        raise ValueError(f"{what} must be an integer, got {s!r}")
    if not 0 <= int(s) <= MAX_SEED:
        raise ValueError(f"{what} must be between 0 and {MAX_SEED}, got {s}")
    return int(s)


def _attempt(task, job: tuple[Any, int]):
    c, seed = job
    task.begin(seed=seed)
    return task.attempt(c, seed=seed)


def attempt_many(scenario, commands: Sequence, seeds: Sequence[int], *, workers=None, log=None,
                 dask=None) -> list:
    """One attempt per (command, seed), in input order, each the first attempt of a session
    begun at its seed (``task.begin(seed=seed)``, then ``task.attempt(c, seed=seed)``), on the
    task of the scenario's family; each attempt's line goes to ``log`` (a
    ``diagrams.logs.AttemptLog`` or None) as ``dict(scenario=..., **result.to_json())``. A
    command is a number for a task of m = 1, else m numbers. ValueError naming the argument,
    before any attempt, for a scenario of no registered family, a command of another shape or
    a seed outside 0 … 2³² − 1."""
    spec = _family(scenario)
    m = _commands_of(spec, scenario)
    commands = [_command(c, m, i, spec.name) for i, c in enumerate(commands)]
    seeds = [_seed(s, f"seeds[{i}]") for i, s in enumerate(seeds)]
    if len(commands) != len(seeds):
        raise ValueError(f"{len(commands)} commands but {len(seeds)} seeds")
    return run_many(_attempt, [(scenario, job) for job in zip(commands, seeds)],
                    workers=workers, log=log, dask=dask)


def throw_many(scenario, commands: Sequence, seeds: Sequence[int], *, workers=None, log=None,
               dask=None) -> list:
    """One throw per (command [s], camera seed), in input order: ``attempt_many``."""
    return attempt_many(scenario, commands, seeds, workers=workers, log=log, dask=dask)


# learn()'s own keywords; of them, a LearnJob's options may hold the session's rules only.
_LEARN_KEYWORDS = frozenset(name for name, p in inspect.signature(learn).parameters.items()
                            if p.kind is inspect.Parameter.KEYWORD_ONLY)
SESSION_OPTIONS = frozenset({"stop_rule", "stall_window", "divergence_window"})


@dataclasses.dataclass(frozen=True)
class LearnJob:
    """One learning session of ``diagrams.learn.learn`` (``options`` may also hold learn()'s
    ``stop_rule``, ``stall_window``, ``divergence_window``; the task's ``session_defaults``
    fill what it leaves out): attempt n uses seed seed + n. Checked as it is made
    (ValueError naming the field)."""

    method: str  # a name of diagrams.learn.METHODS or of the task's own learners
    seed: int = 0
    max_attempts: int = DEFAULT_ATTEMPTS  # the session's budget of attempts
    tolerance: float = TOLERANCE  # [m]
    options: dict = dataclasses.field(default_factory=dict)  # the learner's (and learn()'s) options

    def __post_init__(self):
        self.check()

    def check(self) -> None:
        if not isinstance(self.method, str) or not self.method:
            raise ValueError(f"method must be a learner's name, got {self.method!r}")
        budget = self.max_attempts
        if isinstance(budget, bool) or not isinstance(budget, numbers.Integral) or budget < 1:
            raise ValueError(f"max_attempts must be a positive integer, got {budget!r}")
        tol = self.tolerance
        if isinstance(tol, bool) or not isinstance(tol, numbers.Real) \
                or not math.isfinite(tol) or tol <= 0:
            raise ValueError(f"tolerance must be a positive number [m], got {tol!r}")
        _seed(self.seed, "seed")
        if self.seed + budget - 1 > MAX_SEED:
            raise ValueError(f"seed {self.seed}: a session of {budget} attempts uses seeds up to "
                             f"{self.seed + budget - 1}; seeds end at {MAX_SEED}")
        if not isinstance(self.options, Mapping):
            raise ValueError(f"options must be a dict, got {type(self.options).__name__}")
        for name in self.options:
            if name in _LEARN_KEYWORDS - SESSION_OPTIONS:
                raise ValueError(f"options[{name!r}]: a job's {name} is its own field, or cannot "
                                 "cross to a worker")


def _check_method(spec: TaskSpec, m: int, job: LearnJob) -> None:
    """ValueError naming ``method`` unless the task takes the job's learner for its m
    (``diagrams.learn.check_learner`` on the task's spec)."""
    try:
        check_learner(spec.name, job.method, m, bracket=bool(job.options.get("bracket", False)))
    except ValueError as e:
        raise ValueError(f"method: {e}") from None


def _learn(task, job: tuple[str, LearnJob]) -> Session:
    """One session: ``learn`` finds the job's learner (shared or the task's own) and the task's
    session defaults itself."""
    module, job = job
    spec_of(module)  # a worker finds (imports) the task again
    session = learn(task, job.method, max_attempts=job.max_attempts, tolerance=job.tolerance,
                    seed=job.seed, **job.options)
    session.method = job.method
    return session


def learn_many(scenario, jobs: Sequence[LearnJob], *, workers=None, log=None,
               dask=None) -> list[Session]:
    """One learning session per job, in input order (each is sequential; many run at once),
    on the task of the scenario's family; a session's ``method`` is its job's.

    Before any attempt (ValueError naming the argument): the scenario has a registered
    family, every job is a LearnJob whose learner the task takes for its m (a name of METHODS
    or of the spec's ``learners``: ``diagrams.learn.check_learner``). A session's attempts reach
    ``log`` when it ends (in the serial case, as they land)."""
    spec = _family(scenario)
    jobs = list(jobs)
    m = _commands_of(spec, scenario) if jobs else None  # once for all the jobs
    for i, job in enumerate(jobs):
        if not isinstance(job, LearnJob):
            raise ValueError(f"jobs[{i}] must be a LearnJob, got {type(job).__name__}")
        job.check()
        _check_method(spec, m, job)
    return run_many(_learn, [(scenario, (spec.module, job)) for job in jobs], workers=workers,
                    log=log, dask=dask)
