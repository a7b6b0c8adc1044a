"""analysis/three_throws: a quick run (one session a seed set and learner, one rate session,
one m = 2 case, one carry; the coarse step) against its own log, and its counting.

The quick run is too small to say anything about the learners; it checks that the figure, the
JSON and the log are written, that the sessions ran under learn()'s defaults on the seeds the
issue fixed, and that every number of the JSON is a recount of the logged throws.
"""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import math

import pytest
from matplotlib.image import imread

from analysis import three_throws
from diagrams.learn import DEFAULT_ATTEMPTS
from diagrams.logs import read_attempt_log, read_json_file


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """(exit code, stdout, out dir, JSON) of one quick run."""
    out = tmp_path_factory.mktemp("three_throws")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = three_throws.main(["--quick", "--workers", "1", "--quiet", "--out", str(out)])
    js = out / "three_throws.json"
    return code, stdout.getvalue(), out, read_json_file(js) if js.exists() else None


def test_writes_its_figure_json_and_log(quick):
    code, stdout, out, data = quick
    assert code == 0
    png = out / "three_throws.png"
    height, width = imread(png).shape[:2]
    assert (width, height) == tuple(round(x * three_throws.DPI) for x in three_throws.FIGSIZE)
    assert f"wrote {png}" in stdout and "three throws" in stdout
    assert len(read_attempt_log(out / "three_throws.throws.jsonl.xz")) == data["throws_made"] > 0


def test_the_sessions_ran_under_learns_defaults_on_the_issues_seeds(quick):
    _, _, _, data = quick
    rule = data["stop_rule"]
    assert (rule["kind"], rule["z"], rule["sigma"]) == ("filtered", 1.645, 0.01)
    assert data["throw_budget"] == DEFAULT_ATTEMPTS == 12 and data["stall_window"] == 3
    assert data["seed_sets"] == {"A": [0], "B": [200000]}
    assert data["rate"]["seeds"] == [100000]
    assert list(data["methods"]) == ["fixed", "refined", "local", "planned"]


def test_the_full_runs_seeds_are_the_issues():
    args = three_throws.make_arg_parser().parse_args([])
    sets = three_throws.seed_sets(args)
    assert sets["A"] == list(range(0, 2000, 100))
    assert sets["B"] == [200000 + 12 * k for k in range(20)] and sets["B"][-1] == 200228
    sizes = three_throws._sizes(args)
    assert sizes["rate"] == 200 and len(sizes["m2_cases"]) == 4


def _misses(line, m2=False):
    if line["hit_height_true_m"] is None:
        return None
    h = line["hit_height_true_m"] - line["target_height_m"]
    if not m2:
        return h
    if line.get("hit_lateral_true_m") is None:
        return None
    return max(abs(h), abs(line["hit_lateral_true_m"] - line["target_lateral_m"]))


def _check_row(row, lines, m2=False):
    assert [line["seed"] for line in lines] == [row["seed"] + n for n in range(row["throws"])]
    misses = [_misses(line, m2) for line in lines]
    assert row["true_miss_cm"] == pytest.approx([None if x is None else 100 * x for x in misses])
    first = next((n + 1 for n, x in enumerate(misses) if x is not None and abs(x) <= 0.02), None)
    assert row["first_true_success"] == first
    if row["declared_at"] is None:
        assert row["stop_reason"] != "converged"
    else:
        assert row["stop_reason"] == "converged"
        x = misses[row["declared_at"] - 1]
        assert row["declared_true_miss_cm"] == pytest.approx(None if x is None else 100 * x)


def test_the_json_is_a_recount_of_the_log(quick):
    """Walk the log in the study's order: the m = 1 sets (method, then session), the rate's
    sessions, the m = 2 cases, the carries; each session's numbers from its own lines."""
    _, _, out, data = quick
    log = iter(read_attempt_log(out / "three_throws.throws.jsonl.xz"))
    for name, by_method in data["m1"]["sessions"].items():
        for method, rows in by_method.items():
            for row in rows:
                _check_row(row, [next(log) for _ in range(row["throws"])])
            s = data["m1"]["summary"][name][method]
            assert s == three_throws.attempts_summary(rows)
            assert s["failures"] == sum(r["first_true_success"] is None for r in rows)
    for row in data["rate"]["sessions"]:
        _check_row(row, [next(log) for _ in range(row["throws"])])
    assert data["rate"]["summary"] == three_throws.rate_summary(data["rate"]["sessions"])
    for case in data["m2"]["cases"]:
        for row in case["sessions"]:
            lines = [next(log) for _ in range(row["throws"])]
            assert all(line["target_lateral_m"] == three_throws.LATERAL for line in lines)
            _check_row(row, lines, m2=True)
    for chain in data["transfer"]["chains"]:
        start = [next(log) for _ in range(len(chain["start_true_miss_cm"]))]
        assert [line["seed"] for line in start] == [chain["start_seed"] + n for n in range(len(start))]
        for target in chain["carried"]:
            lines = [next(log) for _ in range(len(target["true_miss_cm"]))]
            assert all(line["target_height_m"] == target["height_m"] for line in lines)
            assert [line["seed"] for line in lines] == [target["seed"] + n for n in range(len(lines))]
            misses = [_misses(line) for line in lines]
            assert target["true_miss_cm"] == pytest.approx([None if x is None else 100 * x
                                                            for x in misses])
    assert next(log, None) is None


def test_the_summary_counts_by_hand():
    """Three sessions: true within ±2 cm first at throws 1 and 3 and never (a failure, beyond the
    budget); declared at 2 (true miss 1 cm), 4 (3 cm: false) and never. Median of (1, 3, ∞) is
    3; the 90th percentile falls on ∞: None."""
    rows = [dict(first_true_success=1, declared_at=2, declared_true_miss_cm=1.0, stop_reason="converged"),
            dict(first_true_success=3, declared_at=4, declared_true_miss_cm=-3.0, stop_reason="converged"),
            dict(first_true_success=None, declared_at=None, declared_true_miss_cm=None,
                 stop_reason="not_converging")]
    s = three_throws.attempts_summary(rows)
    assert (s["median_first_true"], s["p90_first_true"], s["failures"]) == (3, None, 1)
    assert (s["declared"], s["false"], s["median_declared_at"]) == (2, 1, 3)
    r = three_throws.rate_summary(rows)
    assert (r["declared"], r["false"]) == (2, 1) and math.isclose(r["false_rate_of_declared"], 0.5)
    assert r["other_stop_reasons"] == {"not_converging": 1}
    assert three_throws.false_declaration(None) and not three_throws.false_declaration(2.0)
