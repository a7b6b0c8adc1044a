"""The SDF models (strict parsing, the numbers they carry) and the memo's model Ŝ, Ŝ⁻¹, Ĵ."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.geometry import Sphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from diagrams.throw.plant import add_robot_plant
from diagrams.throw.scenario import default_scenario
from diagrams.throw.task import model_of
from sdf import SDF_DIR, make_arm, make_parser
from systems.models.ballistic_model import ThrowModel


def parse(*names):
    """A finalized plant (and its SceneGraph) holding package://throwing/<name>.sdf models."""
    plant, scene_graph = AddMultibodyPlantSceneGraph(DiagramBuilder(), time_step=0.0)
    parser = make_parser(plant)
    models = [parser.AddModelsFromUrl(f"package://throwing/{name}.sdf")[0] for name in names]
    plant.Finalize()
    return plant, scene_graph, models


# -- the SDFs -----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["arm", "ball", "plate"])
def test_sdf_parses_strictly(name):
    plant, _, (model,) = parse(name)
    assert plant.GetModelInstanceName(model) == name
    assert plant.HasBodyNamed({"arm": "link"}.get(name, name), model)


def test_all_models_together():
    plant, _, _ = parse("arm", "ball", "plate")
    # world, link, ball, plate; the plate is free until the diagram welds it.
    assert plant.num_bodies() == 4
    assert plant.num_positions() == 1 + 7 + 7


def test_arm_sdf_is_up_to_date():
    assert (SDF_DIR / "arm.sdf").read_text() == make_arm.arm_sdf(), (
        "sdf/arm.sdf is stale: run `python -m sdf.make_arm`")


def test_the_plant_reads_the_seat_and_the_ball_radius_from_the_models():
    robot = add_robot_plant(DiagramBuilder(), default_scenario())
    assert_allclose(robot.seat_in_link, make_arm.rim_geometry()[1], rtol=0, atol=1e-15)
    assert robot.ball_radius == make_arm.ball_radius() == 0.020
    assert robot.plant.GetFrameByName(make_arm.SEAT_FRAME, robot.arm).body().name() == "link"


def sphere_radii(plant, scene_graph, body):
    inspector = scene_graph.model_inspector()
    radii = []
    for gid in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(gid)
        assert isinstance(shape, Sphere)
        radii.append(shape.radius())
    return radii


def test_ball_is_a_solid_sphere():
    plant, scene_graph, (ball,) = parse("ball")
    body = plant.GetBodyByName("ball", ball)
    (r,) = sphere_radii(plant, scene_graph, body)
    assert r == make_arm.ball_radius() == 0.020
    m = body.default_mass()
    assert m == pytest.approx(0.020)
    # 2/5·m·r² = 0.4 · 0.020 · 0.020² = 3.2e-6 kg m², about the centre, on every axis.
    assert 0.4 * m * r**2 == pytest.approx(3.2e-6)
    assert_allclose(body.default_com(), np.zeros(3))
    assert_allclose(body.default_rotational_inertia().CopyToFullMatrix3(),
                    0.4 * m * r**2 * np.eye(3), rtol=1e-12, atol=1e-15)


def test_rim_inner_edges_lie_on_the_hole():
    spheres, seat = make_arm.rim_geometry()
    spheres, seat = np.array(spheres), np.array(seat)
    assert len(spheres) == make_arm.RIM_SPHERES == 12
    centre = spheres.mean(axis=0)
    axis = (seat - centre) / np.linalg.norm(seat - centre)
    radial = spheres - centre
    # The ring's centres lie in a plane normal to the hole's axis ...
    assert_allclose(radial @ axis, np.zeros(len(spheres)), atol=1e-12)
    # ... and their inner edges on the 3.5 cm circle: |c_k − centre| − 3 mm = 17.5 mm.
    assert_allclose(np.linalg.norm(radial, axis=1) - make_arm.RIM_SPHERE_RADIUS,
                    0.035 / 2, rtol=1e-12)
    # The ball rests on every sphere: |seat − c_k| = 20 mm + 3 mm.
    assert_allclose(np.linalg.norm(spheres - seat, axis=1), 0.023, rtol=1e-12)
    # By hand (no tilt): the hole's centre is (L, 0, −0.01), L = 164 mm, the seat
    # √(0.023² − 0.0205²) = 0.0104283 m out of the leading face (−z).
    L = make_arm.LINK_LENGTH
    assert make_arm.HOLE_TILT_DEG == 0.0 and round(L * 1000) == 164
    assert_allclose(centre, [L, 0.0, -0.01], atol=1e-12)
    assert_allclose(seat, [L, 0.0, -0.0204283268], atol=1e-9)


def test_arm_model_matches_the_rim_geometry():
    plant, scene_graph, (arm,) = parse("arm")
    link = plant.GetBodyByName("link", arm)
    inspector = scene_graph.model_inspector()
    gids = plant.GetCollisionGeometriesForBody(link)
    centres = sorted(tuple(inspector.GetPoseInFrame(gid).translation()) for gid in gids)
    # The SDF rounds the poses to 1 µm.
    assert_allclose(centres, sorted(make_arm.rim_geometry()[0]), atol=1e-6)
    assert_allclose(sphere_radii(plant, scene_graph, link), make_arm.RIM_SPHERE_RADIUS)


def test_arm_has_one_limited_actuator_about_minus_y():
    plant, _, (arm,) = parse("arm")
    assert plant.num_actuators() == 1
    actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices(arm)[0])
    assert actuator.effort_limit() > 0
    assert actuator.effort_limit() == make_arm.EFFORT_LIMIT
    joint = plant.GetJointByName("shoulder", arm)
    assert actuator.joint().index() == joint.index()
    assert_allclose(joint.revolute_axis(), [0.0, -1.0, 0.0])
    # The link's inertia about the joint: I_yy,com + m·x_com² = 0.01712 + 0.8·0.06²
    # = 0.01712 + 0.00288 = 0.020 kg m², the scenario's Î.
    link = plant.GetBodyByName("link", arm)
    I_joint = link.default_spatial_inertia().CalcRotationalInertia().CopyToFullMatrix3()[1, 1]
    assert I_joint == pytest.approx(0.020)
    assert default_scenario().model.link_inertia == pytest.approx(I_joint)


def test_model_and_arm_agree_on_the_link_length():
    assert model_of(default_scenario()).link_length == make_arm.LINK_LENGTH


# -- ThrowModel: Ŝ, Ŝ⁻¹, Ĵ ------------------------------------------------------------------
# The memo's model: the arm's link length, the plate at 5.75 m, a 135° release.
MODEL = ThrowModel(link_length=make_arm.LINK_LENGTH, plate_x=5.75)


def test_default_model_is_the_scenarios():
    assert model_of(default_scenario()) == MODEL
    assert MODEL.release_angle_deg == 135.0


@pytest.mark.parametrize("p", [-2.5, -0.9, 0.0, 0.5, 5.5])
def test_S_hat_inverts_S_hat_inv(p):
    c = MODEL.S_hat_inv(p)
    assert c.shape == (1,) and c[0] > 0
    assert_allclose(MODEL.S_hat(c), [p], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("c", [0.12, 0.138, 0.16, 0.25])
def test_S_hat_inv_inverts_S_hat(c):
    assert_allclose(MODEL.S_hat_inv(MODEL.S_hat(c)), [c], rtol=1e-12)


@pytest.mark.parametrize("c", [0.10, 0.138, 0.17, 0.30])
def test_J_hat_matches_central_differences(c):
    h = 1e-6
    fd = (MODEL.S_hat(c + h) - MODEL.S_hat(c - h)) / (2 * h)
    J = MODEL.J_hat(c)
    assert J.shape == (1, 1)
    assert_allclose(J[0], fd, rtol=1e-6)


def test_default_target_by_hand():
    # Release at 135° on L = 164 mm: (xr, zr) = (−0.115966, 0.115966) m.
    L = make_arm.LINK_LENGTH
    xr, zr = L * math.cos(math.radians(135)), L * math.sin(math.radians(135))
    assert_allclose(MODEL.release_point, [xr, zr], rtol=1e-12)
    assert xr == pytest.approx(-0.115966, abs=1e-6)
    # Plate and target relative to the release: x = 5.75 + 0.115966 = 5.865966 m,
    # y = −0.9 − 0.115966 = −1.015966 m.
    x, y = 5.75 - xr, -0.9 - zr
    # At 45°, y = x − g·x²/v², so v² = 9.81·5.865966²/(5.865966 + 1.015966) = 49.050 m²/s²,
    # v = 7.0036 m/s; v = L·(15/8)·π/c gives c = L·5.890486/7.0036 = 0.137935 s.
    v = math.sqrt(9.81 * x**2 / (x - y))
    assert v == pytest.approx(7.0036, abs=1e-4)
    c_hand = L * 15 / 8 * math.pi / v
    assert c_hand == pytest.approx(0.137935, abs=1e-6)
    c = MODEL.S_hat_inv(-0.9)
    assert abs(c[0] - 0.138) < 1e-3  # the memo's 138 ms, within 1 ms
    assert_allclose(c, [c_hand], rtol=1e-12)
    # p = zr + x − g·x²·c²/(L·k)², so dp/dc = −2·(x − y)/c = −2·6.881931/0.137935
    # = −99.785 m/s.
    J_hand = -2 * (x - y) / c_hand
    assert J_hand == pytest.approx(-99.785, abs=1e-3)
    assert_allclose(MODEL.J_hat(c), [[J_hand]], rtol=1e-12)


@pytest.mark.parametrize("p", [10.0, 5.75 + 0.115966 + 0.115966 + 0.01, float("nan")])
def test_unreachable_height_raises(p):
    # The 45° line from the release point meets the plate at zr + x = 5.98193 m.
    with pytest.raises(ValueError, match=r"cannot reach.*cannot hit above 5\.982 m"):
        MODEL.S_hat_inv(p)


@pytest.mark.parametrize("c", [0.0, -0.138])
def test_non_positive_duration_raises(c):
    with pytest.raises(ValueError, match="positive"):
        MODEL.S_hat(c)
