"""A test module's throws simulated once each, for modules whose runs repeat throws."""

from __future__ import annotations

import contextlib

import pytest

from diagrams.throw import paths, records


@contextlib.contextmanager
def each_throw_simulated_once():
    """Within it, a throw path's run (``diagrams.throw.paths``: the fast and the reference path) is
    simulated once per (path, the scenario's exact repr, c, ψ, seed) and its RunRecord reused:
    a throw is a deterministic function of those, on any task of the scenario (what
    ``analysis.shared.throw_studies.SharedThrows`` relies on; tests/test_throw.py's same-seed test and
    tests/test_paths.py's second task of a scenario, bit for bit, check it). Only the
    simulation is reused: every ThrowTask still scores the record, logs the throw to its own
    log and returns a new ThrowResult, so a program or script run inside it does and writes
    all it does outside. A path with a Meshcat simulates every throw (the animation is the
    throw's own). The RunRecord's Context is the first run's, from another task's diagram
    perhaps: nothing run inside should read a throw's Context (figure8's arm logs do).
    Yields the records, by key."""
    done: dict[tuple, records.RunRecord] = {}

    def once(real):
        def run(self, c, psi, seed):
            if self.meshcat is not None:
                return real(self, c, psi, seed)
            key = (type(self).__name__, repr(self.scenario), float(c),
                   None if psi is None else float(psi), int(seed))
            if key not in done:
                done[key] = real(self, c, psi, seed)
            return done[key]
        return run

    with pytest.MonkeyPatch.context() as mp:
        for cls in (paths.FastPath, paths.ReferencePath):
            mp.setattr(cls, "run", once(cls.run))
        yield done
