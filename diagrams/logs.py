"""Logs and data files every task shares: the JSON-lines attempt log written as the
attempts land (plain, gzip or one xz stream), the figures' JSON files (plain or .xz), their
strict readers, and finite_or_none for JSON's null."""

from __future__ import annotations

import contextlib
import fcntl
import json
import lzma
import math
import os
import pathlib
import tempfile
import zlib

# xz for the committed data (logs, large JSONs): on the 17 MB juggle log 2.78 MB against
# gzip -9's 3.66 MB. Preset 6 (8 MiB dictionary, about 94 MiB to compress) with the extreme
# flag: 2.78 MB in 17 s there, as small as 9 extreme (64 MiB dictionary); preset 6 or 9
# alone gave 2.83 MB in 12 s.
XZ_PRESET = 6 | lzma.PRESET_EXTREME


def xz_compress(data: bytes) -> bytes:
    """One xz stream (CRC64) of data, at ``XZ_PRESET``."""
    return lzma.compress(data, format=lzma.FORMAT_XZ, check=lzma.CHECK_CRC64, preset=XZ_PRESET)


def xz_decompress(data: bytes) -> tuple[bytes, bool]:
    """Every xz stream of data, concatenated, and whether the last one ended (False: the data
    was cut short, and the bytes are what its blocks gave up to the cut)."""
    out = []
    while data:
        stream = lzma.LZMADecompressor(format=lzma.FORMAT_XZ)
        out.append(stream.decompress(data))
        if not stream.eof:
            return b"".join(out), False
        data = stream.unused_data
    return b"".join(out), True


def json_text(data) -> str:
    """A figure's JSON as it is written: compact (one line) and strict."""
    return json.dumps(data, separators=(",", ":"), allow_nan=False) + "\n"


def json_file_bytes(data, path) -> bytes:
    """The bytes of ``json_text(data)`` as a file at path holds them: UTF-8, one xz stream if
    the name ends in ``.xz``."""
    raw = json_text(data).encode("utf-8")
    return xz_compress(raw) if pathlib.Path(path).suffix == ".xz" else raw


def write_json_file(path, data) -> None:
    """Writes ``json_file_bytes(data, path)`` to path."""
    pathlib.Path(path).write_bytes(json_file_bytes(data, path))


def read_json_file(path):
    """A figure's JSON, plain or ``.xz``, as strict JSON (NaN or ±Infinity is a ValueError)."""
    path = pathlib.Path(path)
    raw = path.read_bytes()
    if path.suffix == ".xz":
        raw, whole = xz_decompress(raw)
        if not whole:
            raise ValueError(f"{path}: the xz stream is cut short")
    return json.loads(raw.decode("utf-8"), parse_constant=_no_constant)


def finite_or_none(x) -> float | None:
    """A plain float for JSON, or None for a missing or non-finite value."""
    return float(x) if x is not None and math.isfinite(x) else None


class AttemptLog:
    """A JSON-lines file of throws, opened at its first line and written as each lands.

    A run that throws nothing writes nothing; an interrupted one keeps every throw it made.
    The path is resolved (a symlink is written through to its target, never replaced).
    An existing file is appended to, each line whole under an exclusive ``fcntl.flock`` (so
    runs sharing one log never break a line). With ``replace`` (a figure's own log, which must
    hold that figure's throws and no others) the lines go to a temporary beside the file as
    they land, renamed over it when the log is closed, also after Ctrl-C or SIGTERM; closed
    by an error (``close(keep=False)``), the old file stays as it was.
    A ``.gz`` path is written gzipped, each line its own complete gzip member (``gzip_line``)
    written in one write under the lock: the file is at every moment a valid multi-member gzip
    stream (``zcat`` reads it), whatever the runs sharing it and wherever one was killed.
    A ``.xz`` path (only with ``replace``: a figure's own log) grows as a gzip temporary of the
    same kind (``.NAME.*.live.gz``, readable line by line after a crash, as a ``.gz`` log):
    Python's lzma has no sync flush, so an xz stream cannot be read up to its last line before
    it ends. Closed with keep, the lines are written as one xz stream (``xz_compress``) renamed
    into place and the temporary removed; a run killed outright leaves the temporary.
    Use it as a context manager, or call close().
    """

    def __init__(self, path, *, replace: bool = False):
        self.path = pathlib.Path(os.path.realpath(os.fspath(path)))
        self.replace, self._fd, self._temp = replace, None, None
        self._xz = self.path.suffix == ".xz"
        self._gzip = self.path.suffix == ".gz" or self._xz  # a gzip member per line
        if self._xz and not replace:
            raise ValueError(APPEND_XZ_REFUSAL)

    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.replace:
            fd, name = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.",
                                        suffix=".live.gz" if self._xz else ".tmp")
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)
            self._fd, self._temp = fd, name
        else:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)

    def write(self, record: dict) -> None:
        data = (json.dumps(record, allow_nan=False) + "\n").encode("utf-8")
        if self._fd is None:
            self._open()
        self._write(gzip_line(data) if self._gzip else data)

    def _write(self, data: bytes) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_EX)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._fd, view):]
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_UN)

    def close(self, *, keep: bool = True) -> None:
        """Closes the file; with ``replace``, renames this run's lines into place (keep) or
        drops them (the old file stays)."""
        if self._fd is None:
            return
        os.close(self._fd)
        self._fd = None
        if self._temp is not None:
            temp, self._temp = self._temp, None
            if keep and self._xz:
                self._write_xz(pathlib.Path(temp))
            elif keep:
                os.replace(temp, self.path)
            else:
                os.unlink(temp)

    def _write_xz(self, live: pathlib.Path) -> None:
        """The live gzip temporary's lines as one xz stream, renamed into place; then the
        temporary is removed (it stays if the xz could not be written)."""
        lines = attempt_log_lines(live)
        data = xz_compress("".join(line + "\n" for line in lines).encode("utf-8"))
        fd, name = tempfile.mkstemp(dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp")
        try:
            os.fchmod(fd, os.stat(live).st_mode & 0o777)
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(name, self.path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(name)
            raise
        os.unlink(live)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(keep=exc_type is None or issubclass(exc_type, KeyboardInterrupt))


APPEND_XZ_REFUSAL = ("an .xz log cannot be appended to as the throws land (xz has no sync flush "
                     "here); name it .jsonl.gz or .jsonl")


def gzip_line(data: bytes) -> bytes:
    """One complete gzip member (mtime 0, level 9) of data: a ``.gz`` log's line. Its window
    just covers the line (1 KiB to 32 KiB): as small as the full one, five times faster to
    start on a line of a few hundred bytes."""
    window = min(15, max(10, len(data).bit_length()))
    member = zlib.compressobj(9, zlib.DEFLATED, 16 + window)
    return member.compress(data) + member.flush()


_GZIP_MAGIC = b"\x1f\x8b\x08"  # a gzip member's first bytes: ID1, ID2, deflate


def _gzip_member(view: memoryview, start: int) -> tuple[bytes, int | None, zlib.error | None]:
    """The member of view starting at start: its text, where it ends (None if view ends
    first: cut short) and the zlib error that stopped it (None if none). Fed in chunks that
    grow from 4 KiB, so a log of many small members is read in linear time."""
    member, parts, at, size = zlib.decompressobj(wbits=31), [], start, 4096
    try:
        while at < len(view) and not member.eof:
            chunk = view[at:at + size]
            parts.append(member.decompress(chunk))
            at += len(chunk)
            size = min(2 * size, 1 << 20)
    except zlib.error as e:
        return b"".join(parts), None, e
    return b"".join(parts), (at - len(member.unused_data) if member.eof else None), None


def _whole_lines(text: bytes) -> bytes:
    return text[:text.rfind(b"\n") + 1]


def _gzip_text(data: bytes, path) -> bytes:
    """Every line of a ``.gz`` log's members. A member cut short by the end of the file (a
    run killed as it wrote, a copy cut short) gives its whole lines. A member that stops
    decoding at the start of another (one a killed run left unfinished, then appended to)
    gives its whole lines up to there, and the reading goes on with the next. NUL bytes
    between members are skipped, as gzip skips them. Anything else is a ValueError naming
    the file."""
    view, out, at = memoryview(data), [], 0
    while at < len(data):
        if data[at] == 0:  # NUL padding between members, which gzip skips too
            at = len(data) - len(data[at:].lstrip(b"\0"))
            continue
        text, end, error = _gzip_member(view, at)
        if error is None:
            out.append(text if end is not None else _whole_lines(text))
            if end is None:
                break
            at = end
            continue
        at = _next_member(view, data, at, out)
        if at is None:
            raise ValueError(f"{path}: not a gzip log, or corrupted ({error})")
    return b"".join(out)


def _next_member(view: memoryview, data: bytes, at: int, out: list) -> int | None:
    """For an unfinished member at at: the first gzip header after it before which it
    decodes without an error and at which a member decodes; appends the unfinished member's
    whole lines to out. None if there is no such header (the bytes are corrupted)."""
    start = data.find(_GZIP_MAGIC, at + 1)
    while start != -1:
        text, _, error = _gzip_member(view[:start], at)
        if error is not None:  # past where the member breaks: no later header will do
            return None
        if _gzip_member(view, start)[2] is None:
            out.append(_whole_lines(text))
            return start
        start = data.find(_GZIP_MAGIC, start + 1)
    return None


def attempt_log_lines(path) -> list[str]:
    """The lines of a AttemptLog file, plain, ``.gz`` (every gzip member; of a member that a
    killed run left unfinished, or that a cut ends, its whole lines: ``_gzip_text``) or
    ``.xz`` (every stream; of one cut short, its whole lines). ValueError naming the file for
    one that is corrupted."""
    path = pathlib.Path(path)
    data = path.read_bytes()
    if path.suffix == ".xz":
        try:
            data, whole = xz_decompress(data)
        except lzma.LZMAError as e:
            raise ValueError(f"{path}: not an xz log, or corrupted ({e})") from None
        if not whole:
            data = _whole_lines(data)
    elif path.suffix == ".gz":
        data = _gzip_text(data, path)
    try:
        return data.decode("utf-8").splitlines()
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text, or corrupted ({e})") from None


def _no_constant(name):
    raise ValueError(f"{name} in a throw log or a figure's JSON (both are strict JSON)")


def read_attempt_log(path) -> list[dict]:
    """The records of a AttemptLog file (``attempt_log_lines``), as strict JSON; ValueError naming
    the file and the line for a line that is not."""
    records = []
    for n, line in enumerate(attempt_log_lines(path), 1):
        try:
            records.append(json.loads(line, parse_constant=_no_constant))
        except ValueError as e:
            raise ValueError(f"{path}: line {n}: {e}") from None
    return records
