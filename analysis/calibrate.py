"""System identification: fit the simulated robot's physical parameters to the memo's numbers.

    python -m analysis.calibrate --target paper          # writes diagrams/scenarios/paper.yaml
    python -m analysis.calibrate --target paper-system   # writes diagrams/scenarios/paper-system.yaml
    python -m analysis.calibrate --target paper --quick --out out/smoke.yaml   # a smoke fit

``--quick`` (a coarse step and two evaluations, unless ``--max-evaluations`` says otherwise)
writes only the ``--out`` it is given, never a file in ``diagrams/scenarios/``: the package's
fitted scenarios are replaced only by a full fit asked for by its ``--target``.

The model's beliefs (Ŝ⁻¹, Î) stay as the memo states them; only the *truth* of the robot is
fitted, by least squares (scipy.optimize.least_squares) over simulated, noise-free throws.
Nothing is added to any result. The fitted parameters are

- ``servo.kp``: the servo's position gain (a low-bandwidth servo lags a fast trajectory more);
- ``truth.link_inertia``: the link's true inertia, which the feedforward Î underestimates;
- ``truth.motor_no_load_speed``: the motor's back-EMF, fitted as 1/ω0 (0 = none).

Targets (AI Memo 1006, Sec. 2.1–2.2), with c0 = Ŝ⁻¹(p_d) ≈ 138 ms:

- ``paper``: the learning. e(c0) = +28 cm, and a slope over c0 … c0 + 10 ms of
  0.31·Ĵ, so that the eigenvalue of I − Ĵ⁻¹J is 0.69.
- ``paper-system``: the system. e(c0) = +28 cm and a linear-fit slope J = −1.70 cm/ms over
  138 … 156 ms (the memo's Fig. 6), which puts zero error near 156 ms.

With ``--workers N`` (default: the machine's cores) or ``--dask ADDRESS`` the
finite-difference Jacobian's evaluations (one scenario per parameter) run at once, as one
batch (``diagrams.batch.run_many``, through least_squares' ``workers``), and a lone
evaluation's throws run as one ``throw_many`` batch. The evaluations are printed in the
order least_squares asks for them, and the fit is the same with any number of workers.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import math
import sys

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from scipy.optimize import least_squares

from analysis.shared.convergence import linear_fit, true_heights
from analysis.shared.runner import add_worker_options, open_workers, scenario_input
from analysis.shared.throw_studies import QUICK_TIME_STEP
from diagrams.batch import Workers, run_many, throw_many
from diagrams.cli import OneLineParser, UsageError, int_in, positive_float, run_program
from diagrams.logs import finite_or_none
from diagrams.outputs import RunFiles, resolve, write_text
from diagrams.scenario_files import SCENARIO_DIR
from diagrams.throw.checks import check_commands, check_reach
from diagrams.throw.scenario import Scenario, load_scenario
from diagrams.throw.task import ThrowTask, model_of

PROG = "python -m analysis.calibrate"
DEFAULT_EVALUATIONS = 40
QUICK_EVALUATIONS = 2  # --quick: a smoke fit, unless --max-evaluations says otherwise

PAPER = dict(first_error=0.28, eigenvalue=0.69, J_system=-17.0)  # m, 1, m/s (−1.70 cm/ms)
PARAMETERS = ("servo.kp", "truth.link_inertia", "truth.inverse_no_load_speed")
LOWER = np.array([5.0, 0.020, 0.0])
UPPER = np.array([200.0, 0.080, 1 / 30.0])


def get(scenario: Scenario, name: str) -> float:
    if name == "truth.inverse_no_load_speed":
        w0 = scenario.truth.motor_no_load_speed
        return 0.0 if math.isinf(w0) else 1.0 / w0
    section, field = name.split(".")
    return getattr(getattr(scenario, section), field)


def with_parameters(base: Scenario, x) -> Scenario:
    s = dataclasses.replace(base, truth=dataclasses.replace(base.truth),
                            servo=dataclasses.replace(base.servo),
                            simulation=dataclasses.replace(base.simulation))
    kp, inertia, inv_w0 = (float(v) for v in x)
    s.servo.kp = kp
    s.truth.link_inertia = inertia
    s.truth.motor_no_load_speed = math.inf if inv_w0 <= 1e-9 else 1.0 / inv_w0
    s.truth.camera_noise_sigma = 0.0
    return s


@dataclasses.dataclass
class Measured:
    commands: list
    heights: list
    first_error: float
    slope: float  # m/s
    J_hat: float  # m/s, the model's slope at the middle of the slope's range


def measure(scenario: Scenario, target: str, *, task: ThrowTask | None = None,
            workers=1) -> Measured:
    """The target's quantities, noise-free: on ``task`` (a ThrowTask of the scenario) if
    given, else as one throw_many batch on ``workers`` (a count or a diagrams.batch.Workers)."""
    model = model_of(scenario)
    c0 = float(model.S_hat_inv(scenario.target.height)[0])  # as ThrowTask.c0
    if target == "paper":
        commands = [c0, c0 + 0.010]
    else:
        commands = [0.138, 0.147, 0.156]
    wanted = commands + ([] if commands[0] == c0 else [c0])
    if task is not None:
        heights = true_heights(task, wanted)
    else:
        heights = np.array([np.nan if r.hit_height_true is None else r.hit_height_true
                            for r in throw_many(scenario, wanted, [0] * len(wanted),
                                                workers=workers)])
    p, first = heights[:len(commands)], heights[-1] if commands[0] != c0 else heights[0]
    slope = linear_fit(commands, p)[0] if np.all(np.isfinite(p)) else np.nan
    J_hat = float(model.J_hat(np.mean(commands))[0, 0])
    return Measured(commands=list(commands), heights=[float(v) for v in p],
                    first_error=float(first - scenario.target.height), slope=float(slope),
                    J_hat=J_hat)


def _measure_job(task: ThrowTask, target: str) -> Measured:
    """A batch job (diagrams.batch.run_many): one evaluation, on a worker's task."""
    return measure(task.scenario, target, task=task)


def residuals(m: Measured, target: str) -> np.ndarray:
    """In cm and in cm/ms, so both weigh alike."""
    if not (np.isfinite(m.first_error) and np.isfinite(m.slope)):
        return np.array([1e3, 1e3])
    r_first = (m.first_error - PAPER["first_error"]) * 100
    if target == "paper":
        r_slope = (m.slope - (1 - PAPER["eigenvalue"]) * m.J_hat) * 0.1 * 10
    else:
        r_slope = (m.slope - PAPER["J_system"]) * 0.1 * 10
    return np.array([r_first, r_slope])


def calibrate(base: Scenario, target: str, *, max_evaluations: int, xtol: float = 1e-3,
              diff_step: float = 0.02, log=print, workers: Workers | int = 1):
    """least_squares' fit of PARAMETERS from base's; ``fit.measured`` holds every evaluation's
    Measured by x (``x.tobytes()``), so that the fit's own need not be thrown again."""
    x0 = np.clip([get(base, n) for n in PARAMETERS], LOWER, UPPER)
    landed: dict[bytes, Measured] = {}  # evaluations run ahead as a batch, by x
    measured: dict[bytes, Measured] = {}  # every evaluation, by x

    def f(x):
        key = np.asarray(x, dtype=float).tobytes()
        m = landed.pop(key, None)
        if m is None:
            m = measure(with_parameters(base, x), target, workers=workers)
        measured[key] = m
        r = residuals(m, target)
        log(json.dumps(dict(x=[float(v) for v in x],
                            first_error_cm=finite_or_none(m.first_error * 100),
                            slope_cm_per_ms=finite_or_none(m.slope * 0.1),
                            residuals=[finite_or_none(v) for v in r]), allow_nan=False))
        return r

    def batch_map(fun, xs):
        """least_squares' map for the Jacobian: every x measured at once, then fun(x) in
        order (each finds its measurement landed)."""
        xs = [np.array(x, dtype=float) for x in xs]
        for x, m in zip(xs, run_many(_measure_job, [(with_parameters(base, x), target)
                                                    for x in xs], workers=workers)):
            landed[x.tobytes()] = m
        return [fun(x) for x in xs]

    fit = least_squares(f, x0, bounds=(LOWER, UPPER), x_scale=UPPER - LOWER,
                        diff_step=diff_step, max_nfev=max_evaluations, xtol=xtol, ftol=1e-3,
                        workers=batch_map)
    fit.measured = measured
    return fit


def write_scenario(base: Scenario, x, target: str, m: Measured, fit, path, command: str) -> None:
    s = with_parameters(base, x)
    s.truth.camera_noise_sigma = base.truth.camera_noise_sigma
    s.name = target
    header = [
        f"# The `{target}` scenario, fitted by",
        f"#   {command}",
        f"# on {datetime.date.today().isoformat()}: least squares over noise-free simulated throws",
        f"# ({fit.nfev} evaluations, status {fit.status}: {fit.message}).",
        f"# Fitted: servo.kp = {x[0]:.4g}, truth.link_inertia = {x[1]:.4g} kg m^2, "
        f"truth.motor_no_load_speed = {s.truth.motor_no_load_speed:.4g} rad/s.",
        f"# Measured at the fit: e(c0) = {m.first_error * 100:+.1f} cm, slope "
        f"{m.slope * 0.1:.2f} cm/ms over {', '.join(f'{c * 1e3:.1f}' for c in m.commands)} ms,",
        f"# model slope J_hat = {m.J_hat * 0.1:.2f} cm/ms there. Every other value is the default.",
    ]
    write_text(path, "\n".join(header) + "\ntask: throw  # whose scenario this is: diagrams.throw's family\n"
               + yaml_dump_typed(s))


def _main(argv) -> int:
    parser = OneLineParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("--target", choices=["paper", "paper-system"], required=True)
    parser.add_argument("--start", help="scenario to start from (default: the default, paper.yaml)")
    parser.add_argument("--max-evaluations", type=int_in(1, 1000), default=None,
                        help=f"least_squares' budget (default {DEFAULT_EVALUATIONS}; --quick "
                             f"{QUICK_EVALUATIONS})")
    parser.add_argument("--out", help="where to write the fitted scenario (default "
                        "diagrams/scenarios/TARGET.yaml; with --quick, required and outside "
                        "diagrams/scenarios/)")
    parser.add_argument("--xtol", type=positive_float, default=1e-3, help="least_squares' xtol")
    parser.add_argument("--diff-step", type=positive_float, default=0.02,
                        help="relative finite-difference step (wide: S is rough at ~1 cm)")
    parser.add_argument("--quick", action="store_true",
                        help=f"a smoke fit: a coarse step and {QUICK_EVALUATIONS} evaluations")
    add_worker_options(parser)
    args = parser.parse_args(argv)
    files = RunFiles()
    if args.start is not None:  # (the default start, paper.yaml, is what --target paper refits)
        scenario_input(files, args.start, "--start", task="throw")
    base = load_scenario(args.start)
    try:  # before the first throw: the memo's m = 1 task, its target in the model's reach
        check_commands(base, (1,), PROG)
        check_reach(base)
    except ValueError as e:
        raise UsageError(f"cannot calibrate {base.name}: {e}") from None
    if args.quick:
        # A smoke fit never replaces the package's fitted scenarios (the home of its numbers).
        if args.out is None:
            raise UsageError(f"--quick writes a smoke fit: give --out FILE (it does not replace "
                             f"diagrams/scenarios/{args.target}.yaml)")
        if resolve(args.out).parent == resolve(SCENARIO_DIR):
            raise UsageError(f"--quick writes a smoke fit, not a scenario of the package: "
                             f"--out {args.out} is in diagrams/scenarios/")
    out = files.output(SCENARIO_DIR / f"{args.target}.yaml" if args.out is None else args.out,
                       "--out")
    time_step = base.simulation.time_step
    if args.max_evaluations is None:
        args.max_evaluations = QUICK_EVALUATIONS if args.quick else DEFAULT_EVALUATIONS
    if args.quick:
        base.simulation.time_step = QUICK_TIME_STEP
    try:
        with open_workers(args) as workers:
            fit = calibrate(base, args.target, max_evaluations=args.max_evaluations,
                            xtol=args.xtol, diff_step=args.diff_step,
                            log=lambda line: print(line, flush=True), workers=workers)
            # The fit's x was an evaluation: its throws are not made again (they are
            # deterministic); measured afresh only if least_squares returned another x.
            m = fit.measured.get(np.asarray(fit.x, dtype=float).tobytes())
            if m is None:
                m = measure(with_parameters(base, fit.x), args.target, workers=workers)
    except ValueError as e:  # e.g. the model cannot reach the target: no c0 to fit at
        raise UsageError(f"cannot calibrate {base.name}: {e}") from None
    base.simulation.time_step = time_step  # the written scenario keeps the start's step
    command = " ".join([PROG, *(sys.argv[1:] if argv is None else argv)])
    write_scenario(base, fit.x, args.target, m, fit, out, command)
    print(json.dumps(dict(target=args.target, x=fit.x.tolist(), parameters=PARAMETERS,
                          first_error_cm=finite_or_none(m.first_error * 100),
                          slope_cm_per_ms=finite_or_none(m.slope * 0.1),
                          J_hat_cm_per_ms=finite_or_none(m.J_hat * 0.1), written=str(out)),
                     allow_nan=False))
    return 0


def main(argv=None) -> int:
    return run_program(lambda: _main(argv), prog=PROG)


if __name__ == "__main__":
    sys.exit(main())
