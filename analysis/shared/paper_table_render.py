"""The memo-vs-ours table: its rows, the memo's numbers, and how the table is shown.

``QUANTITIES`` is every row of ``python -m analysis.paper_table``: its key, label, units,
the memo's value (the only typed-in numbers of the table) and the format its cells use.
A row, as ``analysis.paper_table`` measures it, is ``{key, quantity, paper, ours,
paper_system, units}`` (and ``note``). Shown here: as a plain-text table (``text_table``),
as markdown (``markdown_table``, and ``markdown`` with a header and the differences from the
memo), and spliced into a README between two marker lines (``replace_block``).
"""

from __future__ import annotations

import dataclasses
import datetime

BEGIN_MARKER = "<!-- paper-table:begin -->"
END_MARKER = "<!-- paper-table:end -->"


@dataclasses.dataclass(frozen=True)
class Quantity:
    key: str
    quantity: str
    units: str
    memo: float | None  # AI Memo 1006's value, typed in from its text; None: the memo has none
    fmt: str  # how the text and markdown tables show it


# The memo's numbers (AI Memo 1006, Aboaf, Atkeson & Reinkensmeyer 1987), the only values
# typed into this table. Sec. 2.1: c_0 = 138 ms, e_0 = +28 cm; c_1 = 143 ms, e_1 = +22 cm;
# success at 156 ms with Δ = −97 cm "after the eighth iteration". Sec. 2.2: refined-model
# learning "reached in just five iterations". Sec. 2.1 (Fig. 6): J = −1.70, Ĵ = −5.44,
# eigenvalue 0.69. Sec. 3: "an error range of about 0.04 m in the target plane".
QUANTITIES = [
    Quantity("first_command", "first command c_0 (fixed-model, throw 1)", "ms", 138.0, "{:.1f}"),
    Quantity("first_error", "first error e_0", "cm", 28.0, "{:+.1f}"),
    Quantity("second_command", "second command c_1 (throw 2)", "ms", 143.0, "{:.1f}"),
    Quantity("second_error", "second error e_1", "cm", 22.0, "{:+.1f}"),
    Quantity("final_command", "final command (fixed-model, at success)", "ms", 156.0, "{:.1f}"),
    Quantity("final_delta", "final correction Δ (behind the final command)", "cm", -97.0,
             "{:+.1f}"),
    Quantity("throws_fixed", "throws to success, fixed-model (2 cm)", "throws", 8, "{:d}"),
    Quantity("throws_refined", "throws to success, refined-model (2 cm)", "throws", 5, "{:d}"),
    Quantity("J", "J: slope of a line fit of S over 138–160 ms (Fig. 6)", "cm/ms", -1.70,
             "{:.2f}"),
    Quantity("J_hat", "Ĵ: slope of a line fit of Ŝ over 138–160 ms", "cm/ms", -5.44, "{:.2f}"),
    Quantity("eigenvalue", "eigenvalue of I − Ĵ⁻¹J, from the two fits", "1", 0.69, "{:.2f}"),
    Quantity("eigenvalue_c_star", "eigenvalue of I − Ĵ⁻¹J at c* (local J, Ĵ)", "1", None,
             "{:.2f}"),
    Quantity("noise_range", "noise range: max − min of the camera reading, one command", "m",
             0.04, "{:.3f}"),
]
MEMO = {q.key: q.memo for q in QUANTITIES}


FORMATS = {q.key: q.fmt for q in QUANTITIES}


def show(key: str, value) -> str:
    """One cell: the quantity's format, or — for a missing value."""
    if value is None:
        return "—"
    fmt = FORMATS.get(key, "{:.3g}")
    return fmt.format(int(value)) if fmt == "{:d}" else fmt.format(value)


def text_table(rows: list[dict], *, ours_label: str, system_label: str,
               omit_note: str | None = None) -> str:
    """A plain-text table, then the rows' notes (leaving out omit_note, said once instead)."""
    head = ["quantity", "memo", f"ours ({ours_label})", f"ours ({system_label})", "units"]
    body = [[r["quantity"], show(r["key"], r["paper"]), show(r["key"], r["ours"]),
             show(r["key"], r["paper_system"]), r["units"]] for r in rows]
    widths = [max(len(line[i]) for line in [head] + body) for i in range(len(head))]
    out = ["  ".join(h.ljust(w) if i == 0 else h.rjust(w) for i, (h, w) in
                     enumerate(zip(head, widths)))]
    out.append("  ".join("-" * w for w in widths))
    for line in body:
        out.append("  ".join(v.ljust(w) if i == 0 else v.rjust(w) for i, (v, w) in
                             enumerate(zip(line, widths))))
    notes = []
    for r in rows:
        note = "; ".join(part for part in r.get("note", "").split("; ")
                         if part and part != omit_note)
        if note:
            notes.append(f"  {r['key']}: {note}")
    if notes:
        out += ["", "notes:"] + notes
    return "\n".join(out)


def markdown_table(rows: list[dict], *, ours_label: str, system_label: str) -> str:
    """The table alone, as markdown."""
    lines = [f"| quantity | memo | ours ({ours_label}) | ours ({system_label}) | units |",
             "|---|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['quantity']} | {show(r['key'], r['paper'])} | "
                     f"{show(r['key'], r['ours'])} | {show(r['key'], r['paper_system'])} | "
                     f"{r['units']} |")
    return "\n".join(lines)


def _difference(key: str, value, reference) -> str:
    if value is None:
        return "—"
    if key.startswith("throws_"):
        d = int(value) - int(reference)
        return f"{show(key, value)} ({d:+d} throw{'s' if abs(d) != 1 else ''})"
    rel = (value - reference) / reference  # > 0: larger in magnitude than the memo's
    mark = "**" if abs(rel) > 0.2 else ""
    percent = round(rel * 100) + 0  # no "-0"
    return f"{show(key, value)} ({mark}{percent:+d} %{mark})"


def differences(rows: list[dict], *, ours_label: str, system_label: str) -> str:
    """Where ours differ from the memo: each row's (ours − memo)/memo (bold beyond 20 %),
    the difference in throws for the throw counts."""
    lines = []
    memo_eigenvalue = MEMO["eigenvalue"]
    for r in rows:
        reference, against = r["paper"], "memo"
        if reference is None and r["key"] == "eigenvalue_c_star":
            reference, against = memo_eigenvalue, "the memo's fitted eigenvalue"
        if reference is None:
            continue
        lines.append(f"- {r['quantity']} [{r['units']}]: {against} {show(r['key'], reference)}; "
                     f"ours ({ours_label}) {_difference(r['key'], r['ours'], reference)}; "
                     f"ours ({system_label}) "
                     f"{_difference(r['key'], r['paper_system'], reference)}")
    return "\n".join(lines)


def markdown(rows: list[dict], *, generated_by: str, ours_label: str, system_label: str,
             seed: int, quick: bool, system_missing: str | None = None,
             with_differences: bool = True) -> str:
    """The table as markdown under a line saying how it was made, then (by default) the
    differences; generated_by is the command that made it."""
    mode = " (quick mode: 100 µs step, smaller budgets)" if quick else ""
    header = (f"Generated by `{generated_by}` on {datetime.date.today().isoformat()}{mode}: seed {seed}, "
              f"scenarios `{ours_label}` (ours) and `{system_label}` (paper-system). The memo "
              "column is AI Memo 1006's own numbers (Sec. 2.1, 2.2, 3); every other number "
              "was measured in that run.")
    if system_missing:
        header += f" {system_missing}"
    parts = [header, "", markdown_table(rows, ours_label=ours_label, system_label=system_label)]
    if with_differences:
        parts += ["", "Where they differ: (ours − memo)/memo, bold beyond 20 % (throw counts: "
                  "the difference in throws):", "",
                  differences(rows, ours_label=ours_label, system_label=system_label)]
    return "\n".join(parts) + "\n"


def replace_block(text: str, block: str) -> str:
    """text with the lines between the paper-table markers replaced by block."""
    lines = text.splitlines(keepends=True)
    stripped = [line.strip() for line in lines]
    if BEGIN_MARKER not in stripped or END_MARKER not in stripped:
        raise ValueError(f"the markers {BEGIN_MARKER} and {END_MARKER} are not both there")
    begin = stripped.index(BEGIN_MARKER)
    if END_MARKER not in stripped[begin:]:
        raise ValueError(f"{END_MARKER} does not follow {BEGIN_MARKER}")
    end = stripped.index(END_MARKER, begin)
    return "".join(lines[:begin + 1]) + block.rstrip("\n") + "\n" + "".join(lines[end:])
