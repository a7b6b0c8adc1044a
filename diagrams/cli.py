"""What every program shares on the command line: one policy for bad input and for stopping.

- Bad input (a bad option or value, an option given twice, an invalid scenario, an output
  path that cannot be written: ``diagrams.outputs``) is one line on stderr,
  ``PROG: error: ...``, and exit code 2, found before any simulation where it can be known
  up front.
- Output that stdout cannot encode (a non-UTF-8 locale) is printed as backslash escapes.
- Ctrl-C ends with exit code 130 and SIGTERM with 143; both reach the program as a
  KeyboardInterrupt, so it prints its summary and its logs are complete.
- Drake's INFO lines are silent unless the program is asked for them (``--verbose``).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import signal
import sys
import threading
from typing import Callable

from diagrams.scenario_files import ScenarioError
from diagrams.seeds import MAX_SEED


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, delivered like Ctrl-C so that summaries print and logs close."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors raise UsageError, and which takes no abbreviated options."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        raise UsageError(message)

    def parse_known_args(self, args=None, namespace=None):
        self._refuse_repeats(sys.argv[1:] if args is None else list(args))
        return super().parse_known_args(args, namespace)

    def _refuse_repeats(self, argv) -> None:
        """An option given twice is refused, unless it accumulates (append, count, extend):
        argparse would keep the last and drop the first unchecked."""
        seen: dict[str, str] = {}
        for arg in argv:
            if arg == "--":
                break
            if not isinstance(arg, str) or not arg.startswith(tuple(self.prefix_chars)):
                continue
            flag = arg.split("=", 1)[0]
            action = self._option_string_actions.get(flag)
            if action is None or isinstance(action, _ACCUMULATING):
                continue
            if action.dest in seen:
                first = seen[action.dest]
                again = flag if flag == first else f"{first} and {flag}"
                raise UsageError(f"{again} given more than once (it takes one value)")
            seen[action.dest] = flag


_ACCUMULATING = (argparse._AppendAction, argparse._AppendConstAction, argparse._CountAction,
                 argparse._ExtendAction)


def seed(text: str) -> int:
    """A random seed: a non-negative integer below 2³²."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer below 2^32, got {text!r}")
    return value


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def float_in(low: float, high: float, units: str = "") -> Callable[[str], float]:
    """An argparse type: a finite number in [low, high]."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(
                f"must be a number from {low:g} to {high:g}{' ' + units if units else ''}, "
                f"got {text!r}")
        return value
    return parse


def int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in [low, high]."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be an integer from {low} to {high}, got {text!r}")
        return value
    return parse


def quiet_drake(verbose: bool = False) -> None:
    """Drake's INFO lines (e.g. Meshcat's 'listening') only when asked for."""
    logging.getLogger("drake").setLevel(logging.INFO if verbose else logging.WARNING)


_terminated = []  # SIGTERMs received by run_program's handler, in this process


def raise_if_terminated() -> None:
    """Raises Terminated if a SIGTERM has come. The handler raises it where the signal lands,
    but a signal that lands while Drake is calling back into Python can be lost there; a
    program that checks between throws stops all the same."""
    if _terminated:
        raise Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt(received: list):
    def handler(signum, frame):
        received.append(signum)
        _terminated.append(signum)
        raise Terminated()
    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _printable_streams() -> None:
    """On a stdout or stderr that cannot encode every character (PYTHONIOENCODING=ascii, a
    C locale), what it cannot encode is printed as a backslash escape (``\\u0394`` for Δ)
    instead of failing the program."""
    for stream in (sys.stdout, sys.stderr):
        encoding = (getattr(stream, "encoding", None) or "").lower().replace("-", "")
        if encoding not in ("utf8", "utf_8") and hasattr(stream, "reconfigure"):
            try:
                stream.reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a closed or detached stream: nothing to print on
                pass


def run_program(body: Callable[[], int], *, prog: str) -> int:
    """Runs a program's body under the policy above; returns its exit code."""
    _printable_streams()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)  # Ctrl-C: KeyboardInterrupt
    received: list = []
    _terminated.clear()
    try:
        with _sigterm_as_interrupt(received):
            code = body()
    except KeyboardInterrupt:
        code = 130
    except (UsageError, ScenarioError, OSError) as e:
        text = " ".join(str(e).split()) or type(e).__name__
        print(f"{prog}: error: {text}", file=sys.stderr)
        return 2
    if received:
        return 143
    return code
