"""Detects when and how the ball leaves the arm's hole."""

from __future__ import annotations

import enum

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from systems.contacts import find_contact

_UP = np.array([0.0, 0.0, 1.0])


class Release(enum.IntEnum):
    SEATED = 0
    LEAVING = 1
    RELEASED = 2
    NEVER = 3


# The detector's discrete state: the phase, the release it measured, whether the ball has
# touched the link yet.
ReleaseState = namedview("ReleaseState",
                         ["phase", "t", "angle", "speed", "flight_angle", "had_contact"])


_PHASE = ReleaseState.get_fields().index("phase")
_HAD_CONTACT = ReleaseState.get_fields().index("had_contact")
_SEATED = float(Release.SEATED)
NEVER_RELEASED = "the ball never left the arm"
_FINAL = (float(Release.RELEASED), float(Release.NEVER))


class PortReadings:
    """A sensor's inputs read from its input ports in a Context, each when asked for."""

    def __init__(self, system, context):
        self._system, self._context = system, context

    def __getattr__(self, name: str):
        port = getattr(self._system, f"{name}_port")
        return lambda: port.Eval(self._context)


class ReleaseDetector(LeafSystem):
    """Measures the release that emerges from contact: its time, link angle and ball speed.

    Every ``period`` seconds it samples the ball–link contact. The release is the first
    sample without contact after the ball was last touched, and becomes final once the ball
    is ``release_distance`` from its seat (a ball that bounces back into the rim clears the
    candidate). At the release it records the time, the link angle θ, the ball's speed and
    the direction of its velocity above the horizontal in the swing plane. If the ball has
    not left by the ``deadline`` parameter it reports "never released" and ends the
    simulation.

    It works from the plant's frames, whatever the joints above the link: the seat is the
    point ``seat_in_link`` of the link (the SDF frame ``ball_seat``) where the plant's
    ``body_poses`` put the link; the ball's velocity is its spatial velocity in the world
    (``body_spatial_velocities``); the swing plane is the vertical plane normal to the
    shoulder's axis, ``swing_axis_in_link`` turned with the link, and the flight angle is
    atan2(v·ẑ, v·ĥ) with ĥ = ẑ × â the plane's horizontal (+x for the m = 1 arm's −y axis).

    .. pydrake_system::

        name: ReleaseDetector
        input_ports:
        - contact_results
        - arm_state
        - body_poses
        - body_spatial_velocities
        output_ports:
        - release

    ``arm_state`` is the shoulder's [θ, θ̇]; ``body_poses`` and ``body_spatial_velocities``
    are the plant's output ports of those names, read at ``ball_body`` and ``link_body``.
    ``release`` is the state, laid out as ``ReleaseState`` [phase, t, θ, speed, flight
    angle, had contact]; use ``read(context)`` for a dict.
    """

    def __init__(self, *, ball_body, link_body, seat_in_link: np.ndarray, swing_axis_in_link,
                 period: float = 1e-3, release_distance: float = 0.05, deadline: float = 10.0):
        super().__init__()
        self.contact_results_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.arm_state_port = self.DeclareVectorInputPort("arm_state", 2)
        self.body_poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self.body_spatial_velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity.Zero()]))
        initial = ReleaseState(np.full(len(ReleaseState.get_fields()), np.nan))
        initial.phase, initial.had_contact = Release.SEATED, 0.0
        self._state = self.DeclareDiscreteState(initial[:])
        self.release_port = self.DeclareStateOutputPort("release", self._state)
        self._deadline = self.DeclareNumericParameter(BasicVector([deadline]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._ball, self._link = ball_body, link_body
        self.seat_in_link = np.asarray(seat_in_link, dtype=float).reshape(3)
        axis = np.asarray(swing_axis_in_link, dtype=float).reshape(3)
        self.swing_axis_in_link = axis / np.linalg.norm(axis)
        self.release_distance = release_distance

    def set_deadline(self, context, deadline: float) -> None:
        context.get_mutable_numeric_parameter(self._deadline).SetAtIndex(0, deadline)

    def seat_distance(self, context) -> float:
        """|p_WBall − p_WSeat| [m]: the ball's distance from its seat on the link, as posed."""
        return self._seat_distance(self.body_poses_port.Eval(context))

    def _seat_distance(self, poses) -> float:
        seat = poses[int(self._link)].multiply(self.seat_in_link)
        return float(np.linalg.norm(poses[int(self._ball)].translation() - seat))

    def flight_angle(self, context, v: np.ndarray) -> float:
        """The direction of v above the horizontal in the swing plane [rad]."""
        return self._flight_angle(self.body_poses_port.Eval(context), v)

    def _flight_angle(self, poses, v: np.ndarray) -> float:
        axis = poses[int(self._link)].rotation().multiply(self.swing_axis_in_link)
        horizontal = np.cross(_UP, axis)
        horizontal = horizontal / np.linalg.norm(horizontal)
        return float(np.arctan2(v[2], horizontal @ v))

    def _update(self, context, discrete_state):
        state = discrete_state.get_mutable_vector(self._state).get_mutable_value()
        if self.sample(state, context.get_time(), self.deadline(context),
                       PortReadings(self, context)):
            return EventStatus.ReachedTermination(self, NEVER_RELEASED)
        return EventStatus.Succeeded()

    def sample(self, state: np.ndarray, t: float, deadline: float, readings) -> bool:
        """One sample at time t [s]: updates ``state`` (a ``ReleaseState`` vector) in place
        from ``readings`` (``contact_results()``, ``arm_state()``, ``body_poses()``,
        ``body_spatial_velocities()``, each read only if needed: the plant's output ports, as
        ``PortReadings`` gives them). True if the ball never left the arm by the deadline
        (the simulation ends)."""
        if state[_PHASE] in _FINAL:
            return False
        touching = find_contact(readings.contact_results(), self._ball, self._link)
        if touching is not None and state[_PHASE] == _SEATED and state[_HAD_CONTACT] == 1.0 \
                and not t > deadline:
            return False  # seated and touched, as before: nothing changes (most samples)
        x = ReleaseState(state.copy())
        if touching is not None:
            x.phase, x.had_contact = Release.SEATED, 1.0
        elif x.had_contact and x.phase == Release.SEATED:
            q, _ = readings.arm_state()
            v = readings.body_spatial_velocities()[int(self._ball)].translational()
            x.phase = Release.LEAVING
            x.t, x.angle = t, q
            x.speed = np.linalg.norm(v)
            x.flight_angle = self._flight_angle(readings.body_poses(), v)
        if x.phase == Release.LEAVING and (self._seat_distance(readings.body_poses())
                                           > self.release_distance):
            x.phase = Release.RELEASED
        ended = False
        if x.phase == Release.LEAVING and t > deadline:
            x.phase = Release.RELEASED  # out of contact, though still near its seat
        if x.phase == Release.SEATED and t > deadline:
            x.phase = Release.NEVER
            ended = True
        state[:] = x[:]
        return ended

    def deadline(self, context) -> float:
        """The deadline parameter [s]: a ball still seated then is never released."""
        return context.get_numeric_parameter(self._deadline).GetAtIndex(0)

    def read(self, context) -> dict:
        x = ReleaseState(context.get_discrete_state(self._state).CopyToVector())
        return dict(phase=Release(int(x.phase)), t=x.t, angle=x.angle, speed=x.speed,
                    flight_angle=x.flight_angle)
