"""Base of support and the balance measures of the paper (eqs. 2-5).

All functions are pure, on horizontal (x, y) coordinates [m] and velocities [m/s]:

    BoS                convex hull of the soles of the feet on the floor
    DtB   = (u_max - x_CoM) . v / |v|         distance to the BoS boundary   (eq. 5)
    TtBoS = DtB / |v|                         time to the BoS boundary       (eq. 4)
    MoS   = (u_max - XCoM) . v / |v|          margin of stability            (eq. 3)

u_max is where the ray from the CoM along its velocity leaves the BoS. When the CoM is
outside the BoS, DtB is minus its distance to the polygon (negative: already beyond the
boundary) and TtBoS is negative. With zero velocity there is no direction: DtB is the
distance to the nearest edge, TtBoS is +inf and MoS = DtB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(k, 2) counter-clockwise hull of (n, 2) points (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, float).reshape(-1, 2), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def inside(polygon: np.ndarray, p: np.ndarray) -> bool:
    """Whether point p lies inside (or on) the convex CCW polygon."""
    if len(polygon) < 3:
        return False
    e = np.roll(polygon, -1, axis=0) - polygon
    w = p[None, :] - polygon
    return bool(np.all(e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0] >= -1e-12))


def distance_to_boundary(polygon: np.ndarray, p: np.ndarray) -> float:
    """Unsigned distance [m] from p to the polygon's boundary (edges)."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p[None] - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0, 1)
    closest = a + t[:, None] * ab
    return float(np.min(np.linalg.norm(closest - p[None], axis=1)))


def ray_exit(polygon: np.ndarray, p: np.ndarray, direction: np.ndarray) -> float:
    """Distance s >= 0 along unit ``direction`` from p (inside) to where it leaves the polygon.

    Returns 0 if p is on the boundary heading out, NaN if p is outside.
    """
    if not inside(polygon, p):
        return math.nan
    a = polygon
    e = np.roll(polygon, -1, axis=0) - a  # edges (k, 2)
    # p + s d = a + t e  ->  s d - t e = a - p ; solve the 2x2 per edge
    den = direction[0] * (-e[:, 1]) - direction[1] * (-e[:, 0])
    rhs = a - p[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (rhs[:, 0] * (-e[:, 1]) - rhs[:, 1] * (-e[:, 0])) / den
        t = (direction[0] * rhs[:, 1] - direction[1] * rhs[:, 0]) / den
    ok = (np.abs(den) > 1e-15) & (t >= -1e-12) & (t <= 1 + 1e-12) & (s >= -1e-12)
    return float(np.max(s[ok])) if ok.any() else 0.0


@dataclass(frozen=True)
class BalanceMeasures:
    """Balance of one instant.

    Attributes:
        dtb: distance to the BoS boundary along the CoM velocity [m] (eq. 5).
        ttbos: time to the BoS boundary [s] (eq. 4); +inf at rest.
        mos: margin of stability [m] (eq. 3).
        xcom: extrapolated CoM (2,) [m] (eq. 2).
        inside: CoM inside the BoS.
    """

    dtb: float
    ttbos: float
    mos: float
    xcom: np.ndarray
    inside: bool


def balance_measures(polygon: np.ndarray, com: np.ndarray, vel: np.ndarray, omega0: float) -> BalanceMeasures:
    """DtB, TtBoS, MoS and XCoM for a BoS ``polygon`` (k, 2), CoM and velocity (>= 2,)."""
    c = np.asarray(com, float)[:2]
    v = np.asarray(vel, float)[:2]
    x = c + v / omega0
    speed = float(np.hypot(*v))
    if len(polygon) < 3:  # no support at all (both feet in the air)
        return BalanceMeasures(-math.inf, -math.inf, -math.inf, x, False)
    is_in = inside(polygon, c)
    if speed < 1e-9:
        d = distance_to_boundary(polygon, c) * (1.0 if is_in else -1.0)
        return BalanceMeasures(d, math.inf if is_in else -math.inf, d, x, is_in)
    u = v / speed
    if is_in:
        dtb = ray_exit(polygon, c, u)
    else:
        dtb = -distance_to_boundary(polygon, c)
    mos = dtb - speed / omega0
    return BalanceMeasures(dtb, dtb / speed, mos, x, is_in)
