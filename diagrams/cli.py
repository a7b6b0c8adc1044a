"""What the programs share on the command line: bad input is one line and exit code 2."""

from __future__ import annotations

import argparse
import math


class UsageError(Exception):
    """Bad input: reported as one line on stderr with exit code 2."""


class OneLineParser(argparse.ArgumentParser):
    """argparse whose errors raise UsageError instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def seed(text: str) -> int:
    """A random seed: a non-negative integer below 2³²."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {text!r}") from None
    if not 0 <= value < 2**32:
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


def finite_or_none(x) -> float | None:
    """A plain float for JSON, or None for a missing or non-finite value."""
    return float(x) if x is not None and math.isfinite(x) else None
