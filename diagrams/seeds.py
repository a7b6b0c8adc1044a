"""The camera seeds every task shares: their range and their independent streams.

Drake's ``RandomGenerator`` takes a 32-bit seed, so a seed is an integer in 0 … MAX_SEED; an
attempt n of a session from seed s uses s + n. A task that needs a second noise source for one
attempt (the m = 2 throw's lateral camera, the juggle's camera apart from its drop) draws it
from ``seed_stream(seed, k)``: stream k of the seed, independent of the seed itself and of
every other stream."""

from __future__ import annotations

import numpy as np

MAX_SEED = 2**32 - 1  # the largest camera seed (Drake's RandomGenerator takes 32 bits)


def seed_stream(seed: int, stream: int) -> int:
    """A 32-bit seed for stream ``stream`` (≥ 1) of ``seed``: numpy's SeedSequence of the two."""
    return int(np.random.SeedSequence([int(seed), int(stream)]).generate_state(1)[0])


def check_seed(seed, name: str = "seed") -> int:
    """seed as an int if it is an integer in 0 … MAX_SEED (not a bool), else a ValueError
    naming the argument (Drake's generator would silently wrap a larger one)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in 0 … {MAX_SEED}, got {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise ValueError(f"{name} must be in 0 … {MAX_SEED}, got {seed}")
    return int(seed)
