"""One output policy for every program: what a run writes never destroys what it reads, nor
another of its outputs, and a refused or interrupted run leaves every existing file as it was.

- Every path is resolved (symlinks followed). ``RunFiles`` holds a run's inputs (its scenario
  file, a README it updates) and its outputs; two that are one file (the same resolved path,
  or the same inode) are refused in one line (``UsageError``), before any work.
- An output must be a regular file or not exist yet; a folder, a FIFO, a device (``/dev/full``)
  or a socket is refused up front, from ``os.stat`` alone (nothing is opened that could block).
  Its folder must be writable: the check makes a uniquely named temporary beside it and
  removes it at once, so it creates nothing at the path itself (a dangling symlink stays
  dangling, and two runs checking one new path at once cannot trip over each other).
- ``writing(*targets)`` yields temporaries beside the targets and renames them all into place
  (``os.replace``) only when the block ends normally: a figure's PNG and JSON appear together
  or not at all. A symlink is written through: its target is created or replaced, the link
  stays. An appended log (``diagrams.logs.AttemptLog``) is appended to its resolved target.
- ``folder_lock(folder, name)``: one run at a time writes NAME's files in a folder (a lock
  file ``.NAME.lock`` held with ``fcntl.flock``); a second is refused in one line.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import pathlib
import signal
import stat
import tempfile
from typing import Iterator

from diagrams.cli import UsageError
from diagrams.logs import APPEND_XZ_REFUSAL

_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def special_kind(mode: int) -> str | None:
    """'a FIFO', 'a character device', … for a file that is neither regular nor a folder."""
    return next((name for test, name in _KINDS if test(mode)), None)


def resolve(path) -> pathlib.Path:
    """The path with every symlink followed (a dangling link: the file it names)."""
    return pathlib.Path(os.path.realpath(os.fspath(path)))


def _stat(path: pathlib.Path):
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None


def _reason(e: OSError) -> str:
    return e.strerror or str(e)


def _probe_folder(folder: pathlib.Path, option: str, shown) -> None:
    """Refuses unless something can be created in folder (or in its nearest existing
    ancestor, when it does not exist yet); leaves nothing behind."""
    existing = folder
    while _stat(existing) is None and existing != existing.parent:
        existing = existing.parent
    if not stat.S_ISDIR(os.stat(existing).st_mode):
        raise UsageError(f"{option} {shown} cannot be written: {existing} is not a folder")
    try:
        if existing == folder:
            fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-check-")
            os.close(fd)
            os.unlink(probe)
        else:
            os.rmdir(tempfile.mkdtemp(dir=existing, prefix=".write-check-"))
    except OSError as e:
        raise UsageError(f"{option} {shown} cannot be written: {_reason(e)}") from None


def _refuse_unless_regular(st, option: str, path) -> None:
    """UsageError for a folder or a special file (from its stat: nothing is opened)."""
    if stat.S_ISDIR(st.st_mode):
        raise UsageError(f"{option} {path} is a folder, not a file")
    kind = special_kind(st.st_mode)
    if kind is not None:
        raise UsageError(f"{option} {path} is {kind}, not a regular file")


def check_output_file(path, option: str) -> pathlib.Path:
    """The resolved file an output option names; UsageError unless it can be written
    (a regular file, or a new one in a folder that can be written). Creates nothing."""
    if not os.fspath(path).strip():
        raise UsageError(f"{option} needs a file name, got {os.fspath(path)!r}")
    target = resolve(path)
    try:
        st = _stat(target)
        if st is not None:
            _refuse_unless_regular(st, option, path)
            os.close(os.open(target, os.O_WRONLY | os.O_APPEND | os.O_NONBLOCK))
        _probe_folder(target.parent, option, path)
    except OSError as e:
        raise UsageError(f"{option} {path} cannot be written: {_reason(e)}") from None
    return target


def check_output_folder(path, option: str) -> pathlib.Path:
    """The resolved folder an output option names; UsageError unless files can be made in
    it. Creates nothing (the folder is made when the first file is written)."""
    if not os.fspath(path).strip():
        raise UsageError(f"{option} needs a folder name, got {os.fspath(path)!r}")
    target = resolve(path)
    try:
        st = _stat(target)
        if st is not None and not stat.S_ISDIR(st.st_mode):
            raise UsageError(f"{option} {path} is not a folder")
        _probe_folder(target, option, path)
    except OSError as e:
        raise UsageError(f"{option} {path} cannot be written: {_reason(e)}") from None
    return target


def check_input_file(path, option: str) -> pathlib.Path:
    """The resolved file an input option names; UsageError for a folder or a special file
    (decided by os.stat: a FIFO is never opened). A missing file is left to its reader."""
    target = resolve(path)
    try:
        st = _stat(target)
    except OSError as e:
        raise UsageError(f"{option} {path} cannot be read: {_reason(e)}") from None
    if st is not None:
        _refuse_unless_regular(st, option, path)
    return target


class RunFiles:
    """The files one run reads and writes; refuses (UsageError) two that are one file."""

    def __init__(self):
        self._files: list[tuple[pathlib.Path, str, str, bool]] = []  # (resolved, option, given, output)

    def _add(self, resolved: pathlib.Path, option: str, given, output: bool) -> pathlib.Path:
        for other, other_option, other_given, other_output in self._files:
            if (output or other_output) and (other == resolved or _same_inode(other, resolved)):
                raise UsageError(f"{option} {given} is the same file as {other_option} "
                                 f"{other_given}")
        self._files.append((resolved, option, str(given), output))
        return resolved

    def input(self, path, option: str) -> pathlib.Path:
        """An input file (refused if special: see check_input_file); inputs may coincide."""
        return self._add(check_input_file(path, option), option, path, False)

    def output(self, path, option: str) -> pathlib.Path:
        """An output file, checked (check_output_file) and compared with every other file."""
        return self._add(check_output_file(path, option), option, path, True)

    def log(self, path, option: str) -> pathlib.Path:
        """A log the run appends to (``--log``): an output (``output``), never ``.xz``, which
        cannot be appended line by line (``diagrams.logs.AttemptLog``)."""
        if pathlib.Path(path).suffix == ".xz":
            raise UsageError(f"{option} {path}: {APPEND_XZ_REFUSAL}")
        return self.output(path, option)

    def folder(self, path, option: str) -> pathlib.Path:
        """An output folder (check_output_folder); the files in it are added one by one."""
        return check_output_folder(path, option)


def _same_inode(a: pathlib.Path, b: pathlib.Path) -> bool:
    sa, sb = _stat_quiet(a), _stat_quiet(b)
    return sa is not None and sb is not None and (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)


def _stat_quiet(path):
    try:
        return os.stat(path)
    except OSError:
        return None


def _mode_for(target: pathlib.Path) -> int:
    st = _stat_quiet(target)
    if st is not None:
        return stat.S_IMODE(st.st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def writing(*targets) -> Iterator[list[pathlib.Path]]:
    """Temporaries beside each (resolved) target, renamed into place together when the block
    ends normally, removed when it raises: each target is its old file or its new one."""
    resolved = [resolve(t) for t in targets]
    temps: list[pathlib.Path] = []
    try:
        for target in resolved:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                        suffix=f".tmp{target.suffix}")
            os.close(fd)
            os.chmod(name, _mode_for(target))
            temps.append(pathlib.Path(name))
        yield temps
    except BaseException:
        for temp in temps:
            with contextlib.suppress(OSError):
                os.unlink(temp)
        raise
    # No Ctrl-C or SIGTERM between the renames: all of them, or (if one fails) what is left.
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        for temp, target in zip(temps, resolved):
            os.replace(temp, target)
    finally:
        for temp in temps:
            with contextlib.suppress(OSError):
                os.unlink(temp)
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def write_text(target, text: str) -> None:
    """Writes text (UTF-8) to target by a temporary renamed into place."""
    with writing(target) as (temp,):
        temp.write_text(text, encoding="utf-8")


@contextlib.contextmanager
def folder_lock(folder, name: str, option: str = "--out") -> Iterator[pathlib.Path]:
    """Holds FOLDER/.NAME.lock (flock) for the block; UsageError if another run holds it.

    The lock file is removed as the block ends, so a run leaves nothing behind; a run that
    locked a lock file another had just removed sees that its file is gone, and tries again."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f".{name}.lock"
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise UsageError(f"{option} {folder}: another run is writing {name} there "
                             f"({path} is locked)") from None
        now = _stat(path)
        if now is not None and now.st_ino == os.fstat(fd).st_ino:
            break
        os.close(fd)  # the holder before us removed this file as we opened it
    try:
        yield path
    finally:
        os.unlink(path)
        os.close(fd)
