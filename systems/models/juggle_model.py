"""The juggle's task model Ŝ(c; s), its inverse and the analytic Ĵ, free of Drake.

Names from the memo: command c, performance p. One hit:

- c = (v_p, α, β): the paddle's vertical velocity at impact [m/s] and its tilts about x and
  then y [rad], so its normal is n = R_x(α) R_y(β) ẑ = (sin β, −sin α cos β, cos α cos β);
- s = (x, y, z, v_x, v_y, v_z): the context, the incoming ball's state at impact [m, m/s]
  (set with ``set_context``: every hit starts from another ball);
- p = (h, x_l, y_l): the next apex of the ball's centre above the impact plane z_c, and where
  the ball next comes down through that plane, relative to the paddle's centre [m].

The model is the robot's belief: an ideal instantaneous impact with the assumed restitution
e, the paddle exactly at its commanded tilt and velocity (the ball's velocity relative to the
paddle, v_r = v − v_p ẑ, has its normal part reversed and scaled by e, its tangential part
kept: v' = v − (1 + e)(v_r·n) n), then ballistics without drag.
"""

from __future__ import annotations

from typing import Any

import numpy as np

GRAVITY = 9.81
# ``JuggleModel.J_belief``: what the model assumes and cannot know. Its restitution is a guess
# (a ball's restitution changes with the impact speed): ±0.1 about the assumed value; the
# paddle reaches its commanded velocity and tilts, through a servo: each within ±10 %.
SPREAD_RESTITUTION = 0.1
SPREAD_TRACKING = 0.1


def paddle_normal(alpha: float, beta: float) -> np.ndarray:
    """The paddle's unit normal for tilts α (about x) then β (about y)."""
    return np.array([np.sin(beta), -np.sin(alpha) * np.cos(beta), np.cos(alpha) * np.cos(beta)])


def _normal_derivatives(alpha: float, beta: float) -> tuple[np.ndarray, np.ndarray]:
    """∂n/∂α and ∂n/∂β."""
    sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
    return np.array([0.0, -ca * cb, -sa * cb]), np.array([cb, sa * sb, -ca * sb])


def ideal_impact(v: np.ndarray, v_paddle: float, n: np.ndarray, restitution: float) -> np.ndarray:
    """The ball's velocity after an ideal impact on a paddle moving up at v_paddle."""
    v_rel = np.asarray(v, dtype=float) - np.array([0.0, 0.0, v_paddle])
    return np.asarray(v, dtype=float) - (1.0 + restitution) * (v_rel @ n) * n


def flight_time(dz: float, vz: float, gravity: float = GRAVITY) -> float:
    """The time until a ball dz above the plane, rising at vz, comes down through it (NaN: never)."""
    disc = vz * vz + 2.0 * gravity * dz
    if disc < 0.0:
        return float("nan")
    return (vz + np.sqrt(disc)) / gravity


class JuggleModel:
    """Ŝ(c; s) → p, Ŝ⁻¹(p; s) → c and the analytic Ĵ(c; s) = ∂p/∂c, for the context last set.

    ``S_hat_inv`` raises ValueError where no hit gives p (an apex below the ball's height at
    impact, or a paddle that would have to tilt by more than ``max_tilt``).
    """

    m = 3

    def __init__(self, *, restitution: float, gravity: float = GRAVITY, max_tilt: float = 0.35,
                 context: Any = None) -> None:
        if not 0.0 < restitution <= 1.0:
            raise ValueError(f"restitution must be in (0, 1], got {restitution!r}")
        self.restitution, self.gravity, self.max_tilt = float(restitution), float(gravity), max_tilt
        self._s = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -3.0]) if context is None else None
        if context is not None:
            self.set_context(context)

    @property
    def context(self) -> np.ndarray:
        return self._s.copy()

    def set_context(self, s: Any) -> None:
        """s = the incoming ball's (x, y, z − z_c, v_x, v_y, v_z) at impact (z relative to the plane)."""
        s = np.asarray(s, dtype=float).reshape(-1)
        if s.shape != (6,) or not np.all(np.isfinite(s)):
            raise ValueError(f"a context is 6 finite numbers (position, velocity), got {s}")
        self._s = s.copy()

    def outgoing(self, c: Any) -> np.ndarray:
        """The ball's velocity after the hit c."""
        v_p, alpha, beta = np.asarray(c, dtype=float).reshape(3)
        return ideal_impact(self._s[3:], v_p, paddle_normal(alpha, beta), self.restitution)

    def _p_of(self, w: np.ndarray) -> tuple[np.ndarray, float]:
        x, y, dz = self._s[:3]
        g = self.gravity
        t = flight_time(dz, w[2], g)
        return np.array([dz + max(w[2], 0.0) ** 2 / (2 * g), x + w[0] * t, y + w[1] * t]), t

    def S_hat(self, c: Any) -> np.ndarray:
        return self._p_of(self.outgoing(c))[0]

    def S_hat_inv(self, p: Any) -> np.ndarray:
        h, x_l, y_l = np.asarray(p, dtype=float).reshape(3)
        x, y, dz = self._s[:3]
        v, g, e = self._s[3:], self.gravity, self.restitution
        if not h > max(dz, 0.0):
            raise ValueError(f"an apex of {h:.3f} m is not above the ball's height at impact")
        wz = np.sqrt(2 * g * (h - dz))
        t = flight_time(dz, wz, g)
        w = np.array([(x_l - x) / t, (y_l - y) / t, wz])
        dv = w - v
        n = dv / np.linalg.norm(dv)
        if n[2] <= 0.0:
            raise ValueError("the hit would need a paddle facing down")
        alpha, beta = np.arctan2(-n[1], n[2]), np.arcsin(np.clip(n[0], -1.0, 1.0))
        if max(abs(alpha), abs(beta)) > self.max_tilt:
            raise ValueError(f"the hit would need a tilt of {np.degrees(max(abs(alpha), abs(beta))):.1f}°, "
                             f"beyond {np.degrees(self.max_tilt):.1f}°")
        v_p = (w @ n + e * (v @ n)) / ((1 + e) * n[2])
        return np.array([v_p, alpha, beta])

    def J_hat(self, c: Any) -> np.ndarray:
        v_p, alpha, beta = np.asarray(c, dtype=float).reshape(3)
        v, e, g = self._s[3:], self.restitution, self.gravity
        n = paddle_normal(alpha, beta)
        n_a, n_b = _normal_derivatives(alpha, beta)
        v_rel = v - np.array([0.0, 0.0, v_p])
        k = v_rel @ n
        # ∂v'/∂c: v' = v − (1 + e)(v_r·n) n
        dw = np.column_stack([(1 + e) * n[2] * n,
                              -(1 + e) * ((v_rel @ n_a) * n + k * n_a),
                              -(1 + e) * ((v_rel @ n_b) * n + k * n_b)])
        w = v - (1 + e) * k * n
        dz = self._s[2]
        p, t = self._p_of(w)
        root = np.sqrt(w[2] ** 2 + 2 * g * dz)
        dt_dwz = (1 + w[2] / root) / g
        dp_dw = np.array([[0.0, 0.0, max(w[2], 0.0) / g],
                          [t, 0.0, w[0] * dt_dwz],
                          [0.0, t, w[1] * dt_dwz]])
        return dp_dw @ dw

    def J_belief(self, c: Any) -> tuple[np.ndarray, np.ndarray]:
        """What the model believes of the true J at c for the context last set
        (``DeclaresJBelief``, 3×3 each): the mean and standard deviation of J' over the
        model's own family, the restitution at e and e ± ``SPREAD_RESTITUTION`` (within
        (0, 1]) times a tracking gain of 1 and 1 ± ``SPREAD_TRACKING`` on every command
        (J' = Ĵ_e · gain: the paddle does a fraction more or less of what it was told)."""
        members = []
        for e in (self.restitution - SPREAD_RESTITUTION, self.restitution,
                  self.restitution + SPREAD_RESTITUTION):
            if not 0.0 < e <= 1.0:
                continue
            member = JuggleModel(restitution=e, gravity=self.gravity, max_tilt=self.max_tilt,
                                 context=self._s)
            J_e = member.J_hat(c)
            for gain in (1.0 - SPREAD_TRACKING, 1.0, 1.0 + SPREAD_TRACKING):
                members.append(gain * J_e)
        return np.mean(members, axis=0), np.std(members, axis=0)
