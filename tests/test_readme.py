"""The README's promises: its quick start, and its learner example runs as printed."""

import pathlib
import re
import textwrap

ROOT = pathlib.Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_the_quick_start_is_exactly_two_commands_and_ci_runs_the_test_one():
    block = README.split("## Quick start", 1)[1].split("```", 2)[1]
    commands = [line.strip() for line in block.strip().splitlines() if line.strip()]
    assert commands == ["make throw", "make test"]
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_the_learner_example_runs_and_prints_what_the_readme_says(capsys):
    code = textwrap.dedent(re.search(r"```python\n(.*?)```", README, re.S).group(1))
    exec(compile(code, "README example", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out == ["fixed-model converged 7", "refined-model converged 3"]


def test_the_readme_and_the_programs_help_name_every_learning_method(capsys):
    import pytest

    from diagrams.learn import METHODS
    from diagrams.throw import main

    row = next(line for line in README.splitlines() if line.startswith("| `diagrams/learn.py`"))
    listed = re.search(r"`METHODS` \(([^)]*)\)", row).group(1)
    assert [m.strip(" `") for m in listed.split(",")] == list(METHODS)
    with pytest.raises(SystemExit):
        main(["--help"])
    lines = capsys.readouterr().out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("  --learn"))
    end = next(i for i, line in enumerate(lines) if line.startswith("  --throws"))
    help_text = " ".join(lines[start:end]).split("}", 1)[1]  # the help, not the choices
    words = set(re.findall(r"[a-z_]+", help_text))
    assert set(METHODS) <= words, set(METHODS) - words
