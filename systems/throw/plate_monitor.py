"""The plate's impact monitors: the force sensor and camera of AI Memo 1006, Sec. 2.

``PlateImpactMonitor`` samples them every frame (the sampled flight model, and the reference
path's continuous one at the plant's step); ``PlateContactWitness`` reads them where the
integrator finds the contact (the fast path's continuous flight). Both keep an ``ImpactState``
and read it out the same way (``ImpactReadings``)."""

from __future__ import annotations

import enum

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import (
    EventStatus,
    LeafSystem,
    UnrestrictedUpdateEvent,
    WitnessFunctionDirection,
)

from systems.body_state import require_fields
from systems.contacts import find_contact


class Impact(enum.IntEnum):
    FLYING = 0
    HIT = 1
    MISSED = 2


# The monitor's discrete state: the outcome, and the last free-flight camera frame.
# The lateral fields (y: the hit's position across the plate's face) come last.
ImpactState = namedview("ImpactState", ["status", "t_hit", "z_true", "z_measured", "contact_z",
                                        "t_prev", "x_prev", "z_prev", "vx_prev", "vz_prev",
                                        "y_true", "y_measured", "y_prev", "vy_prev"])


_FIELDS = ImpactState.get_fields()
_STATUS = _FIELDS.index("status")
# The last frame's places in the state, in the order of _FRAME_OF_BALL's fields after t.
_FRAME = [_FIELDS.index(f) for f in ("t_prev", "x_prev", "z_prev", "vx_prev", "vz_prev",
                                     "y_prev", "vy_prev")]
_FRAME_OF_BALL = ("x", "z", "vx", "vz", "y", "vy")
_FLYING = float(Impact.FLYING)
# How far short of the plate's face [m] the ball's leading point must be for the plate's
# contact to be impossible: the monitor then does not read the contact results (on the
# continuous model's reference path it samples at every 50 µs plant step, where reading them
# cost ≈ 0.3 s of a 3.7 s throw). A centimetre is ≈ 30 steps of the ball's flight at 7 m/s,
# and far beyond any contact margin (a point contact needs the geometries to overlap).
CONTACT_GATE = 0.01


class ImpactReadings:
    """What both plate monitors share: their sensors' ports and ``ImpactState``
    (``_declare_sensors``), a hit's readings (``_record_hit``), the heights and lateral
    positions carried to the plane where the ball touches the plate (x = face − r), and
    ``read``. Needs ``plate_face_x``, ``ball_radius``, ``gravity``, ``camera_sigma`` and
    ``lateral_sigma``."""

    def _declare_sensors(self, num_fields: int) -> None:
        """The ``ball_state`` and ``camera_noise`` inputs (and ``lateral_noise`` where
        ``lateral_sigma`` is given), the ``ImpactState`` (flying, its frame NaN) and its
        ``impact`` output."""
        self.ball_state_port = self.DeclareVectorInputPort("ball_state", num_fields)
        self.camera_noise_port = self.DeclareVectorInputPort("camera_noise", 1)
        self.lateral_noise_port = None
        if self.lateral_sigma is not None:
            self.lateral_noise_port = self.DeclareVectorInputPort("lateral_noise", 1)
        initial = ImpactState(np.full(len(ImpactState.get_fields()), np.nan))
        initial.status = Impact.FLYING
        self._state = self.DeclareDiscreteState(initial[:])
        self.impact_port = self.DeclareStateOutputPort("impact", self._state)

    def camera_draws(self, context) -> tuple[float, float | None]:
        """The camera's unit draws on the noise inputs (the lateral one None for m = 1)."""
        (n,) = self.camera_noise_port.Eval(context)
        n_y = None
        if self.lateral_noise_port is not None:
            (n_y,) = self.lateral_noise_port.Eval(context)
        return n, n_y

    def _record_hit(self, draws, x, touch) -> None:
        """x (an ``ImpactState``) a hit whose contact point is ``touch`` (world, m): z_true and
        y_true carried from the last frame to the plane of a touch (the contact point's where
        there is no frame, or it cannot be carried), contact_z, and the camera's readings with
        its noise (``draws``: a callable giving the unit draws, ``camera_draws``'s pair)."""
        z_true = y_true = np.nan
        if np.isfinite(x.t_prev):
            z_true = self.touch_height(x.x_prev, x.z_prev, x.vx_prev, x.vz_prev)
            y_true = self.touch_lateral(x.x_prev, x.y_prev, x.vx_prev, x.vy_prev)
        if not np.isfinite(z_true):
            z_true = touch[2]
        n, n_y = draws()
        x.status = Impact.HIT
        x.z_true = z_true
        x.z_measured = z_true + self.camera_sigma * n
        x.contact_z = touch[2]
        x.y_true = y_true if np.isfinite(y_true) else touch[1]
        if self.lateral_noise_port is not None:
            x.y_measured = x.y_true + self.lateral_sigma * n_y

    def touch_height(self, x: float, z: float, vx: float, vz: float) -> float:
        """Height of the ball's centre where it first touches the plate, from a free-flight frame."""
        if vx <= 0:
            return np.nan
        tau = (self.plate_face_x - self.ball_radius - x) / vx
        return z + vz * tau - 0.5 * self.gravity * tau**2

    def touch_lateral(self, x: float, y: float, vx: float, vy: float) -> float:
        """Lateral position of the ball's centre where it first touches the plate."""
        if vx <= 0:
            return np.nan
        return y + vy * (self.plate_face_x - self.ball_radius - x) / vx

    def read(self, context) -> dict:
        x = ImpactState(context.get_discrete_state(self._state).CopyToVector())
        crossing_z = np.nan
        if int(x.status) == Impact.MISSED and np.isfinite(x.t_prev):
            # Where the missed ball's centre crossed (or would have crossed, had the floor
            # not stopped it) the plane of a touch, from the camera's last frame.
            crossing_z = self.touch_height(x.x_prev, x.z_prev, x.vx_prev, x.vz_prev)
        return dict(status=Impact(int(x.status)), t=x.t_hit, z_true=x.z_true,
                    z_measured=x.z_measured, contact_z=x.contact_z, y_true=x.y_true,
                    y_measured=x.y_measured, crossing_z=crossing_z)


class PlateImpactMonitor(ImpactReadings, LeafSystem):
    """Detects the ball's first contact with the plate, records its height, and stops.

    Every ``period`` seconds (the camera's frame interval) it samples the plant's contact
    results and the ball's state. The force sensor's trigger is the first sample with a
    ball–plate contact. The camera measures the height at which the ball reached the plate
    by interpolating its last free-flight frame forward to the plane where the ball touches
    the plate (x = face − r, under gravity, within one frame), so the reading does not jump
    with the frame phase. The measurement adds camera noise σ·n, where n is a unit Gaussian
    sample on the ``camera_noise`` input (a seeded RandomSource in the diagram). A ball that
    passes the plate's plane without touching it, or falls below ``floor_z``, is a miss. On a
    hit or a miss the monitor returns "reached termination", which ends the simulation.

    The hit's lateral position y (across the plate's face) is interpolated the same way (in a
    straight line: no force acts sideways within a frame but the wind's drag). With
    ``lateral_sigma`` given (the m = 2 robot) the camera reads it too, with its own noise
    σ_y·n_y from a second unit Gaussian on the ``lateral_noise`` input; without it (m = 1),
    the port is absent and y_measured stays NaN.

    .. pydrake_system::

        name: PlateImpactMonitor
        input_ports:
        - contact_results
        - ball_state
        - camera_noise
        - lateral_noise (m = 2 only)
        output_ports:
        - impact

    ``ball_state`` is the ball's state as the plant gives it, read through ``state_view``
    (``systems.body_state.body_state_view``: the plant's own state names; the position
    ``x``, ``y``, ``z`` and velocity ``vx``, ``vy``, ``vz`` in the world).
    ``impact`` is the state, laid out as ``ImpactState`` (status, t_hit, z_true, z_measured,
    contact_z, then the last frame); use ``read(context)`` for a dict, which for a miss also
    gives ``crossing_z``: the height at which the ball crossed the plane of a touch, from the
    last frame under gravity (the side it passed the plate on; below the floor if it fell).
    """

    def __init__(self, *, ball_body, plate_body, state_view, plate_face_x: float,
                 ball_radius: float, camera_sigma: float, gravity: float = 9.81,
                 period: float = 1e-3, floor_z: float = -4.5, lateral_sigma: float | None = None):
        super().__init__()
        require_fields(state_view, ("x", "y", "z", "vx", "vy", "vz"), "PlateImpactMonitor")
        fields = state_view.get_fields()
        self._x, self._z = fields.index("x"), fields.index("z")
        self._frame_of_ball = [fields.index(f) for f in _FRAME_OF_BALL]
        self.contact_results_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self.lateral_sigma = lateral_sigma
        self._declare_sensors(len(fields))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._ball, self._plate = ball_body, plate_body
        self.plate_face_x, self.ball_radius = plate_face_x, ball_radius
        self.camera_sigma, self.gravity, self.floor_z = camera_sigma, gravity, floor_z

    def _update(self, context, discrete_state):
        state = discrete_state.get_mutable_vector(self._state).get_mutable_value()
        ended = self.sample(state, context.get_time(), self.ball_state_port.Eval(context),
                            lambda: self.contact_results_port.Eval(context),
                            lambda: self.camera_draws(context))
        if ended is None:
            return EventStatus.Succeeded()
        return EventStatus.ReachedTermination(self, ended)

    def sample(self, state: np.ndarray, t: float, ball_state, contact_results,
               draws) -> str | None:
        """One frame at time t [s]: updates ``state`` (an ``ImpactState`` vector) in place
        from the ball's state and the plant's contact results (``contact_results``: a callable
        giving them, read only where the ball is within ``CONTACT_GATE`` of the plate's face;
        ``draws``: a callable giving the camera's unit draws, read at a hit). None while the
        ball flies, else the message of the throw's end (the simulation ends)."""
        if state[_STATUS] != _FLYING:
            return "the throw has ended"
        far = ball_state[self._x] + self.ball_radius < self.plate_face_x - CONTACT_GATE
        contact = None if far else find_contact(contact_results(), self._ball, self._plate)
        if contact is None and not (ball_state[self._x] > self.plate_face_x
                                    or ball_state[self._z] < self.floor_z):
            # In flight (the common case, every frame): keep this frame for the camera, its
            # fields read by their places (a namedview per frame costs more than the rest).
            state[_FRAME[0]] = t
            state[_FRAME[1:]] = ball_state[self._frame_of_ball]
            return None
        x = ImpactState(state.copy())
        if contact is not None:
            x.t_hit = t
            self._record_hit(draws, x, contact.contact_point())
            state[:] = x[:]
            return "the ball hit the plate"
        x.status = Impact.MISSED
        x.t_hit = t
        state[:] = x[:]
        return "the ball missed the plate"


class PlateContactWitness(ImpactReadings, LeafSystem):
    """The plate's force sensor and camera read at the contact itself, on a continuous plant.

    Where ``PlateImpactMonitor`` samples every frame, this monitor lets the integrator find
    the instants (witness functions, each isolated by the Simulator within its accuracy):
    the ball's first contact with the plate (its signed distance to the plate's collision
    box, ``plate_box``: the sphere's centre to the box, minus r), the ball's centre past the
    plate's face (x > face: it passed beside, above or below) and its fall below ``floor_z``.
    At the first of them it records the outcome in the same ``ImpactState`` as
    ``PlateImpactMonitor`` (its frame fields the ball's state at that instant) and returns
    "reached termination" with the same messages. A hit's z_true (and y_true) is the ball's
    centre carried from that instant to the plane of a touch (x = face − r) under gravity,
    a few microseconds at most for a hit on the face; contact_z is the plate's point
    nearest the ball's centre; the camera's noise is added as the sampled monitor adds it.
    A miss's crossing_z (``read``) is carried from the miss's instant the same way.

    .. pydrake_system::

        name: PlateContactWitness
        input_ports:
        - ball_state
        - camera_noise
        - lateral_noise (m = 2 only)
        output_ports:
        - impact

    ``plate_box`` is (p_WG, R_WG, half): the collision box's centre and orientation in the
    world and its half-extents [m] (``diagrams.throw.plant.plate_box``).
    """

    def __init__(self, *, state_view, plate_box, plate_face_x: float, ball_radius: float,
                 camera_sigma: float, gravity: float = 9.81, floor_z: float = -4.5,
                 lateral_sigma: float | None = None):
        super().__init__()
        require_fields(state_view, ("x", "y", "z", "vx", "vy", "vz"), "PlateContactWitness")
        fields = state_view.get_fields()
        self._position = [fields.index(f) for f in ("x", "y", "z")]
        self._x, self._z = self._position[0], self._position[2]
        self._frame_of_ball = [fields.index(f) for f in _FRAME_OF_BALL]
        self.lateral_sigma = lateral_sigma
        self._declare_sensors(len(fields))
        center, rotation, half = plate_box
        self._center = np.asarray(center, dtype=float).reshape(3)
        self._rotation = np.asarray(rotation, dtype=float).reshape(3, 3)
        self._half = np.asarray(half, dtype=float).reshape(3)
        self.plate_face_x, self.ball_radius = plate_face_x, ball_radius
        self.camera_sigma, self.gravity, self.floor_z = camera_sigma, gravity, floor_z
        down = WitnessFunctionDirection.kPositiveThenNonPositive
        self._witnesses = [
            self.MakeWitnessFunction("contact", down, self._distance_of,
                                     UnrestrictedUpdateEvent(self._ends("contact"))),
            self.MakeWitnessFunction("past the plate", down, self._before_face,
                                     UnrestrictedUpdateEvent(self._ends("past"))),
            self.MakeWitnessFunction("floor", down, self._above_floor,
                                     UnrestrictedUpdateEvent(self._ends("floor")))]

    def DoGetWitnessFunctions(self, context):
        return self._witnesses

    def distance(self, p) -> float:
        """The ball's signed distance to the plate's box [m] (−r with its centre inside)."""
        q = self._rotation.T @ (np.asarray(p) - self._center)
        outside = np.maximum(np.abs(q) - self._half, 0.0)
        return float(np.sqrt(outside.dot(outside))) - self.ball_radius

    def nearest_point(self, p) -> np.ndarray:
        """The plate's point nearest the ball's centre p, in the world [m]."""
        q = self._rotation.T @ (np.asarray(p) - self._center)
        return self._center + self._rotation @ np.clip(q, -self._half, self._half)

    def _distance_of(self, context) -> float:
        return self.distance(self.ball_state_port.Eval(context)[self._position])

    def _before_face(self, context) -> float:
        return self.plate_face_x - self.ball_state_port.Eval(context)[self._x]

    def _above_floor(self, context) -> float:
        return self.ball_state_port.Eval(context)[self._z] - self.floor_z

    def _ends(self, why: str):
        def callback(context, event, state):
            return self._end(context, state, why)
        return callback

    def _end(self, context, state, why: str):
        s = state.get_mutable_discrete_state().get_mutable_vector(int(self._state))
        if s.GetAtIndex(_STATUS) != _FLYING:  # another witness of the same instant ended it
            return EventStatus.ReachedTermination(self, "the throw has ended")
        ball = self.ball_state_port.Eval(context)
        t = context.get_time()
        values = s.CopyToVector()
        values[_FRAME[0]] = t  # the camera's frame at this instant
        values[_FRAME[1:]] = ball[self._frame_of_ball]
        x = ImpactState(values)
        p = ball[self._position]
        x.t_hit = t
        if why != "contact" and self.distance(p) > 0:
            x.status = Impact.MISSED
            s.SetFromVector(x[:])
            return EventStatus.ReachedTermination(self, "the ball missed the plate")
        # Its frame is this instant's.
        self._record_hit(lambda: self.camera_draws(context), x, self.nearest_point(p))
        s.SetFromVector(x[:])
        return EventStatus.ReachedTermination(self, "the ball hit the plate")
