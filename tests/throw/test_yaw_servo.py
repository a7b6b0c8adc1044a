"""The yaw servo alone, with hand-worked values: its reference, its PD law with the encoder
offset, its hold after the move, and a rigid turntable it moves and holds."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem

from systems.throw.yaw_servo import YawServo, smoothstep


def test_smoothstep_by_hand():
    assert smoothstep(-1.0) == (0.0, 0.0) and smoothstep(2.0) == (1.0, 0.0)
    assert smoothstep(0.5) == (0.5, 1.875)  # 10/8 − 15/16 + 6/32; 30/4 · 1/4
    s, ds = smoothstep(0.25)
    assert s == pytest.approx(0.103515625) and ds == pytest.approx(1.0546875)


def servo_at(t, psi, psi_dot, *, kp=60.0, kv=3.0, offset=0.0, cmd=0.2, t_start=0.1, T=0.4):
    servo = YawServo(kp=kp, kv=kv, encoder_offset=offset, move_time=T)
    context = servo.CreateDefaultContext()
    servo.set_command(cmd, t_start)
    context.SetTime(t)
    servo.yaw_state_port.FixValue(context, [psi, psi_dot])
    return servo, context


def test_torque_by_hand():
    # Mid-move: ψd = 0.2·0.5 = 0.1, ψ̇d = 0.2·1.875/0.4 = 0.9375.
    servo, context = servo_at(0.3, 0.08, 0.5)
    assert servo.desired(0.3) == pytest.approx((0.1, 0.9375))
    assert servo.calc_torque(context) == pytest.approx(-60 * (0.08 - 0.1) - 3 * (0.5 - 0.9375))
    # Before the move: hold 0.  After it: hold ψ_cmd.
    servo, context = servo_at(0.05, 0.01, 0.0)
    assert servo.calc_torque(context) == pytest.approx(-0.6)
    servo, context = servo_at(1.0, 0.2, 0.0)
    assert servo.calc_torque(context) == 0.0
    # An encoder offset δ = 0.03: at the true ψ = 0.23 the encoder reads 0.2, so no torque.
    servo, context = servo_at(1.0, 0.23, 0.0, offset=0.03)
    assert servo.calc_torque(context) == pytest.approx(0.0, abs=1e-15)
    # A scale k = 0.5: the encoder reads 0.5·(0.43 − 0.03) = 0.2 at ψ = 0.43, so no torque;
    # at ψ = 0.23 with ψ̇ = 0.2 it reads 0.1 (and 0.1 rad/s): T = −60(0.1 − 0.2) − 3(0.1) = 5.7.
    servo = YawServo(kp=60.0, kv=3.0, encoder_offset=0.03, move_time=0.4, encoder_scale=0.5)
    context = servo.CreateDefaultContext()
    servo.set_command(0.2, 0.1)
    context.SetTime(1.0)
    servo.yaw_state_port.FixValue(context, [0.43, 0.0])
    assert servo.calc_torque(context) == pytest.approx(0.0, abs=1e-14)
    servo.yaw_state_port.FixValue(context, [0.23, 0.2])
    assert servo.calc_torque(context) == pytest.approx(5.7)


def test_the_move_is_the_smoothstep_to_round_off():
    servo = YawServo(kp=60.0, kv=3.0, encoder_offset=0.0, move_time=0.4)
    servo.set_command(0.2, 0.1)
    for tau in np.linspace(-0.5, 1.5, 41):
        s, ds = smoothstep(tau)
        assert servo.desired(0.1 + 0.4 * tau) == pytest.approx((0.2 * s, 0.2 * ds / 0.4),
                                                              rel=1e-12, abs=1e-15)
    assert servo.desired(5.0) == (0.2, 0.0) and servo.desired(0.0) == (0.0, 0.0)


def test_the_pd_law_is_the_expression_to_round_off():
    # B·u + f0 = −Kp·ψ − Kv·ψ̇ + Kp·ψd + Kv·ψ̇d + Kp·δ: −Kp·(ψ − δ − ψd) − Kv·(ψ̇ − ψ̇d).
    servo = YawServo(kp=60.0, kv=3.0, encoder_offset=0.031, move_time=0.4)
    servo.set_command(0.2, 0.1)
    context = servo.CreateDefaultContext()
    rng = np.random.default_rng(2)
    for t in np.linspace(0.0, 0.7, 29):
        psi, psi_dot = rng.normal(size=2) * [0.2, 1.0]
        context.SetTime(t)
        servo.yaw_state_port.FixValue(context, [psi, psi_dot])
        psi_d, psi_dot_d = servo.desired(t)
        assert servo.calc_torque(context) == pytest.approx(
            -60.0 * (psi - 0.031 - psi_d) - 3.0 * (psi_dot - psi_dot_d), abs=1e-13)


def test_is_drakes_blocks_alone():
    leaves = YawServo(kp=1.0, kv=1.0, encoder_offset=0.0, move_time=0.3).GetSystems()
    assert {s.get_name(): type(s).__name__ for s in leaves} == {
        "move": "TrajectorySource", "inputs": "Multiplexer", "pd": "AffineSystem"}
    assert all(type(s).__module__.startswith("pydrake.") for s in leaves)


def test_torque_is_sampled_and_held():
    servo, context = servo_at(0.0, 0.01, 0.0)
    simulator = Simulator(servo, context)
    simulator.AdvanceTo(0.0)
    assert servo.torque_port.Eval(context)[0] == pytest.approx(-0.6)
    assert servo.command() == (0.2, 0.1)


@pytest.mark.parametrize("offset", [0.0, 0.03])
def test_moves_and_holds_a_rigid_turntable(offset):
    # I ψ̈ = T on a 0.07 kg m² turntable: the arm stands at ψ_cmd + δ after the move.
    inertia = 0.07
    builder = DiagramBuilder()
    servo = builder.AddSystem(YawServo(kp=60.0, kv=3.0, encoder_offset=offset, move_time=0.3))
    plant = builder.AddSystem(LinearSystem(A=[[0, 1], [0, 0]], B=[[0], [1 / inertia]],
                                           C=np.eye(2), D=np.zeros((2, 1))))
    builder.Connect(servo.torque_port, plant.get_input_port())
    builder.Connect(plant.get_output_port(), servo.yaw_state_port)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    servo.set_command(0.15, 0.05)
    # The arm starts at rest where its encoder reads 0: truly at ψ = δ.
    plant.GetMyMutableContextFromRoot(context).SetContinuousState([offset, 0.0])
    simulator = Simulator(diagram, context)
    psi_max = 0.0
    for t in np.arange(0.01, 0.5, 0.01):
        simulator.AdvanceTo(t)
        psi_max = max(psi_max, plant.get_output_port().Eval(
            plant.GetMyContextFromRoot(context))[0])
    simulator.AdvanceTo(0.6)  # 0.25 s after the move
    psi, psi_dot = plant.get_output_port().Eval(plant.GetMyContextFromRoot(context))
    assert psi == pytest.approx(0.15 + offset, abs=2e-4)
    assert abs(psi_dot) < 5e-3
    assert psi_max < 0.15 + offset + 0.015  # PD without feedforward: under 10 % overshoot


def test_refuses_a_zero_move_time():
    with pytest.raises(ValueError):
        YawServo(kp=1.0, kv=1.0, encoder_offset=0.0, move_time=0.0)
