"""The toy task S(c): a Drake simulation of the launch, the camera's reading of the apex."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus
from pydrake.systems.primitives import AffineSystem

from tests.toy_task.scenario import ToyScenario, load_toy_scenario

COMMAND_LIMITS = (0.1, 20.0)  # launch speeds the launcher accepts [m/s]


class ToyModel:
    """Ŝ(c) = c²/2g, its inverse and Ĵ = c/g (the model's g)."""

    def __init__(self, gravity: float):
        self.g = gravity

    def S_hat(self, c):
        return np.atleast_1d(np.asarray(c, dtype=float) ** 2 / (2 * self.g))

    def S_hat_inv(self, p):
        p = np.atleast_1d(np.asarray(p, dtype=float))
        if np.any(p <= 0):
            raise ValueError(f"a height of {p[0]:g} m is out of reach")
        return np.sqrt(2 * self.g * p)

    def J_hat(self, c):
        return np.atleast_2d(np.asarray(c, dtype=float) / self.g)


def true_apex(scenario: ToyScenario, c: float) -> float:
    """The apex of the truth's flight in closed form (linear drag): the test's reference."""
    g, b = scenario.truth.gravity, scenario.truth.drag_rate
    v0 = scenario.truth.launch_gain * c
    if b == 0.0:
        return v0 * v0 / (2 * g)
    return v0 / b - g / b**2 * math.log1p(b * v0 / g)


@dataclasses.dataclass
class ToyResult:
    command: float
    status: str
    seed: int
    p: np.ndarray | None
    apex_true: float | None
    target: float
    final: bool = False
    context: None = None

    @property
    def error(self) -> float | None:
        return None if self.p is None else float(self.p[0] - self.target)

    def to_json(self) -> dict:
        return {"command": self.command, "status": self.status, "seed": self.seed,
                "height_m": None if self.p is None else float(self.p[0]),
                "height_true_m": self.apex_true, "error_m": self.error}


class ToyTask:
    """The toy as a task: m = 1, one launch an attempt."""

    task_name = "toy"
    m = 1

    def __init__(self, scenario: ToyScenario | None = None):
        self.scenario = load_toy_scenario() if scenario is None else scenario
        self.model = ToyModel(self.scenario.model.gravity)
        self.p_d = np.array([self.scenario.target.height])
        self.sigma = self.scenario.truth.camera_noise_sigma
        b, g = self.scenario.truth.drag_rate, self.scenario.truth.gravity
        # ẋ = A x + f0 for x = (z, v): ż = v, v̇ = −g − b v
        self.system = AffineSystem(A=[[0.0, 1.0], [0.0, -b]], B=np.zeros((2, 0)), f0=[0.0, -g],
                                   C=np.eye(2), D=np.zeros((2, 0)), y0=[0.0, 0.0])

    @staticmethod
    def _at_apex(context):
        x = context.get_continuous_state_vector().CopyToVector()
        return EventStatus.ReachedTermination(None, "apex") if x[1] <= 0.0 else EventStatus.DidNothing()

    def begin(self, *, seed: int):
        return None

    def simulate(self, c: float) -> float:
        """The apex of a launch at speed c, from Drake's integration of the flight: the step at
        which v turns negative, then back along the flow to v = 0 (a quadratic in the step)."""
        simulator = Simulator(self.system)  # a fresh one: no step size carried from the last launch
        simulator.get_mutable_integrator().set_target_accuracy(1e-10)
        simulator.set_monitor(self._at_apex)
        context = simulator.get_mutable_context()
        context.SetContinuousState([0.0, self.scenario.truth.launch_gain * c])
        simulator.Initialize()
        simulator.AdvanceTo(60.0)
        z, v = context.get_continuous_state_vector().CopyToVector()
        a = -self.scenario.truth.gravity - self.scenario.truth.drag_rate * v
        return float(z - v * v / (2 * a))  # back to v = 0 at the deceleration there

    def attempt(self, c, *, seed: int) -> ToyResult:
        c = np.atleast_1d(np.asarray(c, dtype=float))
        if c.shape != (1,):
            raise ValueError(f"c must hold one launch speed, got shape {c.shape}")
        speed = float(c[0])
        if not COMMAND_LIMITS[0] <= speed <= COMMAND_LIMITS[1]:
            return ToyResult(speed, "out_of_range", seed, None, None, float(self.p_d[0]))
        apex = self.simulate(speed)
        reading = apex + self.sigma * np.random.default_rng(seed).standard_normal()
        return ToyResult(speed, "ok", seed, np.array([reading]), apex, float(self.p_d[0]))
