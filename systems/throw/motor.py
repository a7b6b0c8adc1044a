"""The arm's direct-drive motor: a torque–speed envelope from its voltage limit (back-EMF)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, Saturation


def torque_limits(omega: float, *, stall_torque: float, no_load_speed: float) -> tuple[float, float]:
    """The torque a voltage-limited DC motor can give at speed ω: [−Ts, Ts] − (Ts/ω0)·ω."""
    b = 0.0 if math.isinf(no_load_speed) else stall_torque / no_load_speed
    return -stall_torque - b * omega, stall_torque - b * omega


def make_motor(*, stall_torque: float, no_load_speed: float):
    """A Diagram of Drake blocks: T = sat(T_cmd + b·θ̇, ±Ts) − b·θ̇, with b = Ts/ω0.

    This is a DC motor driven by a saturating voltage amplifier: its current, and so its
    torque, is (V − Kb·θ̇)/R with |V| ≤ Vmax. Driving with the motion it gives at most Ts at
    rest and nothing at the no-load speed ω0; braking against the motion it gives more.
    ``no_load_speed = inf`` leaves a plain ±Ts torque saturation. The controller knows none
    of this: it is part of the truth of the simulated robot.

    Input ports: ``torque_command`` [T_cmd], ``arm_state`` [θ, θ̇]. Output port: ``torque``.
    """
    b = 0.0 if math.isinf(no_load_speed) else stall_torque / no_load_speed
    builder = DiagramBuilder()
    mux = builder.AddNamedSystem("mux", Multiplexer([1, 2]))
    voltage = builder.AddNamedSystem("voltage", MatrixGain(np.array([[1.0, 0.0, b]])))
    limit = builder.AddNamedSystem("voltage_limit", Saturation([-stall_torque], [stall_torque]))
    back_emf = builder.AddNamedSystem("back_emf", MatrixGain(np.array([[0.0, -b]])))
    torque = builder.AddNamedSystem("torque", Adder(2, 1))
    builder.ExportInput(mux.get_input_port(0), "torque_command")
    arm_state = builder.ExportInput(mux.get_input_port(1), "arm_state")
    builder.ConnectInput(arm_state, back_emf.get_input_port())
    builder.Connect(mux.get_output_port(), voltage.get_input_port())
    builder.Connect(voltage.get_output_port(), limit.get_input_port())
    builder.Connect(limit.get_output_port(), torque.get_input_port(0))
    builder.Connect(back_emf.get_output_port(), torque.get_input_port(1))
    builder.ExportOutput(torque.get_output_port(), "torque")
    diagram = builder.Build()
    diagram.set_name("motor")
    return diagram
