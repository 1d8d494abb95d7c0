"""Which leg steps, and whether it crosses over (paper §4.1, Fig. 4: "the stepping leg is
chosen from where the CoM is heading").

Pure functions of the horizontal state at the step decision, in the body's heading frame
(:func:`pushrecovery.stepping.foot_target.heading_frame`; ``right`` is the body's right):

* a *lateral* step, when the CoM's sideways speed v_r exceeds ``lateral_ratio`` times its
  forward/backward speed: the CoM loads the leg on the side of motion. Slower than
  ``crossover_speed`` that loaded leg steps straight out (a side step); faster, the
  unloaded leg crosses in front of it (a crossover). The crossover speed chooses between
  the two kinds of lateral step only: it does not make a step lateral (until session 31 a
  sideways speed above it did, so that a low threshold turned a slow backward step from
  standing after a step, with a little sideways drift, into a crossover). From a wide stance with
  the CoM already past the middle of the feet, the trailing foot steps in under the body;
  from crossed legs, the leg behind uncrosses.
* a *forward / backward* step otherwise: the foot farther behind along the motion steps;
  with the feet side by side (within 3 cm), the less loaded one.
"""

from __future__ import annotations

import numpy as np

from pushrecovery.body.names import SIDES
from pushrecovery.stepping.foot_target import heading_frame
from pushrecovery.stepping.state_machine import other

#: a first step (before any step or relocated foot) is lateral when the CoM's sideways
#: speed exceeds this fraction of its forward/backward speed. At 0.5 (until session 18)
#: an oblique push's forward step was taken by the less-loaded leg on the other side and
#: left the CoM beside the feet's line, creeping sideways for seconds; 0.35 / 0.4 / 0.45
#: brought those runs to rest alike (BENCHMARKS.md, session 18)
LATERAL_RATIO = 0.4
#: the same for a step from standing after a step: 0.4 there turned the re-steps of
#: pushes from behind under sensory noise sideways, and 3 of 10 noisy runs of 200 N for
#: 0.4 s fell where none had
RESTEP_LATERAL_RATIO = 0.5
#: sideways CoM speed [m/s] toward the stance foot above which a step is a quick step-in
STEP_IN_SPEED = 0.1


def choose_leg(
    vel: np.ndarray,
    sole: dict[str, np.ndarray],
    com: np.ndarray,
    fz: dict[str, float],
    yaw: float,
    hip_width: float,
    lateral_ratio: float,
    crossover_speed: float,
) -> tuple[str, bool]:
    """(swing leg, crossover?) from where the CoM heads.

    Args:
        vel: CoM velocity, (2,) or (3,) [m/s] (its horizontal part is used).
        sole: sole centre of each foot, ``{"r": (≥2,), "l": (≥2,)}`` [m].
        com: CoM position, (≥2,) [m].
        fz: vertical load of each foot [N] (breaks the tie of feet side by side).
        yaw: body heading [rad].
        hip_width: lateral distance between the hip joints [m].
        lateral_ratio: sideways / forward speed ratio above which the step is lateral
            (:data:`LATERAL_RATIO`, or :data:`RESTEP_LATERAL_RATIO` after a step).
        crossover_speed: sideways CoM speed [m/s] above which a lateral step crosses over
            (``math.inf``: never).
    """
    fwd, right = heading_frame(yaw)
    v_r = float(vel[:2] @ right)
    if abs(v_r) > lateral_ratio * abs(float(vel[:2] @ fwd)):
        # Lateral: the CoM loads the leg on the side of motion. Fast, the unloaded leg
        # crosses in front of it (crossover); slower, the loaded leg steps straight
        # out (a side step: lifting it puts the body on the other foot, which falls
        # it further the way it goes, so the step lands wide). The other side-step
        # form, the unloaded leg first stepping in beside the loaded one, was tried and
        # fell more often (BENCHMARKS.md).
        toward = "r" if v_r > 0 else "l"
        # From a wide stance with the CoM already past the middle of the feet (after
        # a side step), the trailing foot steps in under the body: lifting the
        # leading foot would leave the body on a foot it has moved away from.
        sgn = 1.0 if v_r > 0 else -1.0
        width = sgn * float((sole[toward][:2] - sole[other(toward)][:2]) @ right)
        past = sgn * float((com[:2] - sole[other(toward)][:2]) @ right)
        if width > 1.5 * hip_width and past > 0.5 * width:
            return other(toward), False
        if width < 0.0:
            # legs crossed (after a crossover): the leg on the side of motion, now
            # behind, uncrosses, stepping out on its own side of the crossing foot
            return toward, False
        if abs(v_r) > crossover_speed:
            return other(toward), True
        return toward, False
    # forward / backward: the trailing foot (farther behind along the motion) steps;
    # with the feet side by side, the less loaded one
    speed = float(np.hypot(vel[0], vel[1]))
    if speed > 1e-6:
        u = vel[:2] / speed
        behind = {s: -float(sole[s][:2] @ u) for s in SIDES}
        if abs(behind["r"] - behind["l"]) > 0.03:
            return ("r" if behind["r"] > behind["l"] else "l"), False
    return ("r" if fz["r"] <= fz["l"] else "l"), False


def steps_in(side: str, vel: np.ndarray, yaw: float) -> bool:
    """Whether a step of ``side`` is a step-in: the CoM moves mostly sideways (more than
    :data:`LATERAL_RATIO` of its forward speed), toward the other (stance) foot's side,
    faster than :data:`STEP_IN_SPEED` [m/s]."""
    fwd, right = heading_frame(yaw)
    v_in = (-1.0 if side == "r" else 1.0) * float(vel[:2] @ right)  # toward the stance side
    return v_in > LATERAL_RATIO * abs(float(vel[:2] @ fwd)) and v_in > STEP_IN_SPEED
