"""The README's promises, and its pages' (docs/*.md, linked from it): the quick start, the
learner example runs as printed, every link resolves, and every command `python -m MODULE ...`
that a page shows names a program whose options parse as written."""

import argparse
import contextlib
import importlib
import inspect
import io
import pathlib
import re
import shlex
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text()
# The README and the pages it links to under docs/.
PAGES = {"README.md": README} | {
    f"docs/{name}": (ROOT / "docs" / name).read_text()
    for name in sorted(set(re.findall(r"\]\(docs/([\w-]+\.md)\)", README)))}


def test_the_quick_start_is_exactly_two_commands_and_ci_runs_the_test_one():
    block = README.split("## Quick start", 1)[1].split("```", 2)[1]
    commands = [line.strip() for line in block.strip().splitlines() if line.strip()]
    assert commands == ["make throw", "make test"]
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_the_readme_links_its_pages():
    assert {"docs/program.md", "docs/open_questions.md", "docs/two_dimensions.md",
            "docs/numerics.md", "docs/beyond_the_memo.md"} <= set(PAGES)


def test_the_learner_example_runs_and_prints_what_the_page_says(capsys):
    examples = [(name, block) for name, text in PAGES.items()
                for block in re.findall(r"```python\n(.*?)```", text, re.S)]
    assert len(examples) == 1, [name for name, _ in examples]
    code = textwrap.dedent(examples[0][1])
    exec(compile(code, f"{examples[0][0]} example", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out == ["fixed-model converged 7", "refined-model converged 3"]


@pytest.mark.parametrize("name", sorted(PAGES))
def test_every_relative_link_resolves(name):
    here = (ROOT / name).parent
    for target in re.findall(r"\]\(([^)#\s]+)\)", PAGES[name]):
        if "://" in target:
            continue
        assert (here / target).exists(), f"{name}: {target}"


def _commands(text: str) -> list[str]:
    """Every `python -m ...` line of the page's shell blocks, and every inline one."""
    found = []
    for block in re.findall(r"^ *```\n(.*?)^ *```", text, re.S | re.M):
        found += [line.strip() for line in block.splitlines() if line.strip().startswith("python -m")]
    found += re.findall(r"`(python -m [^`]+)`", text)
    return found


COMMANDS = sorted({(name, c) for name, text in PAGES.items() for c in _commands(text)})


class _Parsed(BaseException):
    """Raised by parse_args once the options parsed: the program goes no further."""


def test_the_pages_show_commands():
    assert len(COMMANDS) >= 30
    assert {c.split()[2] for _, c in COMMANDS} >= {"diagrams.throw", "analysis.figure5",
                                                   "analysis.aim_2d", "analysis.noise_filtering"}


@pytest.mark.parametrize("name, command", COMMANDS)
def test_every_command_shown_parses(name, command, monkeypatch):
    words = shlex.split(command, comments=True)
    assert words[:2] == ["python", "-m"], command
    module = importlib.import_module(words[2])
    if not hasattr(module, "main"):  # a task package: its program is its `program` module
        module = importlib.import_module(words[2] + ".program")
    if not inspect.signature(module.main).parameters:  # a program without options
        assert words[3:] == [], command
        return
    original = argparse.ArgumentParser.parse_args

    def parse_and_stop(self, args=None, namespace=None):
        raise _Parsed(original(self, args, namespace))

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_and_stop)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        with pytest.raises(_Parsed):
            module.main(words[3:])
    assert not err.getvalue(), f"{name}: {command}: {err.getvalue()}"


def test_the_readme_and_the_programs_help_name_every_learning_method(capsys):
    from diagrams.learn import METHODS, learner_names
    from diagrams.throw.program import main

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
    assert set(learner_names("throw")) <= words, set(learner_names("throw")) - words
