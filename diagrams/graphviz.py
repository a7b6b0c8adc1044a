"""A diagram's graphviz, drawn like the memo's block diagram, and its writer."""

from __future__ import annotations

import pathlib
import shutil
import subprocess


def _port_end(end: str) -> tuple[str, str]:
    """A DOT edge end ``node:port:compass`` (Drake writes ``s7:y0:e -> s9:u1:w``)."""
    node, port, _compass = end.split(":")
    return node, port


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
    used = {end for _, a, b in wires for end in (a, b)}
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


def write_graphviz(diagram, path) -> list[str]:
    """Writes the diagram's block diagram (``block_diagram_dot``) to path, and an SVG beside
    it when `dot` exists."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(block_diagram_dot(diagram))
    written = [str(path)]
    if shutil.which("dot"):
        svg = path.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(path), "-o", str(svg)], check=True)
        written.append(str(svg))
    return written
