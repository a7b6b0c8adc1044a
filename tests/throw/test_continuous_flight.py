"""The continuous flight model (``simulation.flight_model: continuous``, the default robot's)
proven: against the drag's ODE, against the sampled robot (diagrams/scenarios/sampled.yaml),
and on the outcomes that are not hits. Against its own
reference path it is proven where the default's fast path is (tests/throw/test_fast_path.py:
within 0.5 mm over the same commands as here).

The continuous model evaluates the drag at every plant step (a Drake block on the plant's
applied generalized force) and reads the plate where the ball reaches it (a witness function
on the fast path's flight; the monitor at every plant step on the reference path). The
sampled model recomputes the drag every 1 ms and holds it, and samples the plate at 1 kHz.
Camera noise is off where heights are compared, so they are the camera's readings.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from diagrams.throw.__main__ import main as throw_main
from diagrams.throw.records import Handoff
from diagrams.throw.scenario import load_scenario
from diagrams.throw.task import ThrowTask
from systems.throw.plate_monitor import Impact, ImpactState, PlateContactWitness
from tests.helpers import refused

COMMANDS_MS = [130, 134, 138, 141, 144, 148, 152, 156, 160, 165, 170]  # test_fast_path's
G = 9.81


def scenario(model: str, path: str = "fast", *, truth: dict | None = None,
             target: dict | None = None):
    """The default robot, camera noise off unless truth says, with the flight model
    (sampled: the numerics of diagrams/scenarios/sampled.yaml; continuous: the default's) on
    the path."""
    text = yaml.safe_dump(dict(truth={"camera_noise_sigma": 0.0, **(truth or {})},
                               target=target or {}))
    s = load_scenario(data=text)
    s.simulation = copy.deepcopy(load_scenario(None if model == "continuous"
                                               else "sampled").simulation)
    s.simulation.path = path
    return s


@pytest.fixture(scope="module")
def tasks():
    """Both models' fast paths and the continuous model's reference (the tests' three)."""
    return {key: ThrowTask(scenario(*key))
            for key in [("sampled", "fast"), ("continuous", "fast"), ("continuous", "reference")]}


@pytest.fixture(scope="module")
def sweep(tasks):
    """The twelve baseline throws (test_fast_path's commands and c₀) on both models' fast
    paths."""
    fast, sampled = tasks["continuous", "fast"], tasks["sampled", "fast"]
    return {c: dict(continuous=fast.throw(c), sampled=sampled.throw(c),
                    steps=fast.path.last_flight_steps)
            for c in [ms * 1e-3 for ms in COMMANDS_MS] + [fast.c0]}


def test_the_default_is_continuous_and_a_bad_flight_model_is_one_line_and_exit_2(capsys, tmp_path):
    default, sampled = load_scenario(None).simulation, load_scenario("sampled").simulation
    assert default.flight_model == load_scenario("paper-system").simulation.flight_model \
        == "continuous" and sampled.flight_model == "sampled"
    # Each model with its flight integrator: RK3 by its accuracy (10 ms at most), or capped at
    # the 1 kHz events' 1 ms with the accuracy the sampled robot had.
    assert (default.flight.max_step_size, default.flight.accuracy) == (0.01, 1e-3)
    assert (sampled.flight.max_step_size, sampled.flight.accuracy) == (0.001, 1e-6)
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulation:\n  flight_model: smooth\n")
    err = refused(capsys, throw_main, ["--scenario", str(bad)])
    assert "simulation.flight_model must be one of sampled, continuous" in err


def test_the_continuous_robot_hits_within_1_mm_of_the_sampled_robot(sweep):
    # The continuous drag (not held for 1 ms) lifts every hit by a steady ≈ 0.7 mm; the
    # camera at the contact instead of its last frame moves it by less than a micrometre.
    d = np.array([row["continuous"].hit_height_true - row["sampled"].hit_height_true
                  for row in sweep.values()])
    assert all(row["continuous"].status == row["sampled"].status == "hit"
               for row in sweep.values())
    assert len(d) == 12 and np.all(np.abs(d) < 1e-3), d * 1e3
    assert np.all(d > 0) and np.ptp(d) < 2e-4, d * 1e3


def test_the_continuous_flight_takes_the_steps_its_accuracy_allows(sweep, tasks):
    # No 1 kHz event bounds it: a few hundred steps where the sampled flight takes ≥ 1 170.
    steps = [row["steps"] for row in sweep.values()]
    assert max(steps) < 400, steps
    sampled = tasks["sampled", "fast"]
    sampled.throw(0.140)
    assert sampled.path.last_flight_steps > 1000


# -- the drag's ODE ----------------------------------------------------------------------------
def ode_plane_crossing(handoff: Handoff, s) -> np.ndarray:
    """Where the ball's centre reaches the plane x = face − r, integrated by SciPy from the
    hand-off: m·v̇ = m·g − ½ρCdA|u|u, u = v − (0, wind_y, 0). Returns (t, y, z)."""
    truth = s.truth
    r = 0.02  # sdf/ball.sdf's collision sphere (the flight's ball_radius, checked below)
    k = 0.5 * truth.air_density * truth.drag_coefficient * math.pi * r**2 / truth.ball_mass
    wind = np.array([0.0, truth.wind_y, 0.0])
    plane = s.target.plate_x - r

    def f(_, x):
        u = x[3:] - wind
        return np.concatenate([x[3:], [0.0, 0.0, -G] - k * np.linalg.norm(u) * u])

    def reach(_, x):
        return x[0] - plane
    reach.terminal, reach.direction = True, 1
    x0 = np.concatenate([handoff.ball_q[4:7], handoff.ball_v[3:6]])
    sol = solve_ivp(f, (handoff.time, handoff.time + 3.0), x0, method="DOP853", rtol=1e-12,
                    atol=1e-12, events=reach)
    (t,), (x,) = sol.t_events[0], sol.y_events[0]
    return np.array([t, x[1], x[2]])


@pytest.mark.parametrize("wind_y", [0.0, 2.0])
def test_the_continuous_flight_is_the_drag_ode_and_the_sampled_one_its_1_ms_hold(wind_y):
    # From each model's own hand-off (c₀), the flight's reading against SciPy's DOP853 on the
    # drag's ODE: the continuous model within 2 µm (measured: under 0.1 µm), the sampled one
    # off by its hold (the force from the velocity up to 1 ms old: ≈ 0.5 mm over the 1.2 s
    # flight).
    errors = {}
    for model in ("continuous", "sampled"):
        s = scenario(model, truth=dict(wind_y=wind_y))
        task = ThrowTask(s)
        assert task.path.flight_parts()[0].flight.ball_radius == 0.02
        record = task.path.run(task.c0, None, 0)
        impact = record.impact
        assert impact["status"] == Impact.HIT
        t, y, z = ode_plane_crossing(record.handoff, s)
        errors[model] = (impact["z_true"] - z, impact["y_true"] - y)
        if wind_y:
            assert y > 0.01  # the cross-wind carries the ball sideways
    (dz_c, dy_c), (dz_s, _) = errors["continuous"], errors["sampled"]
    assert abs(dz_c) < 2e-6 and abs(dy_c) < 2e-6, errors
    assert 2e-4 < abs(dz_s) < 1e-3, errors


# -- the outcomes that are not hits, and the plate's edges -------------------------------------
def handoff(s, x0, y0, z0, vx, vy, vz, t=0.2) -> Handoff:
    """A hand-made hand-off: a free ball at (x0, y0, z0) with velocity (vx, vy, vz)."""
    monitor = ImpactState(np.full(len(ImpactState.get_fields()), np.nan))
    monitor.status = Impact.FLYING
    return Handoff(time=t, ball_q=np.array([1.0, 0, 0, 0, x0, y0, z0]),
                   ball_v=np.array([0.0, 0.0, 0.0, vx, vy, vz]), monitor_state=monitor[:],
                   noise_draws=np.array([0.5, -1.0][:s.target.commands]),
                   drag_force=np.zeros(3) if s.simulation.flight_model == "sampled" else None)


def fly(task: ThrowTask, h: Handoff) -> tuple[str, dict]:
    message, context = task.path.fly(h, h.time + task.scenario.simulation.max_flight_time)
    monitor = task.path.flight_parts()[0].monitor
    return message, monitor.read(monitor.GetMyContextFromRoot(context))


@pytest.fixture(scope="module")
def still_air():
    """Both models' fast paths in still air with no drag, so a flight is a parabola."""
    return {m: ThrowTask(scenario(m, truth=dict(air_density=0.0)))
            for m in ("continuous", "sampled")}


def test_a_drag_free_flight_reaches_the_plane_on_its_parabola(still_air):
    # From x = 5 m, z = −0.9 m at 6 m/s level: the plane is at x = face − r = 5.73 m, reached
    # after τ = 0.73/6 s, at z = −0.9 − ½·9.81·τ² = −0.97261 m. (At a 0.1 s step the ball
    # crossed into the plate and back unseen: the default's max step is 10 ms.)
    task = still_air["continuous"]
    assert isinstance(task.path.flight_parts()[0].monitor, PlateContactWitness)
    tau = 0.73 / 6.0
    expected = -0.9 - 0.5 * G * tau**2
    assert expected == pytest.approx(-0.97261, abs=1e-5)
    message, impact = fly(task, handoff(task.scenario, 5.0, 0.0, -0.9, 6.0, 0.0, 0.0))
    assert message.endswith('"the ball hit the plate"'), message
    assert impact["status"] == Impact.HIT
    assert impact["z_true"] == pytest.approx(expected, abs=1e-9)  # RK3 is exact on a parabola
    assert impact["t"] == pytest.approx(0.2 + tau, abs=2e-5)  # the witness's isolation
    assert impact["contact_z"] == pytest.approx(impact["z_true"], abs=1e-5)
    assert task.path.last_flight_steps < 100


# (y0, z0, vx, vy, vz) from 5 m before the plate's face, and what the camera then reads: on
# the face, on its side edge (the centre 1 cm beyond the 1.5 m edge: the sphere of r = 2 cm
# touches it), beside it (5 cm beyond), above (over its 4 m top), below (under its −4 m
# bottom, above the floor at −4.5 m), and short (to the floor).
EDGE_CASES = {
    "face": ((0.3, -0.5, 6.0, 0.0, 1.0), Impact.HIT),
    "edge": ((1.51, -0.5, 6.0, 0.0, 1.0), Impact.HIT),
    "beside": ((1.55, -0.5, 6.0, 0.0, 1.0), Impact.MISSED),
    "above": ((0.0, 4.5, 6.0, 0.0, 4.0), Impact.MISSED),
    "below": ((0.0, -0.85, 6.0, 0.0, 0.0), Impact.MISSED),
    "short": ((0.0, -0.5, 1.0, 0.0, 0.0), Impact.MISSED),
}


@pytest.mark.parametrize("case", list(EDGE_CASES))
def test_the_witness_reads_what_the_sampled_monitor_reads(still_air, case):
    (y0, z0, vx, vy, vz), status = EDGE_CASES[case]
    read = {}
    for model, task in still_air.items():
        x0 = task.scenario.target.plate_x - 5.0
        message, impact = fly(task, handoff(task.scenario, x0, y0, z0, vx, vy, vz))
        assert impact["status"] == status, (model, message)
        assert ("hit" if status == Impact.HIT else "missed") in message
        read[model] = impact
    c, s = read["continuous"], read["sampled"]
    if status == Impact.HIT:
        # In still air both carry a free-flight state to the plane under gravity: the same
        # parabola, whichever instant they read it at.
        assert c["z_true"] == pytest.approx(s["z_true"], abs=1e-8)
        assert c["y_true"] == pytest.approx(s["y_true"], abs=1e-8)
        assert abs(c["contact_z"] - s["contact_z"]) < 0.01  # (the sampled one ≤ 1 ms later)
        assert c["t"] <= s["t"] < c["t"] + 1e-3 + 1e-9
        assert math.isnan(c["crossing_z"]) and math.isnan(c["y_measured"])
    else:
        assert c["crossing_z"] == pytest.approx(s["crossing_z"], abs=1e-8, rel=1e-9)
        assert math.isnan(c["z_true"]) and math.isnan(c["z_measured"])
        assert abs(c["t"] - s["t"]) <= 1e-3 + 1e-9
    if case == "below":
        assert -4.5 < c["crossing_z"] < -4.0
    if case == "short":
        assert c["crossing_z"] < -4.5


@pytest.mark.parametrize("c,status", [(0.030, "arm_failure"), (0.250, "missed_plate")])
def test_the_outcomes_that_are_not_hits_are_the_sampled_robots(tasks, c, status):
    # 250 ms falls short, to the floor; 30 ms throws the ball backwards (it falls to the floor
    # too, and the arm's tracking makes the throw an arm failure). The same monitor fields,
    # the same end, within a camera frame.
    results = {m: tasks[m, "fast"].throw(c) for m in ("continuous", "sampled")}
    records = {m: tasks[m, "fast"].path.run(c, None, 0) for m in ("continuous", "sampled")}
    assert results["continuous"].status == results["sampled"].status == status
    a, b = results["continuous"].to_json(), results["sampled"].to_json()
    assert list(a) == list(b) and a["miss_side"] == b["miss_side"]
    ci, si = records["continuous"].impact, records["sampled"].impact
    assert list(ci) == list(si) and ci["status"] == si["status"] == Impact.MISSED
    assert abs(ci["t"] - si["t"]) <= 1e-3 + 1e-9
    assert all(math.isnan(ci[k]) for k in ("z_true", "z_measured", "contact_z", "y_true"))
    if status == "missed_plate":
        # Where it would have crossed the plane, carried from the floor under gravity (the
        # drag's 1 ms hold and the floor's instant move it by ≈ 0.5 mm).
        assert ci["crossing_z"] < -4.5 and abs(ci["crossing_z"] - si["crossing_z"]) < 1e-3
    else:
        assert math.isnan(ci["crossing_z"]) and math.isnan(si["crossing_z"])  # thrown back
    why = [r.message.split("message:")[-1] for r in records.values()]
    assert why[0] == why[1] == ' "the ball missed the plate"'


def test_the_same_seed_draws_the_same_camera_noise_on_both_models():
    noisy = {m: ThrowTask(scenario(m, truth=dict(camera_noise_sigma=0.01)))
             for m in ("continuous", "sampled")}
    for seed in (0, 7):
        c, s = (noisy[m].throw(0.140, seed=seed) for m in ("continuous", "sampled"))
        assert (c.hit_height - c.hit_height_true) == pytest.approx(
            s.hit_height - s.hit_height_true, abs=1e-15)
        assert c.hit_height - c.hit_height_true != 0.0


def test_the_m2_robot_reads_its_lateral_hit_in_a_cross_wind():
    # m = 2 aimed 0.3 m aside, a 1 m/s cross-wind, camera noise on: both models hit, their
    # lateral and height readings within 1 mm, and the same seed's draws; the continuous
    # fast path within 0.5 mm of the continuous reference (the reference's own step error).
    results = {(m, p): ThrowTask(scenario(m, p, truth=dict(camera_noise_sigma=0.01, wind_y=1.0),
                                          target=dict(commands=2, lateral=0.3))).throw(
                                              [0.140, 0.05], seed=4)
               for m, p in [("continuous", "fast"), ("sampled", "fast"), ("continuous", "reference")]}
    c, s, ref = (results[k] for k in [("continuous", "fast"), ("sampled", "fast"),
                                       ("continuous", "reference")])
    assert c.status == s.status == ref.status == "hit"
    assert abs(c.hit_lateral_true - s.hit_lateral_true) < 1e-3
    assert abs(c.hit_height_true - s.hit_height_true) < 1e-3
    assert abs(c.hit_lateral_true - ref.hit_lateral_true) < 5e-4
    assert abs(c.hit_height_true - ref.hit_height_true) < 5e-4
    for other in (s, ref):
        assert (c.hit_lateral - c.hit_lateral_true) == pytest.approx(
            other.hit_lateral - other.hit_lateral_true, abs=1e-15)
    assert (c.hit_lateral - c.hit_lateral_true) != 0.0


# -- the monitor's gate ------------------------------------------------------------------------
def _impact_of(task, c):
    record = task.path.run(c, None, 0)
    return task.throw(c).to_json(), {k: (None if isinstance(v, float) and math.isnan(v) else v)
                                     for k, v in record.impact.items()}


def test_the_monitor_reads_the_contact_only_near_the_plate_and_ends_every_throw_the_same(
        tasks, monkeypatch):
    # The monitor skips the contact results while the ball's leading point is CONTACT_GATE
    # short of the plate's face: the face is the plate's collision box's nearest side (from
    # its SDF), so no contact can exist there. With the gate off (the contact results read at
    # every frame) the same throws end the same, to the bit: the sampled flight's monitor
    # (1 kHz) on a hit, a floor miss and a throw backwards, and the continuous reference's
    # (every 50 µs plant step) on a hit.
    import itertools

    from diagrams.throw.plant import plate_box
    from systems.throw import plate_monitor

    robot = tasks["sampled", "fast"].parts.robot
    center, rotation, half = plate_box(robot.plant, robot.scene_graph, robot.plate_body)
    xs = [float((center + rotation @ np.array(k))[0]) for k in itertools.product(
        *[(-h, h) for h in half])]
    assert min(xs) == pytest.approx(tasks["sampled", "fast"].scenario.target.plate_x, abs=1e-12)
    cases = [("sampled", "fast", c) for c in (0.1379, 0.250, 0.030)] + [
        ("continuous", "reference", 0.1379)]
    gated = {case: _impact_of(tasks[case[:2]], case[2]) for case in cases}
    monkeypatch.setattr(plate_monitor, "CONTACT_GATE", math.inf)  # never far
    for case in cases:
        assert _impact_of(tasks[case[:2]], case[2]) == gated[case], case
