"""The memo-vs-ours table: python -m analysis.paper_table (one quick run, reused).

The run's rows (--json) are checked against the throws it logged (--log), and its rendered
tables (--markdown, --readme, and the plain-text table) against its rows, cell by cell.
"""

import contextlib
import io
import json
import math
import re

import pytest

from analysis import paper_table
from analysis.paper_table import PROG, main
from analysis.shared.paper_table_render import BEGIN_MARKER, END_MARKER, QUANTITIES, replace_block
from diagrams.learn import TOLERANCE
from tests.helpers import PAPER_TABLE_README

# AI Memo 1006's numbers, typed in again here from its text (Sec. 2.1, 2.2, 3).
MEMO = {
    "first_command": 138.0, "first_error": 28.0, "second_command": 143.0, "second_error": 22.0,
    "final_command": 156.0, "final_delta": -97.0, "throws_fixed": 8, "throws_refined": 5,
    "J": -1.70, "J_hat": -5.44, "eigenvalue": 0.69, "eigenvalue_c_star": None,
    "noise_range": 0.04,
}
UNITS = {
    "first_command": "ms", "first_error": "cm", "second_command": "ms", "second_error": "cm",
    "final_command": "ms", "final_delta": "cm", "throws_fixed": "throws",
    "throws_refined": "throws", "J": "cm/ms", "J_hat": "cm/ms", "eigenvalue": "1",
    "eigenvalue_c_star": "1", "noise_range": "m",
}
README = PAPER_TABLE_README  # what the session's run finds in its README before it writes
QUICK_NOISE_THROWS, QUICK_MAX_THROWS = 4, 8
COLUMNS = ("paper", "ours", "paper_system")
LABELS = {"ours": "paper", "paper_system": "paper-system"}


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def run(paper_table_run):
    """One quick run writing JSON, a markdown file, a README block and a throw log (the
    session's run, conftest.paper_table_run: its stderr on a terminal)."""
    r = paper_table_run
    assert r["code"] == 0, r["terminal"]
    lines = [json.loads(line) for line in r["log"].read_text().splitlines()]
    return dict(rows=json.loads(r["out"]), markdown=r["markdown"], readme=r["readme"],
                err=r["terminal"],
                log={name: [x for x in lines if x["scenario"] == name]
                     for name in ("paper", "paper-system")})


def _by_key(rows):
    return {r["key"]: r for r in rows}


def _decimals(key) -> int:
    fmt = {q.key: q.fmt for q in QUANTITIES}[key]
    return 0 if fmt == "{:d}" else int(re.search(r"\.(\d+)f", fmt).group(1))


def _check_cell(key, cell: str, value):
    """A shown cell is the value, to the quantity's decimals ("—" for none)."""
    if value is None:
        assert cell == "—", (key, cell)
        return
    assert cell != "—", (key, cell)
    if _decimals(key) == 0:
        assert int(cell) == value, (key, cell, value)
    else:
        assert float(cell) == pytest.approx(value, abs=0.5 * 10 ** -_decimals(key) + 1e-12), \
            (key, cell, value)


def _within(line):
    return line["error_m"] is not None and abs(line["error_m"]) <= TOLERANCE


def _check_against_log(row, lines, column):
    """The measured column against the throws that scenario logged, in order."""
    r = {key: x[column] for key, x in _by_key(row).items()}
    assert lines, "the scenario's throws are logged"
    assert all({"command_ms", "status", "seed", "error_m"} <= set(x) for x in lines)
    # The fixed-model session comes first: its first and second throws (seeds 0 and 1).
    assert [x["seed"] for x in lines[:2]] == [0, 1]
    for i, (c, e) in enumerate([("first_command", "first_error"),
                                ("second_command", "second_error")]):
        assert r[c] == pytest.approx(lines[i]["command_ms"], rel=1e-12)
        assert r[e] == pytest.approx(lines[i]["error_m"] * 100, rel=1e-12)
    k = r["throws_fixed"]
    if k is not None:
        # Throws to success as the memo counts them: the k-th throw is the first within 2 cm.
        assert [_within(x) for x in lines[:k]] == [False] * (k - 1) + [True]
        assert r["final_command"] == pytest.approx(lines[k - 1]["command_ms"], rel=1e-12)
        # The refined-model session follows, from the same first command and seed.
        refined = lines[k:]
        assert refined[0]["command_ms"] == lines[0]["command_ms"]
        assert refined[0]["error_m"] == lines[0]["error_m"]
        kr = r["throws_refined"]
        if kr is not None:
            assert [_within(x) for x in refined[:kr]] == [False] * (kr - 1) + [True]
            assert [x["seed"] for x in refined[:kr]] == list(range(kr))
    # J: the line through the noise-free S at 138 and 160 ms (the quick run's two commands).
    fits = [i for i in range(len(lines) - 1)
            if lines[i]["command_ms"] == pytest.approx(138.0, abs=1e-9)
            and lines[i + 1]["command_ms"] == pytest.approx(160.0, abs=1e-9)]
    assert fits, "the Fig. 6 fit's throws are logged"
    lo, hi = lines[fits[-1]], lines[fits[-1] + 1]
    J = (hi["hit_height_true_m"] - lo["hit_height_true_m"]) * 100 / 22.0  # cm/ms
    assert r["J"] == pytest.approx(J, rel=1e-9)
    # The noise range: the last throws, one command, seeds 0…3, max − min of the camera.
    noise = lines[-QUICK_NOISE_THROWS:]
    assert [x["seed"] for x in noise] == list(range(QUICK_NOISE_THROWS))
    assert len({x["command_ms"] for x in noise}) == 1
    heights = [x["hit_height_m"] for x in noise if x["hit_height_m"] is not None]
    assert r["noise_range"] == pytest.approx(max(heights) - min(heights), rel=1e-12)


def test_every_throw_of_both_scenarios_is_logged_and_gives_the_measured_values(run):
    _check_against_log(run["rows"], run["log"]["paper"], "ours")
    if any(r["paper_system"] is not None for r in run["rows"]):
        _check_against_log(run["rows"], run["log"]["paper-system"], "paper_system")


def _check_column(rows, column):
    """Finite numbers, null only where a learning session did not reach the tolerance."""
    r = _by_key(rows)
    fixed_reached = r["throws_fixed"][column] is not None
    for key, row in r.items():
        value = row[column]
        if value is None:
            assert key in ("final_command", "final_delta", "throws_fixed", "throws_refined"), key
            if key != "throws_refined":
                assert not fixed_reached, key
            assert "not within" in row["note"], row
            continue
        assert isinstance(value, (int, float)) and not isinstance(value, bool), (key, value)
        assert math.isfinite(value), (key, value)
    for key in ("throws_fixed", "throws_refined"):
        if r[key][column] is not None:
            assert isinstance(r[key][column], int) and 1 <= r[key][column] <= QUICK_MAX_THROWS
    assert r["J"][column] < 0 and r["J_hat"][column] < 0
    # The memo's eigenvalue: I − Ĵ⁻¹J from the two fitted slopes.
    assert r["eigenvalue"][column] == pytest.approx(
        1 - r["J"][column] / r["J_hat"][column], abs=1e-9)
    assert r["noise_range"][column] > 0
    # The model's first command aims at the target, near the memo's 138 ms.
    assert abs(r["first_command"][column] - 138.0) < 2.0
    if fixed_reached:
        # Δ behind the successful command, Eq. 8: minus the sum of the errors before it.
        assert r["final_delta"][column] < 0


def test_every_quantity_has_one_row_with_the_five_keys(run):
    rows = run["rows"]
    assert isinstance(rows, list)
    assert [r["key"] for r in rows] == list(MEMO)
    assert [q.key for q in QUANTITIES] == list(MEMO)
    for row in rows:
        assert {"quantity", "paper", "ours", "paper_system", "units"} <= set(row), row
        assert isinstance(row["quantity"], str) and row["quantity"]
        assert row["units"] == UNITS[row["key"]]


def test_the_paper_column_holds_the_memos_numbers(run):
    for row in run["rows"]:
        assert row["paper"] == MEMO[row["key"]], row


def test_ours_is_measured(run):
    _check_column(run["rows"], "ours")


def test_paper_system_is_measured_or_null_while_its_file_does_not_exist(run):
    rows = run["rows"]
    if all(r["paper_system"] is None for r in rows):
        for row in rows:
            assert "paper-system.yaml does not exist" in row["note"], row
    else:
        _check_column(rows, "paper_system")


def _markdown_cells(text):
    """{quantity: [memo, ours, paper_system, units]} of a markdown table."""
    cells = {}
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| quantity |"):
            parts = [p.strip() for p in line.strip().strip("|").split("|")]
            cells[parts[0]] = parts[1:]
    return cells


def _check_table(cells, rows):
    assert len(cells) == len(rows)
    for row in rows:
        *values, units = cells[row["quantity"]]
        assert units == row["units"]
        for column, cell in zip(COLUMNS, values):
            _check_cell(row["key"], cell, row[column])


def test_the_markdown_file_shows_the_measured_values(run):
    text = run["markdown"].read_text()
    assert text.startswith(f"Generated by `{PROG}`")
    assert "seed 0" in text and "(quick mode" in text
    assert "| quantity | memo | ours (paper) | ours (paper-system) | units |" in text
    assert "|---|" in text
    _check_table(_markdown_cells(text.split("Where they differ")[0]), run["rows"])
    assert "| — |" in text  # the memo has no eigenvalue at c*


def test_the_differences_are_those_of_the_measured_values(run):
    text = run["markdown"].read_text().split("Where they differ", 1)[1]
    lines = [line for line in text.splitlines() if line.startswith("- ")]
    memo_eigenvalue = MEMO["eigenvalue"]
    shown = 0
    for row in run["rows"]:
        reference = row["paper"] if row["paper"] is not None else (
            memo_eigenvalue if row["key"] == "eigenvalue_c_star" else None)
        if reference is None:
            continue
        (line,) = [x for x in lines if x.startswith(f"- {row['quantity']} [")]
        shown += 1
        for column in ("ours", "paper_system"):
            value = row[column]
            part = line.split(f"ours ({LABELS[column]}) ", 1)[1].split(";")[0]
            if value is None:
                assert part == "—"
            elif row["key"].startswith("throws_"):
                assert f"({value - reference:+d} throw" in part, (row, part)
            else:
                rel = (value - reference) / reference
                mark = "**" if abs(rel) > 0.2 else ""
                assert part.endswith(f"({mark}{round(rel * 100) + 0:+d} %{mark})"), (row, part)
    assert shown == len(lines) == len(MEMO)


def test_readme_block_is_replaced_by_the_same_table_and_the_rest_kept(run):
    text = run["readme"].read_text()
    assert "old table" not in text
    head, rest = text.split(BEGIN_MARKER + "\n")
    assert head == "# Project\n\nintro\n\n"
    block, tail = rest.split(END_MARKER + "\n")
    assert tail == "\nthe rest\n"
    assert block.startswith(f"Generated by `{PROG}`")
    assert "Where they differ" not in block
    _check_table(_markdown_cells(block), run["rows"])


def _text_cells(text, rows):
    """{quantity: [memo, ours, paper_system, units]} of the plain-text table."""
    cells = {}
    for line in text.splitlines():
        for row in rows:
            if line.startswith(row["quantity"] + " "):
                cells[row["quantity"]] = line[len(row["quantity"]):].split()
    return cells


def test_the_text_table_shows_the_measured_values(run, monkeypatch):
    """The program's plain-text output, from the fixture's measurements (no new throws)."""
    rows = run["rows"]
    measured = {column: {"values": {r["key"]: r[column] for r in rows}, "notes": {}}
                for column in ("ours", "paper_system")}
    jobs = []

    def measure_job(task, job):
        jobs.append(task.scenario.name)
        return measured["ours" if len(jobs) == 1 else "paper_system"]

    monkeypatch.setattr(paper_table, "_measure_job", measure_job)
    code, out, err = _run(["--quick", "--workers", "1"])
    assert code == 0, err
    assert jobs == ["paper", "paper-system"]
    lines = out.splitlines()
    assert lines[0].split() == ["quantity", "memo", "ours", "(paper)", "ours",
                                "(paper-system)", "units"]
    _check_table(_text_cells(out, rows), rows)


def test_replace_block_alone():
    assert replace_block(f"a\n{BEGIN_MARKER}\nx\ny\n  {END_MARKER}\nb\n", "T\n") == \
        f"a\n{BEGIN_MARKER}\nT\n  {END_MARKER}\nb\n"
    for text in ["no markers\n", f"{BEGIN_MARKER}\nonly the start\n",
                 f"{END_MARKER}\nreversed\n{BEGIN_MARKER}\n"]:
        with pytest.raises(ValueError):
            replace_block(text, "T")


@pytest.fixture
def no_throws(no_robot, monkeypatch):
    """Fails the test if anything is measured: conftest's no_robot, and no measuring job."""
    def refuse(*args, **kwargs):
        raise AssertionError("measured before the outputs were checked")
    monkeypatch.setattr(paper_table, "_measure_job", refuse)


def _one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{PROG}: error: "), err
    assert "Traceback" not in err
    return lines[0]


def test_readme_without_markers_is_exit_code_2_before_any_throw(tmp_path, no_throws):
    readme = tmp_path / "README.md"
    readme.write_text("# no markers here\n")
    code, out, err = _run(["--quick", "--json", "--readme", str(readme)])
    assert code == 2
    assert out == ""
    assert "markers" in _one_error_line(err)
    assert readme.read_text() == "# no markers here\n"


@pytest.mark.parametrize("option, path", [
    ("--markdown", "/proc/x/y.md"),
    ("--markdown", "{regular}/table.md"),
    ("--log", "/proc/x/throws.jsonl"),
])
def test_an_unwritable_output_is_exit_code_2_before_any_throw(tmp_path, no_throws, option,
                                                              path):
    regular = tmp_path / "a-file"
    regular.write_text("x\n")
    path = path.format(regular=regular)
    code, out, err = _run(["--quick", "--json", option, path])
    assert code == 2
    assert out == ""
    line = _one_error_line(err)
    assert option in line and path in line
    assert regular.read_text() == "x\n"


@pytest.mark.parametrize("argv", [
    ["--scenario", "/nonexistent/scenario.yaml"],
    ["--system-scenario", "/nonexistent/paper-system.yaml"],
    ["--scenario", "no-such-scenario-name"],
    ["--seed", "two"],
    ["--max-throws", "0"],
    ["--readme", "/nonexistent/README.md"],
    ["--no-such-flag"],
])
def test_bad_input_is_one_line_on_stderr_and_exit_code_2(argv, no_throws):
    code, out, err = _run(["--quick", "--json", *argv])
    assert code == 2
    assert out == ""
    _one_error_line(err)
