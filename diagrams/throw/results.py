"""What a throw measured, and where it is written: ``ThrowResult`` (one throw's command and
outcome, SI units, with its JSON form) and ``AttemptLog`` (a JSON-lines file written as the throws
land, gzip-compressed when its name ends in ``.gz``, xz-compressed at its end when it ends in
``.xz``), read back by ``read_attempt_log``; a figure's JSON is written and read by
``write_json_file`` and ``read_json_file`` (xz-compressed when its name ends in ``.xz``). Free
of the diagram: the task fills a ThrowResult, the programs and scripts read it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from diagrams.logs import finite_or_none

# A throw's outcomes. "out_of_range": a command outside the robot's range, not simulated.
STATUSES = ("hit", "missed_plate", "never_released", "arm_failure", "out_of_range")

















@dataclasses.dataclass
class ThrowResult:
    """One throw: the command and what the diagram measured (SI units)."""

    command: float  # c, the throw's duration [s]
    status: str  # one of STATUSES
    seed: int
    target_height: float
    hit_height: float | None = None  # the camera's reading, with noise [m]
    hit_height_true: float | None = None  # where the ball really touched [m]
    release_angle: float | None = None  # link angle θ at release [rad]
    release_time: float | None = None  # after the swing began [s]
    release_speed: float | None = None  # [m/s]
    release_flight_angle: float | None = None  # the ball's direction above horizontal [rad]
    flight_time: float | None = None  # release to impact [s]
    message: str = ""
    # The arm's encoder rate θ̇ at release, from the logged [θ, θ̇] [rad/s] (None: no release):
    release_rate: float | None = None
    # A miss: the side of the plate the camera saw the ball pass, "above" or "below" (None:
    # beside it, or not a miss); then ``plate_span`` is the plate's (bottom, top) [m].
    miss_side: str | None = None
    plate_span: tuple[float, float] | None = None
    # The m = 2 task only (None for m = 1):
    azimuth: float | None = None  # ψ, the commanded azimuth [rad]
    target_lateral: float | None = None  # [m]
    hit_lateral: float | None = None  # the camera's lateral reading, with its own noise [m]
    hit_lateral_true: float | None = None  # [m]

    @property
    def error(self) -> float | None:
        """e = p − p_d (Eq. 16/18)."""
        return None if self.hit_height is None else self.hit_height - self.target_height

    @property
    def lateral_error(self) -> float | None:
        """The lateral component of e (m = 2)."""
        if self.hit_lateral is None or self.target_lateral is None:
            return None
        return self.hit_lateral - self.target_lateral

    @property
    def commands(self) -> np.ndarray:
        """The command vector: [c] (m = 1) or [c, ψ] (m = 2)."""
        return np.array([self.command] if self.azimuth is None else [self.command, self.azimuth])

    @property
    def p(self) -> np.ndarray | None:
        """The performance p as the learners read it (None unless the ball hit)."""
        if self.hit_height is None:
            return None
        if self.target_lateral is None:
            return np.array([self.hit_height])
        return None if self.hit_lateral is None else np.array([self.hit_height, self.hit_lateral])

    @property
    def p_limit(self) -> tuple[np.ndarray, np.ndarray] | None:
        """A miss as one-sided information, (limit, sign): p ≥ limit where sign = +1 (the ball
        passed above the plate's top), p ≤ limit where sign = −1 (below its bottom); NaN
        where a component says nothing. None unless the camera saw the side of a miss."""
        if self.miss_side is None or self.plate_span is None:
            return None
        bottom, top = self.plate_span
        limit, sign = (top, 1.0) if self.miss_side == "above" else (bottom, -1.0)
        if self.target_lateral is None:
            return np.array([limit]), np.array([sign])
        return np.array([limit, np.nan]), np.array([sign, 0.0])

    def to_json(self) -> dict:
        def deg(x):
            return None if x is None else math.degrees(x)
        return dict(command_ms=finite_or_none(self.command * 1e3), status=self.status,
                    seed=self.seed, hit_height_m=self.hit_height,
                    hit_height_true_m=self.hit_height_true,
                    target_height_m=self.target_height, error_m=self.error,
                    release_angle_deg=deg(self.release_angle),
                    release_time_ms=None if self.release_time is None else self.release_time * 1e3,
                    release_speed_mps=self.release_speed,
                    release_flight_angle_deg=deg(self.release_flight_angle),
                    flight_time_s=self.flight_time, message=self.message,
                    release_rate_dps=deg(self.release_rate), miss_side=self.miss_side,
                    **({} if self.target_lateral is None else dict(
                        azimuth_deg=deg(self.azimuth), hit_lateral_m=self.hit_lateral,
                        hit_lateral_true_m=self.hit_lateral_true,
                        target_lateral_m=self.target_lateral,
                        lateral_error_m=self.lateral_error)))










