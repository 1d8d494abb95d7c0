"""Analytic inverse kinematics of a leg: hip (3 hinges), knee (1), ankle (3).

The paper's two-step solution (Fig. 6): first the coronal plane (hip abduction, which
tilts the leg plane), then the sagittal plane (hip and knee flexion from the two-link
triangle of thigh L1 and shank L2). The reference implementation used the same analytic
two-link solution rather than CCD; so do we, because it is exact, needs no iterations
(one control tick costs microseconds) and cannot fail to converge. A target out of
reach is clamped to the reachable shell, so the solution is always finite.

Frames: everything is expressed in the pelvis frame of the right leg (x right, y
forward, z up); the left leg is solved as the mirror image (x -> -x), which keeps the
sign conventions of :mod:`pushrecovery.body.joints`. With hip rotation held at 0 the
ankle position q in the thigh frame after the knee is

    q = (0, -L2 sin k, -L1 - L2 cos k)          (k: knee flexion)

and the ankle target a = Rx(f) Ry(-b) q (f: hip flexion, b: hip abduction; the right
hip's abduction axis is -y). The ankle angles then turn the foot to the wanted
orientation: R_shank^T R_foot = Rx(df) Ry(inv) Rz(rot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_MIRROR = np.diag([-1.0, 1.0, 1.0])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


@dataclass(frozen=True)
class LegGeometry:
    """Link lengths [m]: hip-knee ``thigh``, knee-ankle ``shank``."""

    thigh: float
    shank: float

    @property
    def reach(self) -> float:
        return self.thigh + self.shank


@dataclass(frozen=True)
class LegIK:
    """Joint angles of one leg [rad]: hip (flex, abd, rot), knee flex, ankle (flex, inv, rot)."""

    hip: tuple[float, float, float]
    knee: float
    ankle: tuple[float, float, float]
    clamped: bool

    def as_array(self) -> np.ndarray:
        """(7,) angles in model order: hip flex, abd, rot, knee, ankle flex, inv, rot."""
        return np.array([*self.hip, self.knee, *self.ankle])


def leg_ik(
    geom: LegGeometry,
    ankle: np.ndarray,
    foot_rot: np.ndarray | None = None,
    side: str = "r",
    min_knee: float = 0.0,
) -> LegIK:
    """Solve the leg for an ankle position and a foot orientation.

    Args:
        geom: link lengths.
        ankle: (3,) ankle joint centre relative to the hip joint centre, pelvis frame [m].
        foot_rot: (3, 3) foot orientation in the pelvis frame (None: parallel to the
            pelvis, i.e. flat when the pelvis is upright).
        side: 'r' or 'l'.
        min_knee: smallest knee flexion to return [rad] (keeps the knee off its stop).
    """
    ax, ay, az = (float(v) for v in ankle)
    if foot_rot is None:
        R = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    else:
        R = np.asarray(foot_rot, float).tolist()
    if side == "l":  # mirror x -> -x: a -> M a, R -> M R M (M = diag(-1, 1, 1))
        ax = -ax
        R = (
            (R[0][0], -R[0][1], -R[0][2]),
            (-R[1][0], R[1][1], R[1][2]),
            (-R[2][0], R[2][1], R[2][2]),
        )
    L1, L2 = geom.thigh, geom.shank
    n = math.sqrt(ax * ax + ay * ay + az * az)
    d = n
    clamped = False
    d_max = L1 + L2
    d_min = abs(L1 - L2) + 0.05 * d_max
    if d > d_max:
        d, clamped = d_max, True
    elif d < d_min:
        d, clamped = d_min, True
    if n < 1e-9:  # no direction: straight down
        ax, ay, az = 0.0, 0.0, -d
    else:
        ax, ay, az = ax / n * d, ay / n * d, az / n * d
    cos_k = (d * d - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    knee = math.acos(max(-1.0, min(1.0, cos_k)))
    if knee < min_knee:
        knee = min_knee
    sk, ck = math.sin(knee), math.cos(knee)
    qy, qz = -L2 * sk, -L1 - L2 * ck
    # a_x = qz sin(beta) with beta = -abd  (right hip abduction axis is -y)
    sb = max(-1.0, min(1.0, ax / qz))
    beta = math.asin(sb)
    abd = -beta
    cb = math.cos(beta)
    # (a_y, a_z) is (qy, qz cos beta) turned by the flexion angle about x
    flex = math.atan2(az, ay) - math.atan2(qz * cb, qy)
    flex = (flex + math.pi) % (2 * math.pi) - math.pi
    # R_shank = Rx(flex) Ry(beta) Rx(-knee), by columns; the ankle rotation
    # A = R_shank^T R = Rx(df) Ry(inv) Rz(rot) needs A[0, 0], A[0, 1], A[0, 2], A[1, 2], A[2, 2]
    sf, cf = math.sin(flex), math.cos(flex)
    c0 = (cb, sf * sb, -cf * sb)
    c1 = (-sk * sb, ck * cf + sk * sf * cb, ck * sf - sk * cf * cb)
    c2 = (ck * sb, sk * cf - ck * sf * cb, sk * sf + ck * cf * cb)

    def a_(col, j):
        return col[0] * R[0][j] + col[1] * R[1][j] + col[2] * R[2][j]

    inv = math.asin(max(-1.0, min(1.0, a_(c0, 2))))
    df = math.atan2(-a_(c1, 2), a_(c2, 2))
    rot = math.atan2(-a_(c0, 1), a_(c0, 0))
    return LegIK((flex, abd, 0.0), knee, (df, inv, rot), clamped)


def leg_fk(geom: LegGeometry, angles: np.ndarray, side: str = "r") -> tuple[np.ndarray, np.ndarray]:
    """Forward kinematics: ankle position (3,) rel. to the hip and foot rotation (3, 3),
    pelvis frame, from (7,) angles in model order (inverse of :func:`leg_ik`)."""
    flex, abd, rot, knee, df, inv, arot = angles
    R_thigh = _rx(flex) @ _ry(-abd) @ _rz(rot)
    R_shank = R_thigh @ _rx(-knee)
    a = R_thigh @ np.array([0.0, 0.0, -geom.thigh]) + R_shank @ np.array([0.0, 0.0, -geom.shank])
    R_foot = R_shank @ _rx(df) @ _ry(inv) @ _rz(arot)
    if side == "l":
        a = _MIRROR @ a
        R_foot = _MIRROR @ R_foot @ _MIRROR
    return a, R_foot
