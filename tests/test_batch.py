"""diagrams.batch: many throws and sessions in this process, a spawn pool or dask, alike.

Every comparison is exact (``to_json()`` equal, JSON files equal): a throw is a function of
its scenario, command and seed, wherever it runs. The scenario is the default one at a
100 µs step, and the batches are small.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from analysis import calibrate, figure6, model_family, noise_study, paper_table
from diagrams.batch import LearnJob, Workers, learn_many, throw_many
from diagrams.learn import learn
from diagrams.logs import ThrowLog
from diagrams.throw.scenario import default_scenario, load_scenario
from diagrams.throw.task import ThrowTask

psutil = pytest.importorskip("psutil")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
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
    with ThrowLog(path) as log:
        results = throw_many(scenario, COMMANDS, SEEDS, workers=1, log=log)
    return [r.to_json() for r in results], _lines(path)


def _lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_yaml_a_worker_gets_is_the_scenario(scenario):
    from pydrake.common.yaml import yaml_dump_typed
    assert load_scenario(data=yaml_dump_typed(scenario)) == scenario


def test_serial_is_one_task_throwing_in_order(scenario, serial):
    results, log = serial
    task = ThrowTask(scenario)
    assert results == [task.throw(c, seed=s).to_json() for c, s in zip(COMMANDS, SEEDS)]
    assert log == [dict(scenario=scenario.name, **r) for r in results]
    assert [r["seed"] for r in results] == SEEDS


def test_two_processes_give_the_serial_results_and_log(scenario, serial, tmp_path):
    path = tmp_path / "throws.jsonl"
    with ThrowLog(path) as log:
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
        with ThrowLog(path) as log:
            results = throw_many(scenario, COMMANDS, SEEDS, dask=client, log=log)
        assert [r.to_json() for r in results] == serial[0]
        assert _lines(path) == serial[1]
        assert client.status == "running"  # a client of one's own is left open


def test_dask_by_address_from_a_program(cluster, figure6_one_worker, tmp_path):
    """figure6 --dask ADDRESS (no client of its own before it connects): as --workers 1."""
    on_dask = _run(figure6, tmp_path, ["--dask", cluster.scheduler_address])
    assert on_dask == figure6_one_worker


def test_learn_many_gives_the_sequential_sessions(scenario, tmp_path):
    jobs = [LearnJob("fixed", seed=0, max_throws=3),
            LearnJob("refined", seed=20, max_throws=3, options=dict(max_step=0.005, bracket=True))]
    task = ThrowTask(scenario)
    expected = [learn(task, j.method, max_throws=j.max_throws, tolerance=j.tolerance,
                      seed=j.seed, **j.options) for j in jobs]
    path = tmp_path / "throws.jsonl"
    with ThrowLog(path) as log:
        sessions = learn_many(scenario, jobs, workers=2, log=log)
    for got, want in zip(sessions, expected, strict=True):
        assert got.method == want.method
        assert [t.to_json() for t in got.throws] == [t.to_json() for t in want.throws]
        assert got.result.stop_reason == want.result.stop_reason
        assert got.result.converged_at == want.result.converged_at
        assert [r.rule for r in got.result.history] == [r.rule for r in want.result.history]
    assert _lines(path) == [dict(scenario=scenario.name, **t.to_json())
                            for s in expected for t in s.throws]
    with pytest.raises(ValueError):  # seeds past 2³² refused before any throw
        learn_many(scenario, [LearnJob("fixed", seed=2**32 - 2, max_throws=3)], workers=1)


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
