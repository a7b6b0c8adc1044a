"""diagrams.peers: each library's calls are the task's attempts, seeded as a session's; on
analytic tasks with a known root (noise-free) each peer reaches it; a miss reaches the library as
a bound or a penalty; the budget and a final attempt stop the library."""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

pytest.importorskip("scipy")
pytest.importorskip("bayes_opt")
pytest.importorskip("cma")

from diagrams.peers import PEERS, Attempts, BudgetSpent, peers_for, run_peer  # noqa: E402
from systems.learners.model_adapters import LinearModel  # noqa: E402


@dataclasses.dataclass
class Result:
    p: object
    status: str
    seed: int
    p_true: object = None
    p_limit: object = None
    context: object = None
    final: bool = False

    def to_json(self):
        return {"p": None if self.p is None else list(map(float, self.p)), "status": self.status,
                "seed": self.seed}


class Analytic:
    """p = J c + b + k (c − c_ref)² (component-wise; k = 0: linear), noise-free; the model
    Ŝ(c) = Ĵ c + b̂ is wrong (Ĵ ≠ J, b̂ ≠ b). Every attempt's seed is kept. A command with
    c_0 beyond ``miss_above`` measures nothing and bounds p from above by p_d."""

    def __init__(self, J, b, J_hat, b_hat, p_d, *, k=0.0, c_ref=0.0, miss_above=np.inf):
        self.J, self.b = np.atleast_2d(J).astype(float), np.asarray(b, dtype=float)
        self.k, self.c_ref = k, np.asarray(c_ref, dtype=float)
        self.m = self.J.shape[0]
        self.model = LinearModel(J_hat, b_hat)
        self.p_d = np.asarray(p_d, dtype=float)
        self.sigma = 0.0
        self.miss_above = miss_above
        self.seeds: list[int] = []
        self.begun: list[int] = []

    def S(self, c):
        return self.J @ c + self.b + self.k * (c - self.c_ref) ** 2

    def root(self):
        from scipy.optimize import fsolve
        return fsolve(lambda c: self.S(c) - self.p_d, self.model.S_hat_inv(self.p_d), xtol=1e-13)

    def begin(self, *, seed):
        self.begun.append(seed)
        return None

    def attempt(self, c, *, seed):
        c = np.asarray(c, dtype=float).reshape(-1)
        self.seeds.append(seed)
        if c[0] > self.miss_above:
            return Result(None, "miss", seed, p_limit=(self.p_d.copy(), -np.ones(self.m)))
        return Result(self.S(c), "ok", seed)


def one_d(**kw):  # J = 2, Ĵ = 3: the model overstates the slope by half; root c* = 1.35
    return Analytic([[2.0]], [0.1], [[3.0]], [0.0], [2.8], **kw)


def two_d(**kw):  # J coupled, Ĵ diagonal and 30 % off
    return Analytic([[1.0, 0.3], [-0.2, 1.5]], [0.05, -0.1], [[1.3, 0.0], [0.0, 1.1]], [0.0, 0.0],
                    [0.7, 0.4], **kw)


class Counting:
    """Wraps the objective a library sees, counting the calls that returned a value."""

    def __init__(self):
        self.calls = 0

    def __call__(self, f):
        def counted(x):
            value = f(x)
            self.calls += 1
            return value
        return counted


@pytest.mark.parametrize("name,budget", [("secant", 9), ("brentq", 9), ("bo", 9),
                                         ("hybr", 9), ("cma", 14)])
def test_the_librarys_calls_are_the_tasks_attempts_seeded_as_a_session(name, budget):
    task = one_d() if PEERS[name].takes(1) else two_d()
    counter = Counting()
    session = run_peer(task, name, seed=70, max_attempts=budget, reach=1.0, wrap=counter)
    n = len(session.attempts)
    assert counter.calls == n == len(task.seeds) == len(session.result.history)
    assert task.begun == [70] and task.seeds == list(range(70, 70 + n))
    assert [r.n for r in session.result.history] == list(range(n))
    assert n <= budget
    if session.result.stop_reason == "budget":
        assert n == budget
    assert session.times["attempts_s"] >= 0 and session.times["own_s"] >= 0


@pytest.mark.parametrize("name,budget", [("secant", 12), ("brentq", 12), ("bo", 14)])
@pytest.mark.parametrize("k", [0.0, 0.4])
def test_each_m1_peer_reaches_the_known_root(name, budget, k):
    task = one_d(k=k, c_ref=[1.0])
    root = task.root()
    session = run_peer(task, name, seed=0, max_attempts=budget, reach=2.0)  # a box around c*
    best = min(np.abs(r.c - root).max() for r in session.result.history)
    errors = [abs(r.e[0]) for r in session.result.history]
    assert best < (2e-2 if name == "bo" else 1e-6), (name, root, [r.c for r in session.result.history])
    assert min(errors) < (3e-2 if name == "bo" else 1e-6)


@pytest.mark.parametrize("name,budget", [("hybr", 12), ("cma", 80)])
def test_each_m2_peer_reaches_the_known_root(name, budget):
    task = two_d(k=0.2, c_ref=[0.5, 0.5])
    session = run_peer(task, name, seed=1, max_attempts=budget, reach=1.0)
    # (BO is not here: in 14 evaluations in 2-D its UCB explores the box, and its best stays the
    # model's own first command, 6 cm off; in 1-D it reaches the root, above)
    best = min(float(np.linalg.norm(r.e)) for r in session.result.history)
    assert best < {"hybr": 1e-6, "cma": 2e-2}[name], name


def test_a_box_that_does_not_bracket_the_root_stops_brentq_after_its_two_ends():
    task = one_d()  # Ŝ⁻¹(p_d) = 0.933, the box ±1/3 (reach 1): c* = 1.35 lies beyond it
    session = run_peer(task, "brentq", seed=0, max_attempts=12, reach=1.0)
    assert session.result.stop_reason == "no_bracket" and len(task.seeds) == 2
    np.testing.assert_allclose([r.c[0] for r in session.result.history], [0.6, 0.6 + 2 / 3])


def test_the_budget_stops_the_library_and_says_so():
    task = one_d(k=0.4, c_ref=[1.0])
    session = run_peer(task, "secant", seed=0, max_attempts=4, reach=2.0)
    assert len(task.seeds) == 4 and session.result.stop_reason == "budget"


def test_a_miss_reaches_a_root_finder_as_its_bound_and_a_minimiser_as_a_penalty():
    task = one_d(miss_above=1.0)
    a = Attempts(task, seed=5, budget=4, rule="secant", reach=1.0)
    np.testing.assert_allclose(a.error([0.5]), task.S(np.array([0.5])) - task.p_d)
    np.testing.assert_array_equal(a.error([1.5]), [0.0])  # the bound p ≤ p_d: e = limit − p_d
    assert a.cost([1.5]) == pytest.approx(2.0)  # 2 ‖reach‖
    assert [r.status for r in a.history] == ["ok", "miss", "miss"] and task.seeds == [5, 6, 7]
    a.cost([0.2])
    with pytest.raises(BudgetSpent):
        a.cost([0.2])
    assert len(task.seeds) == 4


def test_a_final_attempt_ends_the_session():
    task = two_d()
    attempt = task.attempt

    def final_on_third(c, *, seed):
        r = attempt(c, seed=seed)
        r.final = len(task.seeds) == 3
        return r

    task.attempt = final_on_third
    session = run_peer(task, "cma", seed=0, max_attempts=20, reach=1.0)
    assert len(session.attempts) == 3 and session.result.stop_reason == "final"


class Contextual(Analytic):
    """p = J (c − K s) + b, s a new context each attempt; the model knows K only roughly:
    Ŝ⁻¹(p_d; s) = Ĵ⁻¹(p_d − b̂) + K̂ s. The residual δ* = J⁻¹(p_d − b) − Ĵ⁻¹(p_d − b̂) holds for
    every s when K̂ = K."""

    def __init__(self):
        super().__init__([[1.0, 0.2], [0.0, 1.2]], [0.1, 0.0], [[1.3, 0.0], [0.0, 1.0]], [0.0, 0.0],
                         [0.5, 0.3])
        self.K = np.array([[0.5, 0.0], [0.0, -0.3]])
        self.s = None
        self.rng = np.random.default_rng(0)
        outer = self

        class Model(LinearModel):
            def set_context(self, s):
                self.s = np.asarray(s, dtype=float)

            def S_hat_inv(self, p):
                return super().S_hat_inv(p) + outer.K @ self.s

        self.model = Model(self.model.J, self.model.b)

    def begin(self, *, seed):
        super().begin(seed=seed)
        self.s = self.rng.normal(size=2)
        return self.s.copy()

    def attempt(self, c, *, seed):
        c = np.asarray(c, dtype=float)
        self.seeds.append(seed)
        p = self.J @ (c - self.K @ self.s) + self.b
        self.s = self.rng.normal(size=2)
        return Result(p, "ok", seed, context=self.s.copy())


def test_on_a_contextual_task_the_peer_learns_one_residual_on_the_models_command():
    task = Contextual()
    contexts = []
    inner = task.attempt

    def spy(c, *, seed):
        contexts.append(task.s.copy())
        return inner(c, seed=seed)

    task.attempt = spy
    session = run_peer(task, "hybr", seed=0, max_attempts=15, reach=1.0)
    delta_star = (np.linalg.solve(task.J, task.p_d - task.b)
                  - np.linalg.solve(task.model.J, task.p_d - task.model.b))
    for r, s in zip(session.result.history, contexts):  # c_n = Ŝ⁻¹(p_d; s_n) + δ_n
        task.model.set_context(s)
        assert np.all(np.isfinite(r.c - task.model.S_hat_inv(task.p_d)))
    # SciPy checks f(u_0)'s shape and MINPACK starts at u_0: attempts 0-2 are all δ = 0
    assert all(np.linalg.norm(r.e - session.result.history[0].e) < 1e-12
               for r in session.result.history[:3])
    n = min(range(len(contexts)), key=lambda i: float(np.linalg.norm(session.result.history[i].e)))
    best = session.result.history[n]
    task.model.set_context(contexts[n])
    np.testing.assert_allclose(best.c - task.model.S_hat_inv(task.p_d), delta_star, atol=1e-9)
    assert float(np.linalg.norm(best.e)) < 1e-9


def test_peers_by_m_and_the_refusals():
    assert peers_for(1) == ["secant", "brentq", "bo"]
    assert peers_for(2) == peers_for(3) == ["hybr", "bo", "cma"]
    with pytest.raises(ValueError, match="unknown peer 'newton'"):
        run_peer(one_d(), "newton", max_attempts=3)
    with pytest.raises(ValueError, match="does not take a task of m = 1"):
        run_peer(one_d(), "cma", max_attempts=3)
    with pytest.raises(ValueError, match="max_attempts"):
        run_peer(one_d(), "secant", max_attempts=0)


def test_a_missing_library_is_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "cma", None)
    with pytest.raises(ImportError, match=r"pip install '\.\[peers\]'"):
        run_peer(two_d(), "cma", max_attempts=3)
    with pytest.raises(ImportError, match=r"needs 'cma'"):
        PEERS["cma"].check_installed()
    PEERS["bo"].check_installed()  # installed: nothing raised
