"""The model of the two-command throw, Ŝ(c, ψ) (m = 2): the memo's ballistics in a yawed plane.

The arm turns about a vertical axis through the shoulder by the azimuth ψ before it swings,
so the memo's vertical throwing plane (Sec. 2, Eq. 3–4) is rotated about z by ψ. The model
believes what the m = 1 model believes (`systems.models.ballistic_model.ThrowModel`: the release at
the assumed link angle, v = L·θ̇_peak, gravity only), and that the ball stays in that plane.

Commands c = (c, ψ): the throw's duration [s] and the azimuth [rad], positive toward +y.
Performance p = (h, y): the hit's height and its lateral position on the plate's face [m],
in the shoulder frame (x toward the plate, z up).

Geometry, exact for a release point on the plane's radial line at a horizontal distance x_r
from the yaw axis: the plate is the plane x = X_p, so along the throwing direction the ball
flies a horizontal distance

    D(ψ) = X_p / cos ψ − x_r,

(D(0) = X_p − x_r, the m = 1 model's X) and hits at y = X_p tan ψ; its height is the m = 1
formula with D in place of X:

    h = z_r + D tan α − g D² / (2 v² cos² α),   v = L k / c.

So ψ moves the height too (a yawed throw flies farther and lands lower): Ĵ is upper
triangular, with ∂y/∂c = 0. The inverse is ψ = atan(y / X_p), then c from h at D(ψ).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from systems.models.ballistic_model import ThrowModel

MAX_AZIMUTH = np.radians(60.0)  # |ψ| the model accepts [rad]; the plate's face is far wider
# ``J_belief``: the yaw servo reaches its commanded ψ through an encoder whose scale the model
# takes as exact; it may be off by this fraction (a sideways slope ∂y/∂ψ wrong by as much).
SPREAD_AZIMUTH_SCALE = 0.1


@dataclasses.dataclass(frozen=True)
class ThrowModel2D:
    """Ŝ: (c [s], ψ [rad]) -> (hit height [m], hit lateral position [m]) at the plate."""

    plane: ThrowModel  # the m = 1 model of the throw in its own (yawed) plane

    @classmethod
    def from_lengths(cls, link_length: float, plate_x: float, **kwargs) -> "ThrowModel2D":
        return cls(ThrowModel(link_length=link_length, plate_x=plate_x, **kwargs))

    @property
    def plate_x(self) -> float:
        return self.plane.plate_x

    def _split(self, c) -> tuple[float, float]:
        c = np.asarray(c, dtype=float).reshape(-1)
        if c.shape != (2,) or not np.all(np.isfinite(c)):
            raise ValueError(f"a two-command throw needs (c, ψ), finite, got {c}")
        duration, psi = float(c[0]), float(c[1])
        if duration <= 0:
            raise ValueError(f"a throw duration must be positive, got {duration}")
        if abs(psi) > MAX_AZIMUTH:
            raise ValueError(f"the azimuth {np.degrees(psi):.1f}° is beyond "
                             f"±{np.degrees(MAX_AZIMUTH):.0f}°")
        return duration, psi

    def distance(self, psi: float) -> float:
        """D(ψ): horizontal flight distance in the throwing plane, release point to plate [m]."""
        xr, _ = self.plane.release_point
        return self.plate_x / np.cos(psi) - xr

    def _in_plane(self, psi: float) -> ThrowModel:
        """The m = 1 model whose X is D(ψ) (its plate moved to D(ψ) + x_r)."""
        if psi == 0.0:
            return self.plane  # bit-identical to the m = 1 model at ψ = 0
        return dataclasses.replace(self.plane, plate_x=self.plate_x / np.cos(psi))

    def S_hat(self, c) -> np.ndarray:
        duration, psi = self._split(c)
        h = float(self._in_plane(psi).S_hat(duration)[0])
        return np.array([h, self.plate_x * np.tan(psi)])

    def S_hat_inv(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise ValueError(f"a two-dimensional aim needs (height, lateral), finite, got {p}")
        psi = float(np.arctan2(p[1], self.plate_x))
        if abs(psi) > MAX_AZIMUTH:
            raise ValueError(f"the model cannot aim {p[1]:.3f} m sideways at {self.plate_x} m: "
                             f"that needs |ψ| > {np.degrees(MAX_AZIMUTH):.0f}°")
        duration = float(self._in_plane(psi).S_hat_inv(p[0])[0])
        return np.array([duration, psi])

    def J_hat(self, c) -> np.ndarray:
        """The analytic 2×2 model Jacobian ∂(h, y)/∂(c, ψ)."""
        duration, psi = self._split(c)
        plane = self.plane
        a, g = plane.flight_angle, plane.gravity
        D = self.distance(psi)
        v = plane.release_speed(duration)
        Lk = plane.link_length * plane.speed_factor()
        dh_dc = -g * D**2 * duration / (np.cos(a) ** 2 * Lk**2)
        dh_dD = np.tan(a) - g * D / (v**2 * np.cos(a) ** 2)
        dD_dpsi = self.plate_x * np.sin(psi) / np.cos(psi) ** 2
        dy_dpsi = self.plate_x / np.cos(psi) ** 2
        return np.array([[dh_dc, dh_dD * dD_dpsi], [0.0, dy_dpsi]])

    def J_belief(self, c) -> tuple[np.ndarray, np.ndarray]:
        """What the model believes of the true J (``DeclaresJBelief``, 2×2 each): the height's
        row is the m = 1 model's belief in its own plane (``ThrowModel.J_belief`` at D(ψ)),
        as a fraction of its Ĵ, on both entries (a wrong release changes how ψ's longer flight
        lowers the hit as much); ∂y/∂ψ is Ĵ's, uncertain by ``SPREAD_AZIMUTH_SCALE``; ∂y/∂c
        is 0 and the model is sure of it (the ball stays in its plane whatever its speed)."""
        duration, psi = self._split(c)
        J = self.J_hat(c)
        mean, std = self._in_plane(psi).J_belief(duration)
        ratio, relative = float(mean[0, 0]) / J[0, 0], float(std[0, 0]) / abs(J[0, 0])
        return (np.array([[ratio * J[0, 0], ratio * J[0, 1]], [0.0, J[1, 1]]]),
                np.array([[relative * abs(J[0, 0]), relative * abs(J[0, 1])],
                          [0.0, SPREAD_AZIMUTH_SCALE * abs(J[1, 1])]]))
