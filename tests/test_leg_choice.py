"""Which leg steps (pushrecovery.stepping.leg_choice) on hand-made states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushrecovery.stepping.leg_choice import LATERAL_RATIO, STEP_IN_SPEED, choose_leg, steps_in

HIP = 0.18  # hip width [m]
FEET = {"r": np.array([0.09, 0.0]), "l": np.array([-0.09, 0.0])}  # side by side, yaw 0
EVEN = {"r": 350.0, "l": 350.0}
COM = np.array([0.0, -0.06])


def choose(vel, sole=FEET, com=COM, fz=EVEN, yaw=0.0, ratio=LATERAL_RATIO, crossover_speed=1.0):
    return choose_leg(np.asarray(vel, float), sole, com, fz, yaw, HIP, ratio, crossover_speed)


def test_a_slow_sideways_motion_is_a_side_step_of_the_loaded_leg():
    # at yaw 0 the body's right is +x: moving right loads the right leg, which steps out
    assert choose([0.3, 0.0]) == ("r", False)
    assert choose([-0.3, 0.0]) == ("l", False)


def test_a_fast_sideways_motion_is_a_crossover_of_the_unloaded_leg():
    assert choose([1.2, 0.0]) == ("l", True)
    assert choose([-1.2, 0.0]) == ("r", True)


def test_the_crossover_speed_does_not_make_a_forward_motion_lateral():
    # sideways 1.2 m/s, above the crossover speed, but 0.3 of the forward speed: a forward
    # step by the foot behind along the motion, as with crossovers off (the threshold only
    # picks the kind of a lateral step)
    assert choose([1.2, 4.0]) == choose([1.2, 4.0], crossover_speed=math.inf) == ("l", False)
    assert choose([1.2, 4.0], ratio=0.25) == ("l", True)  # lateral by the ratio: a crossover


def test_an_infinite_crossover_speed_never_crosses_over():
    assert choose([5.0, 0.0], crossover_speed=math.inf) == ("r", False)


def test_the_lateral_ratio_decides_between_a_side_and_a_forward_step():
    # sideways speed 0.35 of the forward one: below 0.4 a forward step, above 0.3 a side step
    vel = [0.35, 1.0]
    assert choose(vel, ratio=0.4) == ("l", False)  # forward: the left foot is behind along this motion
    assert choose(vel, ratio=0.3) == ("r", False)


def test_a_forward_step_is_taken_by_the_foot_behind_or_else_the_less_loaded_one():
    staggered = {"r": np.array([0.09, 0.05]), "l": np.array([-0.09, 0.0])}  # left 5 cm behind
    assert choose([0.0, 0.5], sole=staggered) == ("l", False)
    # backward motion: the foot farther behind along the motion is the one ahead
    assert choose([0.0, -0.5], sole=staggered) == ("r", False)
    # side by side (within 3 cm): the less loaded foot
    assert choose([0.0, 0.5], fz={"r": 200.0, "l": 500.0}) == ("r", False)
    assert choose([0.0, 0.5], fz={"r": 500.0, "l": 200.0}) == ("l", False)
    # at rest: the less loaded foot too
    assert choose([0.0, 0.0], fz={"r": 500.0, "l": 200.0}) == ("l", False)


def test_from_a_wide_stance_past_its_middle_the_trailing_foot_steps_in():
    wide = {"r": np.array([0.40, 0.0]), "l": np.array([-0.09, 0.0])}  # 0.49 m > 1.5 hip widths
    assert choose([0.3, 0.0], sole=wide, com=np.array([0.30, 0.0])) == ("l", False)  # past the middle
    assert choose([0.3, 0.0], sole=wide, com=np.array([0.05, 0.0])) == ("r", False)  # not yet: step out


def test_from_crossed_legs_the_leg_on_the_side_of_motion_uncrosses():
    crossed = {"r": np.array([-0.05, 0.1]), "l": np.array([0.10, 0.0])}  # right foot left of the left
    assert choose([1.2, 0.0], sole=crossed) == ("r", False)  # fast, yet no second crossover
    assert choose([-0.4, 0.0], sole=crossed) == ("l", False)


@pytest.mark.parametrize("yaw", [0.3, -1.2, 2.5])
@pytest.mark.parametrize(
    "vel, sole, com, fz",
    [
        ([0.3, 0.0], FEET, COM, EVEN),
        ([1.2, 0.1], FEET, COM, EVEN),
        ([0.0, 0.5], {"r": np.array([0.09, 0.05]), "l": np.array([-0.09, 0.0])}, COM, EVEN),
        ([0.3, 0.0], {"r": np.array([0.40, 0.0]), "l": np.array([-0.09, 0.0])}, np.array([0.3, 0.0]), EVEN),
    ],
)
def test_the_choice_does_not_depend_on_the_heading(yaw, vel, sole, com, fz):
    """Rotating the whole state (velocity, feet, CoM) and the heading together about the
    vertical gives the same leg: the choice is made in the body's frame."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    turned = {k: rot @ v for k, v in sole.items()}
    assert choose(rot @ np.asarray(vel, float), turned, rot @ com, fz, yaw) == choose(vel, sole, com, fz)


def test_a_step_in_is_a_quick_sideways_motion_toward_the_stance_foot():
    # the left leg steps in while the CoM moves right (toward the right, stance, foot)
    assert steps_in("l", np.array([STEP_IN_SPEED + 0.05, 0.0]), 0.0)
    assert not steps_in("r", np.array([STEP_IN_SPEED + 0.05, 0.0]), 0.0)  # away from the stance foot
    assert not steps_in("l", np.array([STEP_IN_SPEED - 0.05, 0.0]), 0.0)  # too slow
    assert not steps_in("l", np.array([0.3, 1.0]), 0.0)  # mostly forward
    # the same in a body turned by 90 deg: its right is then +y
    assert steps_in("l", np.array([0.0, 0.3]), math.pi / 2)
