"""analysis/stop_rule_rate: a quick run (two sessions a learner, the coarse step) and its counting.

The quick run is too small to say anything about the rate; it checks that the figure, the JSON
and the log are written, that the sessions ran under the library's default stop rule, and that
the JSON's counts are those of the logged throws (the true misses of the declared throws).
"""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io
import math

import pytest
from matplotlib.image import imread

from analysis import stop_rule_rate
from analysis.shared.measures import wilson
from diagrams.learn import DEFAULT_ATTEMPTS
from diagrams.logs import read_attempt_log, read_json_file
from diagrams.seeds import MAX_SEED


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """(exit code, stdout, out dir, JSON) of one quick run."""
    out = tmp_path_factory.mktemp("stop_rule_rate")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = stop_rule_rate.main(["--quick", "--workers", "1", "--quiet", "--out", str(out)])
    js = out / "stop_rule_rate.json"
    return code, stdout.getvalue(), out, read_json_file(js) if js.exists() else None


def test_writes_its_figure_json_and_log(quick):
    code, stdout, out, data = quick
    assert code == 0
    png = out / "stop_rule_rate.png"
    height, width = imread(png).shape[:2]
    assert (width, height) == tuple(round(x * stop_rule_rate.DPI) for x in stop_rule_rate.FIGSIZE)
    assert f"wrote {png}" in stdout and "stop rule rate" in stdout
    log = read_attempt_log(out / "stop_rule_rate.throws.jsonl.xz")
    assert len(log) == data["throws_made"] > 0


def test_the_sessions_ran_under_the_library_default(quick):
    _, _, _, data = quick
    rule = data["stop_rule"]
    assert (rule["kind"], rule["z"], rule["sigma"]) == ("filtered", 1.645, 0.01)
    assert data["throw_budget"] == DEFAULT_ATTEMPTS and data["stall_window"] == 3
    assert math.isclose(data["designed_rate"], 0.05, abs_tol=5e-4)
    assert data["seeds"] == [100000 + DEFAULT_ATTEMPTS * k for k in range(stop_rule_rate.QUICK_SEEDS)]
    assert set(data["summary"]) == {"fixed", "refined", "local"}


def test_the_counts_are_a_recount_of_the_log(quick):
    """Walk the log in the sessions' order; each declared throw's true miss from its own line."""
    _, _, out, data = quick
    log = iter(read_attempt_log(out / "stop_rule_rate.throws.jsonl.xz"))
    declared_any = 0
    for method, rows in data["sessions"].items():
        declared = false = 0
        for row in rows:
            lines = [next(log) for _ in range(row["throws"])]
            assert [line["seed"] for line in lines] == [row["seed"] + n for n in range(row["throws"])]
            if row["declared_at"] is None:
                assert row["stop_reason"] != "converged"
                continue
            assert row["stop_reason"] == "converged"
            line = lines[row["declared_at"] - 1]
            miss = (None if line["hit_height_true_m"] is None
                    else line["hit_height_true_m"] - line["target_height_m"])
            assert row["declared_true_miss_cm"] == pytest.approx(None if miss is None else 100 * miss)
            declared += 1
            false += miss is None or abs(miss) > 0.02
        s = data["summary"][method]
        assert (s["declared"], s["false"], s["sessions"]) == (declared, false, len(rows))
        assert s["false_rate_of_declared_ci95"] == wilson(false, declared)
        assert s["false_rate_of_sessions_ci95"] == wilson(false, len(rows))
        declared_any += declared
    assert next(log, None) is None  # every logged throw belongs to a session
    assert declared_any > 0  # the recount compared at least one declared throw


def test_the_counting_of_hand_made_sessions():
    def row(declared_at, miss_cm, reason="converged"):
        return dict(seed=0, throws=declared_at or 12, stop_reason=reason,
                    declared_at=declared_at, declared_true_miss_cm=miss_cm)

    rows = [row(6, 2.5),      # declared, truly 2.5 cm off: false
            row(7, -1.5),     # declared, truly 1.5 cm off: a true success
            row(5, None),     # declared, but the ball missed the plate: false
            row(None, None, "budget"), row(None, None, "not_converging")]
    s = stop_rule_rate.declaration_counts(rows)
    assert (s["sessions"], s["declared"], s["false"]) == (5, 3, 2)
    assert s["false_rate_of_declared"] == pytest.approx(2 / 3)
    assert s["false_rate_of_sessions"] == pytest.approx(2 / 5)
    assert s["false_rate_of_declared_ci95"] == wilson(2, 3)
    assert s["median_declared_at"] == 6
    assert (s["other_stops"], s["other_stop_reasons"]) == (2, {"budget": 1, "not_converging": 1})
    assert stop_rule_rate.false_declaration(0.025) and stop_rule_rate.false_declaration(-0.025)
    assert not stop_rule_rate.false_declaration(0.015)
    assert stop_rule_rate.false_declaration(None)


def test_seeds_beyond_the_last_are_refused_before_any_throw(tmp_path, capsys):
    code = stop_rule_rate.main(["--quick", "--seed", str(MAX_SEED - 5), "--out", str(tmp_path)])
    assert code == 2
    assert "seeds end at" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
