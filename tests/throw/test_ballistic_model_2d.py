"""The m = 2 model Ŝ(c, ψ): the m = 1 model at ψ = 0, its inverse, its Ĵ against finite
differences, and the geometry worked by hand."""

import numpy as np
import pytest

from sdf import make_arm
from systems.models.ballistic_model import ThrowModel
from systems.models.ballistic_model_2d import ThrowModel2D

PLANE = ThrowModel(link_length=make_arm.LINK_LENGTH, plate_x=5.75)
MODEL = ThrowModel2D(PLANE)


def test_at_zero_azimuth_it_is_the_m1_model_bit_for_bit():
    for c in (0.12, 0.138, 0.16):
        h, y = MODEL.S_hat([c, 0.0])
        assert h == PLANE.S_hat(c)[0] and y == 0.0
        assert MODEL.S_hat_inv([-0.9, 0.0])[0] == PLANE.S_hat_inv(-0.9)[0]
        assert MODEL.J_hat([c, 0.0])[0, 0] == PLANE.J_hat(c)[0, 0]


def test_geometry_by_hand():
    # Release at 135°: x_r = −L/√2. At ψ = 10°, D = 5.75/cos10° + L/√2, y = 5.75 tan10°.
    psi = np.radians(10.0)
    D = 5.75 / np.cos(psi) + make_arm.LINK_LENGTH / np.sqrt(2)
    assert MODEL.distance(psi) == pytest.approx(D, rel=1e-15)
    assert D == pytest.approx(5.954669, abs=1e-6)
    h, y = MODEL.S_hat([0.138, psi])
    assert y == pytest.approx(1.013880, abs=1e-6)
    # The in-plane height with X = D: z_r + D − g D² c² / (L k)², 45° flight.
    L = make_arm.LINK_LENGTH
    k = 15 / 8 * np.radians(180.0)
    expected = L / np.sqrt(2) + D - 9.81 * D**2 * 0.138**2 / (L * k) ** 2
    assert h == pytest.approx(expected, rel=1e-12)
    # a yawed throw flies farther, so it lands lower than the same c straight ahead
    assert h < MODEL.S_hat([0.138, 0.0])[0]


@pytest.mark.parametrize("p", [(-0.9, 0.0), (-0.9, 0.5), (-0.5, -0.7), (0.2, 1.2)])
def test_inverse(p):
    c = MODEL.S_hat_inv(p)
    np.testing.assert_allclose(MODEL.S_hat(c), p, atol=1e-12)
    np.testing.assert_allclose(MODEL.S_hat_inv(MODEL.S_hat(c)), c, rtol=1e-12)


@pytest.mark.parametrize("c", [(0.138, 0.0), (0.14, 0.1), (0.13, -0.2), (0.15, 0.4)])
def test_J_hat_against_central_differences(c):
    c = np.array(c)
    J = MODEL.J_hat(c)
    fd = np.empty((2, 2))
    for j, h in enumerate((1e-6, 1e-7)):
        dc = np.zeros(2)
        dc[j] = h
        fd[:, j] = (MODEL.S_hat(c + dc) - MODEL.S_hat(c - dc)) / (2 * h)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-6)
    assert J[1, 0] == 0.0
    assert np.sign(J[0, 1]) == -np.sign(c[1]) or c[1] == 0.0  # yaw either way lowers the hit


def test_bad_commands_and_aims():
    for c in ([0.138], [0.0, 0.1], [0.138, np.nan], [0.138, 1.2]):
        with pytest.raises(ValueError):
            MODEL.S_hat(c)
    for p in ([-0.9], [-0.9, 20.0], [7.0, 0.0]):
        with pytest.raises(ValueError):
            MODEL.S_hat_inv(p)
