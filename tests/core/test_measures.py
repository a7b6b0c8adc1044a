"""analysis.shared.measures, the studies' shared measures, against values worked by hand; and the
rule that a script (a module run with ``python -m``) imports shared modules, never a script."""

from __future__ import annotations

import ast
import math
import pathlib
from types import SimpleNamespace

import pytest

from analysis.shared.measures import (
    cm,
    deg,
    first_within,
    median_or_none,
    ms,
    percentile_or_none,
    true_misses,
    wilson,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_units_and_missing_values():
    assert cm(0.0123) == pytest.approx(1.23) and ms(0.15) == pytest.approx(150.0)
    assert deg(math.pi / 4) == pytest.approx(45.0)
    assert cm(None) is None and ms(None) is None and deg(None) is None
    assert cm(math.inf) is None and ms(math.nan) is None  # strict JSON: never a non-finite number


def test_medians_and_percentiles():
    assert median_or_none([3.0, None, 1.0, 2.0]) == 2.0 and median_or_none([None]) is None
    assert percentile_or_none([1.0, 2.0, 3.0, 4.0, 5.0], 50) == 3.0
    assert percentile_or_none([1.0, 2.0, 3.0, 4.0], 95) == pytest.approx(3.85)  # 3 + 0.85 · 1
    assert percentile_or_none([1.0, math.inf], 95) is None  # falls on a session that never got there
    assert percentile_or_none([], 50) is None


def test_wilson_interval_by_hand():
    # k = 0, n = 20: the upper bound z²/(n + z²) = 3.8416/23.8416 = 0.16113
    low, high = wilson(0, 20)
    assert low == 0.0 and high == pytest.approx(3.8416 / 23.8416, rel=1e-4)
    assert wilson(0, 0) == [0.0, 1.0]
    low, high = wilson(10, 20)
    assert low + high == pytest.approx(1.0)  # symmetric about 1/2


def test_first_true_success():
    assert first_within([0.05, None, -0.019, 0.0], 0.02) == 3
    assert first_within([0.05, None], 0.02) is None
    throws = [SimpleNamespace(hit_height_true=0.31, target_height=0.30),
              SimpleNamespace(hit_height_true=None, target_height=0.30)]
    assert true_misses(throws) == [pytest.approx(0.01), None]


def test_no_script_imports_another_script():
    scripts = {p.stem for p in (ROOT / "analysis").glob("*.py") if '"__main__"' in p.read_text()}
    assert {"figure5", "noise_filtering", "noise_study", "transfer"} <= scripts
    for path in sorted((ROOT / "analysis").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                parts = name.split(".")
                assert not (parts[0] == "analysis" and len(parts) > 1 and parts[1] in scripts
                            and parts[1] != path.stem), f"{path.name} imports the script {name}"
