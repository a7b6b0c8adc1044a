"""The lateral half of the m = 2 task's sensing and physics: cross-wind in the drag (with no
wind, the still-air force bit for bit) and the plate monitor's lateral reading."""


import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator

from systems.drag import QuadraticDrag, drag_force
from systems.throw.plate_monitor import Impact, ImpactState, PlateImpactMonitor
from tests.test_systems import (
    BALL_STATE,
    COEFFICIENTS,
    FACE,
    NOISE,
    SIGMA,
    Z_TOUCH,
    G,
    R,
    advance_past,
    ball_state,
    fix_monitor_inputs,
    scene,  # noqa: F401  (a fixture: pytest finds it by its name in this module)
)


def test_drag_on_the_velocity_relative_to_the_air_by_hand():
    # v = (3, 0, 0) m/s in a wind w = (0, −4, 0) m/s: u = v − w = (3, 4, 0), |u| = 5,
    # F = −3.5437e-4 · 5 · (3, 4, 0) N.
    F = drag_force([3.0, 0.0, 0.0], wind=[0.0, -4.0, 0.0], **COEFFICIENTS)
    assert_allclose(F, -3.5437165e-4 * 5 * np.array([3.0, 4.0, 0.0]), rtol=1e-7)
    assert F[1] < 0  # the wind blowing toward −y pushes the ball toward −y
    # A ball moving with the air feels no drag.
    assert_allclose(drag_force([1.0, 2.0, 3.0], wind=[1.0, 2.0, 3.0], **COEFFICIENTS), 0.0)


@pytest.mark.parametrize("v", [[3.0, 0.1, 4.0], [-0.3, 1e-9, 7.123456789]])
def test_still_air_is_bit_identical(v):
    still = QuadraticDrag(body_index=BodyIndex(7), state_view=BALL_STATE, period=1e-3,
                          **COEFFICIENTS)
    zero = QuadraticDrag(body_index=BodyIndex(7), state_view=BALL_STATE, period=1e-3,
                         wind=[0.0, 0.0, 0.0], **COEFFICIENTS)
    windy = QuadraticDrag(body_index=BodyIndex(7), state_view=BALL_STATE, period=1e-3,
                          wind=[0.0, 2.0, 0.0], **COEFFICIENTS)
    forces = []
    for drag in (still, zero, windy):
        context = drag.CreateDefaultContext()
        drag.ball_state_port.FixValue(context, ball_state([1.0, 2.0, -0.5], v))
        forces.append(drag.calc_force(context))
    assert np.array_equal(forces[0], forces[1]) and still.wind is None
    assert np.array_equal(drag_force(np.asarray(v), wind=[0.0, 0.0, 0.0], **COEFFICIENTS),
                          drag_force(np.asarray(v), **COEFFICIENTS))
    assert_allclose(forces[2], drag_force(v, wind=[0.0, 2.0, 0.0], **COEFFICIENTS), rtol=1e-14)


@pytest.mark.parametrize("lateral", [False, True])
def test_monitor_reads_the_lateral_hit(scene, lateral):  # noqa: F811
    # The last frame at y = 0.3 m moving at vy = 2 m/s: τ = 1 ms, so y = 0.302 m; the
    # lateral camera (m = 2) reads 0.302 + 0.02 · (−0.5) = 0.292 m.
    monitor = PlateImpactMonitor(ball_body=scene.ball.index(), plate_body=scene.plate.index(),
                                 state_view=BALL_STATE, plate_face_x=FACE, ball_radius=R, camera_sigma=SIGMA,
                                 gravity=G, period=1e-3, floor_z=-3.0,
                                 lateral_sigma=0.02 if lateral else None)
    context = monitor.CreateDefaultContext()
    monitor.camera_noise_port.FixValue(context, [NOISE])
    assert (monitor.lateral_noise_port is not None) == lateral
    if lateral:
        monitor.lateral_noise_port.FixValue(context, [-0.5])
    assert monitor.touch_lateral(x=5.725, y=0.3, vx=5.0, vy=2.0) == pytest.approx(0.302)
    simulator = Simulator(monitor, context)
    frame = dict(p=[5.725, 0.3, -0.85], v=[5.0, 2.0, -3.0])
    fix_monitor_inputs(monitor, context, scene, **frame)
    advance_past(simulator, 0.0)
    x = ImpactState(context.get_discrete_state(0).CopyToVector())
    assert (x.y_prev, x.vy_prev) == (0.3, 2.0)
    fix_monitor_inputs(monitor, context, scene, p=[FACE - R + 1e-3, 0.302, -0.856],
                       v=[5.0, 2.0, -3.01])
    advance_past(simulator, 1e-3)
    impact = monitor.read(context)
    assert impact["status"] == Impact.HIT
    assert impact["z_true"] == pytest.approx(Z_TOUCH, abs=1e-12)
    assert impact["y_true"] == pytest.approx(0.302, abs=1e-12)
    if lateral:
        assert impact["y_measured"] == pytest.approx(0.292, abs=1e-12)
    else:
        assert np.isnan(impact["y_measured"])

