"""The writers and readers of the committed data agree: a figure's own log (``AttemptLog`` on a
``.xz`` path: a gzip temporary as the throws land, a member a line, one xz stream at its end), the
figures' JSON (``json_file_bytes`` / ``read_json_file``, plain or ``.xz``), and the names the
scripts give them (``analysis.shared.runner``). Every value here is written by hand."""

from __future__ import annotations

import gzip
import io
import json
import lzma
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import diagrams.juggle.program
import diagrams.throw.program
from analysis import figure8, paper_table
from analysis.shared.runner import XZ_JSON, figure_json_path, figure_log_path, read_figure_json
from diagrams.logs import (
    AttemptLog,
    attempt_log_lines,
    json_file_bytes,
    read_attempt_log,
    read_json_file,
    write_json_file,
    xz_compress,
    xz_decompress,
)
from tests.helpers import refused

ROOT = pathlib.Path(__file__).resolve().parents[2]
RECORDS = [{"n": 1, "command_ms": 137.93552797443465, "miss_side": None},
           {"n": 2, "x": 1e-300, "e": [-0.0, 0.1]},
           {"n": 3, "message": "Δψ°"}]
# json.dumps of each, as a log line holds it (ASCII escapes, ", " and ": " separators):
LINES = ['{"n": 1, "command_ms": 137.93552797443465, "miss_side": null}',
         '{"n": 2, "x": 1e-300, "e": [-0.0, 0.1]}',
         '{"n": 3, "message": "\\u0394\\u03c8\\u00b0"}']


def _live(folder: pathlib.Path) -> list[pathlib.Path]:
    return sorted(folder.glob(".*.live.gz"))


def test_an_xz_log_grows_as_readable_gzip_and_ends_as_one_xz_stream(tmp_path):
    path = tmp_path / "fig.throws.jsonl.xz"
    log = AttemptLog(path, replace=True)
    for record in RECORDS[:2]:
        log.write(record)
    # mid-run: the lines so far, whole, in the live temporary; the log itself not yet there
    (live,) = _live(tmp_path)
    assert live.name.startswith(".fig.throws.jsonl.xz.") and not path.exists()
    assert attempt_log_lines(live) == LINES[:2]
    log.write(RECORDS[2])
    assert attempt_log_lines(live) == LINES
    log.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.throws.jsonl.xz"]
    data = path.read_bytes()
    assert data[:6] == b"\xfd7zXZ\x00"  # xz's magic
    assert lzma.decompress(data, format=lzma.FORMAT_XZ).decode() == "".join(x + "\n" for x in LINES)
    assert attempt_log_lines(path) == LINES and read_attempt_log(path) == RECORDS


def test_an_xz_log_is_written_after_ctrl_c_and_dropped_after_an_error(tmp_path):
    path = tmp_path / "fig.throws.jsonl.xz"
    with pytest.raises(KeyboardInterrupt), AttemptLog(path, replace=True) as log:
        log.write(RECORDS[0])
        raise KeyboardInterrupt
    assert attempt_log_lines(path) == LINES[:1] and not _live(tmp_path)
    with pytest.raises(ValueError), AttemptLog(path, replace=True) as log:
        log.write(RECORDS[1])
        raise ValueError("a failed run")
    assert attempt_log_lines(path) == LINES[:1] and not _live(tmp_path)  # the old log stays


KILLED = """
import os, signal, sys
from diagrams.logs import AttemptLog
log = AttemptLog(sys.argv[1], replace=True)
log.write({"n": 1, "x": 0.5})
log.write({"n": 2, "x": 0.25})
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_run_killed_outright_leaves_its_live_log_readable_to_the_last_line(tmp_path):
    path = tmp_path / "fig.throws.jsonl.xz"
    run = subprocess.run([sys.executable, "-c", KILLED, str(path)], cwd=ROOT, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert run.returncode == -9 and not path.exists()
    (live,) = _live(tmp_path)
    assert attempt_log_lines(live) == ['{"n": 1, "x": 0.5}', '{"n": 2, "x": 0.25}']
    # a gzip member per line: what the killed run wrote is a whole gzip file, as gzip reads it
    assert gzip.decompress(live.read_bytes()) == b'{"n": 1, "x": 0.5}\n{"n": 2, "x": 0.25}\n'


def test_the_xz_reader_reads_every_stream_and_the_whole_lines_of_one_cut_short(tmp_path):
    text = "".join(f'{{"n": {n}, "x": {n / 7!r}}}\n' for n in range(20000)).encode()
    path = tmp_path / "log.jsonl.xz"
    path.write_bytes(xz_compress(b'{"n": -1}\n') + xz_compress(text))
    assert attempt_log_lines(path) == ['{"n": -1}'] + text.decode().splitlines()
    whole = xz_compress(text)
    assert xz_decompress(whole) == (text, True)
    path.write_bytes(whole[:len(whole) // 2])
    lines = attempt_log_lines(path)
    assert xz_decompress(path.read_bytes())[1] is False
    assert 0 < len(lines) < 20000 and lines == text.decode().splitlines()[:len(lines)]


def test_an_xz_log_cannot_be_appended_to(tmp_path):
    with pytest.raises(ValueError, match="cannot be appended"):
        AttemptLog(tmp_path / "mine.jsonl.xz")
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("program", [diagrams.throw.program.main, diagrams.juggle.program.main, figure8.main,
                                     paper_table.main])
def test_every_program_refuses_an_xz_log_before_anything_runs(capsys, tmp_path, program):
    log = tmp_path / "mine.jsonl.xz"
    argv = ["--log", str(log)] + (["--out", str(tmp_path / "out")] if program is figure8.main else [])
    line = refused(capsys, program, argv)
    assert "--log" in line and "cannot be appended" in line
    assert not list(tmp_path.iterdir())


DATA = {"a": [0.1, 1e-300, -0.0], "s": "ψ", "none": None}
TEXT = '{"a":[0.1,1e-300,-0.0],"s":"\\u03c8","none":null}\n'


def test_a_figures_json_is_written_compact_plain_or_xz_and_read_back(tmp_path):
    plain, packed = tmp_path / "f.json", tmp_path / "f.json.xz"
    assert json_file_bytes(DATA, plain) == TEXT.encode()
    write_json_file(plain, DATA)
    write_json_file(packed, DATA)
    assert plain.read_text() == TEXT
    assert lzma.decompress(packed.read_bytes(), format=lzma.FORMAT_XZ).decode() == TEXT
    assert read_json_file(plain) == DATA and read_json_file(packed) == DATA
    with pytest.raises(ValueError):
        json_file_bytes({"x": float("nan")}, packed)
    packed.write_bytes(xz_compress(b'{"x":NaN}\n'))
    with pytest.raises(ValueError, match="NaN"):
        read_json_file(packed)
    packed.write_bytes(xz_compress(TEXT.encode())[:-12])
    with pytest.raises(ValueError, match="cut short"):
        read_json_file(packed)


def test_the_scripts_name_their_files_and_read_them_by_the_same_names(tmp_path):
    assert figure_json_path(tmp_path, "figure5") == tmp_path / "figure5.json"
    assert figure_json_path(tmp_path, "noise_filtering") == tmp_path / "noise_filtering.json.xz"
    assert figure_log_path(tmp_path, "figure5") == tmp_path / "figure5.throws.jsonl.xz"
    assert figure_log_path(tmp_path, "juggle_hits", "hits") == tmp_path / "juggle_hits.hits.jsonl.xz"
    assert set(XZ_JSON) == {"local_model", "modular", "noise_filtering", "transfer"}
    for name in ("figure5", "transfer"):
        write_json_file(figure_json_path(tmp_path, name), DATA)
        assert read_figure_json(tmp_path, name) == DATA
    assert json.loads((tmp_path / "figure5.json").read_text()) == DATA


def _hit(n, status, apex=None, landing=None, *, method="fixed", seed0=7, p=None, incoming=None,
         context=None, hits=None, e=None) -> dict:
    """A juggle study's record, as analysis.juggle_hits.juggle writes it."""
    from diagrams.juggle.results import JuggleResult
    result = JuggleResult(command=np.array([2.5, 0.0, 0.0]), status=status, seed=seed0 + n,
                          p_d=np.array([0.5, 0.0, 0.0]), incoming=incoming, p=p, context=context,
                          final=status != "hit", apex_true=apex, incoming_landing_true=landing,
                          hits=n + (status == "hit") if hits is None else hits)
    record = dict(method=method, seed0=seed0, n=n, **result.to_json())
    if e is not None:
        record["e"] = e
    return record


def test_the_juggle_hits_log_leaves_out_what_it_can_recompute_and_gives_it_back(tmp_path):
    from analysis import juggle_hits
    s0, s1 = [0.0, 0.0, 0.0, 0.0, 0.0, -3.0], [0.125, -0.5, 0.0, 0.25, 0.5, -3.0]
    z = [-0.0, 0.0, 0.0, 0.0, 0.0, -2.0]
    records = [
        _hit(0, "hit", p=[0.75, 0.125, -0.5], incoming=s0, context=s1),
        _hit(0, "hit", method="none", p=[0.25, 0.0, 0.0], incoming=s0, context=z),
        _hit(1, "hit", p=[0.375, 0.25, 0.0], incoming=s1, context=[0.25, 0.0, 1e-16, 0.0, 0.0, -2.5]),
        _hit(2, "hit", p=[0.8, 0.0, 0.0], incoming=s1, context=None, e=[0.3, 0.0, 0.0]),
        _hit(3, "out_of_range", hits=0),
        _hit(1, "dropped", method="none", incoming=z),
    ]
    path = figure_log_path(tmp_path, "juggle_hits", "hits")
    with juggle_hits.HitsLog(path) as log:
        for r in records:
            log.write(r)
    lines = [json.loads(x) for x in attempt_log_lines(path)]
    # the fields each line keeps, beside method, seed0, n, c, status, final, the times, the
    # true apex and landing, frames and message: a run's first line keeps p_d and incoming;
    # the landing (x, y) is p's, so the context keeps the rest: not where it is -0.0 against
    # p's 0.0; a second line's incoming is the previous context (not s1 at n = 2: that line's
    # previous is n = 1's); e = p − p_d (not 0.3 where p − p_d is 0.30000000000000004); seed
    # = seed0 + n, hits = n + 1 after a hit, n else (0 kept at an out_of_range).
    kept = [{k: x[k] for k in ("p", "e", "p_d", "incoming", "context", "context_rest", "seed", "hits")
             if k in x} for x in lines]
    assert kept == [
        dict(p=[0.75, 0.125, -0.5], p_d=[0.5, 0.0, 0.0], incoming=s0, context_rest=[0.0, 0.25, 0.5, -3.0]),
        dict(p=[0.25, 0.0, 0.0], p_d=[0.5, 0.0, 0.0], incoming=s0, context=z),
        dict(p=[0.375, 0.25, 0.0], context_rest=[1e-16, 0.0, 0.0, -2.5]),
        dict(p=[0.8, 0.0, 0.0], e=[0.3, 0.0, 0.0], incoming=s1, context=None),
        dict(p=None, context=None, hits=0),  # incoming None: n = 2's context
        dict(p=None, context=None),
    ]
    assert juggle_hits.read_hits(path) == records
    assert [list(r) for r in juggle_hits.read_hits(path)] == [list(juggle_hits.FIELDS)] * 6
    # as they land: the live temporary's lean lines read back whole, before the log is closed
    log = juggle_hits.HitsLog(tmp_path / "again.hits.jsonl.xz")
    for r in records[:3]:
        log.write(r)
    assert [juggle_hits.read_hits(live) for live in _live(tmp_path)] == [records[:3]]
    log.close()
    assert juggle_hits.read_hits(tmp_path / "again.hits.jsonl.xz") == records[:3] and not _live(tmp_path)
    with pytest.raises(ValueError, match="not a juggle study's hit record"):
        juggle_hits.lean_hit(dict(records[0], extra=1), None)
    with pytest.raises(ValueError, match="lacks p_d"):  # a later line read without its run's first
        juggle_hits.full_hit(lines[2], None)
    assert records[3]["p"][0] - 0.5 == 0.30000000000000004


def test_the_juggles_json_leaves_out_what_its_log_holds_and_gets_it_back(tmp_path):
    from analysis import juggle_hits
    # three attempts: two hits (true apexes 0.75 and 0.25 m), then the ball is lost
    with juggle_hits.HitsLog(figure_log_path(tmp_path, "juggle_hits", "hits")) as log:
        log.write(_hit(0, "hit", 0.75, [0.0, 0.0]))
        log.write(_hit(1, "hit", 0.25, [0.125, -0.5]))
        log.write(_hit(2, "dropped", None, [0.375, 0.0]))
    run = dict(method="fixed", seed=7, consecutive_hits=2, apex_true_error=[0.25, -0.25],
               landing_true=[[0.125, -0.5], [0.375, 0.0]])
    data = dict(p_d=[0.5, 0.0, 0.0], runs=[run])
    assert juggle_hits.stored(data) == dict(p_d=[0.5, 0.0, 0.0],
                                            runs=[dict(method="fixed", seed=7, consecutive_hits=2)])
    write_json_file(figure_json_path(tmp_path, "juggle_hits"), juggle_hits.stored(data))
    assert (tmp_path / "juggle_hits.json").read_text() == (
        '{"p_d":[0.5,0.0,0.0],"runs":[{"method":"fixed","seed":7,"consecutive_hits":2}]}\n')
    assert juggle_hits.read_figure(tmp_path) == data
    write_json_file(figure_json_path(tmp_path, "juggle_hits"),
                    juggle_hits.stored(dict(data, runs=[dict(run, seed=8)])))
    with pytest.raises(ValueError, match="lacks fixed seed 8"):  # a run the log does not hold
        juggle_hits.read_figure(tmp_path)


def _png(mode, pixels, dpi=110) -> bytes:
    from PIL import Image, PngImagePlugin
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", "by hand")
    out = io.BytesIO()
    Image.fromarray(np.array(pixels, dtype=np.uint8), mode).save(out, format="PNG", pnginfo=info,
                                                                   dpi=(dpi, dpi))
    return out.getvalue()


def test_a_png_is_stored_with_the_same_pixels_and_no_alpha_where_all_are_opaque():
    from PIL import Image

    from analysis.shared.runner import compact_png
    opaque = [[[255, 0, 0, 255], [0, 128, 255, 255]], [[1, 2, 3, 255], [250, 251, 252, 255]]]
    out = Image.open(io.BytesIO(compact_png(_png("RGBA", opaque))))  # 4 colours: a palette, no alpha
    assert out.mode == "P" and "transparency" not in out.info
    assert np.asarray(out.convert("RGB")).tolist() == [[p[:3] for p in row] for row in opaque]
    assert out.text == {"Software": "by hand"} and round(out.info["dpi"][0]) == 110
    seen = [[[255, 0, 0, 255], [0, 128, 255, 128]], [[1, 2, 3, 0], [250, 251, 252, 255]]]
    out = Image.open(io.BytesIO(compact_png(_png("RGBA", seen))))  # alpha that says something
    assert out.mode == "RGBA" and np.asarray(out).tolist() == seen


def test_save_png_writes_what_matplotlib_drew(tmp_path):
    from matplotlib.figure import Figure
    from PIL import Image

    from analysis.shared.runner import save_png
    fig = Figure(figsize=(2, 1))
    fig.add_subplot().plot([0, 1], [1, 0])
    drawn = io.BytesIO()
    fig.savefig(drawn, format="png", dpi=50)
    save_png(fig, tmp_path / "f.png", dpi=50)
    saved = Image.open(tmp_path / "f.png")
    assert saved.size == (100, 50) and saved.mode in ("RGB", "P")  # P: at most 256 colours
    assert (np.asarray(saved.convert("RGB")) == np.asarray(Image.open(drawn).convert("RGB"))).all()


def test_a_png_of_at_most_256_colours_is_stored_as_a_palette_of_exactly_them():
    from PIL import Image

    from analysis.shared.runner import compact_png
    three = [[[255, 0, 0, 255], [0, 128, 255, 255]], [[1, 2, 3, 255], [255, 0, 0, 255]]]
    out = Image.open(io.BytesIO(compact_png(_png("RGBA", three))))
    assert out.mode == "P" and len(out.getpalette()) // 3 <= 256
    assert np.asarray(out.convert("RGB")).tolist() == [[p[:3] for p in row] for row in three]
    assert out.text == {"Software": "by hand"} and round(out.info["dpi"][0]) == 110
    # 257 colours (grey levels 0-255 and one red pixel): no palette holds them, RGB is kept
    many = [[[v, v, v] for v in range(256)] + [[255, 0, 0]]]
    out = Image.open(io.BytesIO(compact_png(_png("RGB", many))))
    assert out.mode == "RGB" and np.asarray(out).tolist() == many
    exactly = [[[v, v, v] for v in range(256)]]  # 256: the palette, every grey kept
    out = Image.open(io.BytesIO(compact_png(_png("RGB", exactly))))
    assert out.mode == "P" and np.asarray(out.convert("RGB")).tolist() == exactly


def _throw(c_ms, seed, status, error, true):
    return dict(scenario="paper", command_ms=c_ms, status=status, seed=seed, target_height_m=-1.0,
                error_m=error, hit_height_true_m=None if true is None else -1.0 + true)


def test_the_noise_filtering_json_leaves_out_its_sessions_throws_and_gets_them_back(tmp_path):
    from analysis import noise_filtering as nf
    # one job (σ = 1 cm, base seed 7): fixed makes throws 0 and 1; kalman's throw 0 is the
    # same throw (SharedThrows), its throw 1 has fixed's command in ms but is another throw
    # (another c in s: it missed), so the log holds it too; then the local slope's two throws.
    log = [_throw(140.0, 7, "hit", 0.25, 0.25), _throw(141.0, 8, "hit", 0.125, 0.125),
           _throw(141.0, 8, "missed_plate", None, None), _throw(146.5, 0, "hit", 0.0, 0.0),
           _throw(147.5, 0, "hit", -0.0625, -0.0625)]
    def session(learner, status, error):
        return dict(sigma_cm=1.0, learner=learner, seed=7, stop_reason="budget",
                    command_ms=[140.0, 141.0], seeds=[7, 8], status=["hit", status],
                    error_cm=[25.0, error], true_error_cm=[25.0, error], true_within=None, declared={})
    data = dict(sigmas_cm=[1.0], seeds=[7], summary=dict(fixed={}, kalman={}),
                sessions=[session("fixed", "hit", 12.5), session("kalman", "missed_plate", None)])
    written = nf.stored(data)
    assert [{k: r[k] for k in ("throws", "shared")} for r in written["sessions"]] == [
        dict(throws=2, shared=[]), dict(throws=2, shared=[[0, "fixed"]])]
    assert list(written["sessions"][0]) == ["sigma_cm", "learner", "seed", "stop_reason", "throws", "shared",
                                           "true_within", "declared"]
    with AttemptLog(figure_log_path(tmp_path, "noise_filtering"), replace=True) as throw_log:
        for record in log:
            throw_log.write(record)
    write_json_file(figure_json_path(tmp_path, "noise_filtering"), written)
    back = nf.read_figure(tmp_path)
    assert back == data and [list(r) for r in back["sessions"]] == [list(r) for r in data["sessions"]]
    with AttemptLog(figure_log_path(tmp_path, "noise_filtering"), replace=True) as throw_log:
        for record in log[:3] + log[4:]:  # a slope throw lost
            throw_log.write(record)
    with pytest.raises(ValueError, match="the log holds 4 throws, the sessions 3 and the slope 2"):
        nf.read_figure(tmp_path)
    write_json_file(figure_json_path(tmp_path, "noise_filtering"), data)  # as --log writes it
    assert nf.read_figure(tmp_path) == data
