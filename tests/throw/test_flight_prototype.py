"""Item 2's flight prototype (analysis/flight_prototype.py), on cases with known answers: in
still air with no drag the ball flies a parabola, so the height where it reaches the plate's
plane is worked out by hand; with drag it lands lower; bad input is one line and exit 2."""

import copy
import math

import numpy as np
import pytest

from analysis.flight_prototype import Prototype, main
from diagrams.throw.records import Handoff
from diagrams.throw.scenario import load_scenario


def handoff(x0, z0, vx, vz):
    return Handoff(time=0.2, ball_q=np.array([1.0, 0, 0, 0, x0, 0.0, z0]),
                   ball_v=np.array([0.0, 0.0, 0.0, vx, 0.0, vz]), monitor_state=np.array([]),
                   noise_draws=np.array([0.0]), drag_force=None)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(None)


def test_a_drag_free_flight_reaches_the_plane_on_its_parabola(scenario):
    # (The case that showed a 0.1 s step too long: the witness missed the plane.)
    scenario = copy.deepcopy(scenario)
    scenario.truth.air_density = 0.0
    prototype = Prototype(scenario)
    # From x = 5 m, z = −0.9 m at 6 m/s level: the plane is at x = face − r = 5.73 m, reached
    # after τ = 0.73/6 s, at z = −0.9 − ½·9.81·τ² = −0.97261 m.
    plane = scenario.target.plate_x - prototype.flight.ball_radius
    tau = (plane - 5.0) / 6.0
    expected = -0.9 - 0.5 * prototype.gravity * tau**2
    assert expected == pytest.approx(-0.97261, abs=1e-5)
    assert prototype.gravity == pytest.approx(9.81)
    for accuracy in (1e-3, 1e-6):
        status, hit, steps, _ = prototype.fly(handoff(5.0, -0.9, 6.0, 0.0), accuracy)
        assert status == "hit"
        assert hit == pytest.approx(expected, abs=1e-9)  # RK3 is exact on a parabola
        assert steps < 100  # no 1 kHz event caps its steps


def test_drag_lowers_the_hit_and_a_short_throw_falls_to_the_floor(scenario):
    prototype = Prototype(scenario)
    plane = scenario.target.plate_x - prototype.flight.ball_radius
    tau = (plane - 3.0) / 6.0
    vacuum = -0.5 + 1.0 * tau - 0.5 * prototype.gravity * tau**2
    status, hit, _, _ = prototype.fly(handoff(3.0, -0.5, 6.0, 1.0), 1e-6)
    assert status == "hit" and hit < vacuum - 0.005
    status, hit, _, _ = prototype.fly(handoff(0.3, 0.2, 1.0, 0.0), 1e-6)
    assert status == "missed" and math.isnan(hit)


@pytest.mark.parametrize("argv", [["--accuracy", "0"], ["--accuracy", "x"], ["--repeats", "0"],
                                  ["--bogus"]])
def test_bad_input_is_one_line_and_exit_2(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("python -m analysis.flight_prototype") and "\n" not in err
