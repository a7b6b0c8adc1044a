"""A ``.gz`` attempt log (``diagrams.logs.AttemptLog``, ``--log FILE.jsonl.gz``) shared by runs
that append at once, appended to after a run killed outright, cut short or corrupted: every
whole line is read back (by ``attempt_log_lines`` and by gzip itself), and a corrupted file is
one ValueError that names it. Every line here is written by hand."""

from __future__ import annotations

import gzip
import json
import lzma
import os
import pathlib
import shutil
import subprocess
import sys
import zlib

import pytest

from diagrams.logs import AttemptLog, attempt_log_lines, read_attempt_log, xz_compress

ROOT = pathlib.Path(__file__).resolve().parents[2]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))

# Waits for GO to exist, then appends N lines, a few ms apart: the writers overlap.
WRITER = """
import os, sys, time
from diagrams.logs import AttemptLog
path, writer, n, go = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
while not os.path.exists(go):
    time.sleep(0.001)
with AttemptLog(path) as log:
    for k in range(n):
        log.write(dict(writer=writer, n=k, pad="x" * 300))
        time.sleep(0.003)
"""

KILLED = """
import os, signal, sys
from diagrams.logs import AttemptLog
log = AttemptLog(sys.argv[1])
log.write({"n": 1, "x": 0.5})
log.write({"n": 2, "x": 0.25})
os.kill(os.getpid(), signal.SIGKILL)
"""


def gzip_line(data: bytes) -> bytes:
    """A line as its own gzip member, as a ``.gz`` AttemptLog writes it."""
    return gzip.compress(data, compresslevel=9, mtime=0)


def _lines(records) -> list[str]:
    return [json.dumps(r) for r in records]


def _zcat(path: pathlib.Path) -> list[str]:
    """The lines gzip itself reads (the zcat program where there is one)."""
    if shutil.which("zcat"):
        done = subprocess.run(["zcat", str(path)], capture_output=True, timeout=60)
        assert done.returncode == 0, done.stderr
        return done.stdout.decode().splitlines()
    return gzip.decompress(path.read_bytes()).decode().splitlines()


def test_runs_appending_to_one_gz_log_at_once_keep_every_line(tmp_path):
    path, go = tmp_path / "l.jsonl.gz", tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(path), w, "25", str(go)],
                              cwd=ROOT, env=ENV) for w in "abc"]
    go.touch()
    assert [p.wait(timeout=120) for p in procs] == [0, 0, 0]
    records = read_attempt_log(path)
    assert len(records) == 75
    for w in "abc":
        assert [r["n"] for r in records if r["writer"] == w] == list(range(25))
    writers = [r["writer"] for r in records]
    assert writers != sorted(writers), "the writers did not overlap: the test tests nothing"
    assert _zcat(path) == attempt_log_lines(path)


def test_a_gz_log_appended_to_after_a_run_killed_outright_keeps_every_line(tmp_path):
    path = tmp_path / "l.jsonl.gz"
    run = subprocess.run([sys.executable, "-c", KILLED, str(path)], cwd=ROOT, env=ENV, timeout=120)
    assert run.returncode == -9
    with AttemptLog(path) as log:
        log.write({"n": 3, "x": 0.125})
    expected = ['{"n": 1, "x": 0.5}', '{"n": 2, "x": 0.25}', '{"n": 3, "x": 0.125}']
    assert attempt_log_lines(path) == expected
    assert _zcat(path) == expected


def _one_member_per_run(lines, *, end: bool) -> bytes:
    """A log as one gzip member for a run's lines, each sync-flushed; ended or not (a run
    killed outright)."""
    member = zlib.compressobj(9, zlib.DEFLATED, 31)
    data = b"".join(member.compress((x + "\n").encode()) + member.flush(zlib.Z_SYNC_FLUSH)
                    for x in lines)
    return data + (member.flush() if end else b"")


def test_a_log_whose_run_left_its_member_unfinished_is_read_past_it(tmp_path):
    """A member a killed run left unfinished, then others (an ended one, a member per line):
    the unfinished member's lines and every later line."""
    path = tmp_path / "l.jsonl.gz"
    first = [f'{{"run": 1, "n": {n}}}' for n in range(30)]
    second = [f'{{"run": 2, "n": {n}}}' for n in range(3)]
    third = [f'{{"run": 3, "n": {n}}}' for n in range(3)]
    path.write_bytes(_one_member_per_run(first, end=False) + _one_member_per_run(second, end=True)
                     + b"".join(gzip_line((x + "\n").encode()) for x in third))
    assert attempt_log_lines(path) == first + second + third
    path.write_bytes(gzip_line(b'{"n": 1}\n') + bytes(100) + gzip_line(b'{"n": 2}\n') + bytes(7))
    # NUL padding between members, as Python's gzip skips it
    assert attempt_log_lines(path) == ['{"n": 1}', '{"n": 2}']
    assert gzip.decompress(path.read_bytes()) == b'{"n": 1}\n{"n": 2}\n'


LINES = _lines([{"n": n, "x": n / 7, "pad": "y" * (n * 37 % 200)} for n in range(12)])


@pytest.mark.parametrize("layout", ["a member per line", "one member per run"])
def test_a_gz_log_cut_anywhere_gives_its_whole_lines(tmp_path, layout):
    whole = (b"".join(gzip_line((x + "\n").encode()) for x in LINES) if layout == "a member per line"
             else _one_member_per_run(LINES, end=True))
    path = tmp_path / "cut.jsonl.gz"
    seen = set()
    for cut in range(len(whole) + 1):
        path.write_bytes(whole[:cut])
        lines = attempt_log_lines(path)
        assert lines == LINES[:len(lines)], cut
        assert read_attempt_log(path) == [json.loads(x) for x in lines]
        seen.add(len(lines))
    assert seen == set(range(len(LINES) + 1))  # every count of whole lines, up to all of them


@pytest.mark.parametrize("damage", ["a byte flipped", "not gzip", "garbage after the end"])
def test_a_corrupted_gz_log_is_one_value_error_naming_it(tmp_path, damage):
    path = tmp_path / "bad.jsonl.gz"
    data = bytearray(b"".join(gzip_line((x + "\n").encode()) for x in LINES))
    if damage == "a byte flipped":
        data[len(data) // 2] ^= 0x55
    elif damage == "not gzip":
        data = bytearray(b"this is not a gzip file\n" * 4)
    else:
        data += b"\xff" * 64
    path.write_bytes(bytes(data))
    for reader in (attempt_log_lines, read_attempt_log):
        with pytest.raises(ValueError, match=str(path)):
            reader(path)


def test_a_corrupted_xz_log_is_one_value_error_naming_it(tmp_path):
    path = tmp_path / "bad.jsonl.xz"
    data = bytearray(xz_compress("".join(x + "\n" for x in LINES).encode()))
    data[len(data) // 2] ^= 0x55
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=str(path)):
        attempt_log_lines(path)
    path.write_bytes(b"not xz at all")
    with pytest.raises(ValueError, match=str(path)):
        attempt_log_lines(path)


def test_a_line_that_is_not_json_is_a_value_error_naming_the_file_and_line(tmp_path):
    path = tmp_path / "l.jsonl"
    path.write_text('{"n": 1}\n{"n": 2, \n')
    with pytest.raises(ValueError, match=rf"{path}: line 2"):
        read_attempt_log(path)


def test_a_gz_log_reads_as_before_when_written_whole(tmp_path):
    """A log of one ended member per run (as written before a member per line), and a figure's
    committed xz log: read as they always were."""
    path = tmp_path / "old.jsonl.gz"
    path.write_bytes(_one_member_per_run(LINES[:5], end=True) + _one_member_per_run(LINES[5:], end=True))
    assert attempt_log_lines(path) == LINES
    xz = tmp_path / "fig.throws.jsonl.xz"
    xz.write_bytes(xz_compress("".join(x + "\n" for x in LINES).encode()))
    assert attempt_log_lines(xz) == lzma.decompress(xz.read_bytes()).decode().splitlines() == LINES
