"""The double-stance CoM goal (pushrecovery.control.hold) on hand-made stances."""

from __future__ import annotations

import numpy as np
import pytest

from pushrecovery.control.hold import HOLD_LATCH_SPEED, hold_point

R, L = np.array([0.3, 0.0, 0.05]), np.array([-0.1, 0.0, 0.05])  # feet 0.4 m apart along x
REL0 = np.array([0.0, 0.02])  # the standing CoM 2 cm ahead of the ankles' midpoint
SLOW, FAST = np.array([0.05, 0.0]), np.array([0.5, 0.0])


def goal(com, vel=FAST, stepped=True, ds_hold=0.25, latched=None, shift=None, r=R, left=L):
    return hold_point(r, left, np.asarray(com, float), vel, REL0, stepped, ds_hold, latched, shift)


def test_before_a_step_the_goal_is_the_feet_midpoint():
    g, latched = goal([0.25, 0.0], stepped=False)
    np.testing.assert_allclose(g, [0.1, 0.02])
    assert latched is None
    # ds_hold 0.5 or more: the midpoint after a step too
    np.testing.assert_allclose(goal([0.25, 0.0], ds_hold=0.5)[0], [0.1, 0.02], atol=1e-12)


def test_after_a_step_the_goal_follows_the_com_along_the_feet_line_within_ds_hold():
    # the CoM 5 cm from the midpoint toward the right foot: the goal is there, on the line
    np.testing.assert_allclose(goal([0.15, 0.07])[0], [0.15, 0.02], atol=1e-12)
    # beyond the clamp (at least ds_hold L = 0.1 m from either foot): held at 0.2 m
    np.testing.assert_allclose(goal([0.29, 0.0])[0], [0.2, 0.02], atol=1e-12)
    np.testing.assert_allclose(goal([-0.3, 0.0])[0], [0.0, 0.02], atol=1e-12)
    np.testing.assert_allclose(goal([0.29, 0.0], ds_hold=0.1)[0], [0.26, 0.02], atol=1e-12)


def test_the_goal_latches_once_the_com_is_slow_and_then_stays():
    g, latched = goal([0.15, 0.0], vel=np.array([HOLD_LATCH_SPEED + 0.01, 0.0]))
    assert latched is None  # still following
    g, latched = goal([0.15, 0.0], vel=SLOW)
    assert latched == pytest.approx(-0.125)  # 5 cm of 0.4 m toward the right foot (e points to the left one)
    # latched: where the CoM goes no longer moves the goal
    g2, latched2 = goal([-0.05, 0.0], vel=FAST, latched=latched)
    np.testing.assert_allclose(g2, g)
    assert latched2 == latched


def test_the_line_is_that_of_the_feet_however_they_stand():
    # staggered feet: the goal lies on the line between them (plus the standing offset)
    r, left = np.array([0.1, 0.2]), np.array([-0.1, -0.2])
    g, _ = goal([0.3, 0.3], r=r, left=left)
    e = (left - r) / np.linalg.norm(left - r)
    off = g - REL0 - 0.5 * (r + left)
    assert abs(off[0] * e[1] - off[1] * e[0]) < 1e-12  # parallel to the feet's line
    np.testing.assert_allclose(np.linalg.norm(off), 0.25 * np.linalg.norm(left - r))  # clamped


def test_in_a_weight_shift_the_goal_is_over_the_lead_foot():
    np.testing.assert_allclose(goal([0.1, 0.0], shift="r")[0], L[:2] + REL0)  # the right foot trails
    np.testing.assert_allclose(goal([0.1, 0.0], shift="l")[0], R[:2] + REL0)


def test_feet_on_one_point_give_the_midpoint():
    np.testing.assert_allclose(goal([0.3, 0.0], r=R, left=R)[0], R[:2] + REL0)
