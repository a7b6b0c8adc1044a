"""The programs' learning session: ``diagrams.learn.learn`` on a task, a row per attempt.

``run_rows`` runs one session and turns each attempt into the program's row (a dict, made by
the program's ``row(record, result)``) as it lands: the row is written to the ``--log`` at
once, printed (``line(row)``, none with ``--json``), and a SIGTERM that has come stops the
session there (``diagrams.cli.raise_if_terminated``), as Ctrl-C does anywhere in it. Stopped
so, the session is ``"interrupted"``: the rows made so far are kept and the log is closed
whole. The program prints its own header and summary from the returned ``SessionRun``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping, Optional

from diagrams.cli import raise_if_terminated
from diagrams.learn import Session, learn
from diagrams.logs import AttemptLog
from systems.learners.sessions import AttemptRecord

INTERRUPTED = "interrupted"  # the stop reason of a session ended by Ctrl-C or SIGTERM


@dataclasses.dataclass
class SessionRun:
    """A program's session: its rows, the Session (None if interrupted), why it stopped."""

    rows: list[dict]
    session: Optional[Session]
    stop_reason: str
    interrupted: bool

    @property
    def message(self) -> str:
        """The session's message on why it stopped ("" if interrupted)."""
        return "" if self.session is None else self.session.result.message

    @property
    def converged_at(self) -> Optional[int]:
        """n of the attempt at which the stop rule declared success (None if interrupted)."""
        return None if self.session is None else self.session.result.converged_at


def run_rows(task, method, *, row: Callable[[AttemptRecord, Any], dict],
             line: Optional[Callable[[dict], str]] = None, log=None,
             log_fields: Optional[Mapping[str, Any]] = None, **learn_options) -> SessionRun:
    """``learn(task, method, **learn_options)`` with a row per attempt, ``row(record, result)``.

    Each row, as its attempt lands, goes to the JSON-lines log at path ``log`` (if given) as
    ``{**log_fields, **row}``, then to stdout as ``line(row)`` (if ``line`` is given), and
    then a SIGTERM that has come raises (``raise_if_terminated``). A KeyboardInterrupt (Ctrl-C,
    or SIGTERM as ``diagrams.cli`` delivers it) ends the session after the rows made so far:
    stop reason ``"interrupted"``, session None. The log is closed however the session ends."""
    rows: list[dict] = []
    fields = dict(log_fields or {})
    throw_log = None if log is None else AttemptLog(log)

    def on_attempt(record: AttemptRecord, result) -> None:
        made = row(record, result)
        rows.append(made)
        if throw_log is not None:
            throw_log.write({**fields, **made})
        if line is not None:
            print(line(made), flush=True)
        raise_if_terminated()  # logged first: a SIGTERM stops the session after this attempt

    try:
        session = learn(task, method, on_attempt=on_attempt, **learn_options)
    except KeyboardInterrupt:
        return SessionRun(rows, None, INTERRUPTED, True)
    finally:
        if throw_log is not None:
            throw_log.close()
    return SessionRun(rows, session, session.result.stop_reason, False)
