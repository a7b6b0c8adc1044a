"""Many throws, or many learning sessions, at once: in this process, a process pool or dask.

    results = throw_many(scenario, commands, seeds, workers=2, log=log)
    sessions = learn_many(scenario, [LearnJob("fixed", seed=0), LearnJob("refined", seed=0)])

A batch is a list of jobs; each job is a function run on a ThrowTask of its scenario,
``fn(task, payload)``. A throw is a deterministic function of its scenario, command and
seed (every throw starts from a clone of the task's prepared Context), so where a job runs
changes nothing: the results come back in input order, value for value the same as the
serial run's. ``Workers`` is where the jobs run:

- ``Workers(1)``: serially in this process, one ThrowTask per scenario, whose log is the
  batch's log (each throw is written as it lands).
- ``Workers(N)``, N > 1 (None: ``os.cpu_count()``): N processes started with the *spawn*
  method. The scenario travels as YAML text (``yaml_dump_typed``); each worker builds its
  ThrowTask once per scenario (in its initializer for the first batch's scenarios, else at
  its first job of that scenario) and keeps the last few. Never Meshcat in a worker. A
  worker keeps its job's log lines and returns them with the result; the parent writes
  them to the batch's log in input order, as soon as every earlier job has landed, so the
  log is the serial run's, line for line. Workers ignore Ctrl-C: on KeyboardInterrupt (or
  the SIGTERM that ``diagrams.cli.run_program`` turns into one) the parent writes what has
  landed, cancels what has not started, terminates the workers, waits for them and
  re-raises, so no process outlives the batch. A worker ends when its parent does, even
  by SIGKILL (``_end_with_parent``: PR_SET_PDEATHSIG on Linux, and a watch on getppid).
- ``Workers(dask=ADDRESS)`` or ``Workers(dask=client)``: the jobs go to a
  ``dask.distributed`` cluster (a scheduler address, connected with a short timeout, or a
  ``distributed.Client`` of one's own, which is left open). Each dask worker thread keeps
  its tasks per scenario YAML text, as a pool worker does. The workers must be able to
  import this project. dask is imported only here, so the package works without it.

``throw_many`` and ``learn_many`` take ``workers=`` as a count or a ``Workers`` (which a
program keeps open across its batches); ``run_many`` runs any module-level job function.
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import importlib
import logging
import multiprocessing
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, Optional, Sequence

from pydrake.common.yaml import yaml_dump_typed

from diagrams.learn import DEFAULT_THROWS, TOLERANCE, Session, check_seeds, learn
from diagrams.throw.checks import check_learner
from diagrams.throw.results import ThrowResult
from diagrams.throw.scenario import Scenario, load_scenario
from diagrams.throw.task import ThrowTask

__all__ = ["LearnJob", "Workers", "learn_many", "run_many", "throw_many"]

TASKS_KEPT = 4  # ThrowTasks a worker keeps, most recently used first
DASK_CONNECT_TIMEOUT = 5.0  # [s]
TERMINATE_WAIT = 5.0  # [s] for a terminated worker to end before it is killed


# ---------------------------------------------------------------------------------------
# In every process that runs jobs
# ---------------------------------------------------------------------------------------
class _Lines:
    """A ThrowLog stand-in in a worker: the job's log lines, returned with its result."""

    def __init__(self):
        self.lines: list[dict] = []

    def write(self, record: dict) -> None:
        self.lines.append(record)


_local = threading.local()  # per thread (a dask worker may run several): its tasks


def _task_for(text: str) -> ThrowTask:
    """This thread's ThrowTask of the scenario given as YAML text, built at most once while
    it stays among the TASKS_KEPT most recently used."""
    tasks = getattr(_local, "tasks", None)
    if tasks is None:
        tasks = _local.tasks = collections.OrderedDict()
    task = tasks.pop(text, None)
    if task is None:
        task = ThrowTask(load_scenario(data=text))
    tasks[text] = task
    while len(tasks) > TASKS_KEPT:
        tasks.popitem(last=False)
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


def _init_worker(parent: int, deathsig: bool, texts: Sequence[str]) -> None:
    """A pool worker: it ends with its parent; Ctrl-C is the parent's to handle; Drake is
    quiet; tasks built once."""
    _end_with_parent(parent, deathsig)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.getLogger("drake").setLevel(logging.WARNING)
    for text in list(texts)[-TASKS_KEPT:]:
        _task_for(text)


def _run_job(fn: Callable, text: str, payload: Any):
    """(fn(task, payload), the log lines of its throws), on this process's task."""
    task = _task_for(text)
    lines = _Lines()
    task.log = lines
    try:
        return fn(task, payload), lines.lines
    finally:
        task.log = None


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
    The dask connection is made here, so a bad address fails (OSError) before any throw.
    """

    def __init__(self, workers: Optional[int] = None, *, dask=None,
                 connect_timeout: float = DASK_CONNECT_TIMEOUT):
        self._pool: Optional[concurrent.futures.ProcessPoolExecutor] = None
        self._client, self._own_client = None, False
        self._serial: dict[str, ThrowTask] = {}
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
    def run(self, fn: Callable, jobs: Sequence[tuple[Scenario, Any]], *, log=None) -> list:
        """[fn(task, payload) for (scenario, payload) in jobs], where task is a ThrowTask of
        the scenario whose log goes to ``log``; in input order."""
        jobs = list(jobs)
        if not jobs:
            return []
        if self.kind == "serial":
            return [self._run_here(fn, scenario, payload, log) for scenario, payload in jobs]
        fn = _importable(fn)
        texts = {}  # id(scenario) -> its YAML text, dumped once per scenario object
        keyed = []
        for scenario, payload in jobs:
            if id(scenario) not in texts:
                texts[id(scenario)] = yaml_dump_typed(scenario)
            keyed.append((texts[id(scenario)], payload))
        if self.kind == "dask":
            return self._run_dask(fn, keyed, log)
        return self._run_pool(fn, keyed, log)

    def _run_here(self, fn, scenario, payload, log):
        key = yaml_dump_typed(scenario)
        task = self._serial.get(key)
        if task is None:
            task = self._serial[key] = ThrowTask(scenario)
            while len(self._serial) > TASKS_KEPT:
                self._serial.pop(next(iter(self._serial)))
        task.log = log
        try:
            return fn(task, payload)
        finally:
            task.log = None

    def _run_pool(self, fn, keyed, log) -> list:
        if self._pool is None:
            unique = list(dict.fromkeys(text for text, _ in keyed))
            self._pool = concurrent.futures.ProcessPoolExecutor(
                max_workers=self.count, mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(os.getpid(), threading.current_thread() is threading.main_thread(), unique))
        futures = []
        try:
            futures = [self._pool.submit(_run_job, fn, text, payload) for text, payload in keyed]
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
            futures = [self._client.submit(_run_job, fn, text, payload, pure=False)
                       for text, payload in keyed]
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


def run_many(fn: Callable, jobs: Sequence[tuple[Scenario, Any]], *, workers=None,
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
# Throws and sessions
# ---------------------------------------------------------------------------------------
def _throw(task: ThrowTask, job: tuple[float, int]) -> ThrowResult:
    c, seed = job
    return task.throw(c, seed=seed)


def throw_many(scenario: Scenario, commands: Sequence[float], seeds: Sequence[int], *,
               workers=None, log=None, dask=None) -> list[ThrowResult]:
    """One throw per (command [s], camera seed), in input order; each throw's line goes to
    ``log`` (a ThrowLog or None) as ``dict(scenario=..., **result.to_json())``."""
    commands, seeds = [float(c) for c in commands], [int(s) for s in seeds]
    if len(commands) != len(seeds):
        raise ValueError(f"{len(commands)} commands but {len(seeds)} seeds")
    return run_many(_throw, [(scenario, job) for job in zip(commands, seeds)],
                    workers=workers, log=log, dask=dask)


@dataclasses.dataclass(frozen=True)
class LearnJob:
    """One learning session of ``diagrams.learn.learn`` with its defaults (``options`` may also
    hold learn()'s ``stop_rule``, ``stall_window``, ``divergence_window``): throw n uses seed
    seed + n."""

    method: str  # a name of diagrams.learn.METHODS
    seed: int = 0
    max_throws: int = DEFAULT_THROWS
    tolerance: float = TOLERANCE
    options: dict = dataclasses.field(default_factory=dict)  # the learner's (and learn()'s) options

    def check(self) -> None:
        check_seeds(self.seed, self.max_throws)


def _learn(task: ThrowTask, job: LearnJob) -> Session:
    return learn(task, job.method, max_throws=job.max_throws, tolerance=job.tolerance,
                 seed=job.seed, **job.options)


def learn_many(scenario: Scenario, jobs: Sequence[LearnJob], *, workers=None, log=None,
               dask=None) -> list[Session]:
    """One learning session per job, in input order (each is sequential; many run at once).

    The seeds of every job, and that its learner learns the scenario's m
    (``diagrams.throw.checks.check_learner``), are checked before any throw (ValueError). A
    session's throws reach ``log`` when it ends (in the serial case, as they land)."""
    jobs = list(jobs)
    for job in jobs:
        job.check()
        check_learner(job.method, scenario.target.commands,
                      bracket=bool(job.options.get("bracket", False)))
    return run_many(_learn, [(scenario, job) for job in jobs], workers=workers, log=log,
                    dask=dask)
