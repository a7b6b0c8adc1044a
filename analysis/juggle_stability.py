"""Open-loop bouncing (Schaal, Sternad and Atkeson 1996): the paddle on a fixed
sinusoidal stroke, no planner and no learning, and the measured stability of the period-one
bounce against the paddle's acceleration at impact, beside the analytic prediction.

    python -m analysis.juggle_stability [--out docs/figures] [--bounces 24] [--quick]

The linearised bounce map (impact time t, outgoing speed u; paddle velocity v_p and acceleration
a at the fixed point's impact, restitution e, flight T = 2u/g; derived in the module's
``bounce_map``) is M = [[1, (1+e)/g], [(1+e)a, e² + (1+e)²a/g]]: det M = e², trace
1 + e² + (1+e)²a/g, so the bounce is stable for −2g(1+e²)/(1+e)² < a < 0 (the paddle
decelerating at impact), and its perturbations shrink by max|λ(M)| per bounce. The robot's e
is measured (a drop on the paddle at the fixed point's impact speed), not assumed.

For each a, the stroke q(t) = A sin(ω(t − T/2) + φ*) puts the fixed point's impact at phase φ*
(A ω cos φ* = v_p = u(1 − e)/(1 + e), −A ω² sin φ* = a) and the ball starts at rest 2 cm above
the fixed point's apex; the monitor's true apex of each bounce gives the deviation d_k, and the
decay per bounce of the envelope of its successive differences is the measured max|λ| (> 1:
unstable). The scenario's truth is
kept but for the tilt encoder offsets and drag (off: this is the vertical bounce the analysis
describes).
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.trajectories import PiecewisePolynomial

from analysis.shared.runner import run_figure, save_png, study_parser
from diagrams.cli import int_in
from diagrams.juggle.diagram import build_juggle_diagram, make_juggle_simulator, set_juggle_initial_state
from systems.juggle.paddle_servo import set_plan

PROG = "python -m analysis.juggle_stability"
NAME = "juggle_stability"
G = 9.81
FREQUENCY = 1.5  # the stroke's [Hz]: T = 0.667 s, a 0.545 m bounce
PERTURBATION = 0.02  # the start above the fixed point's apex [m]


def bounce_map(e: float, a: float, g: float = G) -> np.ndarray:
    """The linearised period-one map of (δt, δu) from one impact to the next.

    δτ = τ δu/(u + v_p) from the ball meeting the paddle again (and u + v_p = 2u/(1+e) at the
    fixed point), δu' = −e δv_in + (1 + e) a δt' with δv_in = δu − g δτ."""
    return np.array([[1.0, (1 + e) / g], [(1 + e) * a, e**2 + (1 + e) ** 2 * a / g]])


def predicted_rate(e: float, a: float) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(bounce_map(e, a)))))


def boundary(e: float, g: float = G) -> float:
    """The acceleration at impact below which the period-one bounce is unstable [m/s²]."""
    return -2 * g * (1 + e**2) / (1 + e) ** 2


def _scenario(s):
    """The scenario with its tilt encoder offsets, drag and drop offsets off."""
    s.truth.drag = False
    s.truth.tilt_encoder_offset_x = s.truth.tilt_encoder_offset_y = 0.0
    s.simulation.drop_x = s.simulation.drop_y = 0.0
    return s


def measure_restitution(scenario, juggle, simulator, speed: float) -> float:
    """e of a drop at ``speed`` on the paddle held at home, from the ball's energy after it."""
    height = speed**2 / (2 * G)
    context = simulator.get_mutable_context()
    juggle.diagram.SetDefaultContext(context)
    context.SetTime(0.0)
    scenario.simulation.drop_height = height
    pc = juggle.plant.GetMyMutableContextFromRoot(context)
    set_juggle_initial_state(juggle, pc, scenario)
    set_plan(juggle.servo, PiecewisePolynomial(np.zeros(3)))
    simulator.Initialize()
    simulator.AdvanceTo(np.sqrt(2 * height / G) + 0.05)
    v = juggle.plant.EvalBodySpatialVelocityInWorld(pc, juggle.ball_body).translational()
    z = juggle.plant.EvalBodyPoseInWorld(pc, juggle.ball_body).translation()[2]
    return float(np.sqrt((0.5 * v @ v + G * (z - juggle.z_plane)) / (G * height)))


def bounce(scenario, juggle, simulator, *, e: float, a: float, bounces: int) -> dict:
    """The open-loop bounce on the stroke whose fixed point has acceleration a at impact."""
    omega, T = 2 * np.pi * FREQUENCY, 1 / FREQUENCY
    u = G * T / 2
    v_p = u * (1 - e) / (1 + e)
    A = np.sqrt((a / omega) ** 2 + v_p**2) / omega
    phi = np.arctan2(-a / omega**2, v_p / omega)  # A cos φ = v_p/ω, A sin φ = −a/ω²
    t = np.arange(0.0, (bounces + 2) * T, 0.005)
    q = A * np.sin(omega * (t - T / 2) + phi)
    qd = A * omega * np.cos(omega * (t - T / 2) + phi)
    zeros = np.zeros_like(t)
    plan = PiecewisePolynomial.CubicHermite(t, np.vstack([q, zeros, zeros]), np.vstack([qd, zeros, zeros]))
    context = simulator.get_mutable_context()
    juggle.diagram.SetDefaultContext(context)
    context.SetTime(0.0)
    set_plan(juggle.servo, plan)
    pc = juggle.plant.GetMyMutableContextFromRoot(context)
    set_juggle_initial_state(juggle, pc, scenario)
    juggle.plant.SetPositions(pc, juggle.paddle, [q[0], 0.0, 0.0])
    juggle.plant.SetVelocities(pc, juggle.paddle, [qd[0], 0.0, 0.0])
    q_hit = A * np.sin(phi)
    apex_fp = u**2 / (2 * G)  # above the impact height
    juggle.plant.SetFreeBodyPose(pc, juggle.ball_body, RigidTransform(
        [0.0, 0.0, juggle.z_plane + q_hit + apex_fp + PERTURBATION]))
    juggle.plant.SetFreeBodySpatialVelocity(pc, juggle.ball_body, SpatialVelocity.Zero())
    simulator.Initialize()
    monitor = juggle.monitor
    deviations = []
    for k in range(bounces):
        # Read each flight's highest frame just before the next impact is due.
        simulator.AdvanceTo(T / 2 + k * T + 0.9 * T)
        state = monitor.read(monitor.GetMyContextFromRoot(context))
        if state["hits"] != k + 1 or state["status"] != 0:
            break
        deviations.append(state["z_max"] - juggle.z_plane - q_hit - apex_fp)
    # Successive differences: they shrink like the deviation from the true fixed point (whose
    # impact phase, and so height, differs a little from the one planned with the measured e).
    d = np.abs(np.diff(np.array(deviations)))
    rate = None
    if d.size >= 6:
        # The envelope (the largest |d| in each run of 3 bounces) falls by rate³ per window.
        env = np.array([d[i:i + 3].max() for i in range(0, d.size - 2, 3)])
        env = env[env > 2e-4] if np.any(env > 2e-4) else env
        if env.size >= 2:
            slope = np.polyfit(np.arange(env.size) * 3.0, np.log(env), 1)[0]
            rate = float(np.exp(slope))
    return dict(a=a, amplitude=A, phase=float(phi), v_p=v_p, bounces=len(deviations),
                deviation=[float(x) for x in deviations], measured_rate=rate,
                kept=len(deviations) == bounces, predicted_rate=predicted_rate(e, a))


def measure(args, scenario, log) -> dict:
    scenario = _scenario(scenario)
    juggle = build_juggle_diagram(scenario)
    simulator = make_juggle_simulator(juggle, scenario)
    T = 1 / FREQUENCY
    u = G * T / 2
    e = 0.8
    for _ in range(3):  # the impact speed depends on e: u + v_p = 2u/(1 + e)
        e = measure_restitution(scenario, juggle, simulator, 2 * u / (1 + e))
    a_star = boundary(e)
    accelerations = np.linspace(-0.5, 1.6 * a_star, args.points)
    runs = [bounce(scenario, juggle, simulator, e=e, a=float(a), bounces=args.bounces)
            for a in accelerations]
    for r in runs:
        print(f"a {r['a']:+7.2f} m/s²: {r['bounces']:>3} bounces, rate measured "
              f"{'—' if r['measured_rate'] is None else format(r['measured_rate'], '.3f')}, "
              f"predicted {r['predicted_rate']:.3f}", file=sys.stderr, flush=True)
    # The measured boundary: between the last a (coming down from 0) whose deviations shrink
    # and the first whose do not, narrowed by bisection.
    def is_stable(r):
        return r["kept"] and r["measured_rate"] is not None and r["measured_rate"] < 1.0

    measured, bracket = None, None
    for r0, r1 in zip(runs, runs[1:]):
        if is_stable(r0) and not is_stable(r1):
            bracket = [r0["a"], r1["a"]]
            break
    refined = []
    if bracket is not None:
        for _ in range(args.bisections):
            mid = bounce(scenario, juggle, simulator, e=e, a=0.5 * sum(bracket), bounces=args.bounces)
            refined.append(mid)
            bracket[0 if is_stable(mid) else 1] = mid["a"]
        measured = 0.5 * sum(bracket)
    return dict(scenario=scenario.name, frequency_hz=FREQUENCY, restitution=e, boundary_predicted=a_star,
                boundary_measured=measured, bracket=bracket,
                boundary_error=None if measured is None else abs(measured - a_star) / abs(a_star),
                step=float(accelerations[1] - accelerations[0]), runs=runs, bisection=refined)


def plot(data: dict, path: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    a = np.linspace(min(r["a"] for r in data["runs"]), 0, 200)
    ax.plot(a, [predicted_rate(data["restitution"], x) for x in a], label="predicted max|λ| (linearised map)")
    ax.scatter([r["a"] for r in data["runs"] if r["measured_rate"] is not None],
               [r["measured_rate"] for r in data["runs"] if r["measured_rate"] is not None],
               color="k", zorder=3, label="measured (simulated robot)")
    lost = [r["a"] for r in data["runs"] if not r["kept"]]
    if lost:
        ax.scatter(lost, np.full(len(lost), 1.05), marker="x", color="r", label="ball lost")
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.axvline(data["boundary_predicted"], color="tab:blue", ls="--", lw=0.8)
    if data["boundary_measured"] is not None:
        ax.axvline(data["boundary_measured"], color="k", ls=":", lw=0.8)
    ax.set_xlabel("paddle acceleration at impact a [m/s²]")
    ax.set_ylabel("contraction per bounce")
    ax.set_title(f"open-loop period-one bounce, e = {data['restitution']:.3f}, {data['frequency_hz']} Hz")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_png(fig, path, dpi=110)
    plt.close(fig)


def made(data: dict) -> int:
    """The bounces the study's strokes made."""
    return sum(r["bounces"] for r in data["runs"] + data["bisection"])


def make_arg_parser():
    p = study_parser(PROG, __doc__.splitlines()[0], task="juggle")
    p.add_argument("--bounces", type=int_in(6, 200), default=None, help="bounces a stroke (default 24)")
    p.add_argument("--points", type=int_in(3, 100), default=None, help="accelerations (default 17)")
    p.add_argument("--bisections", type=int_in(0, 20), default=None,
                   help="bisections of the boundary's bracket (default 5)")
    p.add_argument("--quick", action="store_true", help="5 accelerations of 9 bounces, 1 bisection")
    return p


def check(args, scenario) -> None:
    """Fills in the defaults (--quick's, or the full study's)."""
    args.bounces = args.bounces or (9 if args.quick else 24)
    args.points = args.points or (5 if args.quick else 17)
    if args.bisections is None:
        args.bisections = 1 if args.quick else 5


def summary(data: dict) -> str:
    err, b = data["boundary_error"], data["boundary_measured"]
    text = (f"e = {data['restitution']:.3f}; stability boundary predicted "
            f"{data['boundary_predicted']:.2f} m/s², measured ")
    if b is None:
        return text + "— (no stable-to-unstable step on the grid)"
    return text + (f"{b:.2f} m/s² ({100 * err:.1f} % off; bracket {data['bracket'][0]:.2f} to "
                   f"{data['bracket'][1]:.2f} m/s²)")


def main(argv=None) -> int:
    return run_figure(argv, prog=PROG, parser=make_arg_parser(), task="juggle",
                      name=NAME, measure=measure, plot=plot, summary=summary, check=check,
                      log=None, made=made)


if __name__ == "__main__":
    sys.exit(main())
