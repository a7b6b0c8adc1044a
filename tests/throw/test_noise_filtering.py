"""analysis/noise_filtering, run once through main() in --quick mode (σ ∈ {0, 2} cm, one seed,
6 throws a session). Nothing here asserts how well a learner does: only that the JSON's
numbers are those of its sessions, and the sessions' throws the logged ones."""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import json
import math

import numpy as np
import pytest
from matplotlib.image import imread

from analysis import noise_filtering as nf
from diagrams.logs import attempt_log_lines, read_json_file
from systems.learners.filtering import steady_state_rms


def _strict_json(text):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def built():
    """(method, learner) of every learner the quick run builds (``quick`` fills it)."""
    return []


@pytest.fixture(scope="module")
def quick(tmp_path_factory, built):
    out = tmp_path_factory.mktemp("noise_filtering")
    stdout = io.StringIO()
    real = nf.make_learner

    def recorded(task, method, **options):  # every learner the sessions build, as built
        learner = real(task, method, **options)
        built.append((method, learner))
        return learner
    with contextlib.redirect_stdout(stdout), pytest.MonkeyPatch.context() as mp:
        mp.setattr(nf, "make_learner", recorded)
        code = nf.main(["--quick", "--out", str(out), "--workers", "1"])
    js = out / "noise_filtering.json.xz"  # xz-compressed (runner.XZ_JSON), read strict
    # the sessions' throws from the log beside it (the JSON as written leaves them out)
    return code, stdout.getvalue(), out, nf.read_figure(out) if js.exists() else None


def test_writes_a_png_and_a_json(quick):
    code, stdout, out, data = quick
    assert code == 0
    image = imread(out / "noise_filtering.png")
    width, height = (x * nf.DPI for x in nf.FIGSIZE)
    assert abs(image.shape[0] - height) <= 1 and abs(image.shape[1] - width) <= 1
    assert len(stdout.strip().splitlines()) == 3
    assert data["sigmas_cm"] == [0.0, 2.0] and data["seeds"] == [0]
    assert data["throw_budget"] == 6 and data["rms_throws"] == [4, 6]
    assert len(data["sessions"]) == 2 * len(nf.LEARNERS)


def test_the_sessions_throws_are_the_logged_throws(quick):
    *_, out, data = quick
    written = read_json_file(out / "noise_filtering.json.xz")
    assert not any(set(nf.PER_THROW) & set(r) for r in written["sessions"]) and nf.stored(data) == written
    log = [_strict_json(x) for x in attempt_log_lines(out / "noise_filtering.throws.jsonl.xz")]
    for r in data["sessions"]:
        assert len(r["command_ms"]) == data["throw_budget"]  # sessions never stop early
        for n, (c, e, t) in enumerate(zip(r["command_ms"], r["error_cm"], r["true_error_cm"])):
            assert r["seeds"][n] == r["seed"] + n
            match = [x for x in log if x["command_ms"] == pytest.approx(c, abs=1e-9)
                     and x["seed"] == r["seed"] + n
                     and x["error_m"] * 100 == pytest.approx(e, abs=1e-9)]
            assert match, (r["learner"], r["sigma_cm"], n)
            true = (match[0]["hit_height_true_m"] - match[0]["target_height_m"]) * 100
            assert true == pytest.approx(t, abs=1e-9)
            if r["sigma_cm"] == 0:
                assert e == pytest.approx(t, abs=1e-9)


def _by_hand(errors, kind, tol):
    """The reading-only stop rules on a list of readings [cm]: the declared throw (1-based)."""
    for n in range(len(errors)):
        if kind == "first" and abs(errors[n]) <= tol:
            return n + 1
        if kind == "consecutive" and n >= 1 and all(abs(e) <= tol for e in errors[n - 1:n + 1]):
            return n + 1
    return None


def test_percentiles_never_interpolate_past_a_session_that_never_declared():
    assert nf.percentile_or_none([3, 5], 50) == 4
    assert nf.percentile_or_none([3, math.inf], 95) is None
    assert nf.percentile_or_none([3, 4, 5, math.inf], 50) == 4.5
    assert nf.percentile_or_none([], 50) is None


def test_the_stochastic_learner_uses_the_memos_tolerance(quick, built):
    """Its gain falls after the first reading within ±2 cm, not the sessions' tolerance 0."""
    *_, data = quick
    # Every stochastic learner the script built has the memo's ±2 cm (the quick sessions
    # below seldom read within it early enough for the commands to show it).
    stochastic = [learner for method, learner in built if method == "stochastic"]
    assert stochastic and all(learner.tolerance == nf.TOLERANCE == 0.02 for learner in stochastic)
    for sigma in data["sigmas_cm"]:
        fixed, sa = ([r for r in data["sessions"] if r["learner"] == k and r["sigma_cm"] == sigma][0]
                     for k in ("fixed", "stochastic"))
        n = next((i for i, e in enumerate(fixed["error_cm"]) if abs(e) <= 2.0), None)
        if n is not None and n + 2 < len(fixed["command_ms"]):
            assert sa["command_ms"][n + 2] != fixed["command_ms"][n + 2]


def test_the_declared_throws_and_summaries_are_those_of_the_sessions(quick):
    *_, data = quick
    tol = data["tolerance_cm"]
    for r in data["sessions"]:
        for kind in ("first", "consecutive"):
            assert r["declared"][kind]["throws"] == _by_hand(r["error_cm"], kind, tol)
        for _kind, d in r["declared"].items():
            if d["throws"] is not None:
                t = r["true_error_cm"][d["throws"] - 1]
                assert d["true_abs_miss_cm"] == pytest.approx(abs(t))
        if r["sigma_cm"] == 0:  # no noise: the filtered rule is the first one
            assert r["declared"]["filtered"]["throws"] == r["declared"]["first"]["throws"]
    lo, hi = data["rms_throws"]
    for key, s in data["summary"].items():
        for i, sigma in enumerate(data["sigmas_cm"]):
            rows = [r for r in data["sessions"] if r["learner"] == key and r["sigma_cm"] == sigma]
            for kind, cols in s["rules"].items():
                dec = [r["declared"][kind] for r in rows]
                k = sum(d["throws"] is not None for d in dec)
                true = sum(d["throws"] is not None and d["true_abs_miss_cm"] <= tol for d in dec)
                assert cols["declared"][i] == k / len(rows) and cols["true"][i] == true / len(rows)
                assert cols["false_of_declared"][i] == (None if k == 0 else (k - true) / k)
                lo_ci, hi_ci = cols["true_ci"][i]
                assert 0 <= lo_ci <= cols["true"][i] <= hi_ci <= 1
                ts = [math.inf if d["throws"] is None else d["throws"] for d in dec]
                med = float(np.median(np.minimum(ts, 1e12)))
                assert cols["median_throws"][i] == (med if med <= data["throw_budget"] else None)
            tails = [np.square(np.array(r["true_error_cm"][lo - 1:hi])).mean() for r in rows]
            assert s["rms_true_miss_cm"][i] == pytest.approx(math.sqrt(np.mean(tails)))
            if s["gain"] is not None:
                assert s["rms_theory_cm"][i] == pytest.approx(
                    100 * steady_state_rms(sigma / 100, s["gain"], data["local_J"],
                                           data["model_J_hat"]))
                assert s["rms_linear_mc_cm"][i] is not None
            else:
                assert s["rms_theory_cm"][i] is None
    assert data["J_ratio"] == pytest.approx(data["local_J"] / data["model_J_hat"])
