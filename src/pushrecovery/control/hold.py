"""Where the CoM is held in double stance (the goal of the pelvis and of the CoM driving
F = a_hold (m / 70 kg) (x_hold - x_CoM); ours, going beyond the paper).

Before any step the goal is the feet's midpoint, as in quiet standing. After a step the CoM
is not pulled back to the midpoint (which walked the body back over its trailing foot and
into a backward step) but held where it is along the line between the feet, at a fraction
a of their distance L from the midpoint m,

    x_hold = m + a L e,   a = clamp(((x_CoM - m) · e) / L, -(1/2 - ds_hold), 1/2 - ds_hold)

(e the unit vector from the right foot to the left one), so at least ds_hold L from either
foot; a follows the CoM until its speed drops below :data:`HOLD_LATCH_SPEED` and is then
latched. In the weight shift before a closing step the goal is over the lead foot.
Positions are horizontal, the feet's ankle points plus the standing CoM's offset from the
ankles' midpoint (``com_rel0``) [m].
"""

from __future__ import annotations

import math

import numpy as np

#: CoM speed [m/s] under which the after-step hold point stops following the CoM
HOLD_LATCH_SPEED = 0.2


def hold_point(
    ankle_r: np.ndarray,
    ankle_l: np.ndarray,
    com: np.ndarray,
    vel: np.ndarray,
    com_rel0: np.ndarray,
    stepped: bool,
    ds_hold: float,
    latched: float | None,
    shift: str | None = None,
) -> tuple[np.ndarray, float | None]:
    """(CoM goal (2,) [m], the latched fraction a or None) for this tick.

    Args:
        ankle_r, ankle_l: the feet's ankle points, (≥2,) [m].
        com, vel: CoM position and velocity, (≥2,) [m], [m/s].
        com_rel0: the standing CoM's offset from the ankles' midpoint (2,) [m].
        stepped: whether the body has stepped (else the midpoint).
        ds_hold: the hold's least distance from either foot, a fraction of theirs [-];
            0.5 or more: the midpoint.
        latched: the fraction latched earlier, or None while the hold follows the CoM.
        shift: the trailing foot of a weight shift before a closing step (the goal is
            then over the other, lead, foot), or None.
    """
    ar, al = ankle_r[:2], ankle_l[:2]
    mid = 0.5 * (ar + al) + com_rel0
    if shift is not None:
        return (al if shift == "r" else ar) + com_rel0, latched
    if not (stepped and ds_hold < 0.5):
        return mid, latched
    e = al - ar
    L = math.hypot(e[0], e[1])
    if L <= 1e-6:
        return mid, latched
    e = e / L
    lim = 0.5 - ds_hold
    if latched is not None:
        a = latched
    else:
        a = min(max(float((com[:2] - mid) @ e) / L, -lim), lim)
        if math.hypot(float(vel[0]), float(vel[1])) < HOLD_LATCH_SPEED:
            latched = a  # slow: the hold stops following the CoM
    return mid + a * L * e, latched
