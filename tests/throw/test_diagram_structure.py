"""The exported block diagram, read back with a DOT parser (pydot): every named system of the
design card is a node, and the wires between them are the ones build_diagram connects, port
to port, no more and no fewer.

How Drake writes its DOT (``Diagram.GetGraphvizString(max_depth=1)``): the diagram is a
cluster (``subgraph cluster<id>diagram``) around a cluster of its subsystems; each subsystem
is one node ``s<id>`` whose label is an HTML table: a header cell with the class in ``<B>``
and ``name=<system name>``, then one cell per port with ``PORT="u<i>"`` (input i) or
``PORT="y<i>"`` (output i), the port's name as its text. With ``plant/split: I/O`` the plant
is two nodes, ``s<id>in`` (its inputs) and ``s<id>out`` (its outputs). A wire is an edge
``s<a>:y<i>:e -> s<b>:u<j>:w``. The labels are read as XML (ElementTree), the graph with
pydot: no regular expression reads the text.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from diagrams.graphviz import write_graphviz
from diagrams.throw.diagram import build_diagram
from diagrams.throw.scenario import default_scenario, load_scenario

pydot = pytest.importorskip("pydot")

LOGGERS = {"arm_log", "desired_log", "torque_log", "yaw_log"}


def _all_nodes_and_edges(graph):
    nodes, edges = list(graph.get_nodes()), list(graph.get_edges())
    for sub in graph.get_subgraphs():
        n, e = _all_nodes_and_edges(sub)
        nodes += n
        edges += e
    return nodes, edges


def _label_table(node) -> ET.Element | None:
    label = node.get("label")
    if not label or not label.startswith("<"):
        return None
    return ET.fromstring(label[1:-1].strip())  # an HTML label is <...>: its inside is XML


def read_block_diagram(text: str):
    """(the diagram's name, {system: {port id: port name}}, {wire: its edge attributes}).

    A wire is ((system, output port name), (system, input port name)); a split system's
    nodes (the plant's inputs and outputs) are one system.
    """
    graphs = pydot.graph_from_dot_data(text)
    assert len(graphs) == 1
    graph = graphs[0]
    diagram_cluster = graph.get_subgraphs()[0]
    header = ET.fromstring(diagram_cluster.get("label")[1:-1])
    diagram_name = _name_of("".join(header.itertext()))
    nodes, edges = _all_nodes_and_edges(graph)
    node_system, systems = {}, {}
    for node in nodes:
        table = _label_table(node)
        if table is None:
            continue
        cells = list(table.iter("TD"))
        name = _name_of("".join(cells[0].itertext()))
        node_system[node.get_name()] = name
        ports = systems.setdefault(name, {})
        for cell in cells[1:]:
            if cell.get("PORT") and "".join(cell.itertext()).strip():  # Drake's empty stubs skip
                ports[cell.get("PORT")] = "".join(cell.itertext()).strip()
    wires = {}
    for edge in edges:
        (a, pa), (b, pb) = (_end(edge.get_source()), _end(edge.get_destination()))
        sa, sb = node_system[a], node_system[b]
        assert pa.startswith("y") and pb.startswith("u"), (edge.get_source(), edge.get_destination())
        wire = ((sa, systems[sa][pa]), (sb, systems[sb][pb]))
        assert wire not in wires, f"{wire} twice"
        wires[wire] = edge.get_attributes()
    return diagram_name, systems, wires


def _name_of(header_text: str) -> str:
    names = [line.strip()[len("name="):] for line in header_text.splitlines()
             if line.strip().startswith("name=")]
    assert len(names) == 1, header_text
    return names[0]


def _end(end: str) -> tuple[str, str]:
    node, port, compass = end.split(":")
    assert compass in ("e", "w")
    return node, port


def _export(tmp_path, text=None):
    parts = build_diagram(default_scenario() if text is None else load_scenario(data=text))
    path = tmp_path / "diagram.dot"
    assert write_graphviz(parts.diagram, path)[0] == str(path)
    return (*read_block_diagram(path.read_text()), parts)


# The design card's wires, by hand from the memo's block diagram and build_diagram.
M1_WIRES = {
    (("trajectory", "desired"), ("controller", "desired")),
    (("plant", "arm_state"), ("controller", "arm_state")),
    (("controller", "torque"), ("motor", "torque_command")),
    (("plant", "arm_state"), ("motor", "arm_state")),
    (("motor", "torque"), ("plant", "arm_actuation")),
    # The drag (the continuous flight model's, the default: a SymbolicVectorSystem of the
    # ball's velocity on the plant's applied generalized force; the sampled model's below).
    (("plant", "ball_state"), ("drag", "u0")),
    (("drag", "y0"), ("plant", "applied_generalized_force")),
    (("plant", "contact_results"), ("release_detector", "contact_results")),
    (("plant", "arm_state"), ("release_detector", "arm_state")),
    (("plant", "body_poses"), ("release_detector", "body_poses")),
    (("plant", "body_spatial_velocities"), ("release_detector", "body_spatial_velocities")),
    (("plant", "contact_results"), ("plate_monitor", "contact_results")),
    (("plant", "ball_state"), ("plate_monitor", "ball_state")),
    (("camera_noise", "output"), ("plate_monitor", "camera_noise")),
    (("plant", "geometry_pose"), ("scene_graph", "plant_pose")),
    (("plant", "deformable_body_configuration"), ("scene_graph", "plant_configuration")),
    (("scene_graph", "query"), ("plant", "geometry_query")),
    (("plant", "arm_state"), ("arm_log", "data")),
    (("trajectory", "desired"), ("desired_log", "data")),
    (("controller", "torque"), ("torque_log", "data")),
}
# The sampled flight model's drag (diagrams/scenarios/sampled.yaml): QuadraticDrag, held for
# 1 ms, on the plant's applied spatial force.
SAMPLED_DRAG_WIRES = {
    (("plant", "ball_state"), ("drag", "ball_state")),
    (("drag", "spatial_forces"), ("plant", "applied_spatial_force")),
}
DESIGN_CARD = {"trajectory", "controller", "plant", "release_detector", "plate_monitor", "drag",
               "camera_noise"}


def _check_drawing(systems, wires):
    """The drawing's conventions: logger wires dashed grey, the plant showing only its ports in
    use, every port in use on a wire."""
    for ((a, _), (b, _)), attributes in wires.items():
        if b in LOGGERS:
            assert attributes.get("style") == "dashed", (a, b)
        else:
            assert attributes.get("style") is None, (a, b)
    used = {(s, p) for wire in wires for s, p in wire}
    assert {("plant", p) for p in systems["plant"].values()} <= used  # the unused ports trimmed


def test_the_m1_diagram_has_the_design_cards_systems_and_wires(tmp_path):
    name, systems, wires, _ = _export(tmp_path)
    assert name == "ball_throwing_robot"
    assert DESIGN_CARD <= set(systems)
    assert set(systems) == DESIGN_CARD | {"scene_graph", "motor", "arm_log", "desired_log",
                                          "torque_log"}
    assert set(wires) == M1_WIRES
    _check_drawing(systems, wires)
    # the plant's inputs and outputs, only those in use
    assert sorted(systems["plant"].values()) == sorted([
        "geometry_query", "applied_generalized_force", "arm_actuation", "geometry_pose",
        "deformable_body_configuration", "contact_results", "arm_state", "ball_state",
        "body_poses", "body_spatial_velocities"])


def test_the_sampled_models_drag_is_the_quadratic_drag_on_the_spatial_force(tmp_path):
    _, systems, wires, parts = _export(tmp_path, "simulation: {flight_model: sampled}\n")
    assert set(systems) == DESIGN_CARD | {"scene_graph", "motor", "arm_log", "desired_log",
                                          "torque_log"}
    drag = {w for w in M1_WIRES if "drag" in (w[0][0], w[1][0])}
    assert set(wires) == (M1_WIRES - drag) | SAMPLED_DRAG_WIRES
    assert type(parts.drag).__name__ == "QuadraticDrag" and parts.block_drag is None
    _check_drawing(systems, wires)


def test_without_drag_there_is_no_drag_block(tmp_path):
    _, systems, wires, _ = _export(tmp_path, "truth: {drag: false}\n")
    assert "drag" not in systems and DESIGN_CARD - {"drag"} <= set(systems)
    assert set(wires) == {w for w in M1_WIRES if "drag" not in (w[0][0], w[1][0])}


def test_the_m2_diagram_adds_the_yaw_servo_and_the_lateral_camera(tmp_path):
    name, systems, wires, parts = _export(tmp_path, "target: {commands: 2, lateral: 0.3}\n")
    assert name == "ball_throwing_robot"
    yaw = {"shoulder_state", "yaw_state", "yaw_servo", "actuation", "lateral_noise", "yaw_log"}
    assert set(systems) == DESIGN_CARD | yaw | {"scene_graph", "motor", "arm_log", "desired_log",
                                                "torque_log"}
    # The arm's state reaches the controller, motor, release detector and logger through the
    # shoulder's selector; the plant's actuation is the multiplexed [shoulder, yaw] torques; the
    # release detector reads the bodies' poses, whatever the yaw. The multiplexer's inputs are in the
    # order of the arm's actuators (the model's, read from the plant).
    plant, arm = parts.robot.plant, parts.robot.arm
    into = {joint: f"u{plant.GetJointActuatorByName(joint, arm).input_start()}"
            for joint in ("shoulder", "yaw")}
    assert sorted(into.values()) == ["u0", "u1"]
    shoulder = ("shoulder_state", "y0")
    expected = set()
    for (a, b) in M1_WIRES:
        if a == ("plant", "arm_state"):
            a = shoulder
        if a == ("motor", "torque"):
            b = ("actuation", into["shoulder"])
        expected.add((a, b))
    expected |= {
        (("plant", "state"), ("shoulder_state", "u0")),
        (("plant", "state"), ("yaw_state", "u0")),
        (("yaw_state", "y0"), ("yaw_servo", "yaw_state")),
        (("yaw_servo", "torque"), ("actuation", into["yaw"])),
        (("actuation", "y0"), ("plant", "arm_actuation")),
        (("yaw_state", "y0"), ("yaw_log", "data")),
        (("lateral_noise", "output"), ("plate_monitor", "lateral_noise")),
    }
    assert set(wires) == expected
    _check_drawing(systems, wires)


def test_the_parser_reads_drakes_own_dot_too():
    """Drake's untrimmed export of the same diagram holds the same wires (the export only
    trims and styles): the reader is not fitted to the rewritten text alone."""
    diagram = build_diagram(default_scenario()).diagram
    text = diagram.GetGraphvizString(max_depth=1, options={"plant/split": "I/O"})
    _, systems, wires = read_block_diagram(text)
    assert set(wires) == M1_WIRES
    assert "WorldModelInstance_actuation" in systems["plant"].values()  # untrimmed
    assert all(attributes.get("style") is None for attributes in wires.values())
