"""The XCoM at touch-down and the offset beyond it (pushrecovery.stepping.capture)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushrecovery.stepping.capture import capture_offset, predicted_xcom, xcom_over_sole

W0 = math.sqrt(9.81 / 0.95)  # omega0 of a 0.95 m pendulum [1/s]
HALF = (0.05, 0.13)  # sole half width, half length [m]


def test_with_no_time_left_the_prediction_is_the_xcom_now():
    com, vel = np.array([0.01, 0.02]), np.array([0.1, 0.4])
    xi = predicted_xcom(com, vel, np.array([0.0, 0.05]), 0.0, HALF, W0, 0.0)
    np.testing.assert_allclose(xi, com + vel / W0, atol=1e-15)
    # a negative time left counts as none
    np.testing.assert_allclose(predicted_xcom(com, vel, np.zeros(2), 0.0, HALF, W0, -0.2), xi, atol=1e-15)


def test_an_xcom_over_the_sole_stays_where_it_is():
    """The pivot is the point of the sole nearest the XCoM: with the XCoM over the sole it
    is the XCoM itself, and the pendulum on it does not move it."""
    com, vel = np.array([0.0, 0.0]), np.array([0.0, 0.3])  # XCoM 0.093 m ahead, on the sole
    xi = predicted_xcom(com, vel, np.array([0.0, 0.05]), 0.0, HALF, W0, 0.3)
    np.testing.assert_allclose(xi, com + vel / W0, atol=1e-12)


def test_an_xcom_beyond_the_toes_runs_away_from_them_exponentially():
    # stance sole centred at the origin, toes at y = 0.13; XCoM now at y = 0.23
    com, vel = np.array([0.0, 0.1]), np.array([0.0, 0.13 * W0])
    t = 0.25
    xi = predicted_xcom(com, vel, np.zeros(2), 0.0, HALF, W0, t)
    expected = 0.13 + (0.23 - 0.13) * math.exp(W0 * t)
    assert xi == pytest.approx([0.0, expected], abs=1e-12)


def test_the_pivot_follows_a_turned_foot():
    """The same case in a body and foot turned by 90 deg (forward is then -x)."""
    yaw = math.pi / 2
    com, vel = np.array([-0.1, 0.0]), np.array([-0.13 * W0, 0.0])
    t = 0.25
    xi = predicted_xcom(com, vel, np.zeros(2), yaw, HALF, W0, t)
    assert xi == pytest.approx([-(0.13 + 0.10 * math.exp(W0 * t)), 0.0], abs=1e-12)


def test_the_offset_lies_along_the_motion_with_its_own_forward_and_sideways_sizes():
    # at yaw 0 forward is +y and the body's right +x
    np.testing.assert_allclose(capture_offset(np.array([0.0, 0.5]), 0.0, 0.12, 0.10), [0.0, 0.12], atol=1e-15)
    np.testing.assert_allclose(capture_offset(np.array([-0.5, 0.0]), 0.0, 0.12, 0.10), [-0.10, 0.0], atol=1e-15)
    r = 1.0 / math.sqrt(2.0)
    np.testing.assert_allclose(capture_offset(np.array([0.3, 0.3]), 0.0, 0.12, 0.10), [0.10 * r, 0.12 * r])
    np.testing.assert_allclose(capture_offset(np.zeros(2), 0.0, 0.12, 0.10), [0.0, 0.0])
    # turned by 90 deg: forward is -x, right +y
    np.testing.assert_allclose(capture_offset(np.array([-0.5, 0.0]), math.pi / 2, 0.12, 0.10), [-0.12, 0.0], atol=1e-15)


def test_xcom_over_sole_is_a_rectangle_test_in_the_foot_frame():
    sole = np.array([0.2, 0.3])
    at_rest = np.zeros(2)
    assert xcom_over_sole(sole, at_rest, sole, 0.0, HALF, W0, 0.01)
    assert xcom_over_sole(sole + [0.035, 0.11], at_rest, sole, 0.0, HALF, W0, 0.01)
    assert not xcom_over_sole(sole + [0.045, 0.0], at_rest, sole, 0.0, HALF, W0, 0.01)  # within 1 cm of the side
    assert not xcom_over_sole(sole + [0.0, 0.125], at_rest, sole, 0.0, HALF, W0, 0.01)  # of the toes
    # the velocity counts: a CoM over the heel moving forward has its XCoM at the sole's middle
    assert xcom_over_sole(sole + [0.0, -0.15], np.array([0.0, 0.15 * W0]), sole, 0.0, HALF, W0, 0.01)
    # a foot turned by 90 deg: its length along x
    assert xcom_over_sole(sole + [0.11, 0.0], at_rest, sole, math.pi / 2, HALF, W0, 0.01)
    assert not xcom_over_sole(sole + [0.0, 0.11], at_rest, sole, math.pi / 2, HALF, W0, 0.01)
