"""A diagram's graphviz, drawn like the memo's block diagram, and the programs' one writer of
it (``--graphviz FILE.dot``, and ``FILE.svg`` beside it where Graphviz's `dot` exists).

The writer follows the output policy (``diagrams.outputs``): ``graphviz_files`` registers the
.dot and, when `dot` exists, the SVG as outputs of the run, before any work (compared with the
run's inputs and other outputs, special files refused); ``GraphvizFiles.write`` writes both
through temporaries renamed into place together, the SVG made by `dot` from the temporary
.dot (within ``DOT_TIMEOUT``). A `dot` that fails, hangs or writes nothing is a ``UsageError``
(one line, exit code 2) and leaves the old files as they were.
"""

from __future__ import annotations

import dataclasses
import os
import pathlib
import shutil
import subprocess
import sys

from diagrams.cli import UsageError
from diagrams.outputs import RunFiles, resolve, writing

DOT_TIMEOUT = 60.0  # [s] for `dot` to draw the SVG; the block diagram takes well under 1 s
_COMPASS = {"n", "ne", "e", "se", "s", "sw", "w", "nw", "c", "_"}


def _port_end(end: str) -> tuple[str, str | None]:
    """A DOT edge end ``node[:port][:compass]`` as (node, port or None): Drake writes
    ``s7:y0:e -> s9:u1:w`` between ports, and ``s89:e -> meshcat_in`` from a Meshcat
    visualizer to the Meshcat it draws in."""
    node, *rest = end.split(":")
    if rest and rest[-1] in _COMPASS:
        rest = rest[:-1]
    return node, (rest[0] if rest else None)


def _system_name(table) -> str:
    """The system's name in a Drake node label: its header cell's ``name=...`` line."""
    header = "".join(table.find("TR/TD").itertext())
    return next(line.strip()[len("name="):] for line in header.splitlines()
                if line.strip().startswith("name="))


def block_diagram_dot(diagram) -> str:
    """The diagram's graphviz, drawn like the memo's block diagram: left to right, the plant
    split into its inputs and its outputs with only the ports in use, the loggers at the far
    right on dashed grey wires.

    An edit of Drake's DOT as a graph (pydot), its node labels as the HTML tables they are
    (ElementTree): Drake's graphviz has no option to hide unused ports or to style one
    system's wires.
    """
    import xml.etree.ElementTree as ET

    import pydot  # only the export needs it

    text = diagram.GetGraphvizString(max_depth=1, options={"plant/split": "I/O"})
    (graph,) = pydot.graph_from_dot_data(text)
    cluster = graph.get_subgraphs()[0]  # the diagram: a cluster around its subsystems' cluster
    subsystems = cluster.get_subgraphs()[0]
    wires = [(edge, _port_end(edge.get_source()), _port_end(edge.get_destination()))
             for edge in subsystems.get_edges()]
    used = {end for _, a, b in wires for end in (a, b) if end[1] is not None}
    loggers = set()
    for node in subsystems.get_nodes():
        label = node.get("label") or ""
        if not label.startswith("<"):
            continue
        table = ET.fromstring(label[1:-1])  # an HTML label <...>: its inside is XML
        name = _system_name(table)
        if name.endswith("_log"):
            loggers.add(node.get_name())
        if name != "plant":
            continue
        table.find("TR/TD").set("COLSPAN", "1")
        for row in table.findall("TR")[1:]:
            for cell in row.findall("TD"):
                if cell.get("STYLE") == "dotted":  # the "(split)" cell
                    row.remove(cell)
            ports = [cell.get("PORT") for cell in row.findall("TD") if cell.get("PORT")]
            if ports and all((node.get_name(), p) not in used for p in ports):
                table.remove(row)
        node.set("label", "<" + ET.tostring(table, encoding="unicode") + ">")
    for edge, _, (to, _) in wires:
        if to in loggers:
            edge.set("style", "dashed")
            edge.set("color", "grey60")
    if loggers:  # the loggers in one column at the right, out of the signal's way
        sink = pydot.Subgraph(rank="sink")
        for name in sorted(loggers):
            sink.add_node(pydot.Node(name))
        cluster.add_subgraph(sink)
    return graph.to_string()


def svg_beside(dot_path) -> pathlib.Path:
    """The SVG written beside a .dot file: the resolved .dot's name with the suffix .svg."""
    return resolve(dot_path).with_suffix(".svg")


@dataclasses.dataclass(frozen=True)
class GraphvizFiles:
    """What ``--graphviz`` writes: the .dot, and the SVG when ``dot_program`` (Graphviz's
    `dot`, found when the files were registered) is not None."""

    dot: pathlib.Path
    svg: pathlib.Path | None
    dot_program: str | None
    option: str = "--graphviz"
    given: str = ""

    def write(self, diagram) -> list[str]:
        """Writes the block diagram (``block_diagram_dot``) and its SVG, both or neither;
        returns the files written. UsageError (the old files untouched) if `dot` fails."""
        targets = [self.dot] + ([self.svg] if self.svg is not None else [])
        with writing(*targets) as temps:
            temps[0].write_text(block_diagram_dot(diagram), encoding="utf-8")
            if self.svg is not None:
                self._draw_svg(temps[0], temps[1])
        return [self.given or str(self.dot)] + ([str(self.svg)] if self.svg is not None else [])

    def write_and_report(self, diagram) -> None:
        """``write``, then a line on stderr for each file written, or for the SVG's absence."""
        for name in self.write(diagram):
            print(f"wrote {name}", file=sys.stderr)
        if self.svg is None:
            print(NO_DOT.format(path=self.given or self.dot), file=sys.stderr)

    def _draw_svg(self, dot_file: pathlib.Path, svg_file: pathlib.Path) -> None:
        where = f"{self.option} {self.given or self.dot}"
        try:
            done = subprocess.run([self.dot_program, "-Tsvg", str(dot_file), "-o", str(svg_file)],
                                  stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                  errors="replace", timeout=DOT_TIMEOUT)
        except subprocess.TimeoutExpired:
            raise UsageError(f"{where}: dot ({self.dot_program}) did not finish within "
                             f"{DOT_TIMEOUT:g} s") from None
        except OSError as e:
            raise UsageError(f"{where}: dot ({self.dot_program}) cannot run: "
                             f"{e.strerror or e}") from None
        if done.returncode != 0:
            detail = " ".join(done.stderr.split()) or f"exit code {done.returncode}"
            raise UsageError(f"{where}: dot failed: {detail}")
        if os.stat(svg_file).st_size == 0:
            raise UsageError(f"{where}: dot ({self.dot_program}) wrote no SVG")


def graphviz_files(files: RunFiles, path, option: str = "--graphviz") -> GraphvizFiles:
    """Registers path (the .dot) and, when Graphviz's `dot` is on PATH, the SVG beside it
    (``svg_beside``) as outputs of the run; UsageError for a path whose SVG would be itself
    (FILE.svg), or for either file that the output policy refuses."""
    if svg_beside(path) == resolve(path):
        raise UsageError(f"{option} {path}: name the .dot file (its SVG is written beside it, "
                         "as FILE.svg)")
    dot = files.output(path, option)
    program = shutil.which("dot")
    svg = files.output(svg_beside(path), f"{option}'s SVG") if program else None
    return GraphvizFiles(dot=dot, svg=svg, dot_program=program, option=option, given=str(path))


def write_graphviz(diagram, path) -> list[str]:
    """Writes the diagram's block diagram (``block_diagram_dot``) to path, and the SVG beside
    it when `dot` exists (``graphviz_files`` and ``GraphvizFiles.write``, on a run of its
    own); returns the files written. ValueError naming path if either cannot be written or
    `dot` fails (the old files stay)."""
    try:
        return graphviz_files(RunFiles(), path, option="path").write(diagram)
    except UsageError as e:
        raise ValueError(str(e)) from None


NO_DOT = ("no SVG: Graphviz's `dot` is not installed (apt-get install graphviz, or render it "
          "with: dot -Tsvg {path} -o FILE.svg)")
