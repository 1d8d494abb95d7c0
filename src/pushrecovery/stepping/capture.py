"""Where the step must land to stop the body: the XCoM predicted at touch-down and Hof's
offset beyond it (ours, going beyond the paper's eq. 6; blended with it by ``w_capture``,
see :func:`pushrecovery.stepping.foot_target.plan_step`).

Linear inverted pendulum on the stance foot, the pivot p being the point of the stance
sole nearest the XCoM (the foot can put its centre of pressure anywhere on the sole):

    xi_0 = x + v / omega0                       (XCoM now, Hof 2005)
    xi(t) = p + (xi_0 - p) e^(omega0 t)         (t: the swing time left)

and the landing point xi(t) + b, b along the CoM's horizontal motion with a
forward/backward part ``margin`` and a sideways part ``margin_side`` [m] in the body's
heading frame (a lateral step must also stop the push still acting and the closing leg's
swing, which a wider landing does).
"""

from __future__ import annotations

import math

import numpy as np


def predicted_xcom(
    com: np.ndarray,
    vel: np.ndarray,
    stance_sole: np.ndarray,
    yaw: float,
    foot_half: tuple[float, float],
    omega0: float,
    t_remaining: float,
) -> np.ndarray:
    """XCoM xi(t) (2,) [m] after ``t_remaining`` [s] (clamped at 0) on the stance foot.

    Args:
        com, vel: CoM position and velocity, horizontal parts used [m], [m/s].
        stance_sole: stance sole centre (≥2,) [m].
        yaw: the body's (and the sole's) heading [rad].
        foot_half: the sole's half width and half length [m].
        omega0: sqrt(g / l) [1/s].
    """
    vx, vy = float(vel[0]), float(vel[1])
    x0, y0 = float(com[0]) + vx / omega0, float(com[1]) + vy / omega0  # XCoM now
    fx, fy = -math.sin(yaw), math.cos(yaw)  # heading_frame: forward, right
    rx, ry = fy, -fx
    sx, sy = float(stance_sole[0]), float(stance_sole[1])
    hx, hy = foot_half
    dr = min(max((x0 - sx) * rx + (y0 - sy) * ry, -hx), hx)
    df = min(max((x0 - sx) * fx + (y0 - sy) * fy, -hy), hy)
    px, py = sx + dr * rx + df * fx, sy + dr * ry + df * fy
    grow = math.exp(omega0 * max(t_remaining, 0.0))
    return np.array([px + (x0 - px) * grow, py + (y0 - py) * grow])


def capture_offset(vel: np.ndarray, yaw: float, margin: float, margin_side: float) -> np.ndarray:
    """Hof's offset b (2,) [m] beyond the XCoM along the CoM's horizontal motion: its
    forward/backward part scaled by ``margin``, its sideways part by ``margin_side``
    [m]; zero for a CoM at rest."""
    vx, vy = float(vel[0]), float(vel[1])
    fx, fy = -math.sin(yaw), math.cos(yaw)  # heading_frame: forward, right
    rx, ry = fy, -fx
    speed = math.hypot(vx, vy)
    ux, uy = (vx / speed, vy / speed) if speed > 1e-9 else (0.0, 0.0)
    mf = margin * (ux * fx + uy * fy)
    ms = margin_side * (ux * rx + uy * ry)
    return np.array([mf * fx + ms * rx, mf * fy + ms * ry])


def xcom_over_sole(
    com: np.ndarray,
    vel: np.ndarray,
    sole_xy: np.ndarray,
    yaw: float,
    foot_half: tuple[float, float],
    omega0: float,
    inside: float,
) -> bool:
    """Whether the XCoM (com + v / omega0) lies inside the sole rectangle centred at
    ``sole_xy`` (heading ``yaw``, half sizes ``foot_half`` [m]) by at least ``inside`` [m]."""
    fx, fy = -math.sin(yaw), math.cos(yaw)  # heading_frame: forward, right
    dx = float(com[0]) + float(vel[0]) / omega0 - float(sole_xy[0])
    dy = float(com[1]) + float(vel[1]) / omega0 - float(sole_xy[1])
    hx, hy = foot_half
    return abs(dx * fy - dy * fx) <= hx - inside and abs(dx * fx + dy * fy) <= hy - inside
