"""The juggle's hit monitor: each bounce off the paddle, and the ball leaving its reach."""

from __future__ import annotations

import enum

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import EventStatus, LeafSystem

from systems.body_state import require_fields


class Juggle(enum.IntEnum):
    JUGGLING = 0
    LEFT = 1  # the ball fell below the paddle's reach: the juggle has ended


# The monitor's discrete state: the juggle's status, the hits counted, the last hit's frame
# time, and the true flight: the highest frame since that hit, and where the ball last came
# down through the impact plane (the first crossing after each hit; NaN before any), then the
# last frame [t, x, y, z, vx, vy, vz], then the ball's energy per unit mass over the impact
# plane, ½|v|² + g(z − z_plane) [J/kg], at the last frame before the last hit and at its frame.
HitState = namedview("HitState", ["status", "hits", "t_hit", "z_max", "t_cross", "x_cross",
                                  "y_cross", "t_prev", "x_prev", "y_prev", "z_prev", "vx_prev", "vy_prev",
                                  "vz_prev", "energy_in", "energy_out"])
_N = len(HitState.get_fields())


class HitMonitor(LeafSystem):
    """Counts the paddle's hits and ends the simulation when the ball leaves the paddle's reach.

    It samples the ball's true state every ``period`` seconds (the camera's frames; a bounce
    lasts about 5 ms, so a sampled contact result would miss most of them, but its effect
    cannot be missed): a hit is a frame at which the ball moves up (v_z > 0) within ``zone``
    metres above the impact plane, after a frame at which it moved down. The contact itself
    comes from the plant; nothing here changes the ball. Between hits the monitor keeps the
    truth of the flight: the highest frame since the last hit (within one frame of the apex,
    where v_z ≈ 0, so within g·T²/8 = 0.3 mm at 60 Hz) and the point where the ball's centre
    came down through the impact plane ``z_plane`` (interpolated between the frames on either
    side, or, when the bounce came between two frames above the plane, extrapolated from the
    last frame before it under gravity; the first crossing after a hit, kept through the next
    hit, so that it can be read after the bounce it led to). At each hit it keeps the ball's
    energy per unit mass over the impact plane at the frames either side of the bounce (what a
    check of the bounce's energy needs: the flight between a frame and the contact keeps it,
    but for drag). A ball whose
    centre falls ``reach`` below the impact plane has left: the status becomes LEFT and the
    monitor returns "reached termination", which ends the simulation.

    .. pydrake_system::

        name: HitMonitor
        input_ports:
        - ball_state
        output_ports:
        - hits

    ``ball_state`` is the ball's state as the plant gives it, read through ``state_view``
    (``systems.body_state.body_state_view``: ``x``, ``y``, ``z``, ``vx``, ``vy``, ``vz`` in the
    world); ``hits`` is ``HitState``.
    """

    def __init__(self, *, z_plane: float, reach: float, state_view, period: float = 1 / 60,
                 zone: float = 0.2, gravity: float = 9.81):
        super().__init__()
        require_fields(state_view, ("x", "y", "z", "vx", "vy", "vz"), "HitMonitor")
        self._view = state_view
        self.ball_state_port = self.DeclareVectorInputPort("ball_state", len(state_view.get_fields()))
        initial = HitState(np.full(_N, np.nan))
        initial.status, initial.hits = Juggle.JUGGLING, 0
        self._state = self.DeclareDiscreteState(initial[:])
        self.hits_port = self.DeclareStateOutputPort("hits", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.z_plane, self.reach, self.zone, self.period = z_plane, reach, zone, period
        self.gravity = gravity

    def _update(self, context, discrete_state):
        vector = discrete_state.get_mutable_vector(self._state)
        s = HitState(vector.CopyToVector())
        if s.status != Juggle.JUGGLING:
            return EventStatus.ReachedTermination(self, "the ball has left the paddle")
        ball = self._view(self.ball_state_port.Eval(context))
        t, x, y, z, vx, vy, vz = context.get_time(), ball.x, ball.y, ball.z, ball.vx, ball.vy, ball.vz
        first_since_hit = np.isnan(s.t_cross) or (np.isfinite(s.t_hit) and s.t_cross < s.t_hit)
        if np.isfinite(s.vz_prev) and s.vz_prev < 0 <= vz and z < self.z_plane + self.zone:
            if first_since_hit:  # the bounce came between frames: from the last one before it
                tau = (s.vz_prev + np.sqrt(max(s.vz_prev**2 + 2 * self.gravity * (s.z_prev - self.z_plane),
                                               0.0))) / self.gravity
                s.t_cross = s.t_prev + tau
                s.x_cross, s.y_cross = s.x_prev + s.vx_prev * tau, s.y_prev + s.vy_prev * tau
            s.hits += 1
            s.t_hit, s.z_max = t, z
            s.energy_in = self._energy(s.vx_prev, s.vy_prev, s.vz_prev, s.z_prev)
            s.energy_out = self._energy(vx, vy, vz, z)
            first_since_hit = False
        if np.isfinite(s.t_hit):
            s.z_max = max(s.z_max, z)
        if np.isfinite(s.z_prev) and s.z_prev >= self.z_plane > z and vz < 0 and first_since_hit:
            w = (s.z_prev - self.z_plane) / (s.z_prev - z)
            s.t_cross = s.t_prev + w * (t - s.t_prev)
            s.x_cross = s.x_prev + w * (x - s.x_prev)
            s.y_cross = s.y_prev + w * (y - s.y_prev)
        s.t_prev, s.x_prev, s.y_prev, s.z_prev = t, x, y, z
        s.vx_prev, s.vy_prev, s.vz_prev = vx, vy, vz
        left = z < self.z_plane - self.reach
        if left:
            s.status = Juggle.LEFT
        vector.SetFromVector(s[:])
        if left:
            return EventStatus.ReachedTermination(self, "the ball has left the paddle")
        return EventStatus.Succeeded()

    def _energy(self, vx, vy, vz, z) -> float:
        return 0.5 * (vx**2 + vy**2 + vz**2) + self.gravity * (z - self.z_plane)

    def read(self, context) -> dict:
        """The state as a dict (the status as ``Juggle``)."""
        s = HitState(context.get_discrete_state(self._state).CopyToVector())
        out = {f: float(getattr(s, f)) for f in HitState.get_fields()}
        out["status"], out["hits"] = Juggle(int(s.status)), int(s.hits)
        return out
