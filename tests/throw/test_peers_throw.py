"""analysis/peers on the m = 1 throw: a quick run of one learner and one peer (one session each,
the coarse step): its JSON against its log, and the default stop rule's replayed declaration
against a session run under that rule."""

import os

os.environ["MPLBACKEND"] = "Agg"  # before anything imports matplotlib

import contextlib
import io

import pytest

pytest.importorskip("scipy")

from analysis import peers  # noqa: E402
from analysis.shared.measures import first_within  # noqa: E402
from diagrams import registry  # noqa: E402
from diagrams.learn import learn  # noqa: E402
from diagrams.logs import read_attempt_log, read_json_file  # noqa: E402


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("peers")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = peers.main(["--quick", "--seeds", "1", "--workers", "1", "--quiet",
                           "--methods", "refined,secant", "--out", str(out)])
    js = out / "peers-throw.json"
    return code, stdout.getvalue(), out, read_json_file(js) if js.exists() else None


def test_the_rows_are_a_recount_of_the_log(quick):
    code, stdout, out, data = quick
    assert code == 0, stdout
    assert list(data["summary"]) == ["refined", "secant"] and "--methods refined,secant" in data["command"]
    log = read_attempt_log(out / "peers-throw.throws.jsonl.xz")
    assert len(log) == data["attempts_made"] == 2 * data["budget"]
    for row in data["sessions"]:
        mine = [r for r in log if r["method"] == row["method"]]
        assert [r["seed"] for r in mine] == [row["seed"] + n for n in range(row["attempts"])]
        misses = [None if r["hit_height_true_m"] is None
                  else abs(r["hit_height_true_m"] - r["target_height_m"]) for r in mine]
        assert row["true_miss_cm"] == pytest.approx([None if x is None else 100 * x for x in misses])
        assert row["first_true_success"] == first_within(misses, 0.02)
        assert row["sim_s"] > 0 and row["own_s"] >= 0
    # the same seeds and the same first command (the model's) for both
    first, other = log[0], log[data["budget"]]
    assert first["command_ms"] == other["command_ms"] and first["seed"] == other["seed"]


def test_the_replayed_declaration_is_the_default_sessions(quick):
    _, _, _, data = quick
    row = next(r for r in data["sessions"] if r["method"] == "refined")
    spec = registry.spec_of("throw")
    scenario = spec.load_scenario()
    spec.quick_scenario(scenario)
    session = learn(spec.make_task(scenario), "refined", seed=row["seed"], max_attempts=data["budget"])
    if session.result.stop_reason == "converged":
        assert row["declared_at"] == session.attempts_to_success
    else:  # it stopped otherwise, before any declaration the replay may find later
        assert row["declared_at"] is None or row["declared_at"] > len(session.attempts)
