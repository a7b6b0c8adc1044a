"""``--graphviz FILE.dot`` in both programs (``diagrams.graphviz``): the SVG beside it is an
output of the run, checked up front; the .dot and the SVG appear together or not at all; a
`dot` that fails or hangs is one line and exit code 2, the old files untouched; a diagram
with a Meshcat visualizer (``--html``) is drawn too. `dot` is a fake on PATH: the machine may
have no Graphviz."""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import shutil

import pytest

import diagrams.graphviz
import diagrams.juggle.program
import diagrams.throw.program
from diagrams.graphviz import _port_end
from tests.helpers import refused

PROGRAMS = {"throw": (diagrams.throw.program.main, ["--duration-ms", "150", "--json"]),
            "juggle": (diagrams.juggle.program.main, ["--hits", "1", "--json"])}


def _fake_dot(tmp_path, monkeypatch, body: str) -> pathlib.Path:
    """A `dot` on PATH (first) running the shell body; `dot -Tsvg IN -o OUT`: OUT is $4."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(exist_ok=True)
    dot = bin_dir / "dot"
    dot.write_text(f"#!/bin/sh\n{body}\n")
    dot.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    assert shutil.which("dot") == str(dot)
    return dot


@pytest.fixture
def good_dot(tmp_path, monkeypatch):
    """A `dot` that copies its input's first line into the SVG (so the SVG shows it was
    made from this run's .dot)."""
    return _fake_dot(tmp_path, monkeypatch, 'head -n 1 "$2" > "$4"')


def _files(folder: pathlib.Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.mark.parametrize("name", PROGRAMS)
def test_a_failing_dot_is_one_line_and_leaves_the_old_files(capsys, tmp_path, monkeypatch, name):
    program, argv = PROGRAMS[name]
    _fake_dot(tmp_path, monkeypatch, 'echo "Error: syntax error in line 3" >&2\nexit 1')
    out = tmp_path / "out"
    out.mkdir()
    (out / "g.dot").write_text("old dot\n")
    (out / "g.svg").write_text("old svg\n")
    before = _files(out)
    line = refused(capsys, program, ["--graphviz", str(out / "g.dot"), *argv])
    assert "dot failed" in line and "syntax error in line 3" in line
    assert _files(out) == before  # and no temporary left beside them


@pytest.mark.parametrize("name", PROGRAMS)
def test_a_dot_that_hangs_is_stopped_and_refused(capsys, tmp_path, monkeypatch, name):
    program, argv = PROGRAMS[name]
    _fake_dot(tmp_path, monkeypatch, "exec sleep 30")
    monkeypatch.setattr(diagrams.graphviz, "DOT_TIMEOUT", 0.5)
    line = refused(capsys, program, ["--graphviz", str(tmp_path / "g.dot"), *argv])
    assert "did not finish within 0.5 s" in line
    assert not list(tmp_path.glob("*g.*"))


@pytest.mark.parametrize("name", PROGRAMS)
def test_a_folder_at_the_svg_is_refused_before_anything_is_written(capsys, tmp_path, monkeypatch,
                                                                   good_dot, name):
    program, argv = PROGRAMS[name]
    (tmp_path / "g.svg").mkdir()
    (tmp_path / "g.dot").write_text("old dot\n")
    line = refused(capsys, program, ["--graphviz", str(tmp_path / "g.dot"), *argv])
    assert "SVG" in line and "is a folder" in line
    assert (tmp_path / "g.dot").read_text() == "old dot\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bin", "g.dot", "g.svg"]


@pytest.mark.parametrize("name", PROGRAMS)
def test_a_fifo_at_the_svg_is_refused_without_blocking(capsys, tmp_path, good_dot, name):
    program, argv = PROGRAMS[name]
    os.mkfifo(tmp_path / "g.svg")
    line = refused(capsys, program, ["--graphviz", str(tmp_path / "g.dot"), *argv])
    assert "SVG" in line and "FIFO" in line
    assert not (tmp_path / "g.dot").exists()


@pytest.mark.parametrize("name", PROGRAMS)
def test_the_svg_beside_the_dot_never_replaces_the_scenario(capsys, tmp_path, monkeypatch,
                                                            good_dot, name):
    program, argv = PROGRAMS[name]
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "s.svg"
    scenario.write_text("{}\n")
    line = refused(capsys, program, ["--scenario", "s.svg", "--graphviz", "s.dot", *argv])
    assert "same file" in line and "--scenario" in line
    assert scenario.read_text() == "{}\n" and not (tmp_path / "s.dot").exists()


@pytest.mark.parametrize("name", PROGRAMS)
def test_graphviz_with_html_draws_the_meshcat_visualizer(capsys, tmp_path, good_dot, name):
    program, argv = PROGRAMS[name]
    dot, page = tmp_path / "g.dot", tmp_path / "g.html"
    with contextlib.redirect_stdout(io.StringIO()):
        assert program(["--graphviz", str(dot), "--html", str(page), *argv]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    text = dot.read_text()
    assert text.startswith("digraph") and "meshcat_visualizer" in text and "plant" in text
    assert (tmp_path / "g.svg").read_text() == text.splitlines()[0] + "\n"  # made from it
    assert page.read_text().lstrip().startswith("<")
    assert f"wrote {dot}" in err and f"wrote {tmp_path / 'g.svg'}" in err


def test_the_two_programs_write_the_same_files_and_lines(capsys, tmp_path, good_dot):
    for name, (program, argv) in PROGRAMS.items():
        dot = tmp_path / f"{name}.dot"
        with contextlib.redirect_stdout(io.StringIO()):
            assert program(["--graphviz", str(dot), *argv]) == 0
        err = capsys.readouterr().err
        assert err.splitlines()[:2] == [f"wrote {dot}", f"wrote {tmp_path / (name + '.svg')}"]
        assert (tmp_path / f"{name}.svg").read_text().startswith("digraph")
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_without_dot_only_the_dot_file_is_written_and_the_svg_named_is_free(capsys, tmp_path,
                                                                             monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name, *a, **k: None)
    (tmp_path / "g.svg").mkdir()  # not an output when there is no `dot`
    program, argv = PROGRAMS["juggle"]
    with contextlib.redirect_stdout(io.StringIO()):
        assert program(["--graphviz", str(tmp_path / "g.dot"), *argv]) == 0
    err = capsys.readouterr().err
    assert (tmp_path / "g.dot").read_text().startswith("digraph")
    assert "no SVG" in err and (tmp_path / "g.svg").is_dir()


def test_an_edge_end_is_a_node_a_port_and_a_compass_point():
    assert _port_end("s7:y0:e") == ("s7", "y0")
    assert _port_end("s89:e") == ("s89", None)  # a Meshcat visualizer's edge to its Meshcat
    assert _port_end("meshcat_in") == ("meshcat_in", None)
    assert _port_end("s2in:u3") == ("s2in", "u3")



def test_the_library_writer_raises_a_value_error_naming_the_path(tmp_path, monkeypatch):
    from diagrams.graphviz import write_graphviz
    from diagrams.throw.diagram import build_diagram
    from diagrams.throw.scenario import default_scenario

    diagram = build_diagram(default_scenario()).diagram
    _fake_dot(tmp_path, monkeypatch, "exit 3")
    (tmp_path / "g.dot").write_text("old dot\n")
    with pytest.raises(ValueError, match=r"path .*g\.dot: dot failed: exit code 3"):
        write_graphviz(diagram, tmp_path / "g.dot")
    assert (tmp_path / "g.dot").read_text() == "old dot\n" and not (tmp_path / "g.svg").exists()
    with pytest.raises(ValueError, match="is a folder"):
        write_graphviz(diagram, tmp_path)
