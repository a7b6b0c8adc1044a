"""The figure scripts (analysis/figure5–8, model_family), run through main() in --quick mode.

Each script runs once per module (a shared fixture); the tests read what it wrote. In quick
mode the budgets are tiny, so nothing here asserts on how fast learning converges.
"""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json
import math

import pytest

from analysis import figure5, figure6, figure7, figure8, model_family

SCRIPTS = {"figure5": figure5, "figure6": figure6, "figure7": figure7, "figure8": figure8,
           "model_family": model_family}


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """run(name) -> (exit code, stdout, out dir, JSON); each script runs at most once."""
    cache = {}

    def get(name):
        if name not in cache:
            out = tmp_path_factory.mktemp(name)
            stdout = io.StringIO()
            with contextlib.redirect_stdout(stdout):
                code = SCRIPTS[name].main(["--quick", "--out", str(out)])
            js = out / f"{name}.json"
            data = json.loads(js.read_text()) if js.exists() else None
            cache[name] = (code, stdout.getvalue(), out, data)
        return cache[name]

    return get


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_writes_a_png_and_a_json_and_says_so(run, name):
    code, stdout, out, data = run(name)
    assert code == 0
    png, js = out / f"{name}.png", out / f"{name}.json"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000  # a drawn figure, not an empty canvas
    assert isinstance(data, dict) and data["quick"] is True and data["time_step_s"] == 1e-4
    assert str(png) in stdout and str(js) in stdout
    assert len(stdout.strip().splitlines()) == 3  # two paths and a one-line summary


def test_figure5_errors_match_its_throws(run):
    *_, data = run("figure5")
    sessions = data["sessions"]
    assert set(sessions) == {"fixed", "refined"}
    for s in sessions.values():
        k = len(s["n"])
        assert 1 <= k <= data["throw_budget"] == 4
        for key in ("command_ms", "error_cm", "status", "rule", "seed"):
            assert len(s[key]) == k, key
        assert s["n"] == list(range(k))
        assert all(e is None or _finite(e) for e in s["error_cm"])
        assert _finite(s["error_cm"][0])
        assert s["stop_reason"] in ("converged", "budget", "diverged", "failed_attempts",
                                    "unreachable")
        if s["throws_to_success"] is not None:
            assert s["throws_to_success"] == k and abs(s["error_cm"][-1]) <= data["tolerance_cm"]
    # Same model, same first command, same camera seed: the same first throw.
    f, r = sessions["fixed"], sessions["refined"]
    assert f["command_ms"][0] == r["command_ms"][0]
    assert f["error_cm"][0] == r["error_cm"][0]


def test_figure6_slopes_are_negative(run):
    *_, data = run("figure6")
    n = len(data["command_ms"])
    assert n == 3
    assert all(130 - 1e-9 <= c <= 170 + 1e-9 for c in data["command_ms"])
    for key in ("hit_height_true_m", "hit_height_camera_m", "model_height_m", "status"):
        assert len(data[key]) == n, key
    assert sum(_finite(p) for p in data["hit_height_true_m"]) >= 2
    assert len(data["model_curve"]["command_ms"]) == len(data["model_curve"]["height_m"]) > n
    for fit in ("fit_system", "fit_system_camera", "fit_model"):
        slope = data[fit]["slope_cm_per_ms"]
        assert _finite(slope) and slope < 0, fit
    assert _finite(data["eigenvalue_of_fits"])


def test_figure7_reports_a_finite_predicted_and_observed_rate(run):
    *_, data = run("figure7")
    pr = data["predicted"]
    for key in ("c_star_ms", "J_cm_per_ms", "J_hat_cm_per_ms", "eigenvalue"):
        assert _finite(pr[key]), key
    assert 130 < pr["c_star_ms"] < 175
    assert pr["J_cm_per_ms"] < 0 and pr["J_hat_cm_per_ms"] < 0
    assert pr["eigenvalue"] == pytest.approx(1 - pr["J_cm_per_ms"] / pr["J_hat_cm_per_ms"])
    k = len(data["n"])
    assert 1 <= k <= 4 and len(data["error_cm"]) == len(data["theory_abs_error_cm"]) == k
    assert data["theory_abs_error_cm"][0] == pytest.approx(abs(data["error_cm"][0]))
    assert data["rate_floor_cm"] == pytest.approx(2 * data["camera_noise_sigma_cm"])
    assert _finite(data["observed_rate"])


def test_figure8_logs_the_final_throw_again(run):
    *_, data = run("figure8")
    final = data["final_throw"]
    assert final["n"] == len(data["session"]["command_ms"]) - 1
    assert final["reproduced"] is True  # the re-run is the session's final throw
    assert data["command_ms"] == pytest.approx(data["session"]["command_ms"][-1])
    for trace in ("desired", "actual", "actual_minus_desired"):
        t, v = data[trace]["t_ms"], data[trace]["speed_rad_s"]
        assert len(t) == len(v) > 100 and all(map(_finite, v)), trace
        assert t[0] < 0 < data["command_ms"] < t[-1]
    # The quintic's peak speed, 15/8 · π / c, sampled by a 1 kHz log.
    c = data["command_ms"] * 1e-3
    assert data["peak_desired_rad_s"] == pytest.approx(15 / 8 * math.pi / c, rel=0.01)
    assert _finite(data["peak_actual_rad_s"]) and data["peak_actual_rad_s"] > 0
    release = data["release"]
    assert _finite(release["time_ms"]) and 0 < release["time_ms"] < data["command_ms"]


def test_model_family_predicts_and_observes_each_member(run):
    *_, data = run("model_family")
    models = data["models"]
    assert len(models) == 3 and data["throw_budget"] == 3
    assert data["camera_noise_sigma_cm"] == 0 and _finite(data["J_cm_per_ms"])
    lengths = [m["link_length_m"] for m in models]
    assert lengths == sorted(lengths) and len(set(lengths)) == 3
    for m in models:
        assert m["predicted_eigenvalue"] == pytest.approx(1 - m["ratio_target"], abs=1e-6)
        assert _finite(m["observed_rate"])
        assert len(m["error_cm"]) == len(m["command_ms"]) == len(m["status"]) >= 2
        assert m["start_command_ms"] == pytest.approx(data["c_star_ms"] - 3.0)
    # With the camera off, the member whose |λ| > 1 grows its error.
    (wild,) = [m for m in models if abs(m["predicted_eigenvalue"]) > 1]
    assert abs(wild["error_cm"][-1]) > abs(wild["error_cm"][0])


@pytest.mark.parametrize("name", sorted(SCRIPTS))
@pytest.mark.parametrize("argv", [["--scenario", "/nonexistent.yaml"], ["--seed", "x"]])
def test_bad_input_is_one_line_on_stderr_and_exit_code_2(capsys, tmp_path, name, argv):
    assert SCRIPTS[name].main(argv + ["--quick", "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.strip().splitlines()) == 1
    assert "Traceback" not in captured.err
    assert not list(tmp_path.iterdir())


def test_figure5_logs_every_throw_as_a_json_line(run):
    *_, out, data = run("figure5")
    lines = [json.loads(line) for line in (out / "figure5.throws.jsonl").read_text().splitlines()]
    sessions = data["sessions"].values()
    assert len(lines) == sum(len(s["n"]) for s in sessions)
    logged = [round(line["command_ms"], 9) for line in lines]
    assert logged == [round(c, 9) for s in sessions for c in s["command_ms"]]
