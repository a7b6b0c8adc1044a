"""Settled throw Contexts kept by scenario (``SettleCache``): the fast path's settles, so that
a task built again on a scenario this process has seen carries the settle over instead of
simulating it. ``FastPath.shared_settles`` is the process's cache, of the last
``SETTLE_CACHE_SIZE`` scenarios; a ``FastPath`` given a cache of its own keeps its settles
there."""

from __future__ import annotations

import collections

from diagrams.throw.diagram import ThrowDiagram

SETTLE_CACHE_SIZE = 4  # the settled Contexts a process keeps, by scenario


class SettleCache:
    """The last ``size`` settles, each a throw diagram and its Context at the settle's end,
    by key (a scenario's exact text); the least recently used goes first."""

    def __init__(self, size: int = SETTLE_CACHE_SIZE):
        if not isinstance(size, int) or size < 1:
            raise ValueError(f"size must be a whole number of settles, at least 1: {size!r}")
        self.size = size
        self._settled: collections.OrderedDict = collections.OrderedDict()

    def get(self, key: str) -> tuple[ThrowDiagram, object] | None:
        """The settle kept for key, (its diagram, its Context), now the most recent; None if
        there is none."""
        found = self._settled.get(key)
        if found is not None:
            self._settled.move_to_end(key)
        return found

    def keep(self, key: str, parts: ThrowDiagram, context) -> None:
        """Keeps a diagram's settled Context for key, dropping the oldest beyond ``size``."""
        self._settled[key] = (parts, context)
        while len(self._settled) > self.size:
            self._settled.popitem(last=False)

    def clear(self) -> None:
        self._settled.clear()

    def __len__(self) -> int:
        return len(self._settled)
