"""The figure scripts (analysis/figure5–8, model_family), run through main() in --quick mode.

Each script runs once per module (a shared fixture); the tests read what it wrote: the PNG,
the JSON of every plotted number and the log of every throw it made. The JSON's numbers are
checked against the logged throws (the same throws, in the same order) and recomputed from
the plotted points where the JSON derives them (fits, rates). In quick mode the budgets are
tiny, so nothing here asserts on how fast learning converges.
"""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json
import math

import numpy as np
import pytest
from matplotlib.image import imread

from analysis import figure5, figure6, figure7, figure8, model_family
from analysis.shared.convergence import QUICK_C_STAR_TOL
from analysis.shared.measures import cm
from diagrams.logs import attempt_log_lines
from diagrams.throw.scenario import default_scenario
from diagrams.throw.task import model_of

SCRIPTS = {"figure5": figure5, "figure6": figure6, "figure7": figure7, "figure8": figure8,
           "model_family": model_family}
# figure6's three throws run in this process: no worker interpreters to spawn (its run on a
# pool, the same JSON and log byte for byte, is tests/core/test_batch.py's). model_family keeps the
# pool (the machine's cores): its members' log in input order is checked below.
SERIAL = {"figure6": ["--workers", "1"]}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _strict_json(text: str):
    """json.loads refusing NaN and ±Infinity, which strict JSON does not have."""
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


def _same(a, b, rel=1e-12):
    """Equal lists of numbers or None, to rounding."""
    assert len(a) == len(b), (a, b)
    for x, y in zip(a, b):
        assert (x is None) == (y is None), (a, b)
        if x is not None:
            assert x == pytest.approx(y, rel=rel, abs=1e-12), (a, b)


def geometric_rate(errors, floor):
    """The geometric mean of |e_{n+1}/e_n| over the leading errors above floor (None: none)."""
    kept = []
    for e in errors:
        if e is None or abs(e) <= floor:
            break
        kept.append(e)
    ratios = [b / a for a, b in zip(kept, kept[1:])]
    if not ratios:
        return None, ratios
    return math.exp(sum(math.log(abs(r)) for r in ratios) / len(ratios)), ratios


def _check_rate(observed, errors, floor):
    magnitude, ratios = geometric_rate(errors, floor)
    assert magnitude is not None and _finite(observed)
    assert abs(observed) == pytest.approx(magnitude, rel=1e-9)
    if all(r > 0 for r in ratios):
        assert observed > 0
    if all(r < 0 for r in ratios):
        assert observed < 0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """run(name) -> dict(code, stdout, out, data, log); each script runs at most once."""
    cache = {}

    def get(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(name)
            stdout = io.StringIO()
            with contextlib.redirect_stdout(stdout):
                code = SCRIPTS[name].main(["--quick", "--out", str(out), *SERIAL.get(name, [])])
            js, log = out / f"{name}.json", out / f"{name}.throws.jsonl.xz"
            cache[name] = dict(
                code=code, stdout=stdout.getvalue(), out=out,
                data=_strict_json(js.read_text()) if js.exists() else None,
                log=[_strict_json(line) for line in attempt_log_lines(log)]
                if log.exists() else None)
        return cache[name]

    return get


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_writes_a_png_and_a_json_and_says_so(run, name):
    r = run(name)
    assert r["code"] == 0
    png, js = r["out"] / f"{name}.png", r["out"] / f"{name}.json"
    image = imread(png)  # decodes, as a PNG of the script's figure size
    width, height = (x * SCRIPTS[name].DPI for x in SCRIPTS[name].FIGSIZE)
    assert image.ndim == 3 and abs(image.shape[0] - height) <= 1 and abs(image.shape[1] - width) <= 1
    rgb = image[..., :3].reshape(-1, 3)
    assert len(np.unique(rgb, axis=0)) > 50  # a drawn figure, not an empty canvas
    data = r["data"]
    assert isinstance(data, dict) and data["quick"] is True and data["time_step_s"] == 1e-4
    assert data["scenario"] == "paper" and data["seed"] == 0
    lines = r["stdout"].strip().splitlines()
    assert lines[:2] == [f"wrote {png}", f"wrote {js}"]
    assert len(lines) == 3  # two paths and a one-line summary
    assert r["log"], "every throw is logged"
    assert {line["scenario"] for line in r["log"]} == {"paper"}


def test_figure5_errors_match_its_throws(run):
    data = run("figure5")["data"]
    sessions = data["sessions"]
    assert set(sessions) == {"fixed", "refined"}
    for s in sessions.values():
        k = len(s["n"])
        assert 1 <= k <= data["throw_budget"] == figure5.QUICK_THROWS == 3
        for key in ("command_ms", "error_cm", "status", "rule", "seed"):
            assert len(s[key]) == k, key
        assert s["n"] == list(range(k)) and s["seed"] == list(range(k))
        assert _finite(s["error_cm"][0])
        assert s["stop_reason"] in ("converged", "budget", "diverged", "failed_attempts",
                                    "unreachable")
        if s["throws_to_success"] is not None:
            assert s["throws_to_success"] == k and abs(s["error_cm"][-1]) <= data["tolerance_cm"]
        else:
            assert all(e is None or abs(e) > data["tolerance_cm"] for e in s["error_cm"])
    # Same model, same first command c_0 = Ŝ⁻¹(p_d), same camera seed: the same first throw.
    f, r = sessions["fixed"], sessions["refined"]
    c0 = model_of(default_scenario()).S_hat_inv(data["target_height_m"])[0]
    assert f["command_ms"][0] == r["command_ms"][0] == pytest.approx(c0 * 1e3, rel=1e-12)
    assert f["error_cm"][0] == r["error_cm"][0]


def test_figure5_logs_every_throw_and_plots_their_errors(run):
    r = run("figure5")
    log, sessions = r["log"], r["data"]["sessions"]
    k_fixed = len(sessions["fixed"]["n"])
    assert len(log) == k_fixed + len(sessions["refined"]["n"])
    # The fixed-model session's throws, then the refined-model one's, as they landed.
    for s, lines in ((sessions["fixed"], log[:k_fixed]), (sessions["refined"], log[k_fixed:])):
        _same(s["error_cm"], [cm(line["error_m"]) for line in lines])
        _same(s["command_ms"], [line["command_ms"] for line in lines])
        assert s["seed"] == [line["seed"] for line in lines]
        assert s["status"] == [line["status"] for line in lines]


def test_figure6_plots_its_throws_and_fits_them(run):
    r = run("figure6")
    data, log = r["data"], r["log"]
    n = len(data["command_ms"])
    assert n == 3 and len(log) == n
    assert all(130 - 1e-9 <= c <= 170 + 1e-9 for c in data["command_ms"])
    # The plotted points are the logged throws.
    _same(data["command_ms"], [line["command_ms"] for line in log])
    _same(data["hit_height_true_m"], [line["hit_height_true_m"] for line in log])
    _same(data["hit_height_camera_m"], [line["hit_height_m"] for line in log])
    assert data["throw_seed"] == [line["seed"] for line in log] == [0, 1, 2]
    assert data["status"] == [line["status"] for line in log]
    # The model's heights are Ŝ(c), and its curve is drawn over the whole range.
    model = model_of(default_scenario())
    _same(data["model_height_m"], [model.S_hat(c * 1e-3)[0] for c in data["command_ms"]], rel=1e-9)
    assert len(data["model_curve"]["command_ms"]) == len(data["model_curve"]["height_m"]) > n
    # Each slope is the least-squares line through its plotted points (cm/ms).
    for fit, key in (("fit_system", "hit_height_true_m"), ("fit_system_camera", "hit_height_camera_m"),
                     ("fit_model", "model_height_m")):
        assert data[fit]["of"] == key
        pts = [(c, p) for c, p in zip(data["command_ms"], data[key]) if p is not None]
        assert len(pts) >= 2, fit
        c_ms, p_m = np.array(pts).T
        slope_cm_per_ms, _ = np.polyfit(c_ms, p_m * 100, 1)
        _, intercept_m = np.polyfit(c_ms * 1e-3, p_m, 1)
        assert data[fit]["slope_cm_per_ms"] == pytest.approx(slope_cm_per_ms, rel=1e-9), fit
        assert data[fit]["intercept_m"] == pytest.approx(intercept_m, rel=1e-9), fit
        assert data[fit]["slope_cm_per_ms"] < 0, fit
    J, J_hat = data["fit_system"]["slope_cm_per_ms"], data["fit_model"]["slope_cm_per_ms"]
    assert data["eigenvalue_of_fits"] == pytest.approx(1 - J / J_hat, rel=1e-9)
    assert data["model_command_ms"] == pytest.approx(
        model.S_hat_inv(data["target_height_m"])[0] * 1e3, rel=1e-12)


def test_figure7_reports_the_rates_of_its_throws(run):
    r = run("figure7")
    data, log = r["data"], r["log"]
    pr = data["predicted"]
    for key in ("c_star_ms", "J_cm_per_ms", "J_hat_cm_per_ms", "eigenvalue"):
        assert _finite(pr[key]), key
    assert 130 < pr["c_star_ms"] < 175
    assert pr["J_cm_per_ms"] < 0 and pr["J_hat_cm_per_ms"] < 0
    assert pr["eigenvalue"] == pytest.approx(1 - pr["J_cm_per_ms"] / pr["J_hat_cm_per_ms"])
    k = len(data["n"])
    assert 1 <= k <= 4 and len(data["error_cm"]) == len(data["theory_abs_error_cm"]) == k
    # The log: the search for c* (its last throw at c*), J's two throws at c* ∓ 4 ms, then
    # the session's throws.
    session, (lo, hi), at_c_star = log[-k:], log[-k - 2:-k], log[-k - 3]
    _same(data["error_cm"], [cm(line["error_m"]) for line in session])
    _same(data["command_ms"], [line["command_ms"] for line in session])
    assert data["status"] == [line["status"] for line in session]
    assert at_c_star["command_ms"] == pytest.approx(pr["c_star_ms"], rel=1e-12)
    # The search for c* stopped where S(c*) is within the quick run's tolerance of p_d.
    assert abs(at_c_star["hit_height_true_m"] - data["target_height_m"]) < QUICK_C_STAR_TOL
    assert lo["command_ms"] == pytest.approx(pr["c_star_ms"] - 4.0, rel=1e-9)
    assert hi["command_ms"] == pytest.approx(pr["c_star_ms"] + 4.0, rel=1e-9)
    J = (hi["hit_height_true_m"] - lo["hit_height_true_m"]) * 100 / 8.0  # cm/ms
    assert pr["J_cm_per_ms"] == pytest.approx(J, rel=1e-9)
    # The theory is |e_0|·|λ|^n from the plotted first error; the rate is recomputed from
    # the plotted errors above the floor (2σ).
    e0 = abs(data["error_cm"][0])
    _same(data["theory_abs_error_cm"], [e0 * abs(pr["eigenvalue"]) ** n for n in data["n"]],
          rel=1e-9)
    assert data["rate_floor_cm"] == pytest.approx(2 * data["camera_noise_sigma_cm"])
    _check_rate(data["observed_rate"], data["error_cm"], data["rate_floor_cm"])
    e = data["error_cm"]
    _same(data["observed_ratios"], [b / a for a, b in zip(e, e[1:])], rel=1e-9)


def test_figure8_logs_the_final_throw_again(run):
    r = run("figure8")
    data, log = r["data"], r["log"]
    final = data["final_throw"]
    k = len(data["session"]["command_ms"])
    assert final["n"] == k - 1 and len(log) == k + 1  # the session's throws, and one again
    _same(data["session"]["error_cm"], [cm(line["error_m"]) for line in log[:k]])
    _same(data["session"]["command_ms"], [line["command_ms"] for line in log[:k]])
    again = log[-1]
    assert final["reproduced"] is True  # the re-run is the session's final throw
    assert again["command_ms"] == log[-2]["command_ms"] == pytest.approx(data["command_ms"])
    assert again["seed"] == log[-2]["seed"] == final["seed"]
    assert again["hit_height_true_m"] == log[-2]["hit_height_true_m"] == final["hit_height_true_m"]
    assert final["status"] == again["status"]
    _same([final["error_cm"]], [cm(again["error_m"])])
    release = data["release"]
    assert release["time_ms"] == pytest.approx(again["release_time_ms"], rel=1e-12)
    assert release["angle_deg"] == pytest.approx(again["release_angle_deg"], rel=1e-12)
    assert release["ball_speed_m_s"] == pytest.approx(again["release_speed_mps"], rel=1e-12)
    assert _finite(release["time_ms"]) and 0 < release["time_ms"] < data["command_ms"]
    for trace in ("desired", "actual", "actual_minus_desired"):
        t, v = data[trace]["t_ms"], data[trace]["speed_rad_s"]
        assert len(t) == len(v) > 100 and all(map(_finite, v)), trace
        assert t[0] < 0 < data["command_ms"] < t[-1]
    # The peaks are the plotted traces' maxima.
    for name in ("desired", "actual"):
        v = data[name]["speed_rad_s"]
        i = int(np.argmax(v))
        assert data[f"peak_{name}_rad_s"] == max(v)
        assert data[f"peak_{name}_time_ms"] == data[name]["t_ms"][i]
    # The quintic's peak speed, 15/8 · π / c, sampled by a 1 kHz log.
    c = data["command_ms"] * 1e-3
    assert data["peak_desired_rad_s"] == pytest.approx(15 / 8 * math.pi / c, rel=0.01)
    assert data["peak_actual_rad_s"] > 0
    diff = np.array(data["actual"]["speed_rad_s"]) - np.interp(
        data["actual"]["t_ms"], data["desired"]["t_ms"], data["desired"]["speed_rad_s"])
    assert data["actual_minus_desired"]["speed_rad_s"] == pytest.approx(diff.tolist(), abs=1e-12)


def test_model_family_predicts_and_observes_each_member(run):
    r = run("model_family")
    data, log = r["data"], r["log"]
    models = data["models"]
    assert len(models) == 3 and data["throw_budget"] == 3
    assert data["camera_noise_sigma_cm"] == 0 and _finite(data["J_cm_per_ms"])
    lengths = [m["link_length_m"] for m in models]
    assert lengths == sorted(lengths) and len(set(lengths)) == 3
    # The log: the search for c*, J's two throws at c* ∓ 4 ms, then each member's session.
    total = sum(len(m["command_ms"]) for m in models)
    at_c_star, lo, hi = log[-total - 3:-total]
    assert at_c_star["command_ms"] == pytest.approx(data["c_star_ms"], rel=1e-12)
    assert abs(at_c_star["hit_height_true_m"] - at_c_star["target_height_m"]) < QUICK_C_STAR_TOL
    J = (hi["hit_height_true_m"] - lo["hit_height_true_m"]) * 100 / 8.0  # cm/ms
    assert data["J_cm_per_ms"] == pytest.approx(J, rel=1e-9)
    start = len(log) - total
    for m in models:
        lines = log[start:start + len(m["command_ms"])]
        start += len(m["command_ms"])
        _same(m["error_cm"], [cm(line["error_m"]) for line in lines])
        _same(m["command_ms"], [line["command_ms"] for line in lines])
        assert m["status"] == [line["status"] for line in lines]
        # With the camera off, the camera reads the true height.
        assert all(line["hit_height_m"] == line["hit_height_true_m"] for line in lines)
        assert m["predicted_eigenvalue"] == pytest.approx(1 - m["ratio_target"], abs=1e-6)
        assert m["J_over_J_hat"] == pytest.approx(J / m["J_hat_cm_per_ms"], rel=1e-9)
        assert len(m["error_cm"]) == len(m["command_ms"]) == len(m["status"]) >= 2
        assert m["start_command_ms"] == pytest.approx(data["c_star_ms"] - 3.0)
        _check_rate(m["observed_rate"], m["error_cm"], data["rate_floor_cm"])
    # With the camera off, the member whose |λ| > 1 grows its error.
    (wild,) = [m for m in models if abs(m["predicted_eigenvalue"]) > 1]
    assert abs(wild["error_cm"][-1]) > abs(wild["error_cm"][0])


def _one_line_error(capsys, prog):
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"{prog}: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


@pytest.mark.parametrize("name", sorted(SCRIPTS))
@pytest.mark.parametrize("argv", [["--scenario", "/nonexistent.yaml"], ["--seed", "x"]])
def test_bad_input_is_one_line_on_stderr_and_exit_code_2(capsys, tmp_path, name, argv):
    assert SCRIPTS[name].main(argv + ["--quick", "--out", str(tmp_path)]) == 2
    _one_line_error(capsys, SCRIPTS[name].PROG)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", sorted(SCRIPTS))
@pytest.mark.parametrize("option", ["--out", "--log"])
def test_an_unwritable_output_is_exit_code_2_before_any_throw(capsys, tmp_path, no_robot,
                                                              name, option):
    regular = tmp_path / "a-file"
    regular.write_text("not a folder\n")
    bad = regular / ("figures" if option == "--out" else "throws.jsonl")
    out = [] if option == "--out" else ["--out", str(tmp_path / "out")]  # no option twice
    argv = ["--quick", *out, option, str(bad)]
    assert SCRIPTS[name].main(argv) == 2
    line = _one_line_error(capsys, SCRIPTS[name].PROG)
    assert option in line and str(bad) in line
    assert regular.read_text() == "not a folder\n"
    assert not list(tmp_path.rglob("*.throws.jsonl*")) and not list(tmp_path.rglob("*.png"))


def test_a_rerun_replaces_the_figures_log_and_an_own_log_is_appended(tmp_path):
    """The figure's own log holds that run's throws only; a --log of one's own keeps
    every run's (nothing a user ran is lost): here it already holds the first run's throws
    when a third run appends its own. A session of one throw: two throws a run."""
    out, own = tmp_path / "out", tmp_path / "own.jsonl"
    quick = ["--quick", "--throws", "1"]
    with contextlib.redirect_stdout(io.StringIO()):
        assert SCRIPTS["figure8"].main([*quick, "--out", str(out)]) == 0
        first = attempt_log_lines(out / "figure8.throws.jsonl.xz")
        assert len(first) == 2  # the session's throw and the same again
        own.write_text("".join(line + "\n" for line in first))
        assert SCRIPTS["figure8"].main([*quick, "--out", str(out)]) == 0
        assert SCRIPTS["figure8"].main([*quick, "--out", str(tmp_path / "o2"),
                                        "--log", str(own)]) == 0
    once = attempt_log_lines(out / "figure8.throws.jsonl.xz")
    assert once == first  # replaced by the rerun's own throws (the same throws)
    assert own.read_text().splitlines() == first + once
