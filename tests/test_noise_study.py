"""analysis/noise_study, run once through main() in --quick mode (σ ∈ {0, 2} cm, one seed).

The budgets are tiny (4 throws), so nothing here asserts on how often or how fast a learner
succeeds: only that every number is there, finite or null, with the right shape.
"""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json
import math

import pytest

from analysis import noise_study

LEARNERS = ("fixed", "refined", "refined_safeguarded")
STOP_REASONS = ("converged", "budget", "diverged", "failed_attempts", "unreachable")


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _finite_or_null(x) -> bool:
    return x is None or _finite(x)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """(exit code, stdout, out dir, JSON) of one quick run."""
    out = tmp_path_factory.mktemp("noise_study")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = noise_study.main(["--quick", "--out", str(out)])
    js = out / "noise_study.json"
    return code, stdout.getvalue(), out, json.loads(js.read_text()) if js.exists() else None


def test_writes_a_png_and_a_json_and_says_so(quick):
    code, stdout, out, data = quick
    assert code == 0
    png, js = out / "noise_study.png", out / "noise_study.json"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000  # a drawn figure, not an empty canvas
    assert str(png) in stdout and str(js) in stdout
    assert len(stdout.strip().splitlines()) == 3  # two paths and a one-line summary
    assert data["quick"] is True and data["time_step_s"] == 1e-4
    assert data["command"].startswith(noise_study.PROG) and "--quick" in data["command"]


def test_quick_mode_grid(quick):
    *_, data = quick
    assert data["sigmas_cm"] == [0.0, 2.0]
    assert data["seeds"] == [0]
    assert data["throw_budget"] == 4 and data["tolerance_cm"] == 2.0
    assert len(data["sessions"]) == len(data["sigmas_cm"]) * len(LEARNERS) * len(data["seeds"])
    assert 0 < data["throws_simulated"] <= data["throws_made"]
    p = data["p_reading_within_tolerance_at_c_star"]
    assert p[0] == 1.0 and p[1] == pytest.approx(math.erf(1 / math.sqrt(2)))
    assert any("1 cm" in note for note in data["notes"])


def test_summaries_per_sigma_and_learner(quick):
    *_, data = quick
    k = len(data["sigmas_cm"])
    assert set(data["summary"]) == set(LEARNERS)
    for key, s in data["summary"].items():
        assert s["sessions"] == [len(data["seeds"])] * k
        for name in ("success_fraction", "true_success_fraction"):
            assert len(s[name]) == k and all(_finite(x) and 0 <= x <= 1 for x in s[name]), name
        for name in ("median_throws_to_success", "median_final_abs_error_cm",
                     "median_final_true_abs_error_cm"):
            assert len(s[name]) == k and all(_finite_or_null(x) for x in s[name]), name
        for frac, median in zip(s["success_fraction"], s["median_throws_to_success"]):
            assert (median is None) == (frac == 0)
    assert data["summary"]["refined_safeguarded"]["options"] == {"max_step": 0.005,
                                                                 "bracket": True}


def test_each_session_record(quick):
    *_, data = quick
    tol = data["tolerance_cm"]
    for r in data["sessions"]:
        assert r["learner"] in LEARNERS and r["sigma_cm"] in data["sigmas_cm"]
        assert r["stop_reason"] in STOP_REASONS
        n = len(r["error_cm"])
        assert 1 <= n <= data["throw_budget"]
        assert len(r["command_ms"]) == len(r["status"]) == len(r["rule"]) == n
        assert all(_finite_or_null(e) for e in r["error_cm"])
        assert _finite_or_null(r["final_abs_error_cm"])
        if r["error_cm"][-1] is not None:
            assert r["final_abs_error_cm"] == pytest.approx(abs(r["error_cm"][-1]))
        if r["throws_to_success"] is not None:
            assert r["stop_reason"] == "converged" and r["throws_to_success"] == n
            assert r["final_abs_error_cm"] <= tol
        if r["sigma_cm"] == 0:  # no noise: the camera reads the true height
            assert r["final_true_abs_error_cm"] == pytest.approx(r["final_abs_error_cm"])
    # Same model, same first command, same camera seed: the same first throw.
    for sigma in data["sigmas_cm"]:
        first = {(r["command_ms"][0], r["error_cm"][0]) for r in data["sessions"]
                 if r["sigma_cm"] == sigma and r["seed"] == data["seeds"][0]}
        assert len(first) == 1


def test_missing_scenario_is_exit_2(tmp_path, capsys):
    code = noise_study.main(["--scenario", "/nonexistent.yaml", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(noise_study.PROG + ": error:") and "\n" not in err
    assert not (tmp_path / "noise_study.json").exists()


def test_bad_seed_count_is_exit_2(tmp_path, capsys):
    assert noise_study.main(["--seeds", "0", "--out", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
