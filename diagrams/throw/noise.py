"""The camera noise's unit draws of a throw's seed, worked out without simulating.

``unit_gaussian_draws`` gives the values a ``RandomSource(kGaussian)`` holds once its Context
is randomized by a seed; ``camera_draws`` gives a throw's draws, as the reference path's
sources hold them after their update at t = 0 (the fast path sets them directly);
``lateral_seed`` is the lateral camera's seed (m = 2). ``tests/throw/test_paths.py`` proves them
equal to the sources' own, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common import RandomGenerator

from diagrams.seeds import seed_stream
from diagrams.throw.scenario import Scenario


def lateral_seed(seed: int) -> int:
    """The lateral camera's seed for a throw's seed: an independent 32-bit stream."""
    return seed_stream(seed, 1)


def _canonical(generator: RandomGenerator) -> float:
    """A uniform double in [0, 1) from two 32-bit draws of the Mersenne twister, as
    ``std::generate_canonical<double, 53>`` makes it."""
    total = float(generator()) + float(generator()) * 4294967296.0
    u = total / 18446744073709551616.0
    return u if u < 1.0 else math.nextafter(1.0, 0.0)


def unit_gaussian_draws(seed: int, n: int = 2) -> list[float]:
    """The first n unit Gaussians of a ``RandomSource(kGaussian)`` whose Context was
    randomized by ``SetRandomContext(context, RandomGenerator(seed))``, without simulating it.

    The source seeds its own generator with the first draw of ``RandomGenerator(seed)`` and
    samples ``std::normal_distribution`` (the polar method, which makes its values in pairs:
    the second of each pair is the one saved for the next call). The first value is what
    ``SetRandomContext`` leaves in the source's state; the second, what its periodic update
    at t = 0 puts there. ``tests/throw/test_paths.py`` proves them equal to the source's own."""
    generator = RandomGenerator(RandomGenerator(int(seed))())
    values: list[float] = []
    while len(values) < n:
        while True:
            x = 2.0 * _canonical(generator) - 1.0
            y = 2.0 * _canonical(generator) - 1.0
            r2 = x * x + y * y
            if 0.0 < r2 <= 1.0:
                break
        scale = math.sqrt(-2.0 * math.log(r2) / r2)
        values += [y * scale, x * scale]
    return values[:n]


def camera_draws(scenario: Scenario, seed: int) -> np.ndarray:
    """The camera noise's unit draws of a throw's seed, as the reference path's sources hold
    them after their update at t = 0: [height] (m = 1) or [height, lateral] (m = 2)."""
    seeds = [int(seed)] + ([lateral_seed(seed)] if scenario.target.commands == 2 else [])
    return np.array([unit_gaussian_draws(s)[1] for s in seeds])
