"""The committed figures in docs/figures/: each NAME.json (compact, strict) has its picture and
its throws log (NAME.throws.jsonl.gz) beside it, the log loads, and the two agree."""

from __future__ import annotations

import gzip
import json
import pathlib

import pytest

from diagrams.results import STATUSES, read_throw_log, throw_log_lines

FIGURES = pathlib.Path(__file__).resolve().parent.parent / "docs" / "figures"
NAMES = sorted(p.stem for p in FIGURES.glob("*.json"))


def _strict(text):
    return json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))


# The juggle's figures: the study logs every hit (NAME.hits.jsonl.gz), on the default scenario
# and on juggle-upper (juggle_hits-STEM); open-loop bouncing has no attempts to log (a fixed
# stroke), its every bounce is in its JSON; juggle_context's three juggles are in its JSON.
JUGGLE_LOGS = {"juggle_hits": "hits", "juggle_hits-juggle-upper": "hits", "juggle_stability": None,
               "juggle_context": None}
THROW_NAMES = [n for n in NAMES if n not in JUGGLE_LOGS]


def test_every_figure_has_its_json_picture_and_compressed_log():
    assert len(THROW_NAMES) >= 10 and set(JUGGLE_LOGS) <= set(NAMES)
    for name in NAMES:
        assert (FIGURES / f"{name}.png").exists(), name
        kind = JUGGLE_LOGS.get(name, "throws")
        if kind is not None:
            assert (FIGURES / f"{name}.{kind}.jsonl.gz").exists(), name
    assert not list(FIGURES.glob("*.jsonl")), "a log left uncompressed"
    assert {p.name.split(".")[0] for p in FIGURES.glob("*.gz")} <= set(NAMES)


@pytest.mark.parametrize("name", sorted(JUGGLE_LOGS))
def test_the_juggles_json_is_compact_and_strict(name):
    text = (FIGURES / f"{name}.json").read_text(encoding="utf-8")
    data = _strict(text)
    assert text == json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n"
    assert data["scenario"] == (name.split("-", 1)[1] if "-" in name else "juggle")
    if JUGGLE_LOGS[name] == "hits":
        path = FIGURES / f"{name}.hits.jsonl.gz"
        assert gzip.decompress(path.read_bytes()).decode("utf-8").splitlines() == throw_log_lines(path)
        assert read_throw_log(path)


@pytest.mark.parametrize("name", THROW_NAMES)
def test_the_json_is_compact_and_the_log_agrees_with_it(name):
    text = (FIGURES / f"{name}.json").read_text(encoding="utf-8")
    data = _strict(text)
    assert text.count("\n") == 1 and text.endswith("\n"), "written compactly, on one line"
    assert text == json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n"
    path = FIGURES / f"{name}.throws.jsonl.gz"
    assert gzip.decompress(path.read_bytes()).decode("utf-8").splitlines() == throw_log_lines(path)
    log = read_throw_log(path)
    assert log, name
    for record in log:
        assert record["status"] in STATUSES
        assert record["scenario"].startswith(data["scenario"]), (name, record["scenario"])
    # The log holds the throws simulated; a study that reuses a throw counts it once per use.
    if "throws_simulated" in data:
        assert len(log) == data["throws_simulated"]
    if "throws_made" in data:
        assert len(log) <= data["throws_made"]
    assert data["quick"] is False  # the committed figures are full runs


def test_the_m2_log_holds_every_throw_of_its_sessions_and_jacobians():
    data = _strict((FIGURES / "aim_2d.json").read_text(encoding="utf-8"))
    log = read_throw_log(FIGURES / "aim_2d.throws.jsonl.gz")
    # per case: 8 central-difference throws (two points, two commands, ±) and both sessions
    n = sum(8 + len(c["sessions"]["fixed"]["n"]) + len(c["sessions"]["refined"]["n"])
            for c in data["cases"])
    assert len(log) == n
    # the sessions' first throws are the log's: each case starts with its fixed session
    at = 0
    for c in data["cases"]:
        fixed = c["sessions"]["fixed"]
        first = log[at]
        assert first["command_ms"] == pytest.approx(fixed["command_ms"][0], abs=1e-9)
        assert first["azimuth_deg"] == pytest.approx(fixed["azimuth_deg"][0], abs=1e-9)
        at += 8 + len(fixed["n"]) + len(c["sessions"]["refined"]["n"])


def test_transfer_logs_every_throw_it_made():
    data = _strict((FIGURES / "transfer.json").read_text(encoding="utf-8"))
    assert len(read_throw_log(FIGURES / "transfer.throws.jsonl.gz")) == data["throws_made"]
