"""Swing trajectory and foot targets (Fig. 5, eqs. 6-7)."""

from __future__ import annotations

import numpy as np
import pytest

from pushrecovery.stepping.foot_target import CROSSOVER_AHEAD, StepPlan, plan_step, step_time
from pushrecovery.stepping.swing import HEIGHT_KNOTS, SwingTrajectory, catmull_rom, pass_point


def test_catmull_rom_passes_through_its_knots():
    for x, y in HEIGHT_KNOTS:
        assert catmull_rom(HEIGHT_KNOTS, x) == pytest.approx(y)


def _plan(target=(0.1, 0.5), crossover=False):
    return StepPlan("r", np.array([0.1, 0.0]), np.array(target), 0.4, crossover)


def test_straight_swing_starts_and_ends_on_the_line_and_lifts_with_the_step_length():
    short = SwingTrajectory(_plan((0.1, 0.2)), 1.0, 1.7, 1.0, 0.0)
    long = SwingTrajectory(_plan((0.1, 0.6)), 1.0, 1.7, 1.0, 0.0)
    np.testing.assert_allclose(long.position(1.0), [0.1, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(long.position(1.4)[:2], [0.1, 0.6], atol=1e-12)
    assert long.position(1.4)[2] < 0  # pressed into the floor at the end
    mid = [long.position(t) for t in np.linspace(1.0, 1.4, 41)]
    assert all(abs(p[0] - 0.1) < 1e-12 for p in mid)  # straight on the ground plane
    assert max(p[2] for p in mid) > max(short.position(t)[2] for t in np.linspace(1.0, 1.4, 41))
    assert long.position(1.6)[2] < long.position(1.4)[2]  # keeps sinking until contact


def test_height_gain_scales_the_clearance():
    a = SwingTrajectory(_plan(), 0.0, 1.7, 1.0, 0.0)
    b = SwingTrajectory(_plan(), 0.0, 1.7, 2.0, 0.0)
    assert b.position(0.12)[2] == pytest.approx(2 * a.position(0.12)[2])


def test_crossing_path_passes_the_stance_ankle_at_the_pass_point_then_lands_on_target():
    # right foot crosses in front of the left (stance) sole at (-0.09, 0.06)
    plan = StepPlan("r", np.array([0.09, 0.06]), np.array([-0.25, 0.20]), 0.3, True)
    tr = SwingTrajectory(plan, 0.0, 1.7, 1.0, 0.0, around=0.12)
    path = np.array([tr.position(t) for t in np.linspace(0, 0.3, 301)])
    # wherever the foot is within a shank's width of the stance foot's line, it is the
    # pass point's 0.12 m ahead of the stance sole (the foot has not yet turned to the target)
    near = np.abs(path[:, 0] + 0.09) < 0.04
    assert near.any()
    np.testing.assert_allclose(path[near, 1], 0.06 + 0.12, atol=1e-9)
    np.testing.assert_allclose(path[0, :2], [0.09, 0.06], atol=1e-12)
    np.testing.assert_allclose(path[-1, :2], [-0.25, 0.20], atol=1e-9)
    assert np.all(np.abs(np.diff(path[:, :2], axis=0)) < 0.01)  # continuous


def test_pass_point_moves_the_crossing_out_to_the_clearance_on_its_own_side():
    # a crossover from beside the stance foot to 0.06 m ahead: the straight line would
    # pass 0.03 m in front of the stance sole; it is moved out to the 0.1 m clearance
    assert pass_point(0.0, 0.06, 0.18, -0.18, 0.1) == pytest.approx(0.1)
    # already clear in front: the straight line's own crossing point (no bulge)
    assert pass_point(0.0, 0.30, 0.18, -0.18, 0.1) == pytest.approx(0.15)
    # uncrossing from 0.2 m behind to 0.1 m behind: clear behind, straight line kept
    assert pass_point(-0.2, -0.1, -0.15, 0.2, 0.1) == pytest.approx(-0.2 + (0.15 / 0.35) * 0.1)
    # from just behind to level: moved back to the clearance
    assert pass_point(-0.05, 0.0, -0.15, 0.15, 0.1) == pytest.approx(-0.1)
    # a path on one side of the stance foot (a side step) is straight
    assert pass_point(0.0, 0.1, 0.18, 0.4, 0.1) is None


RIGHT, LEFT = np.array([0.09, 0.06]), np.array([-0.09, 0.06])  # sole centres, feet together


def _plan_step(side, velocity, crossover=False):
    """plan_step of a 1.75 m body with the reference's eq. 6-7 constants, heading +y."""
    swing, stance = (RIGHT, LEFT) if side == "r" else (LEFT, RIGHT)
    return plan_step(
        side,
        swing,
        stance,
        np.array(velocity, float),
        1.75,
        0.0,
        a1=1 / 1.75,
        a2=0.1845,
        b2=0.2722,
        hip_width=0.18,
        foot_length=0.27,
        crossover=crossover,
    )


def test_plan_step_eq6_eq7_and_limits():
    p = _plan_step("l", [0.0, 0.5])
    np.testing.assert_allclose(p.target, [-0.09, 0.06 + 0.5], atol=1e-12)  # foot + a1 H v
    assert p.duration == pytest.approx(step_time(0.1845, 0.2722, 0.5))
    assert p.duration == pytest.approx(0.1845 + 0.2722 * 0.5)  # eq. 7, by hand
    far = _plan_step("l", [0.0, 5.0])
    assert far.target[1] - 0.06 == pytest.approx(0.6 * 1.75)  # clipped at 0.6 H forward
    back = _plan_step("l", [0.0, -5.0])
    assert back.target[1] - 0.06 == pytest.approx(-0.45 * 1.75)  # 0.45 H backward
    wide = _plan_step("l", [-5.0, 0.0])
    assert wide.target[0] - 0.09 == pytest.approx(-0.4 * 1.75)  # 0.4 H sideways of the stance foot
    narrow = _plan_step("l", [2.0, 0.0])  # toward the stance side: kept a hip width out
    assert narrow.target[0] - 0.09 == pytest.approx(-0.18)
    cross = _plan_step("r", [-0.4, 0.0], crossover=True)
    assert cross.target[0] < -0.09  # lands past the stance foot
    assert cross.target[1] >= 0.06 + CROSSOVER_AHEAD * 0.27 - 1e-9  # CROSSOVER_AHEAD foot lengths ahead
