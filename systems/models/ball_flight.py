"""The ball's flight from camera frames: a least-squares ballistic fit, free of Drake."""

from __future__ import annotations

import dataclasses

import numpy as np

from systems.models.juggle_model import GRAVITY, flight_time


@dataclasses.dataclass(frozen=True)
class Flight:
    """A ballistic flight: position p0 and velocity v0 at time t0, under gravity g (no drag)."""

    t0: float
    p0: np.ndarray
    v0: np.ndarray
    gravity: float = GRAVITY
    frames: int = 0  # how many frames the fit used

    def state_at(self, t: float) -> np.ndarray:
        """(position, velocity) at t, 6 numbers."""
        tau = t - self.t0
        a = np.array([0.0, 0.0, -self.gravity])
        return np.concatenate([self.p0 + self.v0 * tau + 0.5 * a * tau**2, self.v0 + a * tau])

    @property
    def apex(self) -> float:
        """The highest point of the centre [m] (the start, if the ball only falls)."""
        return float(self.p0[2] + max(self.v0[2], 0.0) ** 2 / (2 * self.gravity))

    def crossing_time(self, z_plane: float) -> float:
        """When the ball comes down through z = z_plane (NaN if it never does)."""
        return self.t0 + flight_time(self.p0[2] - z_plane, self.v0[2], self.gravity)


def fit_flight(times, positions, *, gravity: float = GRAVITY) -> Flight:
    """The ballistic flight that fits frames (times [s], positions N×3 [m]) in least squares.

    Gravity is known: each coordinate is a line in time once ½g(t − t0)² is added back to z, so
    the fit is linear; t0 is the last frame's time. Needs at least 2 frames (ValueError).
    """
    t = np.asarray(times, dtype=float).reshape(-1)
    xyz = np.asarray(positions, dtype=float).reshape(-1, 3)
    if t.size < 2 or xyz.shape[0] != t.size or not (np.all(np.isfinite(t)) and np.all(np.isfinite(xyz))):
        raise ValueError(f"a flight needs at least 2 finite frames, got {t.size}")
    t0 = float(t[-1])
    tau = t - t0
    y = xyz.copy()
    y[:, 2] += 0.5 * gravity * tau**2
    A = np.column_stack([np.ones_like(tau), tau])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return Flight(t0=t0, p0=coef[0], v0=coef[1], gravity=gravity, frames=int(t.size))
