"""The memo's model of the throwing task, Ŝ and Ŝ⁻¹ (AI Memo 1006, Sec. 2, Eq. 3–4).

The model is what the robot *believes*: gravity-only ballistics from a release at the
assumed link angle (135°, so the ball leaves 45° upward toward the target), the link
kinematics (release speed v = L·θ̇), and the quintic trajectory's peak velocity
(θ̇_peak = 15/8 · |θ_end − θ_start| / c, reached at mid-swing).

Names follow the paper: command c (the throw's duration, s), performance p (the ball's
height where it hits the plate, m, relative to the shoulder), model Jacobian J_hat (Ĵ).
Commands and performances are 1-D arrays (m = 1 for ball throwing) so the learners in
`systems.learners` can use this model through its vector interface.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from systems.models.swing import END_ANGLE_DEG, QUINTIC_PEAK_VELOCITY, START_ANGLE_DEG, quintic

# What the model assumes and cannot know, as ranges for ``ThrowModel.J_belief`` (its own
# family of models, never the simulated truth): the ball leaves the link at mid-swing (135°,
# the quintic's peak speed), but it leaves through contact as the arm slows, so anywhere from
# 135° down to 115° (the quintic's speed there is 0.90 of its peak); and the arm follows the
# quintic exactly, so the release speed scales as 1/c, while a servo that lags or a motor at
# its speed limit loses part of a shorter throw's extra speed: v ∝ c^(−κ) with κ anywhere from
# 0 (a saturated arm, whose speed does not depend on c) to 1 (the model's perfect tracking).
SPREAD_RELEASE_ANGLES_DEG = (115.0, 120.0, 125.0, 130.0, 135.0)
SPREAD_TRACKING_EXPONENTS = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclasses.dataclass(frozen=True)
class ThrowModel:
    """Ŝ: command c (throw duration, s) -> performance p (hit height at the plate, m).

    All lengths are in the shoulder frame: x toward the plate, z up.
    """

    link_length: float  # shoulder to ball centre, as the model believes [m]
    plate_x: float  # horizontal distance shoulder -> plate [m]
    release_angle_deg: float = 135.0  # link angle at release, as assumed [deg]
    start_angle_deg: float = START_ANGLE_DEG
    end_angle_deg: float = END_ANGLE_DEG
    gravity: float = 9.81

    # -- geometry of the assumed release --------------------------------------
    @property
    def release_point(self) -> tuple[float, float]:
        th = np.radians(self.release_angle_deg)
        return self.link_length * np.cos(th), self.link_length * np.sin(th)

    @property
    def flight_angle(self) -> float:
        """Direction of the release velocity above the horizontal [rad] (45° at 135°)."""
        # The link swings toward smaller angles, so the tip moves at θ − 90°.
        return np.radians(self.release_angle_deg) - np.pi / 2

    def _flight(self) -> tuple[float, float, float]:
        """(X, z_r, α): the plate's distance from the release point, the release height
        and the flight angle."""
        xr, zr = self.release_point
        return self.plate_x - xr, zr, self.flight_angle

    def speed_factor(self) -> float:
        """k such that the release speed is v = L·k / c."""
        sweep = np.radians(abs(self.end_angle_deg - self.start_angle_deg))
        return QUINTIC_PEAK_VELOCITY * sweep

    def release_speed(self, c: float) -> float:
        return self.link_length * self.speed_factor() / c

    # -- Ŝ, Ŝ⁻¹, Ĵ --------------------------------------------------------------
    @staticmethod
    def _command(c) -> np.ndarray:
        c = np.atleast_1d(np.asarray(c, dtype=float))
        if not np.all(c > 0):
            raise ValueError(f"a throw duration must be positive, got {c}")
        return c

    def S_hat(self, c: np.ndarray) -> np.ndarray:
        """Eq. 3–4: predicted hit height for throw duration c."""
        c = self._command(c)
        X, zr, a = self._flight()
        v = self.release_speed(c)
        return zr + X * np.tan(a) - self.gravity * X**2 / (2 * v**2 * np.cos(a) ** 2)

    def S_hat_inv(self, p: np.ndarray) -> np.ndarray:
        """Eq. 2: the throw duration the model predicts will hit height p."""
        p = np.atleast_1d(np.asarray(p, dtype=float))
        X, zr, a = self._flight()
        rise = X * np.tan(a) - (p - zr)
        if np.any(~np.isfinite(p)) or np.any(rise <= 0):
            raise ValueError(
                f"the model cannot reach a height of {p} m at {self.plate_x} m: a "
                f"{np.degrees(a):.0f}° throw cannot hit above {zr + X * np.tan(a):.3f} m")
        v = np.sqrt(self.gravity * X**2 / (2 * np.cos(a) ** 2 * rise))
        return self.link_length * self.speed_factor() / v

    def J_hat(self, c: np.ndarray) -> np.ndarray:
        """Model Jacobian dp/dc at c, analytic (1×1)."""
        c = self._command(c)
        X, _, a = self._flight()
        Lk = self.link_length * self.speed_factor()
        return np.atleast_2d(-self.gravity * X**2 * c / (np.cos(a) ** 2 * Lk**2))

    def J_belief(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the model believes of the true J at c (``DeclaresJBelief``, 1×1 each): the mean
        and standard deviation of J' over the model's own family, every pair of a release
        angle of ``SPREAD_RELEASE_ANGLES_DEG`` (the release speed the quintic's at that angle)
        and a tracking exponent of ``SPREAD_TRACKING_EXPONENTS`` (dv/dc = −κ v/c), each
        member's slope J' = −κ g X² / (v² c cos² α) with its own release point X and flight
        angle α. On the paper model at c₀ = 137.9 ms: mean 0.41 Ĵ, standard deviation 0.30 |Ĵ|
        (J'/Ĵ from 0 to 1: the model's own Ĵ is the family's steepest member, perfect
        tracking)."""
        c = self._command(c)
        sweep = abs(self.end_angle_deg - self.start_angle_deg)
        slopes = []
        for angle in SPREAD_RELEASE_ANGLES_DEG:
            other = dataclasses.replace(self, release_angle_deg=angle)  # a member of the family
            s = abs(self.start_angle_deg - angle) / sweep  # the quintic's phase at release
            fraction = quintic(s)[1] / QUINTIC_PEAK_VELOCITY
            X, _, a = other._flight()
            v = other.release_speed(float(c[0])) * fraction
            for kappa in SPREAD_TRACKING_EXPONENTS:
                slopes.append(-kappa * self.gravity * X**2 / (v**2 * float(c[0]) * np.cos(a) ** 2))
        return np.array([[float(np.mean(slopes))]]), np.array([[float(np.std(slopes))]])
