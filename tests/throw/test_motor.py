"""The motor's torque–speed envelope, tested alone with fixed inputs."""

import math

import pytest

from systems.throw.motor import make_motor, torque_limits


def _torque(motor, command, omega):
    context = motor.CreateDefaultContext()
    motor.GetInputPort("torque_command").FixValue(context, [command])
    motor.GetInputPort("arm_state").FixValue(context, [1.0, omega])
    return motor.GetOutputPort("torque").Eval(context)[0]


def test_envelope_by_hand():
    # Ts = 40 N·m, ω0 = 50 rad/s: b = 0.8 N·m·s. At ω = −30 rad/s (the throw turns θ down):
    # driving with the motion (negative torque) the limit is −40 + 0.8·30 = −16 N·m;
    # braking against it (positive torque) it is 40 + 24 = 64 N·m.
    lo, hi = torque_limits(-30.0, stall_torque=40.0, no_load_speed=50.0)
    assert (lo, hi) == pytest.approx((-16.0, 64.0))
    motor = make_motor(stall_torque=40.0, no_load_speed=50.0)
    assert _torque(motor, -30.0, -30.0) == pytest.approx(-16.0)
    assert _torque(motor, 80.0, -30.0) == pytest.approx(64.0)
    assert _torque(motor, -10.0, -30.0) == pytest.approx(-10.0)  # inside: passes through
    assert _torque(motor, -100.0, -50.0) == pytest.approx(0.0)  # no torque at no-load speed
    assert _torque(motor, -100.0, 0.0) == pytest.approx(-40.0)  # stall torque at rest


def test_infinite_no_load_speed_is_a_plain_saturation():
    motor = make_motor(stall_torque=40.0, no_load_speed=math.inf)
    for omega in (-45.0, 0.0, 20.0):
        assert _torque(motor, -55.0, omega) == pytest.approx(-40.0)
        assert _torque(motor, 12.5, omega) == pytest.approx(12.5)


def test_the_motor_is_made_of_drake_blocks_and_named():
    motor = make_motor(stall_torque=40.0, no_load_speed=50.0)
    assert motor.get_name() == "motor"
    names = {s.get_name() for s in motor.GetSystems()}
    assert {"voltage", "voltage_limit", "back_emf", "torque"} <= names
