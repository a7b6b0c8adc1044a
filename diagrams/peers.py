"""Peers: what a practitioner would pick today for a task's c, as adapters onto the task interface.

Each peer is a well-kept library driven through ``systems.learners.protocols.Task`` as the
project's learners are (``diagrams.learn.learn``): ``task.begin(seed=s)`` once, and the library's
n-th evaluation is the attempt ``task.attempt(c, seed=s + n)``, so a peer sees the same seeds
and camera draws as a learner's session from s. Nothing here is a reimplementation:

* ``secant``: SciPy's ``root_scalar(method="secant")`` on e(c) (m = 1), from the model's
  command c_0 = Ŝ⁻¹(p_d) and c_0 + a tenth of the search box's half-width;
* ``brentq``: SciPy's ``brentq`` (bracketing) on e(c) over the search box (m = 1); its first two
  attempts are the box's ends, and a box whose ends do not bracket the root stops it
  ("no_bracket");
* ``hybr``: SciPy's ``root(method="hybr")`` (MINPACK's Powell hybrid: a finite-difference
  Jacobian, then Broyden updates) on e (m ≥ 2), in box units (c = c_0 + h (u − 1), from u = 1)
  with a difference step of ``FD_STEP`` of the box and a first step within the box;
* ``bo``: Bayesian optimisation (the ``bayesian-optimization`` package, ask/tell) of −‖e‖ over
  the search box (in box units, u = 1 the model's command), its Gaussian process's noise
  ``alpha`` set to σ² (the task's own σ), the model's command probed first;
* ``cma``: CMA-ES (``cma``) on ‖e‖ in box units, with its ``NoiseHandler`` (re-evaluations,
  each an attempt, and step-size control), m ≥ 2 (``cma`` needs two dimensions), from c_0.

The search box: c_0 ± h, h = |Ĵ(c_0)⁻¹| r (the commands the model says move p by the ``reach``
r, per component, in p's units), cut to the spec's ``command_bounds``. For a contextual task
(``begin`` gives a context: the incoming ball), every library optimises one constant
correction δ added to the model's own command for each context, c_n = Ŝ⁻¹(p_d; s_n) + δ (the
practitioner's "residual" trick), from δ = 0 over the box ±h.

An attempt that measured nothing (a missed plate, a dropped ball, a refused command) reaches
the library as a number: for the root finders, e = limit − p_d where the attempt bounds p (the
throw's ball seen above or below the plate: a bound on e), else ``MISS_ERROR`` in every
component; for ``bo`` and ``cma``, the cost ``2 ‖r‖`` (beyond any reading inside the box the
model expects). An attempt after which the task cannot go on (``final``: the juggle's ball
has left the paddle) ends the session. The budget stops the library: the objective raises
``BudgetSpent`` when the library asks for one attempt more, and the adapter catches it, so a
peer never makes more attempts than its budget. The libraries' own tolerances are set tiny, so
that, like the learners under the stop rule "never", a peer runs its budget unless its library
stops itself (a zero secant slope, no bracket, a converged CMA-ES): its ``stop_reason`` says so.

``run_peer(task, name, seed=s, max_attempts=N)`` returns a ``diagrams.learn.Session``: the
attempts' results in order (``analysis.shared.measures.true_misses`` and ``first_within`` work
on them), a ``SessionResult`` with each attempt's ``AttemptRecord`` (its ``rule`` the peer's
name), and ``times``: the seconds spent inside ``task.attempt`` and in the library's own work.
The libraries are imported when a peer runs: ``pip install '.[peers]'`` (scipy,
bayesian-optimization, cma); a missing one is a one-line ``ImportError`` naming the extra.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from typing import Any, Callable, Optional

import numpy as np

from diagrams.learn import Session, check_seeds, task_spec
from diagrams.seeds import check_seed
from systems.learners.protocols import Task, as_outcome
from systems.learners.sessions import AttemptRecord, SessionResult

MISS_ERROR = 10.0  # a root finder's e for an attempt that measured and bounded nothing [p's units]
FD_STEP = 0.02  # hybr's finite-difference step, as a fraction of the search box's half-width
SECANT_STEP = 0.1  # the secant's second point: c_0 + this fraction of the half-width
DEFAULT_REACH = 1.0  # the search box: the commands that move Ŝ by this much [p's units]
TINY = 1e-12  # the libraries' own tolerances: off, so the budget is what stops them


class BudgetSpent(Exception):
    """The library asked for an attempt beyond the budget."""


class TaskOver(Exception):
    """The task cannot go on (an attempt's outcome was ``final``)."""


def _need(module: str, extra: str = "peers"):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"the peer needs {module!r}: pip install '.[{extra}]'") from None


class Attempts:
    """The objective a library sees: its n-th evaluation is ``task.attempt(c, seed=seed + n)``.

    ``begin(seed=seed)`` is called here, once. x is what the library optimises: c itself, or
    for a contextual task the correction δ (c = Ŝ⁻¹(p_d; s) + δ at the current context s).
    ``outcome(x)`` makes the attempt (``BudgetSpent`` beyond ``budget``, ``TaskOver`` after a
    final one), ``error(x)`` gives e as a root finder takes it and ``cost(x)`` ‖e‖ as a
    minimiser takes it (a miss as the module's docstring says). ``results`` are the task's
    results, ``history`` their ``AttemptRecord``s; ``sim_s`` the seconds inside
    ``task.attempt``. ``wrap`` (tests) is applied to each objective before a library gets it.
    """

    def __init__(self, task: Task, *, seed: int, budget: int, rule: str, reach=DEFAULT_REACH,
                 on_attempt: Optional[Callable[[AttemptRecord, Any], None]] = None):
        self.task, self.seed, self.budget, self.rule = task, seed, budget, rule
        self.on_attempt = on_attempt
        self.p_d = np.asarray(task.p_d, dtype=float).reshape(-1)
        self.m = int(task.m)
        self.results: list = []
        self.history: list[AttemptRecord] = []
        self.sim_s = 0.0
        t0 = time.perf_counter()
        self.context = task.begin(seed=seed)
        self.sim_s += time.perf_counter() - t0
        self.residual = self.context is not None
        reach = np.broadcast_to(np.asarray(reach, dtype=float), self.p_d.shape)
        self.miss_cost = 2.0 * float(np.linalg.norm(reach))
        c0 = self.model_command()
        h = np.abs(np.linalg.inv(np.atleast_2d(task.model.J_hat(c0)))) @ reach
        self._last_model_c = c0
        self.x0 = np.zeros(self.m) if self.residual else c0
        lo, hi = self.x0 - h, self.x0 + h
        spec = task_spec(task)
        if not self.residual and spec is not None and spec.command_bounds is not None:
            scenario = getattr(task, "scenario", None)
            b_lo, b_hi = (np.asarray(b, dtype=float).reshape(-1) for b in spec.command_bounds(scenario))
            lo, hi = np.maximum(lo, b_lo), np.minimum(hi, b_hi)
        self.h, self.lo, self.hi = h, lo, hi

    def model_command(self) -> np.ndarray:
        """Ŝ⁻¹(p_d) (at the current context for a contextual task)."""
        if self.residual:
            self.task.model.set_context(self.context)
        return np.asarray(self.task.model.S_hat_inv(self.p_d), dtype=float).reshape(-1)

    def command(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=float).reshape(-1)
        if not self.residual:
            return x.copy()
        try:
            return self.model_command() + x
        except ValueError:  # the model cannot reach p_d from this ball: its nearest, as learn's do
            return self._last_model_c + x

    def outcome(self, x):
        n = len(self.results)
        if n >= self.budget:
            raise BudgetSpent
        c = self.command(x)
        if self.residual:
            self._last_model_c = c - np.asarray(x, dtype=float).reshape(-1)
        t0 = time.perf_counter()
        result = self.task.attempt(c.copy(), seed=self.seed + n)
        self.sim_s += time.perf_counter() - t0
        out = as_outcome(result)
        e = None if out.p is None else out.p - self.p_d
        record = AttemptRecord(n=n, c=c, p=out.p, e=e, delta=None, status=out.status,
                               rule=self.rule,
                               error_norm=None if e is None else float(np.max(np.abs(e))))
        self.results.append(result)
        self.history.append(record)
        if self.on_attempt is not None:
            self.on_attempt(record, result)
        if out.context is not None:
            self.context = out.context
        if out.final:
            raise TaskOver
        return out

    def error(self, x) -> np.ndarray:
        out = self.outcome(x)
        if out.p is not None:
            return out.p - self.p_d
        e = np.full(self.m, MISS_ERROR)
        if out.bounded:
            known = (out.sign != 0) & np.isfinite(out.limit)
            e[known] = out.limit[known] - self.p_d[known]
        return e

    def cost(self, x) -> float:
        out = self.outcome(x)
        return self.miss_cost if out.p is None else float(np.linalg.norm(out.p - self.p_d))


@dataclasses.dataclass(frozen=True)
class Peer:
    """A peer: its library call ``run(attempts, seed, wrap) -> stop_reason`` and the m it takes."""

    name: str
    library: str  # its module, as imported
    run: Callable[[Attempts, int, Callable], str]
    takes: Callable[[int], bool]
    what: str

    def check_installed(self) -> None:
        """ImportError (one line, naming the extra) unless the peer's library imports."""
        _need(self.library)


def _identity(f):
    return f


def _secant(a: Attempts, seed: int, wrap) -> str:
    optimize = _need("scipy.optimize")
    f = wrap(lambda c: float(a.error([c])[0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # "Tolerance of ... reached": a flat secant
        sol = optimize.root_scalar(f, method="secant", x0=float(a.x0[0]),
                                   x1=float(a.x0[0] + SECANT_STEP * a.h[0]),
                                   xtol=TINY, rtol=TINY, maxiter=10 * a.budget)
    return "converged" if sol.converged else f"library: {sol.flag}"


def _brentq(a: Attempts, seed: int, wrap) -> str:
    optimize = _need("scipy.optimize")
    f = wrap(lambda c: float(a.error([c])[0]))
    try:
        optimize.brentq(f, float(a.lo[0]), float(a.hi[0]), xtol=TINY, rtol=4 * np.finfo(float).eps,
                        maxiter=10 * a.budget)
    except ValueError as err:  # "f(a) and f(b) must have different signs"
        if "different signs" not in str(err):
            raise
        return "no_bracket"
    return "converged"


def _box_units(a: Attempts):
    """x of u (box units): x = x_0 + h (u − 1), so u = 1 is the model's command."""
    return lambda u: a.x0 + a.h * (np.asarray(u, dtype=float) - 1.0)


def _hybr(a: Attempts, seed: int, wrap) -> str:
    optimize = _need("scipy.optimize")
    x_of = _box_units(a)
    f = wrap(lambda u: a.error(x_of(u)))
    sol = optimize.root(f, np.ones(a.m), method="hybr",
                        options=dict(xtol=TINY, maxfev=100 * a.budget, eps=FD_STEP ** 2,
                                     factor=1.0))
    return "converged" if sol.success else f"library: {sol.message}"


def _bo(a: Attempts, seed: int, wrap) -> str:
    bayes_opt = _need("bayes_opt")
    keys = [f"u{i}" for i in range(a.m)]
    x_of = _box_units(a)
    u_lo, u_hi = 1.0 + (a.lo - a.x0) / a.h, 1.0 + (a.hi - a.x0) / a.h
    opt = bayes_opt.BayesianOptimization(f=None, pbounds={k: (float(lo), float(hi)) for k, lo, hi
                                                          in zip(keys, u_lo, u_hi)},
                                         random_state=seed, verbose=0, allow_duplicate_points=True)
    sigma = float(getattr(a.task, "sigma", 0.0))
    opt.set_gp_params(alpha=max(sigma ** 2, 1e-10))  # the readings' noise variance
    f = wrap(lambda u: -a.cost(x_of(u)))
    u = np.clip(np.ones(a.m), u_lo, u_hi)  # the model's command first
    while True:
        opt.register(params=np.asarray(u, dtype=float), target=f(u))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sklearn's ConvergenceWarning on a few points
            suggestion = opt.suggest()
        u = np.array([suggestion[k] for k in keys])


def _cma(a: Attempts, seed: int, wrap) -> str:
    cma = _need("cma")
    x_of = _box_units(a)
    u_lo, u_hi = 1.0 + (a.lo - a.x0) / a.h, 1.0 + (a.hi - a.x0) / a.h
    es = cma.CMAEvolutionStrategy(np.ones(a.m), 0.3, {
        "bounds": [list(u_lo), list(u_hi)], "seed": seed + 1, "verbose": -9,
        "tolfun": 0, "tolx": TINY, "tolfunhist": 0, "tolstagnation": 10 ** 9})
    nh = cma.NoiseHandler(es.N, maxevals=[1, 1, 30])
    f = wrap(lambda u: a.cost(x_of(u)))
    while not es.stop():
        X, fit = es.ask_and_eval(f, evaluations=nh.evaluations)
        es.tell(X, fit)
        es.sigma *= nh(X, fit, f, es.ask)
    return "library: " + ", ".join(f"{k}" for k in es.stop())


PEERS = {
    "secant": Peer("secant", "scipy.optimize", _secant, lambda m: m == 1,
                   "SciPy root_scalar(method='secant') on e"),
    "brentq": Peer("brentq", "scipy.optimize", _brentq, lambda m: m == 1,
                   "SciPy brentq (bracketing) on e over the search box"),
    "hybr": Peer("hybr", "scipy.optimize", _hybr, lambda m: m >= 2,
                 "SciPy root(method='hybr'): MINPACK's Powell hybrid on e"),
    "bo": Peer("bo", "bayes_opt", _bo, lambda m: m >= 1,
               "Bayesian optimisation of −‖e‖, GP noise alpha = σ²"),
    "cma": Peer("cma", "cma", _cma, lambda m: m >= 2,
                "CMA-ES on ‖e‖ with its NoiseHandler"),
}


def peers_for(m: int) -> list[str]:
    """The peers that take a task of m commands."""
    return [name for name, peer in PEERS.items() if peer.takes(m)]


def run_peer(task: Task, name: str, *, seed: int = 0, max_attempts: int, reach=DEFAULT_REACH,
             on_attempt: Optional[Callable[[AttemptRecord, Any], None]] = None,
             wrap: Callable = _identity) -> Session:
    """One session of the peer ``name`` (``PEERS``) on the task: ``begin(seed=seed)``, then its
    library's n-th evaluation is ``attempt(c, seed=seed + n)``, at most ``max_attempts`` of them.
    ``reach`` sets the search box (the module's docstring); ``on_attempt(record, result)`` is
    called as each attempt lands. The Session's ``result.stop_reason``: "budget", "final" (the
    task cannot go on), or the library's own stop ("converged", "no_bracket", "library: ...");
    its ``times``: ``{"attempts_s": inside task.attempt (and begin), "own_s": the rest}``.
    ValueError for an unknown peer or one that does not take the task's m."""
    if name not in PEERS:
        raise ValueError(f"unknown peer {name!r}; the peers are {', '.join(PEERS)}")
    peer = PEERS[name]
    if not peer.takes(int(task.m)):
        raise ValueError(f"the peer {name!r} does not take a task of m = {task.m}; "
                         f"for m = {task.m}: {', '.join(peers_for(int(task.m)))}")
    if isinstance(max_attempts, bool) or not isinstance(max_attempts, int) or max_attempts < 1:
        raise ValueError(f"max_attempts must be a positive integer, got {max_attempts!r}")
    check_seed(seed, "seed")
    check_seeds(seed, max_attempts)
    t0 = time.perf_counter()
    a = Attempts(task, seed=seed, budget=max_attempts, rule=name, reach=reach, on_attempt=on_attempt)
    try:
        stop = peer.run(a, seed, wrap)
    except BudgetSpent:
        stop = "budget"
    except TaskOver:
        stop = "final"
    wall = time.perf_counter() - t0
    result = SessionResult(method=name, tolerance=0.0, p_d=a.p_d.copy(), converged_at=None,
                           stop_reason=stop, history=a.history,
                           message=f"{peer.what}; {len(a.results)} attempts")
    session = Session(method=name, result=result, attempts=a.results)
    session.times = {"attempts_s": a.sim_s, "own_s": max(wall - a.sim_s, 0.0)}
    return session
