"""The committed figures in docs/figures/: each figure's JSON (compact, strict: NAME.json, or
NAME.json.xz for the studies of ``analysis.shared.runner.XZ_JSON``) has its picture and its log
(NAME.throws.jsonl.xz) beside it, every compressed file is one whole xz stream, the log loads,
and the two agree."""

from __future__ import annotations

import json
import lzma
import pathlib

import pytest

from analysis.shared.runner import XZ_JSON, figure_json_path, figure_log_path, read_figure_json
from diagrams.logs import attempt_log_lines, json_text, read_attempt_log
from diagrams.throw.results import STATUSES
from diagrams.throw.scenario import load_scenario

FIGURES = pathlib.Path(__file__).resolve().parents[2] / "docs" / "figures"
NAMES = sorted({p.name.split(".")[0] for p in FIGURES.glob("*.json*")})


def _strict(text):
    return json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in JSON"))


# The juggle's figures: the study logs every hit (NAME.hits.jsonl.xz); the study on
# juggle-upper (juggle_hits-STEM) is committed as its JSON and picture, its 2.4 MB log left to
# its command (docs/juggling.md), to keep docs/figures lean; open-loop bouncing has no attempts
# to log (a fixed stroke), its every bounce is in its JSON; juggle_context's three juggles are
# in its JSON.
JUGGLE_LOGS = {"juggle_hits": "hits", "juggle_hits-juggle-upper": None, "juggle_stability": None,
               "juggle_context": None, "peers-juggle": None}  # peers-juggle's: test_the_peers_logs_...
THROW_NAMES = [n for n in NAMES if n not in JUGGLE_LOGS]


def _json_text(name) -> str:
    """The JSON's text, decompressed by lzma itself (not by the project's reader)."""
    path = figure_json_path(FIGURES, name)
    raw = path.read_bytes()
    return (lzma.decompress(raw, format=lzma.FORMAT_XZ) if name in XZ_JSON else raw).decode("utf-8")


def test_every_figure_has_its_json_picture_and_compressed_log():
    assert len(THROW_NAMES) >= 10 and set(JUGGLE_LOGS) - {"peers-juggle"} <= set(NAMES) \
        and set(XZ_JSON) <= set(NAMES)
    for name in NAMES:
        assert figure_json_path(FIGURES, name).exists(), name
        assert (FIGURES / f"{name}.png").exists(), name
        kind = JUGGLE_LOGS.get(name, "throws")
        if kind is not None:
            assert figure_log_path(FIGURES, name, kind).exists(), name
    assert not list(FIGURES.glob("*.jsonl")), "a log left uncompressed"
    assert not list(FIGURES.glob("*.gz")), "a log left in gzip (the figures' logs are .xz)"
    assert not [n for n in XZ_JSON if (FIGURES / f"{n}.json").exists()], "a JSON stored twice"
    assert {p.name.split(".")[0] for p in FIGURES.glob("*.xz")} <= set(NAMES)
    for path in FIGURES.glob("*.xz"):  # each one whole xz stream, as the writers end it
        assert path.read_bytes()[:6] == b"\xfd7zXZ\x00", path.name
        lzma.decompress(path.read_bytes(), format=lzma.FORMAT_XZ)


@pytest.mark.parametrize("name", sorted(JUGGLE_LOGS))
def test_the_juggles_json_is_compact_and_strict(name):
    text = _json_text(name)
    data = _strict(text)
    assert text == json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n"
    assert read_figure_json(FIGURES, name) == data and json_text(data) == text
    assert data["scenario"] == (name.split("-", 1)[1] if "-" in name else "juggle")
    if JUGGLE_LOGS[name] == "hits":
        from analysis import juggle_hits
        assert not any(set(juggle_hits.PER_HIT) & set(r) for r in data["runs"])  # the log's
        full = juggle_hits.read_figure(FIGURES, name)
        assert juggle_hits.stored(full) == data
        path = figure_log_path(FIGURES, name, "hits")
        assert lzma.decompress(path.read_bytes()).decode("utf-8").splitlines() == attempt_log_lines(path)
        log = juggle_hits.read_hits(path)
        # every juggle's hits are in the log (and the attempt that lost the ball, if one did)
        runs = [(r["method"], r["seed"], r["consecutive_hits"]) for r in data["runs"]]
        assert all(len(r["apex_true_error"]) == len(r["landing_true"]) == r["consecutive_hits"]
                   for r in full["runs"])
        hits = {}
        for record in log:
            key = (record["method"], record["seed0"])
            hits[key] = hits.get(key, 0) + (record["status"] == "hit")
        assert [(m, s, hits.get((m, s))) for m, s, _ in runs] == runs


@pytest.mark.parametrize("name", THROW_NAMES)
def test_the_json_is_compact_and_the_log_agrees_with_it(name):
    text = _json_text(name)
    data = _strict(text)
    assert text.count("\n") == 1 and text.endswith("\n"), "written compactly, on one line"
    assert text == json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n"
    assert read_figure_json(FIGURES, name) == data
    path = figure_log_path(FIGURES, name)
    assert lzma.decompress(path.read_bytes()).decode("utf-8").splitlines() == attempt_log_lines(path)
    log = read_attempt_log(path)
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
    # Made by the robot the scenario now is: a figure of another flight model (the sampled
    # one) would not be the default's.
    assert data.get("flight_model") == load_scenario(data["scenario"]).simulation.flight_model \
        == "continuous", (name, data.get("flight_model"))


def test_the_m2_log_holds_every_throw_of_its_sessions_and_jacobians():
    data = read_figure_json(FIGURES, "aim_2d")
    log = read_attempt_log(figure_log_path(FIGURES, "aim_2d"))
    # per case: 8 central-difference throws (two points, two commands, ±) and both sessions;
    # a run that counts its throws (throws_simulated) made those the sessions share and J at
    # c* = c0 (the refined session unconverged) once
    def simulated(c):
        return c.get("throws_simulated", 8 + len(c["sessions"]["fixed"]["n"])
                     + len(c["sessions"]["refined"]["n"]))
    n = sum(simulated(c) for c in data["cases"])
    assert len(log) == n
    # the sessions' first throws are the log's: each case starts with its fixed session
    at = 0
    for c in data["cases"]:
        fixed = c["sessions"]["fixed"]
        first = log[at]
        assert first["command_ms"] == pytest.approx(fixed["command_ms"][0], abs=1e-9)
        assert first["azimuth_deg"] == pytest.approx(fixed["azimuth_deg"][0], abs=1e-9)
        at += simulated(c)


PEERS_NAMES = [n for n in NAMES if n.startswith("peers-")]


@pytest.mark.parametrize("name", PEERS_NAMES)
def test_the_peers_logs_hold_every_session_attempt_by_attempt(name):
    """analysis.peers: each session's lines (method, base seed) are its attempts n = 0, 1, …
    at seeds base + n, as many as its row says, and the log holds no other attempt."""
    data = read_figure_json(FIGURES, name)
    assert data["quick"] is False and len(data["seeds"]) >= 20
    log = read_attempt_log(figure_log_path(FIGURES, name, "hits" if data["task"] == "juggle" else "throws"))
    assert len(log) == data["attempts_made"]
    lines: dict = {}
    for r in log:
        lines.setdefault((r["method"], r["seed0"]), []).append(r)
    for row in data["sessions"]:
        mine = lines.pop((row["method"], row["seed"]))
        assert [r["n"] for r in mine] == list(range(row["attempts"])), (row["method"], row["seed"])
        assert [r["seed"] for r in mine] == [row["seed"] + r["n"] for r in mine]
    training = data.get("rl_training")
    rest = [] if training is None else lines.pop(("sac-training", data["seeds"][0]))
    assert not lines and len(rest) == (0 if training is None else training["episodes"])
    assert {m: sorted({r["seed"] for r in data["sessions"] if r["method"] == m})
            for m in data["summary"]} == {m: data["seeds"] for m in data["summary"]}


def test_transfer_logs_every_throw_it_made():
    data = read_figure_json(FIGURES, "transfer")
    assert len(read_attempt_log(figure_log_path(FIGURES, "transfer"))) == data["throws_made"]


# The SHA-256 of the committed juggle hits log's records, one JSON line each (json.dumps), as
# its reader gives them back: the log is stored leaner (analysis.juggle_hits.lean_hit). At
# 93e86b8 this was checked against the study's own records (every field of every hit); the
# log was re-run on 2026-12-22 (the juggle's integrator new at every begin, the planned learner
# among the methods: 27 836 records, 180 runs), and this pins what its reader gives back.
JUGGLE_HITS_RECORDS_SHA256 = "45566617f1e2f5e361a68ae0338029ab732c23d5ba908f0f7cbc04fb01e4b3c8"


def test_the_juggle_hits_log_gives_back_every_record_the_study_wrote():
    import hashlib

    from analysis import juggle_hits

    path = figure_log_path(FIGURES, "juggle_hits", "hits")
    records = juggle_hits.read_hits(path)
    text = "".join(json.dumps(r) + "\n" for r in records)
    assert len(records) == 27836
    assert hashlib.sha256(text.encode("utf-8")).hexdigest() == JUGGLE_HITS_RECORDS_SHA256
    # and the committed lines are the lean ones: written again, the same lines
    lines, previous = [], {}
    for r in records:
        lines.append(json.dumps(juggle_hits.lean_hit(r, previous.get((r["method"], r["seed0"])))))
        previous[(r["method"], r["seed0"])] = r
    assert lines == attempt_log_lines(path)
    kept = [set(json.loads(x)) & {"e", "p_d", "incoming", "context"} for x in lines]
    assert not any("e" in k for k in kept)  # e = p − p_d, bit for bit, on every line
    # a hit's context begins with its landing (x, y), p's; a lost ball's is None, kept
    assert [r["status"] == "hit" for r in records] == ["context" not in k for k in kept]
    assert sum("incoming" in k for k in kept) == sum("p_d" in k for k in kept) == 180  # the runs' first


# The SHA-256 of the committed noise_filtering JSON's whole text (json_text), every session's
# throws in it: the JSON is stored without the sessions' per-throw arrays, which
# analysis.noise_filtering.read_figure gives back from the log. The hash is of the committed
# pair's read-back (the study writes only the stored form), so it pins the pair against
# change; that a run's read-back sessions are its logged throws is
# tests/throw/test_noise_filtering.py's.
NOISE_FILTERING_JSON_SHA256 = "9baedd4133846c69fae1fcfa22fddf5216e5f5273eaee60048959f265eefe8cf"


def test_the_noise_filtering_json_gives_back_every_session_throw_from_its_log():
    import hashlib

    from analysis import noise_filtering as nf

    written = read_figure_json(FIGURES, "noise_filtering")
    assert not any(set(nf.PER_THROW) & set(r) for r in written["sessions"])  # the log's
    full = nf.read_figure(FIGURES)
    assert hashlib.sha256(json_text(full).encode("utf-8")).hexdigest() == NOISE_FILTERING_JSON_SHA256
    assert nf.stored(full) == written
    assert sum(len(r["command_ms"]) for r in full["sessions"]) == full["throws_made"] == 24072
