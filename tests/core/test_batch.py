"""diagrams.batch: many attempts and sessions in this process, a spawn pool or dask, alike.

Every comparison is exact (``to_json()`` equal, JSON files equal): an attempt is a function of
its scenario, command and seed, wherever it runs. Every registered task runs the same batches
(``diagrams.registry.tasks()``: its default scenario, the throw's at a 100 µs step); the
throw's programs run theirs on one worker and two. The batches are small.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed

from analysis import calibrate, figure6, model_family, noise_study, paper_table
from diagrams import registry
from diagrams.batch import LearnJob, Workers, attempt_many, learn_many, throw_many
from diagrams.learn import METHODS, learn
from diagrams.logs import AttemptLog
from diagrams.seeds import MAX_SEED
from diagrams.throw.scenario import default_scenario, load_scenario
from diagrams.throw.task import ThrowTask
from tests.helpers import EVERY_TASK

psutil = pytest.importorskip("psutil")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COMMANDS = [0.130, 0.143, 0.157, 0.170]
SEEDS = [7, 8, 9, 10]


@pytest.fixture(scope="module")
def scenario():
    s = default_scenario()
    s.simulation.time_step = 1e-4
    return s


@pytest.fixture(scope="module")
def serial(scenario, tmp_path_factory):
    path = tmp_path_factory.mktemp("serial") / "throws.jsonl"
    with AttemptLog(path) as log:
        results = throw_many(scenario, COMMANDS, SEEDS, workers=1, log=log)
    return [r.to_json() for r in results], _lines(path)


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_yaml_a_worker_gets_is_the_scenario(scenario):
    assert load_scenario(data=yaml_dump_typed(scenario)) == scenario


def test_serial_is_one_task_throwing_in_order(scenario, serial):
    results, log = serial
    task = ThrowTask(scenario)
    assert results == [task.throw(c, seed=s).to_json() for c, s in zip(COMMANDS, SEEDS)]
    assert log == [dict(scenario=scenario.name, **r) for r in results]
    assert [r["seed"] for r in results] == SEEDS


def test_two_processes_give_the_serial_results_and_log(scenario, serial, tmp_path):
    path = tmp_path / "throws.jsonl"
    with AttemptLog(path) as log:
        results = throw_many(scenario, COMMANDS, SEEDS, workers=2, log=log)
    assert [r.to_json() for r in results] == serial[0]
    assert _lines(path) == serial[1]  # every throw, in input order


def test_workers_are_checked():
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError):
            Workers(bad)
    assert Workers(None).count == os.cpu_count()
    with pytest.raises(ValueError):
        throw_many(default_scenario(), [0.15], [0, 1], workers=1)


@pytest.fixture(scope="module")
def cluster():
    """One local cluster of two worker processes for the module's dask tests (each start costs
    a second or two): a test connects a client of its own, or gives a program the address."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        yield cluster


def test_dask_cluster_gives_the_serial_results(scenario, serial, cluster, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(cluster) as client:
        path = tmp_path / "throws.jsonl"
        with AttemptLog(path) as log:
            results = throw_many(scenario, COMMANDS, SEEDS, dask=client, log=log)
        assert [r.to_json() for r in results] == serial[0]
        assert _lines(path) == serial[1]
        assert client.status == "running"  # a client of one's own is left open


def test_dask_by_address_from_a_program(cluster, figure6_one_worker, tmp_path):
    """figure6 --dask ADDRESS (no client of its own before it connects): as --workers 1."""
    on_dask = _run(figure6, tmp_path, ["--dask", cluster.scheduler_address])
    assert on_dask == figure6_one_worker


# ---------------------------------------------------------------------------------------
# Every task: the serial batch, a pool of 2 and a dask cluster agree
# ---------------------------------------------------------------------------------------
BUDGET = 3  # attempts per session: a juggle of 3 hits, 3 throws
QUICK = {"throw": lambda s: setattr(s.simulation, "time_step", 1e-4)}  # the throw's coarse step


@pytest.fixture(scope="module")
def pool():
    """One pool of two spawned workers for the module's task-neutral tests (its workers keep
    each task they build)."""
    with Workers(2) as workers:
        yield workers


TASKS = EVERY_TASK  # tests/helpers.py: diagrams' own and the toy


@pytest.fixture(scope="module", params=TASKS)
def batch(request, tmp_path_factory):
    """A task's cheap batches (two first attempts; a session of the learner "fixed" and one of
    the task's own learners, BUDGET attempts each) and their serial results and log lines."""
    spec = registry.spec_of(request.param)
    scenario = spec.load_scenario()
    QUICK.get(spec.name, lambda s: None)(scenario)
    task = spec.make_task(scenario)
    c0 = np.asarray(task.model.S_hat_inv(task.p_d), dtype=float).reshape(-1)
    commands = [c0, 1.01 * c0] if task.m > 1 else [float(c0[0]), 1.01 * float(c0[0])]
    own = next((name for name in spec.learners if name not in METHODS), "refined")
    jobs = [LearnJob("fixed", seed=0, max_attempts=BUDGET),
            LearnJob(own, seed=20, max_attempts=BUDGET)]
    b = dict(name=request.param, spec=spec, scenario=scenario, task=task, commands=commands,
             seeds=[3, 4], jobs=jobs)
    b["serial"] = _batches(b, tmp_path_factory.mktemp(f"serial-{spec.name}"), workers=1)
    return b


def _batches(b, folder, **where):
    """(the attempts' JSON, their log lines, the sessions' outcomes, their log lines)."""
    with AttemptLog(folder / "attempts.jsonl") as log:
        attempts = attempt_many(b["scenario"], b["commands"], b["seeds"], log=log, **where)
    with AttemptLog(folder / "sessions.jsonl") as log:
        sessions = learn_many(b["scenario"], b["jobs"], log=log, **where)
    return ([r.to_json() for r in attempts], _lines(folder / "attempts.jsonl"),
            [_outcome(s) for s in sessions], _lines(folder / "sessions.jsonl"))


def _outcome(session) -> dict:
    return dict(method=session.method, attempts=[t.to_json() for t in session.attempts],
                stop_reason=session.result.stop_reason, converged_at=session.result.converged_at,
                rules=[r.rule for r in session.result.history])


def test_the_yaml_a_worker_gets_is_each_tasks_scenario(batch):
    spec, scenario = batch["spec"], batch["scenario"]
    assert registry.family_of(scenario) is spec
    again = registry.spec_of(spec.module).load_scenario(data=yaml_dump_typed(scenario))
    assert again == scenario


def test_the_serial_batch_is_one_task_attempting_in_order(batch, request):
    """The first attempts of sessions begun at their seeds; learn() on one task, with the
    task's session defaults; each attempt's line in the log as it landed."""
    spec, scenario, task = batch["spec"], batch["scenario"], batch["task"]
    attempts, attempt_lines, sessions, session_lines = batch["serial"]
    want = []
    for c, s in zip(batch["commands"], batch["seeds"]):
        task.begin(seed=s)
        want.append(task.attempt(c, seed=s).to_json())
    assert attempts == want
    assert attempt_lines == [dict(scenario=scenario.name, **r) for r in attempts]
    fixed = learn(task, "fixed", max_attempts=BUDGET, seed=0, **spec.session_defaults)
    assert sessions[0] == _outcome(fixed)
    assert session_lines == [dict(scenario=scenario.name, **a) for s in sessions for a in s["attempts"]]
    assert [a["seed"] for a in sessions[1]["attempts"]] == list(range(20, 20 + len(sessions[1]["attempts"])))


def test_a_pool_of_two_gives_the_serial_batches(batch, pool, tmp_path, request):
    assert _batches(batch, tmp_path, workers=pool) == batch["serial"]


def test_a_dask_cluster_gives_the_serial_batches(batch, cluster, tmp_path, request):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(cluster) as client:
        assert _batches(batch, tmp_path, dask=client) == batch["serial"]


def test_batch_names_no_task():
    """diagrams.batch (besides throw_many, the first task's word kept for its callers) uses no
    class of a task package and no task's name: the registry gives it the task."""
    import ast
    import importlib
    import pathlib

    import diagrams.batch

    specs = [registry.spec_of(name) for name in TASKS]
    folders = [pathlib.Path(importlib.import_module(s.module).__file__).parent for s in specs]
    classes = {node.name for folder in folders for path in folder.glob("*.py")
               for node in ast.walk(ast.parse(path.read_text())) if isinstance(node, ast.ClassDef)}
    tree = ast.parse(pathlib.Path(diagrams.batch.__file__).read_text())
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} \
        | {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)} \
        | {a.name.split(".")[-1] for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
           for a in n.names}
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    assert classes and not used & classes
    assert not strings & {s.name for s in specs} and not strings & {s.module for s in specs}


# ---------------------------------------------------------------------------------------
# Entry points: a ValueError naming the argument, before any attempt
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("seeds, words", [([-1], "seeds[0]"), ([2**32], "seeds[0]"), ([1.5], "seeds[0]"),
                                          ([True], "seeds[0]"), ([0, 1], "1 commands but 2 seeds")])
def test_attempt_seeds_are_checked(no_robot, seeds, words):
    scenario = default_scenario()
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        throw_many(scenario, [0.15], seeds, workers=1)


@pytest.mark.parametrize("name, command", [("throw", [0.15, 0.0]), ("throw", "fast"),
                                           ("juggle", 1.0), ("juggle", [1.0, 0.0])])
def test_a_command_of_another_shape_than_the_tasks_m_is_refused(no_robot, name, command):
    scenario = registry.spec_of(name).load_scenario()
    with pytest.raises(ValueError, match=r"commands\[0\]"):
        attempt_many(scenario, [command], [0], workers=1)


def test_a_scenario_of_no_family_is_refused(no_robot):
    for call in (lambda: throw_many(object(), [0.15], [0], workers=1),
                 lambda: learn_many({"name": "x"}, [LearnJob("fixed")], workers=1),
                 lambda: Workers(1).run(_no_job, [(object(), None)])):
        with pytest.raises(ValueError, match="scenario: .* not a scenario of any registered task"):
            call()


def _no_job(task, payload):
    raise AssertionError("a job ran")


@pytest.mark.parametrize("fields, words", [
    (dict(max_attempts=0), "max_attempts"), (dict(max_attempts=-3), "max_attempts"),
    (dict(max_attempts=2.5), "max_attempts"), (dict(max_attempts=True), "max_attempts"),
    (dict(tolerance=-0.01), "tolerance"), (dict(tolerance=0.0), "tolerance"),
    (dict(tolerance=float("nan")), "tolerance"), (dict(tolerance="2 cm"), "tolerance"),
    (dict(seed=-1), "seed"), (dict(seed=2**32), "seed"), (dict(seed=1.0), "seed"),
    (dict(seed=MAX_SEED - 1, max_attempts=3), "seed"), (dict(options=dict(seed=3)), "options"),
    (dict(options=dict(on_attempt=print)), "options")])
def test_a_learn_job_is_checked_as_it_is_made(fields, words):
    with pytest.raises(ValueError, match=words):
        LearnJob("fixed", **fields)


@pytest.mark.parametrize("name, method, words", [
    ("throw", "surface", "unknown learning method"),
    ("juggle", "modular", "the learners of the juggle task are"),
    ("juggle", "refined", "bracketing"), ("throw", "nope", "unknown learning method")])
def test_learn_many_refuses_a_learner_the_task_does_not_take(no_robot, name, method, words):
    scenario = registry.spec_of(name).load_scenario()
    options = dict(bracket=True) if method == "refined" else {}
    with pytest.raises(ValueError, match=f"method.*{words}"):
        learn_many(scenario, [LearnJob(method, options=options)], workers=1)


# ---------------------------------------------------------------------------------------
# Stopping: no process outlives the batch
# ---------------------------------------------------------------------------------------
BATCH = textwrap.dedent("""
    import sys
    from diagrams.batch import throw_many
    from diagrams.cli import run_program
    from diagrams.throw.scenario import default_scenario

    def body():
        s = default_scenario()
        s.simulation.time_step = 1e-4
        throw_many(s, [0.15] * 40, range(40), workers=2)
        return 0

    sys.exit(run_program(body, prog="batch"))
""")


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_stopped_batch_leaves_no_process(sig, code):
    proc = subprocess.Popen([sys.executable, "-c", BATCH], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    parent = psutil.Process(proc.pid)
    children = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # until both workers are up and throwing
        children = parent.children(recursive=True)
        workers = [c for c in children if "spawn_main" in " ".join(_cmdline(c))]
        if len(workers) >= 2 and all(_busy(c) for c in workers):
            break
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("the workers did not start")
    time.sleep(0.5)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err.decode()
    assert b"Traceback" not in err, err.decode()
    end = time.monotonic() + 10
    alive = children
    while alive and time.monotonic() < end:
        alive = [c for c in children if _alive(c)]
        time.sleep(0.1)
    assert not alive, [(c.pid, _cmdline(c)) for c in alive]


def _cmdline(p):
    try:
        return p.cmdline()
    except psutil.Error:
        return []


def _busy(p):
    try:
        return p.cpu_times().user > 0.5  # past importing Drake: building or throwing
    except psutil.Error:
        return False


def _alive(p):
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.Error:
        return False


# ---------------------------------------------------------------------------------------
# The scripts: the same numbers with 1 worker and 2
# ---------------------------------------------------------------------------------------
def _run(module, tmp_path, argv):
    out = tmp_path / "-".join(argv).replace("/", "_")
    code = module.main(["--quick", "--out", str(out), *argv])
    assert code == 0
    return (out / f"{module.__name__.split('.')[-1]}.json").read_text(), \
        (out / f"{module.__name__.split('.')[-1]}.throws.jsonl.xz").read_bytes()


@pytest.fixture(scope="module")
def figure6_one_worker(tmp_path_factory):
    """figure6 --quick on one worker: its JSON text and its log's bytes."""
    return _run(figure6, tmp_path_factory.mktemp("figure6"), ["--workers", "1"])


def test_figure6_is_the_same_with_one_worker_and_two(figure6_one_worker, tmp_path, capsys):
    two = _run(figure6, tmp_path, ["--workers", "2"])
    assert figure6_one_worker == two  # the JSON (no workers count is recorded) and the log, byte for byte


def _prefix(module, tmp_path):
    if module is paper_table:
        return ["--quick", "--log", str(tmp_path / "throws.jsonl")]
    if module is calibrate:
        return ["--target", "paper", "--quick", "--out", str(tmp_path / "fit.yaml")]
    return ["--quick", "--out", str(tmp_path)]


@pytest.mark.parametrize("module", [figure6, model_family, noise_study, paper_table, calibrate])
@pytest.mark.parametrize("argv, words", [
    (["--workers", "0"], "--workers"), (["--workers", "1000"], "--workers"),
    (["--workers", "two"], "--workers"), (["--dask", "tcp://127.0.0.1:9"], "--dask")])
def test_bad_workers_or_dask_is_one_line_and_exit_2(module, argv, words, tmp_path, capsys):
    start = time.monotonic()
    assert module.main([*_prefix(module, tmp_path), *argv]) == 2
    assert time.monotonic() - start < 30
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{module.PROG}: error:"), captured.err
    assert words in lines[0] and "Traceback" not in captured.err
    assert not list(tmp_path.iterdir())  # nothing thrown, nothing written
