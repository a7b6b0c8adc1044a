"""The juggle's Drake-free parts: the model Ŝ, Ŝ⁻¹, Ĵ against hand-worked impacts and
finite differences, the flight fit on exact parabolas, and the stroke planner alone."""

import numpy as np
import pytest

from systems.models.ball_flight import fit_flight
from systems.models.juggle_model import JuggleModel, ideal_impact, paddle_normal
from systems.models.stroke_planner import impact_height, plan_stroke, quintic

G = 9.81


def test_a_flat_paddle_reverses_and_scales_the_relative_velocity_and_keeps_the_tangential():
    # Ball down at 3 m/s with 0.2 m/s along x, paddle up at 0.5 m/s, e = 0.8:
    # v'_z = e·3 + (1 + e)·0.5 = 2.4 + 0.9 = 3.3 m/s, so the apex is 3.3²/(2g) = 0.555 m above the
    # plane, and the ball comes down 2·3.3/g = 0.6728 s later at x = 0.2·0.6728 = 0.1346 m.
    model = JuggleModel(restitution=0.8, gravity=G, context=[0.0, 0.0, 0.0, 0.2, 0.0, -3.0])
    np.testing.assert_allclose(model.outgoing([0.5, 0.0, 0.0]), [0.2, 0.0, 3.3])
    np.testing.assert_allclose(model.S_hat([0.5, 0.0, 0.0]),
                               [3.3**2 / (2 * G), 0.2 * 2 * 3.3 / G, 0.0], rtol=1e-12)


def test_a_tilted_elastic_paddle_at_rest_mirrors_the_ball():
    # e = 1, a paddle at rest tilted by β about y: a vertical ball leaves at 2β from vertical at
    # its speed, so its apex is (3 cos 2β)²/(2g) and it lands 2·9 sin 2β cos 2β/g = 9 sin 4β/g away.
    beta = 0.1
    model = JuggleModel(restitution=1.0, gravity=G, context=[0.0, 0.0, 0.0, 0.0, 0.0, -3.0])
    np.testing.assert_allclose(model.outgoing([0.0, 0.0, beta]),
                               [3 * np.sin(2 * beta), 0.0, 3 * np.cos(2 * beta)], atol=1e-12)
    np.testing.assert_allclose(model.S_hat([0.0, 0.0, beta]),
                               [(3 * np.cos(2 * beta)) ** 2 / (2 * G), 9 * np.sin(4 * beta) / G, 0.0],
                               atol=1e-12)
    # A tilt about x by α sends the ball toward −y (the normal is (0, −sin α, cos α)).
    np.testing.assert_allclose(paddle_normal(0.1, 0.0), [0.0, -np.sin(0.1), np.cos(0.1)])
    assert model.S_hat([0.0, 0.1, 0.0])[2] == pytest.approx(-9 * np.sin(0.4) / G)


def test_the_ideal_impact_only_changes_the_normal_relative_velocity():
    n = paddle_normal(0.05, -0.08)
    v = np.array([0.3, -0.2, -3.5])
    w = ideal_impact(v, 0.7, n, 0.75)
    v_rel, w_rel = v - [0, 0, 0.7], w - [0, 0, 0.7]
    assert w_rel @ n == pytest.approx(-0.75 * (v_rel @ n))
    np.testing.assert_allclose(w_rel - (w_rel @ n) * n, v_rel - (v_rel @ n) * n, atol=1e-12)


@pytest.mark.parametrize("s", [[0.02, -0.01, 0.0, 0.1, -0.05, -3.1], [-0.05, 0.04, 0.01, -0.3, 0.2, -2.5]])
def test_the_inverse_inverts_and_J_hat_is_the_derivative(s):
    model = JuggleModel(restitution=0.8, gravity=G, context=s)
    for p in ([0.5, 0.0, 0.0], [0.4, 0.05, -0.03]):
        c = model.S_hat_inv(p)
        np.testing.assert_allclose(model.S_hat(c), p, atol=1e-12)
        h = 1e-6
        J = np.column_stack([(model.S_hat(c + h * d) - model.S_hat(c - h * d)) / (2 * h) for d in np.eye(3)])
        np.testing.assert_allclose(model.J_hat(c), J, atol=1e-7)


def test_the_inverse_refuses_what_no_hit_gives():
    model = JuggleModel(restitution=0.8, gravity=G, context=[0.0, 0.0, 0.0, 0.0, 0.0, -3.0])
    with pytest.raises(ValueError, match="apex"):
        model.S_hat_inv([-0.1, 0.0, 0.0])
    with pytest.raises(ValueError, match="tilt"):
        model.S_hat_inv([0.05, 1.5, 0.0])  # 1.5 m sideways on a 5 cm apex
    with pytest.raises(ValueError):
        model.set_context([0.0, 0.0, np.nan, 0.0, 0.0, -3.0])


def test_the_flight_fit_recovers_an_exact_parabola_and_its_crossing():
    t = np.arange(12) / 60
    p0, v0 = np.array([0.01, -0.02, 1.033]), np.array([0.1, -0.05, 3.0])
    xyz = p0 + np.outer(t, v0) + np.outer(0.5 * t**2, [0, 0, -G])
    flight = fit_flight(t, xyz, gravity=G)
    np.testing.assert_allclose(flight.state_at(0.0), np.concatenate([p0, v0]), atol=1e-12)
    assert flight.apex == pytest.approx(1.033 + 9 / (2 * G))
    assert flight.crossing_time(1.033) == pytest.approx(6 / G)
    with pytest.raises(ValueError):
        fit_flight([0.0], [[0, 0, 1]])


def test_a_quintic_meets_its_ends():
    coef = quintic((0.0, 0.0, 0.0), (0.0, 0.6, -4.9), 0.3)
    T = 0.3
    q = sum(coef[k] * T**k for k in range(6))
    v = sum(k * coef[k] * T ** (k - 1) for k in range(1, 6))
    a = sum(k * (k - 1) * coef[k] * T ** (k - 2) for k in range(2, 6))
    np.testing.assert_allclose([q, v, a], [0.0, 0.6, -4.9], atol=1e-12)


def test_the_planned_stroke_meets_the_ball_at_the_commanded_velocity_and_tilt():
    c = (0.6, 0.03, -0.02)
    stroke = plan_stroke(t_now=1.0, start=np.zeros((3, 3)), t_impact=1.3, c=c, ball_xy=(0.05, -0.02),
                         radius=0.033, impact_acceleration=-4.9, return_time=0.2, tilt_lead=0.05,
                         min_stroke_time=0.08)
    # Tilted by (α, β), the surface under a ball at (x, y) is (n_x x + n_y y)/n_z below the centre
    # above the centre, so the stroke meets it at q = r − (r − n_x x − n_y y)/n_z.
    n = paddle_normal(0.03, -0.02)
    q_hit = 0.033 - (0.033 - n[0] * 0.05 - n[1] * -0.02) / n[2]
    assert impact_height(c, (0.05, -0.02), 0.033) == pytest.approx(q_hit)
    np.testing.assert_allclose(stroke.state_at(1.3), [q_hit, 0.03, -0.02, 0.6, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(stroke.state_at(1.25)[1:3], [0.03, -0.02])  # tilts reached 50 ms before
    np.testing.assert_allclose(stroke.state_at(1.5), [0, .03, -0.02, 0, 0, 0], atol=1e-12)  # home, tilts kept
    np.testing.assert_allclose(stroke.state_at(1.0), np.zeros(6), atol=1e-12)  # from where it was
    assert stroke.positions[0].min() < -0.02  # it winds down before it hits up
    # A ball due too soon gets the shortest stroke (it will be late: an outcome).
    late = plan_stroke(t_now=1.0, start=np.zeros((3, 3)), t_impact=1.01, c=c, ball_xy=(0, 0), radius=0.033,
                       impact_acceleration=-4.9, return_time=0.2, tilt_lead=0.05, min_stroke_time=0.08)
    assert late.t_impact == pytest.approx(1.08)
