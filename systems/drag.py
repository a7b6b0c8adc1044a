"""Quadratic aerodynamic drag on the ball: ``QuadraticDrag``, held between samples, through the
plant's applied-spatial-force input; ``continuous_drag``, a Drake block the plant evaluates at
every step, through its applied-generalized-force input."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.symbolic import Variable, sqrt
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import SymbolicVectorSystem

from systems.body_state import require_fields


def drag_constant(*, air_density: float, drag_coefficient: float, radius: float) -> float:
    """k = −½·ρ·Cd·A (A = π r²) of F = k·|u|·u [kg/m]: ``drag_force``'s and both drag
    systems' one product, so that they give the same bits."""
    return -0.5 * air_density * drag_coefficient * (np.pi * radius**2)


def drag_force(v: np.ndarray, *, air_density: float, drag_coefficient: float,
               radius: float, wind=None) -> np.ndarray:
    """F = −½·ρ·Cd·A·|u|·u, u = v − w the velocity relative to the air (w the wind), with
    A = π r² the ball's frontal area [N]."""
    u = np.asarray(v) if wind is None or not np.any(wind) else np.asarray(v) - np.asarray(wind)
    k = drag_constant(air_density=air_density, drag_coefficient=drag_coefficient, radius=radius)
    return k * np.linalg.norm(u) * u


class QuadraticDrag(LeafSystem):
    """Air drag on the ball, F = −½ρ·Cd·A·|u|·u at its centre of mass, u = v − w its velocity
    relative to the air, which moves at the steady wind w (zero: still air, and then
    exactly the force of u = v).

    The force is recomputed every ``period`` seconds from the ball's velocity and held in
    between. Over 1 ms the ball's speed changes by about 1 %, so the hold is far finer
    than drag's effect on the flight (a few centimetres over 5.75 m).

    .. pydrake_system::

        name: QuadraticDrag
        input_ports:
        - ball_state
        output_ports:
        - spatial_forces

    ``ball_state`` is the ball's state as the plant gives it, read through ``state_view``
    (``systems.body_state.body_state_view``: the plant's own state names; the velocity
    ``vx``, ``vy``, ``vz`` in the world); ``spatial_forces`` is a list of one
    ExternallyAppliedSpatialForce.
    """

    def __init__(self, *, body_index, state_view, air_density: float = 1.2,
                 drag_coefficient: float = 0.47, radius: float = 0.02, period: float = 1e-3,
                 wind=(0.0, 0.0, 0.0)):
        super().__init__()
        require_fields(state_view, ("vx", "vy", "vz"), "QuadraticDrag")
        self.ball_state_port = self.DeclareVectorInputPort(
            "ball_state", len(state_view.get_fields()))
        self._forces = self.DeclareAbstractState(
            AbstractValue.Make([self._applied(body_index, np.zeros(3))]))
        self.spatial_forces_port = self.DeclareStateOutputPort("spatial_forces", self._forces)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.body_index = body_index
        self.coefficients = dict(air_density=air_density, drag_coefficient=drag_coefficient,
                                 radius=radius)
        self._k = drag_constant(air_density=air_density, drag_coefficient=drag_coefficient,
                                radius=radius)
        self._state_index = int(self._forces)
        # The velocity's places in the ball's state (read by name once: the update runs at
        # 1 kHz, and a namedview per sample costs more than the force).
        self._velocity = [state_view.get_fields().index(f) for f in ("vx", "vy", "vz")]
        self._template = self._applied(body_index, np.zeros(3))  # set_value copies it
        wind = np.asarray(wind, dtype=float).reshape(3)
        self.wind = wind.copy() if np.any(wind) else None  # None: still air

    @staticmethod
    def _applied(body_index, force: np.ndarray) -> ExternallyAppliedSpatialForce:
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = body_index
        applied.p_BoBq_B = np.zeros(3)
        applied.F_Bq_W = SpatialForce(np.zeros(3), force)
        return applied

    def applied_forces(self, force) -> list:
        """The ``spatial_forces`` output's value for a held force [N] in the world."""
        return [self._applied(self.body_index, np.asarray(force, dtype=float))]

    def held_force(self, context) -> np.ndarray:
        """The force held since the last sample [N], in the world frame."""
        (applied,) = context.get_abstract_state(int(self._forces)).get_value()
        return applied.F_Bq_W.translational().copy()

    def set_held_force(self, context, force) -> None:
        """Holds force [N] until the next sample (e.g. to continue another diagram's throw)."""
        context.get_mutable_abstract_state(int(self._forces)).set_value(
            self.applied_forces(force))

    def calc_force(self, context) -> np.ndarray:
        return self.force_of(self.ball_state_port.Eval(context))

    def force_of(self, ball_state) -> np.ndarray:
        """The drag [N] on a ball in the state ``ball_state`` (the ``ball_state`` input's
        layout)."""
        v = ball_state[self._velocity]  # a new contiguous [vx, vy, vz]
        if self.wind is not None:
            v = v - self.wind
        return self._k * np.sqrt(v.dot(v)) * v  # np.linalg.norm's own sum, without its checks

    def _update(self, context, state):
        self._template.F_Bq_W = SpatialForce(np.zeros(3), self.calc_force(context))
        state.get_mutable_abstract_state(self._state_index).set_value([self._template])


def continuous_drag(*, state_view, velocity_start: int, num_velocities: int, air_density: float,
                    drag_coefficient: float, radius: float, wind=(0.0, 0.0, 0.0),
                    continuous_plant: bool) -> SymbolicVectorSystem:
    """The drag of ``drag_force`` as a ``SymbolicVectorSystem`` (C++: no Python per
    evaluation): input the ball's state (read through ``state_view``, as ``QuadraticDrag``'s),
    output the plant's generalized forces (``num_velocities``), the force at the ball's
    translational velocities (``velocity_start`` + 3 … + 5: a free body's generalized
    velocities are [ω_WB, v_WB] in the world) and zero elsewhere. Nothing is held: the
    plant reads it at each of its steps (a discrete plant) or at each of the integrator's
    stages (a continuous one).

    On a ``continuous_plant`` it carries one constant state (pydrake 1.51's
    SymbolicVectorSystem without state fails its DoCalcTimeDerivatives inside a continuous
    diagram; its derivative is 0, so it never limits a step); on a discrete plant it has none.
    """
    fields = list(state_view.get_fields())
    require_fields(state_view, ("vx", "vy", "vz"), "continuous_drag")
    x = [Variable(name) for name in fields]
    w = np.asarray(wind, dtype=float).reshape(3)
    u = [x[fields.index(n)] - w_i if w_i else x[fields.index(n)]
         for n, w_i in zip(("vx", "vy", "vz"), w)]
    k = drag_constant(air_density=air_density, drag_coefficient=drag_coefficient, radius=radius)
    speed = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    zero = 0.0 * x[0]
    output = [zero] * num_velocities
    for i in range(3):
        output[velocity_start + 3 + i] = k * speed * u[i]
    if not continuous_plant:
        return SymbolicVectorSystem(input=x, output=output)
    constant = Variable("constant")
    return SymbolicVectorSystem(state=[constant], dynamics=[0.0 * constant], input=x,
                                output=output)
