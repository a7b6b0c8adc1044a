"""The paddle's stroke for one hit, planned from the estimated incoming ball, free of Drake.

``plan_stroke`` returns knots (times, positions, velocities) of the three joints [stroke, tilt_x,
tilt_y], for a cubic Hermite spline (``PiecewisePolynomial.CubicHermite``) that the servo's
TrajectorySource follows:

- the stroke: a quintic from the joint's current desired (q, q̇, q̈) to the impact, where it
  passes the impact height at the commanded velocity v_p with the acceleration
  ``impact_acceleration`` (< 0: decelerating, which Schaal, Sternad and Atkeson (1996) found
  stabilises the bounce), then a quintic back to rest at home (q = 0) over ``return_time``;
- each tilt: a quintic from its current desired state to the commanded tilt, reached
  ``tilt_lead`` before impact, then held.

The knots are ``step`` apart (and at the impact and the tilts' arrival exactly), so the
spline's position and velocity are the quintics' at each knot.
"""

from __future__ import annotations

import dataclasses

import numpy as np


def quintic(start, end, duration: float) -> np.ndarray:
    """Coefficients a0 … a5 of q(τ) = Σ a_k τ^k with q, q̇, q̈ = start at τ = 0 and end at duration."""
    q0, v0, a0 = start
    q1, v1, a1 = end
    T = float(duration)
    if not T > 0:
        raise ValueError(f"a quintic needs a positive duration, got {T}")
    M = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    rhs = np.array([q1 - (q0 + v0 * T + 0.5 * a0 * T**2), v1 - (v0 + a0 * T), a1 - a0])
    return np.concatenate([[q0, v0, 0.5 * a0], np.linalg.solve(M, rhs)])


def _eval(coef: np.ndarray, tau) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tau = np.asarray(tau, dtype=float)
    k = np.arange(6)
    q = sum(coef[i] * tau**i for i in k)
    v = sum(i * coef[i] * tau ** (i - 1) for i in k[1:])
    a = sum(i * (i - 1) * coef[i] * tau ** (i - 2) for i in k[2:])
    return q, v, a


@dataclasses.dataclass(frozen=True)
class Stroke:
    """A planned stroke: knot times [s], positions and velocities (3 × N) of the three joints."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    t_impact: float
    q_impact: float  # the stroke joint's position at impact [m]

    def state_at(self, t: float) -> np.ndarray:
        """(q, q̇) of the three joints at t by linear interpolation of the knots (for tests)."""
        return np.concatenate([[np.interp(t, self.times, row) for row in self.positions],
                               [np.interp(t, self.times, row) for row in self.velocities]])


def impact_height(c, ball_xy, radius: float) -> float:
    """The stroke joint's position at which a paddle tilted by c[1:] touches a ball centred at
    (x, y) on the impact plane (one radius above the surface at home): the tilted surface
    passes through its centre, so q = r − (r − n_x x − n_y y)/n_z."""
    _, alpha, beta = c
    n = np.array([np.sin(beta), -np.sin(alpha) * np.cos(beta), np.cos(alpha) * np.cos(beta)])
    x, y = ball_xy
    return float(radius - (radius - n[0] * x - n[1] * y) / n[2])


def plan_stroke(*, t_now: float, start, t_impact: float, c, ball_xy, radius: float,
                impact_acceleration: float, return_time: float, tilt_lead: float,
                min_stroke_time: float, step: float = 0.005) -> Stroke:
    """The stroke for the hit c = (v_p, α, β) of a ball expected on the impact plane at t_impact,
    at (x, y) = ball_xy. ``start`` is 3 × 3: each joint's desired (q, q̇, q̈) now. A ball due
    sooner than ``min_stroke_time`` gets a stroke that long (it will be late: an outcome)."""
    start = np.asarray(start, dtype=float).reshape(3, 3)
    v_p = float(c[0])
    T = max(t_impact - t_now, min_stroke_time)
    t_hit = t_now + T
    q_hit = impact_height(c, ball_xy, radius)
    up = quintic(start[0], (q_hit, v_p, impact_acceleration), T)
    back = quintic((q_hit, v_p, impact_acceleration), (0.0, 0.0, 0.0), return_time)
    T_tilt = max(T - tilt_lead, min(T, min_stroke_time))
    tilts = [quintic(start[i], (float(c[i]), 0.0, 0.0), T_tilt) for i in (1, 2)]
    t_end = t_hit + return_time
    times = np.unique(np.concatenate([np.arange(t_now, t_end, step), [t_hit, t_now + T_tilt, t_end]]))
    times = times[np.concatenate([[True], np.diff(times) > 1e-9])]
    q = np.zeros((3, times.size))
    v = np.zeros((3, times.size))
    tau = times - t_now
    first = tau <= T
    q[0, first], v[0, first], _ = _eval(up, tau[first])
    q[0, ~first], v[0, ~first], _ = _eval(back, tau[~first] - T)
    for row, coef in zip((1, 2), tilts):
        moving = tau <= T_tilt
        q[row, moving], v[row, moving], _ = _eval(coef, tau[moving])
        q[row, ~moving], v[row, ~moving] = c[row], 0.0
    # Rest at home after the return, tilts held: one more knot, so that the spline ends flat.
    times = np.append(times, t_end + 1.0)
    q = np.column_stack([q, q[:, -1]])
    v = np.column_stack([v, np.zeros(3)])
    q[0, -2:], v[0, -2:] = 0.0, 0.0
    return Stroke(times=times, positions=q, velocities=v, t_impact=t_hit, q_impact=q_hit)
