"""Modular learning (AI Memo 1006, Sec. 3), free of Drake.

The memo: "Instead of applying task-level learning to the system, learning can be applied to
each module independently. This modular learning approach can guarantee convergence in
certain cases where task-level learning actually degrades performance." Here the modules are
the two halves of the memo's model Ŝ (`systems.models.ballistic_model.ThrowModel`), each learned
from the sensor between them, the arm's encoders (θ, θ̇ at release):

* the arm module, c -> release (θ_r, ω_r): the link angle θ_r(c) and the "swing factor"
  s(c) = −ω_r(c)·c at release (ω_r = θ̇ < 0: the link swings toward smaller angles). The
  model believes θ_r = 135° and s = 15/8·|θ_end − θ_start| (the quintic's peak rate, for any
  c). Both are fitted from every throw's encoders, hits and misses, by locally weighted
  linear regression in c (a Gaussian kernel of width ``arm_bandwidth``), which falls back
  to the model's belief far from any throw (a weak prior, ``prior_weight``);
* the flight module, (θ_r, ω_r) -> p: the memo's gravity-only ballistics from a ball at the
  effective radius r on the ray θ_r + β (release point r(cos, sin)(θ_r + β)), leaving
  perpendicular to it at the speed r|ω_r|, i.e. at θ_r + β − 90° above the horizontal. The
  model believes r = link_length and β = 0 (then it is Ŝ bit for bit). r and β are physical
  (the seat's radius and angle off the link's axis, and a ball that leaves faster than the
  link point, e.g. rolling out of its hole); they are fitted from the hits (the camera's p)
  by a regularised Levenberg–Marquardt least squares (priors r ~ N(link_length, ``r_sd``²),
  β ~ N(0, ``beta_sd``²), readings of standard deviation ``sigma``; by default r alone, β = 0,
  ``fit_beta`` fits both), the hits weighted by a
  kernel of width ``flight_bandwidth`` around the command being predicted, so that what the
  two parameters cannot explain (drag, a release that depends on c) is absorbed locally.

The flight is fitted on the arm module's estimate of each throw's release, not on the raw
encoder angle: on the simulated robot the link angle at which the ball leaves the rim
jitters by about 0.5° from throw to throw while the ball's direction does not, and 0.5° is
about 10 cm at 5.75 m. The composed model is then consistent: Ŝ_mod(c_i) is what the fit
matched to p_i.

The composed model Ŝ_mod(c) = flight(arm(c)) is inverted by a grid scan of c and bisection
(Ŝ_mod need not be monotone: a motor-limited arm's s(c) falls at short c); of the roots the
one on a falling branch (dp/dc < 0, the model's branch) nearest the last measured command
is taken, and when p_d is out of Ŝ_mod's reach the command whose prediction is closest.
The next command is c_{n+1} = Ŝ_mod⁻¹(p_d) (rule "modular"). Nothing is an offset: after
the data, only θ_r, s, r and β change.

Names follow the memo: command c (throw duration, s), performance p (hit height, m), desired
performance p_d, error e = p − p_d. SI units. The `systems.learners.protocols.Learner` protocol, plus
``observe_attempt(c, result)`` (`systems.learners.protocols.AttemptObserver`: a throw's result carries
its release) and ``observe_release(c, angle, rate)`` for the encoders.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any, Optional

import numpy as np

from systems.learners.vectors import as_vector, check_finite
from systems.models.ballistic_model import ThrowModel

__all__ = ["ModularLearner", "FlightParameters", "flight_height", "ModularModel"]

CARRIED_HIT_WEIGHT = 0.1  # an old task's hits in the flight fit after carry_to


def flight_height(theta, omega, r, beta, *, plate_x: float, gravity: float = 9.81) -> np.ndarray:
    """The flight module: the hit height p [m] for releases at link angle θ [rad] and rate ω
    [rad/s], a ball at radius r [m] on the ray θ + β, leaving perpendicular to it at r|ω|
    (gravity only, the memo's Eq. 3–4). NaN where the ball cannot reach the plate forward.
    With β = 0 and r, θ, ω = link_length, 135°, −k/c it is ThrowModel.S_hat."""
    theta, omega = np.asarray(theta, dtype=float), np.asarray(omega, dtype=float)
    phi = theta + beta
    x_r, z_r = r * np.cos(phi), r * np.sin(phi)
    alpha = phi - np.pi / 2  # the flight angle above the horizontal
    v = r * np.abs(omega)
    X = plate_x - x_r
    with np.errstate(divide="ignore", invalid="ignore"):
        p = z_r + X * np.tan(alpha) - gravity * X**2 / (2 * v**2 * np.cos(alpha) ** 2)
    ok = (np.cos(alpha) > 1e-6) & (v > 0) & (X > 0)
    return np.where(ok, p, np.nan)


@dataclasses.dataclass(frozen=True)
class FlightParameters:
    """The flight module's physical parameters: radius r [m] and ray offset β [rad]."""

    r: float
    beta: float


@dataclasses.dataclass
class _Release:
    c: float
    theta: float
    swing: float  # s = −ω c [rad]


class ModularModel:
    """Ŝ_mod = flight ∘ arm, the model composed from the learned modules (a `TaskModel`,
    m = 1). Built by `ModularLearner` from its data; see the module docstring."""

    def __init__(self, learner: "ModularLearner") -> None:
        self._l = learner

    def arm(self, c: float) -> tuple[float, float]:
        """(θ_r [rad], ω_r [rad/s]) the arm module predicts at release for command c."""
        theta, swing = self._l.arm_fit(float(c))
        return theta, -swing / float(c)

    def flight(self, c: float) -> FlightParameters:
        """The flight parameters fitted around command c."""
        return self._l.flight_fit(float(c))

    def height(self, c: float) -> float:
        theta, omega = self.arm(c)
        q = self.flight(c)
        return float(flight_height(theta, omega, q.r, q.beta, plate_x=self._l.model.plate_x,
                                   gravity=self._l.model.gravity))

    def S_hat(self, c: Any) -> np.ndarray:
        return np.array([self.height(float(as_vector(c)[0]))])

    def J_hat(self, c: Any) -> np.ndarray:
        c = float(as_vector(c)[0])
        h = 1e-4 * c
        return np.array([[(self.height(c + h) - self.height(c - h)) / (2 * h)]])

    def S_hat_inv(self, p: Any, near: Optional[float] = None) -> np.ndarray:
        return np.array([self._l.invert(float(as_vector(p)[0]), near)[0]])


class ModularLearner:
    """Modular learning: the arm and flight modules of Ŝ learned from the encoders and the
    camera, and c_{n+1} = Ŝ_mod⁻¹(p_d) (see the module docstring).

    ``model`` stays the memo's ThrowModel (the session's "bound" step after a first miss
    uses it); ``composed`` is Ŝ_mod. c_0 = Ŝ⁻¹(p_d), as for the task-level learners.
    Options (keyword-only): ``arm_bandwidth`` and ``flight_bandwidth`` (the kernels' widths
    in c [s]), ``sigma`` (the camera noise the fit assumes [m]), ``r_sd`` [m] and
    ``beta_sd`` [rad] (the flight priors' widths), ``prior_weight`` (the model's belief in
    the arm fit, in units of one throw's weight), ``command_range`` (where Ŝ_mod⁻¹ looks
    [s]), ``fit_beta`` (True: r and β; the default fits r alone, β = 0).

    Why r alone and 10 ms kernels by default: on the simulated robot, the first hits of a
    session lie close together in c, so r and β are nearly collinear there, and a
    two-parameter fit through two hits near the top of S (the 0.40 m model's first hits)
    found β = −40°. Measured on a replay of the robot's S (`tests/throw/test_modular.py` has the
    analytic cases), 10 ms kernels took 3–4 throws (default scenario) and 8 (the 0.40 m
    model) to a true miss within 2 cm against 4 and 12 or more with 20/40 ms.
    """

    name = "modular"

    def __init__(self, model: ThrowModel, p_d: Any, *, arm_bandwidth: float = 0.01,
                 flight_bandwidth: float = 0.01, sigma: float = 0.01, r_sd: float = 0.1,
                 beta_sd: float = 0.2, prior_weight: float = 1e-4,
                 command_range: tuple[float, float] = (0.02, 2.0),
                 fit_beta: bool = False) -> None:
        self.model = model
        self.p_d = as_vector(p_d)
        if self.p_d.size != 1:
            raise ValueError("ModularLearner is for the m = 1 throwing task")
        if not (arm_bandwidth > 0 and flight_bandwidth > 0 and sigma > 0 and r_sd > 0
                and beta_sd > 0 and prior_weight > 0):
            raise ValueError("bandwidths, sigma, prior widths and prior_weight must be positive")
        if not 0 < command_range[0] < command_range[1]:
            raise ValueError(f"bad command_range {command_range}")
        self.arm_bandwidth, self.flight_bandwidth = arm_bandwidth, flight_bandwidth
        self.sigma, self.r_sd, self.beta_sd = sigma, r_sd, beta_sd
        self.prior_weight = prior_weight
        self.command_range = command_range
        self.fit_beta = fit_beta
        # The model's beliefs: θ_r = release angle, s = the quintic's peak rate times c.
        self.theta_model = math.radians(model.release_angle_deg)
        self.swing_model = model.speed_factor()
        self.releases: list[_Release] = []
        # (c, p, plate_x, weight): each hit with the plate distance it was thrown at and its
        # weight in the flight fit (1; carry_to lowers the old task's, see there)
        self.hits: list[tuple[float, float, float, float]] = []
        self.composed = ModularModel(self)
        self._cache: dict = {}
        self._last_c: Optional[float] = None
        self._proposed: Optional[np.ndarray] = None
        self._how = "root"
        self._carried = False  # set by carry_to: the first command comes from the modules
        self.last_rule = "model"
        self.last_clipped = False
        self.delta = None  # no fixed-model correction behind these commands

    # -- data ----------------------------------------------------------------------------
    def observe_attempt(self, c: Any, result: Any) -> None:
        """One attempt's full result (`systems.learners.protocols.AttemptObserver`): a result that carries
        the release as the encoders saw it (``release_angle`` [rad] and ``release_rate``
        [rad/s], as ``diagrams.throw.results.ThrowResult`` does) goes to `observe_release`; any
        other result teaches the arm module nothing."""
        angle = getattr(result, "release_angle", None)
        rate = getattr(result, "release_rate", None)
        if angle is not None and rate is not None:
            self.observe_release(c, angle, rate)

    def observe_release(self, c: Any, angle: Optional[float], rate: Optional[float]) -> None:
        """One throw's release as the encoders saw it: θ [rad], θ̇ [rad/s]; None: no release."""
        if angle is None or rate is None:
            return
        c = float(as_vector(c)[0])
        if not (math.isfinite(angle) and math.isfinite(rate) and rate < 0 and c > 0):
            return
        self.releases.append(_Release(c, float(angle), -float(rate) * c))
        self._changed()

    def observe(self, c: Any, e: Any) -> None:
        c, e = as_vector(c), as_vector(e)
        check_finite(c, e)
        self.hits.append((float(c[0]), float((self.p_d + e)[0]), float(self.model.plate_x), 1.0))
        self._last_c = float(c[0])
        self._changed()

    def _changed(self) -> None:
        self._cache = {}
        self._proposed = None

    # -- the arm module ------------------------------------------------------------------
    def arm_fit(self, c: float) -> tuple[float, float]:
        """The arm module at command c: (θ_r [rad], s = −ω_r c [rad]) by locally weighted linear
        regression on the releases, with the model's belief as a weak prior."""
        key = ("arm", c)
        if key not in self._cache:
            self._cache[key] = self._arm_uncached(c)
        return self._cache[key]

    def _arm_uncached(self, c: float) -> tuple[float, float]:
        if not self.releases:
            return self.theta_model, self.swing_model
        h = self.arm_bandwidth
        cs = np.array([x.c for x in self.releases])
        y = np.column_stack([[x.theta for x in self.releases], [x.swing for x in self.releases]])
        w = np.exp(-0.5 * ((cs - c) / h) ** 2)
        A = np.column_stack([np.ones_like(cs), cs - c])
        # Priors: the value toward the model's belief (weak), the slope toward 0 (a ridge a
        # hundred times stronger, so one throw moves the value, not the slope).
        P = np.diag([self.prior_weight, 100 * self.prior_weight * h**2])
        prior = np.array([[self.theta_model, self.swing_model], [0.0, 0.0]])
        coef = np.linalg.solve(A.T @ (w[:, None] * A) + P, A.T @ (w[:, None] * y) + P @ prior)
        return float(coef[0, 0]), float(coef[0, 1])

    # -- the flight module ---------------------------------------------------------------
    def flight_fit(self, c: float) -> FlightParameters:
        """The flight module around command c: r, β fitted to the hits weighted around c (the
        priors alone without hits)."""
        key = ("flight", c)
        if key not in self._cache:
            self._cache[key] = self._flight_uncached(c)
        return self._cache[key]

    def _hit_releases(self) -> tuple[np.ndarray, ...]:
        """(c_i, θ̂_i, ω̂_i, p_i, X_i, w_i) of the hits, the release from the arm module at c_i,
        X_i the plate distance of hit i and w_i its weight."""
        key = ("hits",)
        if key not in self._cache:
            cs = np.array([h[0] for h in self.hits])
            ps = np.array([h[1] for h in self.hits])
            xs = np.array([h[2] for h in self.hits])
            ws = np.array([h[3] for h in self.hits])
            arm = [self.composed.arm(c) for c in cs]
            th = np.array([a[0] for a in arm])
            om = np.array([a[1] for a in arm])
            self._cache[key] = (cs, th, om, ps, xs, ws)
        return self._cache[key]

    def _flight_uncached(self, c: float) -> FlightParameters:
        r0 = self.model.link_length
        if not self.hits:
            return FlightParameters(r0, 0.0)
        cs, th, om, ps, xs, ws = self._hit_releases()
        sw = np.sqrt(ws * np.exp(-0.5 * ((cs - c) / self.flight_bandwidth) ** 2)) / self.sigma
        kw = dict(plate_x=xs, gravity=self.model.gravity)
        n_q = 2 if self.fit_beta else 1
        sd = np.array([self.r_sd, self.beta_sd])[:n_q]
        mean = np.array([r0, 0.0])[:n_q]

        def residual(q: np.ndarray) -> np.ndarray:
            beta = q[1] if n_q == 2 else 0.0
            fit = sw * (flight_height(th, om, q[0], beta, **kw) - ps)
            return np.concatenate([fit, (q - mean) / sd])

        def cost(q: np.ndarray) -> float:
            res = residual(q)
            return float(res @ res) if np.all(np.isfinite(res)) else math.inf

        # Start from the global fit (all hits weighted alike), then Levenberg–Marquardt.
        q = mean.copy() if ("global",) not in self._cache else self._cache[("global",)].copy()
        f, lam = cost(q), 1e-3
        for _ in range(30):
            res = residual(q)
            J = np.empty((res.size, n_q))
            for j in range(n_q):
                dq = np.zeros(n_q)
                dq[j] = 1e-6 * max(abs(q[j]), 1e-2)
                J[:, j] = (residual(q + dq) - residual(q - dq)) / (2 * dq[j])
            if not (np.all(np.isfinite(J)) and np.all(np.isfinite(res))):
                break
            g, H = J.T @ res, J.T @ J
            while lam < 1e12:
                step = -np.linalg.solve(H + lam * np.diag(np.diag(H) + 1e-12), g)
                f_new = cost(q + step)
                if f_new < f:
                    q, f, lam = q + step, f_new, max(lam / 10, 1e-9)
                    break
                lam *= 10
            else:
                break
            if np.max(np.abs(step) / sd) < 1e-9:
                break
        return FlightParameters(float(q[0]), float(q[1]) if n_q == 2 else 0.0)

    # -- Ŝ_mod⁻¹ ---------------------------------------------------------------------------
    def invert(self, p: float, near: Optional[float] = None) -> tuple[float, str]:
        """Ŝ_mod⁻¹(p) as (c, how): a root of Ŝ_mod(c) = p on a falling branch nearest ``near``
        (default the last measured command) ("root"), any root ("root"), or the command of the
        closest prediction ("closest"). ValueError if Ŝ_mod predicts no hit anywhere."""
        lo, hi = self.command_range
        if near is None:
            near = self._last_c if self._last_c is not None else float(
                self.model.S_hat_inv(np.array([p]))[0]) if self._reachable(p) else math.sqrt(lo * hi)
        # A global fit to start each local one from.
        if self.hits and ("global",) not in self._cache:
            wide, self.flight_bandwidth = self.flight_bandwidth, math.inf
            try:
                q = self._flight_uncached(near)
            finally:
                self.flight_bandwidth = wide
            self._cache[("global",)] = np.array([q.r, q.beta][:2 if self.fit_beta else 1])
        grid = np.geomspace(lo, hi, 160)
        f = np.array([self.composed.height(c) - p for c in grid])
        roots = []
        for a, b, fa, fb in zip(grid[:-1], grid[1:], f[:-1], f[1:]):
            if np.isfinite(fa) and np.isfinite(fb) and fa * fb <= 0 and fa != fb:
                for _ in range(50):  # bisection to ~1e-15 relative
                    m = 0.5 * (a + b)
                    fm = self.composed.height(m) - p
                    if not np.isfinite(fm):
                        break
                    if fa * fm <= 0:
                        b, fb = m, fm
                    else:
                        a, fa = m, fm
                    if b - a < 1e-9 * m:
                        break
                roots.append((0.5 * (a + b), fb < fa))
        if roots:
            falling = [c for c, down in roots if down] or [c for c, _ in roots]
            return min(falling, key=lambda c: abs(math.log(c / near))), "root"
        ok = np.isfinite(f)
        if not np.any(ok):
            raise ValueError("the composed model predicts no hit for any command")
        return float(grid[ok][np.argmin(np.abs(f[ok]))]), "closest"

    def _reachable(self, p: float) -> bool:
        try:
            self.model.S_hat_inv(np.array([p]))
            return True
        except ValueError:
            return False

    # -- learner API ---------------------------------------------------------------------
    def carry_to(self, model: ThrowModel, p_d: Any, *,
                 old_weight: float = CARRIED_HIT_WEIGHT) -> "ModularLearner":
        """This learner for a related task (another target height, another plate distance
        in ``model``), carrying its modules: the arm's releases and the flight's hits (each
        with the plate distance it was thrown at), which do not depend on the target. Its
        first command is then Ŝ_mod⁻¹(p_d') with the new plate's flight, the root nearest
        the model's Ŝ'⁻¹(p_d'). The old task's hits keep ``old_weight`` of their weight in
        the flight fit: the one-parameter flight is not right everywhere (it absorbs drag and
        a release that depends on c near where it was fitted), so at the new target its
        own hits must soon outweigh them."""
        new = copy.copy(self)
        new.model, new.p_d = model, as_vector(p_d)
        if new.p_d.size != 1:
            raise ValueError("ModularLearner is for the m = 1 throwing task")
        if not 0 < old_weight <= 1:
            raise ValueError("old_weight must be in (0, 1]")
        new.releases = list(self.releases)
        new.hits = [(c, p, x, w * old_weight) for c, p, x, w in self.hits]
        new.composed = ModularModel(new)
        new._cache, new._proposed = {}, None
        new.theta_model = math.radians(model.release_angle_deg)
        new.swing_model = model.speed_factor()
        new._carried = bool(self.hits)
        # Of Ŝ_mod's roots for the new task, take the one nearest the model's own answer
        # Ŝ'⁻¹(p_d'), not the old task's last command (the old region may hold spurious roots).
        new._last_c = None
        return new

    def first_command(self) -> np.ndarray:
        """c_0 = Ŝ⁻¹(p_d), the memo's model (Ŝ_mod before any data is Ŝ); a carried learner
        with hits starts from Ŝ_mod⁻¹(p_d) instead."""
        self.last_clipped = False
        if self._carried:
            self._carried = False
            return self.next_command()
        self.last_rule = "model"
        self._proposed = as_vector(self.model.S_hat_inv(self.p_d))
        return self._proposed.copy()

    def next_command(self) -> np.ndarray:
        if self._proposed is None:
            c, how = self.invert(float(self.p_d[0]))
            self._proposed = np.array([c])
            self._how = how
        self.last_rule = "modular" if self._how == "root" else "modular_closest"
        self.last_clipped = False
        return self._proposed.copy()

    def parameters(self, c: Optional[float] = None) -> dict:
        """The learned modules at command c (default the last measured one, else c_0): the
        release angle [deg], rate [rad/s] and swing factor s = −ω c [rad], the flight's r [m]
        and β [deg], and how many releases and hits they come from."""
        if c is None:
            c = self._last_c if self._last_c is not None else float(
                self.model.S_hat_inv(self.p_d)[0])
        if self.hits and ("global",) not in self._cache:
            self.invert(float(self.p_d[0]))  # sets up the global start of the local fits
        theta, swing = self.arm_fit(c)
        q = self.flight_fit(c)
        return dict(c_ms=c * 1e3, release_angle_deg=math.degrees(theta),
                    release_rate_rad_s=-swing / c, swing_factor_rad=swing, r_m=q.r,
                    beta_deg=math.degrees(q.beta), releases=len(self.releases),
                    hits=len(self.hits))
