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
_FINAL = (float(Release.RELEASED), float(Release.NEVER))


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
        poses = self.body_poses_port.Eval(context)
        seat = poses[int(self._link)].multiply(self.seat_in_link)
        return float(np.linalg.norm(poses[int(self._ball)].translation() - seat))

    def flight_angle(self, context, v: np.ndarray) -> float:
        """The direction of v above the horizontal in the swing plane [rad]."""
        axis = self.body_poses_port.Eval(context)[int(self._link)].rotation().multiply(
            self.swing_axis_in_link)
        horizontal = np.cross(_UP, axis)
        horizontal = horizontal / np.linalg.norm(horizontal)
        return float(np.arctan2(v[2], horizontal @ v))

    def _update(self, context, discrete_state):
        s = discrete_state.get_mutable_vector(self._state)
        if s.GetAtIndex(_PHASE) in _FINAL:
            return EventStatus.Succeeded()
        x = ReleaseState(s.CopyToVector())
        touching = find_contact(self.contact_results_port.Eval(context), self._ball, self._link)
        if touching is not None:
            x.phase, x.had_contact = Release.SEATED, 1.0
        elif x.had_contact and x.phase == Release.SEATED:
            q, _ = self.arm_state_port.Eval(context)
            v = self.body_spatial_velocities_port.Eval(context)[int(self._ball)].translational()
            x.phase = Release.LEAVING
            x.t, x.angle = context.get_time(), q
            x.speed = np.linalg.norm(v)
            x.flight_angle = self.flight_angle(context, v)
        if x.phase == Release.LEAVING and self.seat_distance(context) > self.release_distance:
            x.phase = Release.RELEASED
        status = EventStatus.Succeeded()
        deadline = context.get_numeric_parameter(self._deadline).GetAtIndex(0)
        if x.phase == Release.LEAVING and context.get_time() > deadline:
            x.phase = Release.RELEASED  # out of contact, though still near its seat
        if x.phase == Release.SEATED and context.get_time() > deadline:
            x.phase = Release.NEVER
            status = EventStatus.ReachedTermination(self, "the ball never left the arm")
        s.SetFromVector(x[:])
        return status

    def read(self, context) -> dict:
        x = ReleaseState(context.get_discrete_state(self._state).CopyToVector())
        return dict(phase=Release(int(x.phase)), t=x.t, angle=x.angle, speed=x.speed,
                    flight_angle=x.flight_angle)
