"""The small measures the studies share: units at the edges (cm, ms, degrees), medians,
percentiles and intervals, and "the first throw whose true miss is within tolerance".

Each takes None (a throw that measured nothing) and gives None back, and never returns a
non-finite number (JSON is strict). One home for each: a script imports them from here.
"""

from __future__ import annotations

import math
import statistics
from typing import Iterable, Optional, Sequence

import numpy as np

from diagrams.learn import TOLERANCE
from diagrams.logs import finite_or_none


def cm(x) -> Optional[float]:
    """Metres to centimetres."""
    return None if x is None else finite_or_none(x * 100)


def ms(x) -> Optional[float]:
    """Seconds to milliseconds."""
    return None if x is None else finite_or_none(float(x) * 1e3)


def deg(x) -> Optional[float]:
    """Radians to degrees."""
    return None if x is None else finite_or_none(math.degrees(x))


def median_or_none(xs: Iterable) -> Optional[float]:
    """The median of the values that are not None (None if there are none)."""
    xs = [x for x in xs if x is not None]
    return finite_or_none(statistics.median(xs)) if xs else None


def percentile_or_none(xs: list[float], q: float) -> Optional[float]:
    """The q-th percentile (numpy's linear rule) of xs, None if it falls on an infinite value."""
    if not xs:
        return None
    a = np.array(xs, dtype=float)
    finite = a[np.isfinite(a)]
    v = float(np.percentile(np.where(np.isfinite(a), a, 1e12), q))  # no inf − inf
    return v if finite.size and v <= finite.max() else None


def wilson(k: int, n: int, z: float = 1.96) -> list[float]:
    """The 95 % Wilson score interval of a fraction k/n."""
    if n == 0:
        return [0.0, 1.0]
    p, d = k / n, 1 + z * z / n
    mid, half = (p + z * z / (2 * n)) / d, z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return [max(0.0, mid - half), min(1.0, mid + half)]


def first_within(errors: Sequence[Optional[float]], tolerance: float) -> Optional[int]:
    """The throw (1-based) of the first error within ±tolerance, None if none is; for true
    misses (``hit_height_true`` − target), the first true success."""
    return next((n + 1 for n, e in enumerate(errors) if e is not None and abs(e) <= tolerance),
                None)


def true_misses(throws) -> list[Optional[float]]:
    """Each throw's true miss, ``hit_height_true`` − target [m] (None: no hit), which the
    robot never sees: what says whether a declared success is true."""
    return [None if t.hit_height_true is None else t.hit_height_true - t.target_height
            for t in throws]


def false_declaration(true_miss: Optional[float], tolerance: float = TOLERANCE) -> bool:
    """Whether a declared success is false: the declared throw's true miss [m] beyond
    ±tolerance, or None (the ball missed the plate: no true hit height)."""
    return true_miss is None or abs(true_miss) > tolerance


def declaration_counts(rows: Sequence[dict], tolerance_cm: float = TOLERANCE * 100) -> dict:
    """The counts of one learner's sessions (rows with a ``declared_at`` throw, 1-based or
    None, its ``declared_true_miss_cm`` and the ``stop_reason``): declarations, false ones,
    their rates with Wilson 95 % intervals, the median declared throw and the other stop
    reasons."""
    declared = [r for r in rows if r["declared_at"] is not None]
    false = [r for r in declared
             if false_declaration(None if r["declared_true_miss_cm"] is None
                                  else r["declared_true_miss_cm"] / 100, tolerance_cm / 100)]
    other: dict[str, int] = {}
    for r in rows:
        if r["declared_at"] is None:
            other[r["stop_reason"]] = other.get(r["stop_reason"], 0) + 1
    n, d, f = len(rows), len(declared), len(false)
    return dict(
        sessions=n, declared=d, false=f,
        false_rate_of_declared=f / d if d else None, false_rate_of_declared_ci95=wilson(f, d),
        false_rate_of_sessions=f / n if n else None, false_rate_of_sessions_ci95=wilson(f, n),
        median_declared_at=median_or_none(r["declared_at"] for r in declared),
        other_stops=sum(other.values()), other_stop_reasons=dict(sorted(other.items())))
