"""Where the swing foot goes and how long the step takes (paper eqs. 6-7).

    (X_D, Z_D) = x_foot + a1 · H · v_CoM           (eq. 6; horizontal, H body height)
    StepTime   = a2 + b2 · |v_CoM|                 (eq. 7)

v_CoM is the horizontal CoM velocity when the step is triggered. The target is then
limited to what the leg can reach — at most 0.6 H forward and 0.4 H sideways of the
stance foot, as in the reference implementation — and kept clear of the stance foot
(a crossover lands past it, a side step at least a hip width away from it). A step whose
StepTime is below the micro-step filter T_f is not taken.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepPlan:
    """A planned step.

    Attributes:
        side: swing leg 'r' or 'l'.
        start: (2,) sole centre at lift-off [m].
        target: (2,) sole centre at touch-down [m].
        duration: StepTime [s].
        crossover: the swing leg crosses in front of the stance leg.
        closing: a closing step bringing the feet together.
        walk_on: the trailing leg walking on after a step (it lands a walking step's width
            beside the lead foot, :meth:`RecoveryController._walk_on_target`).
    """

    side: str
    start: np.ndarray
    target: np.ndarray
    duration: float
    crossover: bool
    closing: bool = False
    walk_on: bool = False

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.target - self.start))


def step_time(a2: float, b2: float, speed: float) -> float:
    """StepTime = a2 + b2 |v| [s] (eq. 7)."""
    return a2 + b2 * speed


def heading_frame(yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit forward and right vectors (2,) of a heading ``yaw`` [rad] (0: facing +y)."""
    fwd = np.array([-math.sin(yaw), math.cos(yaw)])
    right = np.array([fwd[1], -fwd[0]])
    return fwd, right


#: a crossover lands at least this many foot lengths ahead of the stance foot
CROSSOVER_AHEAD = 0.6


def plan_step(
    side: str,
    swing_foot: np.ndarray,
    stance_foot: np.ndarray,
    com_vel: np.ndarray,
    height: float,
    yaw: float,
    a1: float,
    a2: float,
    b2: float,
    hip_width: float,
    foot_length: float,
    crossover: bool,
    capture: tuple[np.ndarray, float, float] | None = None,
) -> StepPlan:
    """Plan a step (eqs. 6-7) with reach limits and clearance from the stance foot.

    Args:
        side: swing leg.
        swing_foot, stance_foot: (2,) sole centres [m].
        com_vel: (2,) horizontal CoM velocity at the trigger [m/s].
        height: body height H [m].
        yaw: body heading [rad].
        a1, a2, b2: eq. 6-7 parameters.
        hip_width: lateral distance between the hip joints [m].
        foot_length: sole length [m].
        crossover: the swing leg crosses the stance leg.
        capture: optional (XCoM at touch-down (2,) [m], margin, weight w in [0, 1]):
            the target becomes (1 - w) eq. 6 + w (XCoM_td + offset), the offset being
            margin v/|v| for a scalar margin [m] or the margin itself for a (2,) vector.
    """
    v = np.asarray(com_vel, float)[:2]
    target = np.asarray(swing_foot, float) + a1 * height * v
    if capture is not None:
        # blend toward the capture target: the XCoM predicted at touch-down plus a margin
        # along the motion (Hof's constant offset beyond the XCoM)
        xcom_td, margin, w = capture
        offset = np.asarray(margin, float)
        if offset.ndim == 0:
            speed = float(np.hypot(*v))
            offset = offset * (v / speed if speed > 1e-9 else np.zeros(2))
        target = (1.0 - w) * target + w * (np.asarray(xcom_td, float) + offset)
    fwd, right = heading_frame(yaw)
    rel = target - stance_foot
    f, r = float(rel @ fwd), float(rel @ right)
    sign = 1.0 if side == "r" else -1.0  # the swing foot's own side
    f = max(-0.45 * height, min(0.6 * height, f))
    if crossover:
        # lands on the far side of the stance foot, CROSSOVER_AHEAD foot lengths ahead, so the
        # shanks pass in front of each other instead of colliding
        r = -sign * max(0.6 * hip_width, min(0.4 * height, -sign * r))
        f = max(f, CROSSOVER_AHEAD * foot_length)
    else:
        r = sign * max(hip_width, min(0.4 * height, sign * r))
    target = stance_foot + f * fwd + r * right
    duration = step_time(a2, b2, float(np.hypot(*v)))
    return StepPlan(side, np.asarray(swing_foot, float).copy(), target, duration, crossover)
