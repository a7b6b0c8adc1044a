"""Writes sdf/arm.sdf: the memo's last arm link, with the ball's hole at its end; and
sdf/arm_yaw.sdf: the same link on a base that yaws about a vertical axis through the shoulder
(the m = 2 robot; the m = 1 robot keeps arm.sdf, whose one joint is the shoulder).

Run `python -m sdf.make_arm` after changing a number below; the SDF is committed so the
model can be read without running this. The hole is a 3.5 cm-diameter rim, modelled as a
ring of small contact spheres whose inner edges lie on the 3.5 cm circle. The 4 cm ball
rests on the rim, on the link's leading face, so it is pushed along while the arm speeds up
and leaves through contact dynamics as the arm slows down.

Frames: the joint turns about −y, so the joint angle q is the memo's link angle θ measured
from the +x axis (toward the plate) up toward +z. In the link frame the link lies along +x,
and the leading face (the direction of motion for θ̇ < 0) is −z.
"""

from __future__ import annotations

import math
import pathlib
import xml.etree.ElementTree as ElementTree

LINK_LENGTH = 0.164  # shoulder to the hole's centre [m]; gives Ŝ⁻¹ ≈ 138 ms at the target
HOLE_DIAMETER = 0.035  # [m], AI Memo 1006 Sec. 2
RIM_SPHERE_RADIUS = 0.003
RIM_SPHERES = 12
# Tilt of the hole's axis back toward the shoulder, away from the link face's normal. The
# memo's hole is drilled straight through the link (0); a positive tilt lets the swing's
# centrifugal load seat the ball and delays the release.
HOLE_TILT_DEG = 0.0
LINK_THICKNESS = 0.020
LINK_MASS = 0.80  # [kg] link and the rotor of its direct-drive motor
LINK_COM_X = 0.060
LINK_INERTIA_YY_AT_COM = 0.01712  # [kg m²]: 0.020 kg m² about the joint with the COM offset
EFFORT_LIMIT = 40.0  # [N m] motor torque saturation
# The base's yaw joint (arm_yaw.sdf): a turntable about +z through the shoulder; its inertia
# here is a placeholder that the scenario's truth.yaw_inertia replaces.
TURNTABLE_MASS = 1.0  # [kg], centred on the axis (so it adds no gravity load)
TURNTABLE_INERTIA_ZZ = 0.05  # [kg m²]
YAW_EFFORT_LIMIT = 20.0  # [N m]; the scenario's truth.yaw_torque_limit replaces it
SEAT_FRAME = "ball_seat"  # the ball's seated centre, a frame of the arm's model


def ball_radius() -> float:
    """The ball's radius, read from ball.sdf's collision sphere [m]."""
    root = ElementTree.parse(pathlib.Path(__file__).with_name("ball.sdf")).getroot()
    return float(root.find("./model/link/collision/geometry/sphere/radius").text)


def rim_geometry() -> tuple[list[tuple[float, float, float]], tuple[float, float, float]]:
    """Centres of the rim spheres, and the ball's seated centre, in the link frame."""
    a = HOLE_DIAMETER / 2 + RIM_SPHERE_RADIUS  # ring radius of the sphere centres
    d = math.sqrt((ball_radius() + RIM_SPHERE_RADIUS) ** 2 - a**2)  # seat height above ring
    b = math.radians(HOLE_TILT_DEG)
    n_out = (-math.sin(b), 0.0, -math.cos(b))  # out of the hole
    u = (math.cos(b), 0.0, -math.sin(b))  # in the ring plane, in the swing plane
    w = (0.0, 1.0, 0.0)  # in the ring plane, along the joint axis
    centre = (LINK_LENGTH, 0.0, -LINK_THICKNESS / 2)
    spheres = []
    for k in range(RIM_SPHERES):
        phi = 2 * math.pi * k / RIM_SPHERES
        spheres.append(tuple(centre[i] + a * (math.cos(phi) * u[i] + math.sin(phi) * w[i])
                             for i in range(3)))
    seat = tuple(centre[i] + d * n_out[i] for i in range(3))
    return spheres, seat


def arm_sdf(*, yaw: bool = False) -> str:
    """The arm's SDF: the shoulder on the world (yaw False), or on a yawing turntable."""
    spheres, seat = rim_geometry()
    x, y, z = seat
    collisions = "\n".join(
        f"""      <collision name="rim_{k}">
        <pose>{x:.6f} {y:.6f} {z:.6f} 0 0 0</pose>
        <geometry><sphere><radius>{RIM_SPHERE_RADIUS}</radius></sphere></geometry>
        <surface><friction><ode><mu>0.8</mu><mu2>0.8</mu2></ode></friction></surface>
        <drake:proximity_properties>
          <drake:point_contact_stiffness>2000</drake:point_contact_stiffness>
          <drake:hunt_crossley_dissipation>2.0</drake:hunt_crossley_dissipation>
        </drake:proximity_properties>
      </collision>"""
        for k, (x, y, z) in enumerate(spheres))
    bar_len = LINK_LENGTH + 0.07
    turntable = f"""    <link name="turntable">
      <inertial>
        <mass>{TURNTABLE_MASS}</mass>
        <inertia>
          <ixx>{TURNTABLE_INERTIA_ZZ / 2}</ixx><iyy>{TURNTABLE_INERTIA_ZZ / 2}</iyy><izz>{TURNTABLE_INERTIA_ZZ}</izz>
          <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>
        </inertia>
      </inertial>
      <visual name="base">
        <pose>0 0 -0.08 0 0 0</pose>
        <geometry><cylinder><radius>0.05</radius><length>0.08</length></cylinder></geometry>
        <material><diffuse>0.25 0.25 0.25 1</diffuse></material>
      </visual>
    </link>
    <joint name="yaw" type="revolute">
      <parent>world</parent>
      <child>turntable</child>
      <axis>
        <xyz>0 0 1</xyz>
        <limit>
          <lower>-10</lower>
          <upper>10</upper>
          <effort>{YAW_EFFORT_LIMIT}</effort>
        </limit>
        <dynamics><damping>0</damping></dynamics>
      </axis>
    </joint>
"""
    plane = ("one\n     revolute joint swinging in the vertical x-z plane" if not yaw else
             "its\n     shoulder on a base that yaws about +z through the shoulder (joint yaw), "
             "so the\n     swing's plane turns by the azimuth")
    return f"""<?xml version="1.0"?>
<!-- Generated by sdf/make_arm.py; edit that file, not this one.
     The last link of the MIT Serial Link Direct Drive Arm as AI Memo 1006 uses it: {plane}. The frame {SEAT_FRAME} is the ball's
     seated centre in the link frame. -->
<sdf version="1.9" xmlns:drake="http://drake.mit.edu">
  <model name="arm">
    <link name="link">
      <inertial>
        <pose>{LINK_COM_X} 0 0 0 0 0</pose>
        <mass>{LINK_MASS}</mass>
        <inertia>
          <ixx>0.002</ixx><iyy>{LINK_INERTIA_YY_AT_COM}</iyy><izz>{LINK_INERTIA_YY_AT_COM}</izz>
          <ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>
        </inertia>
      </inertial>
      <visual name="bar">
        <pose>{bar_len / 2 - 0.04:.4f} 0 0 0 0 0</pose>
        <geometry><box><size>{bar_len:.4f} 0.05 {LINK_THICKNESS}</size></box></geometry>
        <material><diffuse>0.3 0.35 0.45 1</diffuse></material>
      </visual>
      <visual name="hub">
        <pose>0 0 0 1.5707963 0 0</pose>
        <geometry><cylinder><radius>0.04</radius><length>0.06</length></cylinder></geometry>
        <material><diffuse>0.2 0.2 0.2 1</diffuse></material>
      </visual>
{collisions}
    </link>
    <frame name="{SEAT_FRAME}" attached_to="link">
      <pose relative_to="link">{x!r} {y!r} {z!r} 0 0 0</pose>
    </frame>
{turntable if yaw else ""}    <joint name="shoulder" type="revolute">
      <parent>{"turntable" if yaw else "world"}</parent>
      <child>link</child>
      <axis>
        <xyz>0 -1 0</xyz>
        <limit>
          <lower>-10</lower>
          <upper>10</upper>
          <effort>{EFFORT_LIMIT}</effort>
        </limit>
        <dynamics><damping>0</damping></dynamics>
      </axis>
    </joint>
  </model>
</sdf>
"""


def main() -> None:
    for name, yaw in [("arm.sdf", False), ("arm_yaw.sdf", True)]:
        path = pathlib.Path(__file__).with_name(name)
        path.write_text(arm_sdf(yaw=yaw))
        print(f"wrote {path}; seat {rim_geometry()[1]}")


if __name__ == "__main__":
    main()
