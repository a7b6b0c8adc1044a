"""Hostile input: every refusal is exit code 2, one line on stderr, no traceback, and
nothing is simulated before a refusal that can be known up front. Also: Meshcat listens on
loopback only, and SIGTERM ends a session like Ctrl-C (its summary printed, its log whole).
"""

from __future__ import annotations

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import pytest

import diagrams.throw.results
import diagrams.throw.task
from diagrams.throw.program import main
from tests.helpers import refused

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def no_simulation(monkeypatch):
    """Fails the test if anything is simulated."""
    def refuse(self, c, *, seed=0):
        raise AssertionError(f"simulated a throw at c = {c} before refusing")
    monkeypatch.setattr(diagrams.throw.task.ThrowTask, "simulate", refuse)


def scenario_file(tmp_path, text: str, name: str = "s.yaml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# -- the command line ---------------------------------------------------------------------
BAD_ARGV = [
    (["--duration-ms", "1e308"], "duration"),
    (["--duration-ms", "1e-320"], "duration"),
    (["--duration-ms", "100000"], "duration"),
    (["--duration-ms", "9.99"], "duration"),
    (["--duration-ms", "5000.1"], "duration"),
    (["--duration-ms", "-138"], "duration"),
    (["--duration-ms", "0"], "duration"),
    (["--duration-ms", "nan"], "duration"),
    (["--duration-ms", "inf"], "duration"),
    (["--duration-ms", "-inf"], "duration"),
    (["--duration-ms", "0x10"], "duration"),
    (["--duration-ms", ""], "duration"),
    (["--duration-ms", "138ms"], "duration"),
    (["--dur", "150"], "unrecognized"),
    (["--durations-ms", "150"], "unrecognized"),
    (["--seed", "-1"], "seed"),
    (["--seed", "4294967296"], "seed"),
    (["--seed", "1.5"], "seed"),
    (["--seed", "1e3"], "seed"),
    (["--learn", "fixed", "--seed", "4294967295"], "seed"),
    (["--learn", "fixed", "--seed", "4294967290", "--throws", "7"], "seeds"),
    (["--learn", "sideways"], "invalid choice"),
    (["--learn", "fixed", "--throws", "0"], "throws"),
    (["--learn", "fixed", "--throws", "1001"], "throws"),
    (["--learn", "fixed", "--throws", "many"], "throws"),
    (["--learn", "fixed", "--tolerance-cm", "0"], "tolerance"),
    (["--learn", "fixed", "--tolerance-cm", "nan"], "tolerance"),
    (["--learn", "refined", "--max-step-ms", "-1"], "max-step"),
    (["--learn", "fixed", "--bracket"], "safeguard"),
    (["--learn", "fixed", "--max-step-ms", "3"], "safeguard"),
    (["--throws", "3"], "--learn"),
    (["--tolerance-cm", "1"], "--learn"),
    (["--bracket"], "--learn"),
    (["--max-step-ms", "2"], "--learn"),
    (["--stall-window", "3"], "--learn"),
    (["--learn", "fixed", "--stall-window", "-1"], "stall-window"),
    (["--learn", "local", "--stall-window", "x"], "stall-window"),
    (["--learn", "fixed", "--duration-ms", "150"], "--duration-ms"),
    (["--learn", "fixed", "--html", "/proc/no/such.html"], "--html"),
    (["--meshcat-host", "0.0.0.0"], "--meshcat"),
    (["--json", "extra"], "unrecognized"),
    (["--scenario"], "expected one argument"),
]


@pytest.mark.parametrize("argv,says", BAD_ARGV, ids=[" ".join(a) for a, _ in BAD_ARGV])
def test_bad_arguments_are_refused_before_any_throw(capsys, no_simulation, argv, says):
    assert says in refused(capsys, main, argv)


def test_unwritable_outputs_are_refused_before_any_throw(capsys, no_simulation, tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for option in ("--html", "--log", "--graphviz"):
        assert option in refused(capsys, main, [option, str(a_file / "under.x")])
        assert option in refused(capsys, main, [option, "/proc/no/such.x"])
        assert "folder" in refused(capsys, main, [option, str(tmp_path)])
    assert not list(tmp_path.glob("**/*.jsonl*"))  # plain or gzip


# -- scenarios ----------------------------------------------------------------------------
BAD_SCENARIOS = [
    ("model:\n  release_angle_deg: .nan\n", "release_angle_deg"),
    ("model:\n  release_angle_deg: 200\n", "release_angle_deg"),
    ("model:\n  release_angle_deg: 45\n", "release_angle_deg"),
    ("truth:\n  link_inertia: .inf\n", "link_inertia"),
    ("truth:\n  link_inertia: 0.001\n", "link_inertia"),
    ("truth:\n  ball_mass: -0.02\n", "ball_mass"),
    ("truth:\n  ball_mass: .nan\n", "ball_mass"),
    ("truth:\n  torque_limit: .inf\n", "torque_limit"),
    ("truth:\n  camera_noise_sigma: -0.01\n", "camera_noise_sigma"),
    ("truth:\n  grip_stiffness: 1.0e12\n", "grip_stiffness"),
    ("truth:\n  drag: 3\n", "drag"),
    ("truth:\n  drag_coefficient: .inf\n", "drag_coefficient"),
    ("servo:\n  kp: -1\n", "kp"),
    ("servo:\n  period: 0.00001\n", "period"),
    ("target:\n  height: .nan\n", "height"),
    ("target:\n  height: 10.0\n", "height"),
    ("target:\n  plate_x: 0.1\n", "plate_x"),
    ("target:\n  plate_x: 1.0e9\n", "plate_x"),
    ("simulation:\n  time_step: 1\n", "time_step"),
    ("simulation:\n  time_step: 1.0e-9\n", "time_step"),
    ("simulation:\n  settle_time: 1.0e9\n", "settle_time"),
    ("simulation:\n  max_flight_time: 1.0e9\n", "max_flight_time"),
    ("simulation:\n  sample_period: 0.00002\n", "sample_period"),
    ("simulation:\n  contact_approximation: tamsi\n", "contact_approximation"),
    ("simulation:\n  contact_approximation: magic\n", "contact_approximation"),
    ("truth:\n  ball_mass: 0.02\n  ball_mass: 0.03\n", "duplicate key 'ball_mass'"),
    ("target:\n  height: -0.9\ntarget:\n  height: -0.5\n", "duplicate key 'target'"),
    ("truth:\n  bogus_field: 1\n", "bogus_field"),
    ("truth: [\n", "invalid scenario"),
    ("- 1\n- 2\n", "invalid scenario"),
    ("", "empty"),
    ("name: ''\n", "name"),
    ("name: 3\n", "name"),
    ("truth:\n  ball_mass: heavy\n", "invalid scenario"),
    ("a: &a [1]\nb: *a\n", "invalid scenario"),
]


@pytest.mark.parametrize("text,says", BAD_SCENARIOS, ids=[s for _, s in BAD_SCENARIOS])
def test_bad_scenarios_are_refused_before_any_throw(capsys, no_simulation, tmp_path, text, says):
    assert says in refused(capsys, main, ["--scenario", scenario_file(tmp_path, text)])


def test_scenario_files_that_cannot_be_read(capsys, no_simulation, tmp_path):
    assert "not found" in refused(capsys, main, ["--scenario", str(tmp_path / "missing.yaml")])
    assert "folder" in refused(capsys, main, ["--scenario", str(tmp_path)])
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    assert "UTF-8" in refused(capsys, main, ["--scenario", str(binary)])
    huge = tmp_path / "huge.yaml"
    huge.write_text("name: huge\n" + "# padding\n" * 150_000)  # 1.5 MB
    t = time.perf_counter()
    assert "limit" in refused(capsys, main, ["--scenario", str(huge)])
    assert time.perf_counter() - t < 5  # refused by its size, not parsed


def test_a_scenario_at_the_edges_of_its_ranges_is_accepted_and_simulates(tmp_path):
    # The coarsest step, the longest settle, the shortest flight: still an outcome.
    path = scenario_file(tmp_path, "simulation:\n  time_step: 0.001\n  settle_time: 0.5\n"
                                   "  max_flight_time: 0.1\n")
    task = diagrams.throw.task.ThrowTask(diagrams.throw.scenario.load_scenario(path))
    assert task.throw(0.150).status in diagrams.throw.results.STATUSES


# -- the analysis scripts ----------------------------------------------------------------
def _analysis(name):
    import importlib
    return importlib.import_module(f"analysis.{name}").main


BAD_ANALYSIS = [
    ("figure5", ["--seed", "-1"], "seed"),
    ("figure5", ["--throws", "0"], "throws"),
    ("figure5", ["--throws", "100000"], "throws"),
    ("figure5", ["--seed", "4294967295"], "seed"),
    ("figure6", ["--scenario", "/no/such/scenario.yaml"], "not found"),
    ("figure6", ["--quik"], "unrecognized"),
    ("figure7", ["--out", "/proc/no/such/folder"], "--out"),
    ("figure8", ["--log", "/proc/no/such.jsonl"], "--log"),
    ("model_family", ["--start", "sideways"], "invalid choice"),
    ("noise_study", ["--seeds", "0"], "seeds"),
    ("noise_study", ["--seeds", "1000000"], "seeds"),
    ("benchmark", ["--duration-ms", "1e308"], "duration"),
    ("benchmark", ["--repeats", "1000000"], "repeats"),
    ("benchmark", ["--rep", "3"], "unrecognized"),
    ("paper_table", ["--markdown", "/proc/no/such.md"], "--markdown"),
    ("paper_table", ["--max-throws", "0"], "max-throws"),
    ("calibrate", ["--target", "moon"], "invalid choice"),
    ("calibrate", ["--target", "paper", "--max-evaluations", "100000"], "max-evaluations"),
]


@pytest.mark.parametrize("name,argv,says", BAD_ANALYSIS,
                         ids=[f"{n} {' '.join(a)}" for n, a, _ in BAD_ANALYSIS])
def test_the_analysis_scripts_refuse_bad_input_before_any_throw(capsys, no_simulation, tmp_path,
                                                                monkeypatch, name, argv, says):
    monkeypatch.chdir(tmp_path)  # a default --out lands here
    assert says in refused(capsys, _analysis(name), argv)
    assert not list(tmp_path.glob("**/*.jsonl*"))  # plain or gzip


@pytest.mark.parametrize("name", ["figure5", "figure6", "benchmark", "paper_table"])
def test_the_analysis_scripts_refuse_a_bad_scenario_before_any_throw(capsys, no_simulation,
                                                                     tmp_path, name):
    bad = scenario_file(tmp_path, "simulation:\n  time_step: 1.0e-9\n")
    assert "time_step" in refused(capsys, _analysis(name), ["--scenario", bad])


# -- strict JSON --------------------------------------------------------------------------
def test_json_output_is_strict(capsys):
    assert main(["--json", "--duration-ms", "400"]) == 0  # a miss: nulls, never NaN
    out = capsys.readouterr().out
    record = json.loads(out, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))
    assert record["status"] == "missed_plate" and record["error_m"] is None


# -- the processes: Meshcat on loopback, SIGTERM ------------------------------------------
def _listening_addresses(port: int) -> set[str]:
    """The local addresses with a socket LISTENing on port, from /proc/net/tcp{,6}."""
    found = set()
    for name in ("tcp", "tcp6"):
        path = pathlib.Path("/proc/net") / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:
                found.add(address)
    return found


def _other_address() -> str | None:
    """A non-loopback IPv4 address of this machine, if it has one."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # no packet is sent
            address = s.getsockname()[0]
        except OSError:
            return None
    return None if address.startswith("127.") else address


def _program(*argv, **kwargs):
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-m", "diagrams.throw", *argv], cwd=ROOT, env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.mark.skipif(not pathlib.Path("/proc/net/tcp").exists(), reason="needs /proc/net/tcp")
def test_meshcat_listens_on_loopback_only_and_prints_the_url_it_serves():
    proc = _program("--meshcat", "--duration-ms", "150", "--json")
    try:
        line = proc.stderr.readline().strip()
        assert line.startswith("Meshcat: http://localhost:"), line
        port = int(line.rsplit(":", 1)[1].strip("/"))
        addresses = _listening_addresses(port)
        # 127.0.0.1 (0100007F) or ::1, never 0.0.0.0 / ::
        assert addresses and addresses <= {"0100007F", "00000000000000000000000001000000"}, addresses
        with socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
        other = _other_address()
        if other is not None:
            with pytest.raises(OSError):
                socket.create_connection((other, port), timeout=2).close()
    finally:
        out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert json.loads(out)["status"] == "hit"
    assert "INFO:drake" not in err  # quiet unless --verbose


def test_sigterm_ends_a_session_like_ctrl_c(tmp_path):
    log = tmp_path / "session.jsonl"
    proc = _program("--learn", "fixed", "--throws", "12", "--tolerance-cm", "0.001",
                    "--log", str(log), "--json")
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not (log.exists() and log.read_text().count("\n") >= 1):
            time.sleep(0.2)
        assert log.exists(), "no throw landed"
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    summary = json.loads(out)
    assert summary["stop_reason"] == "interrupted"
    lines = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(lines) == len(summary["throws"]) >= 1
    assert [line["n"] for line in lines] == [row["n"] for row in summary["throws"]]
    assert "Traceback" not in err
