"""analysis/noise_study, run once through main() in --quick mode (σ ∈ {0, 2} cm, one seed).

The budgets are tiny (3 throws), so nothing here asserts on how often or how fast a learner
succeeds: only that every number is there, finite or null, with the right shape, that the
sessions' throws are the logged ones and that the summaries are those of the sessions.
"""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json
import math
import statistics

import numpy as np
import pytest
from matplotlib.image import imread

from analysis import noise_study
from diagrams.logs import attempt_log_lines
from diagrams.throw.task import ThrowTask

LEARNERS = ("fixed", "refined", "refined_safeguarded")
STOP_REASONS = ("converged", "budget", "diverged", "failed_attempts", "unreachable")


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _finite_or_null(x) -> bool:
    return x is None or _finite(x)


def _strict_json(text: str):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """(exit code, stdout, out dir, JSON) of one quick run."""
    out = tmp_path_factory.mktemp("noise_study")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = noise_study.main(["--quick", "--out", str(out)])
    js = out / "noise_study.json"
    return code, stdout.getvalue(), out, _strict_json(js.read_text()) if js.exists() else None


def test_writes_a_png_and_a_json_and_says_so(quick):
    code, stdout, out, data = quick
    assert code == 0
    png, js = out / "noise_study.png", out / "noise_study.json"
    image = imread(png)  # decodes, as a PNG of the figure's size
    width, height = (x * noise_study.DPI for x in noise_study.FIGSIZE)
    assert abs(image.shape[0] - height) <= 1 and abs(image.shape[1] - width) <= 1
    assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50  # not an empty canvas
    assert stdout.strip().splitlines()[:2] == [f"wrote {png}", f"wrote {js}"]
    assert len(stdout.strip().splitlines()) == 3  # two paths and a one-line summary
    assert data["quick"] is True and data["time_step_s"] == 1e-4
    assert data["command"].startswith(noise_study.PROG) and "--quick" in data["command"]


def test_quick_mode_grid(quick):
    *_, data = quick
    assert data["sigmas_cm"] == [0.0, 2.0]
    assert data["seeds"] == [0]
    assert data["throw_budget"] == noise_study.QUICK_THROWS == 3 and data["tolerance_cm"] == 2.0
    assert len(data["sessions"]) == len(data["sigmas_cm"]) * len(LEARNERS) * len(data["seeds"])
    assert 0 < data["throws_simulated"] <= data["throws_made"]
    p = data["p_reading_within_tolerance_at_c_star"]
    assert p[0] == 1.0 and p[1] == pytest.approx(math.erf(1 / math.sqrt(2)))
    assert any("1 cm" in note for note in data["notes"])


def test_summaries_per_sigma_and_learner(quick):
    *_, data = quick
    k = len(data["sigmas_cm"])
    assert set(data["summary"]) == set(LEARNERS)
    for _key, s in data["summary"].items():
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


def test_the_sessions_throws_are_the_logged_throws(quick):
    *_, out, data = quick
    log = [_strict_json(line) for line in attempt_log_lines(out / "noise_study.throws.jsonl.xz")]
    # Shared throws are simulated (and logged) once.
    assert len(log) == data["throws_simulated"]
    for r in data["sessions"]:
        for n, (c, e) in enumerate(zip(r["command_ms"], r["error_cm"])):
            e_m = None if e is None else e / 100
            match = [x for x in log if round(x["command_ms"], 9) == round(c, 9)
                     and x["seed"] == r["seed"] + n
                     and (x["error_m"] is None if e_m is None
                          else x["error_m"] == pytest.approx(e_m, rel=1e-12))]
            assert match, (r["learner"], r["sigma_cm"], n)
    assert data["throws_made"] == sum(len(r["command_ms"]) for r in data["sessions"])


def test_the_summaries_are_those_of_the_sessions(quick):
    *_, data = quick
    tol = data["tolerance_cm"]
    for key, s in data["summary"].items():
        for i, sigma in enumerate(data["sigmas_cm"]):
            rows = [r for r in data["sessions"] if r["learner"] == key and r["sigma_cm"] == sigma]
            ok = [r["throws_to_success"] for r in rows if r["throws_to_success"] is not None]
            assert s["successes"][i] == len(ok)
            assert s["success_fraction"][i] == len(ok) / len(rows)
            assert s["median_throws_to_success"][i] == (statistics.median(ok) if ok else None)
            finals = [r["final_abs_error_cm"] for r in rows if r["final_abs_error_cm"] is not None]
            assert s["median_final_abs_error_cm"][i] == (statistics.median(finals)
                                                         if finals else None)
            true_ok = [r for r in rows if r["final_true_abs_error_cm"] is not None
                       and r["final_true_abs_error_cm"] <= tol]
            assert s["true_success_fraction"][i] == len(true_ok) / len(rows)


def test_an_unwritable_out_is_exit_2_before_any_throw(tmp_path, capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a ThrowTask was built or thrown before --out was checked")
    monkeypatch.setattr(ThrowTask, "__init__", refuse)
    monkeypatch.setattr(ThrowTask, "simulate", refuse)
    regular = tmp_path / "a-file"
    regular.write_text("x\n")
    assert noise_study.main(["--quick", "--out", str(regular / "figures")]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith(noise_study.PROG + ": error: --out ")
    assert not list(tmp_path.rglob("*.throws.jsonl*"))


def test_missing_scenario_is_exit_2(tmp_path, capsys):
    code = noise_study.main(["--scenario", "/nonexistent.yaml", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(noise_study.PROG + ": error:") and "\n" not in err
    assert not (tmp_path / "noise_study.json").exists()


def test_bad_seed_count_is_exit_2(tmp_path, capsys):
    assert noise_study.main(["--seeds", "0", "--out", str(tmp_path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(noise_study.PROG + ": error:") and "--seeds" in line
