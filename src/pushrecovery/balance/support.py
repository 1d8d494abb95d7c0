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

from pushrecovery.errors import PushRecoveryError, check_range, check_real, short_repr


def convex_hull(points: np.ndarray) -> np.ndarray:
    """(k, 2) counter-clockwise hull of (n, 2) points (Andrew's monotone chain).

    ``points``: an (n, 2) array, or a list of (x, y) float pairs, all finite.
    """
    return hull_and_edges(_points(points))[0]


def _points(points) -> np.ndarray:
    """``points`` as a finite (n, 2) float array, else the one-line error."""
    try:
        a = np.asarray(points, float)
    except (TypeError, ValueError):
        raise PushRecoveryError(f"support points must be (x, y) numbers, got {short_repr(points)}") from None
    if a.ndim != 2 or a.shape[1] != 2:
        raise PushRecoveryError(f"support points must be an (n, 2) array of (x, y) [m], got shape {a.shape}")
    if not np.isfinite(a).all():
        raise PushRecoveryError("support points must be finite numbers (a NaN or an infinity was given)")
    return a


def hull_and_edges(points) -> tuple[np.ndarray, list[tuple[float, float, float, float]] | None]:
    """:func:`convex_hull` and its :func:`polygon_edges` (None below 3 vertices) in one pass,
    on plain floats (the controller's per-tick path)."""
    if not isinstance(points, list):
        points = np.asarray(points, float).reshape(-1, 2).tolist()
    pts = sorted(set(map(tuple, points)))
    if len(pts) <= 2:
        return np.array(pts, float).reshape(-1, 2), None

    def chain(seq):
        out: list = []
        for p in seq:
            while (
                len(out) >= 2
                and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0]))
                <= 0
            ):
                out.pop()
            out.append(p)
        return out

    hull = chain(pts)[:-1] + chain(reversed(pts))[:-1]
    if len(hull) < 3:  # collinear points
        return np.array(hull, float).reshape(-1, 2), None
    return np.array(hull, float), _edges_of(hull)


def _edges_of(pts: list) -> list[tuple[float, float, float, float]]:
    return [(ax, ay, bx - ax, by - ay) for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1], strict=True)]


def _edges(polygon) -> list[tuple[float, float, float, float]]:
    return _edges_of([(float(x), float(y)) for x, y in polygon])


# The polygons here have at most 8 vertices: plain floats are ~10x faster than numpy.
def inside(polygon: np.ndarray, p: np.ndarray, edges=None) -> bool:
    """Whether point p lies inside (or on) the convex CCW polygon."""
    if len(polygon) < 3:
        return False
    px, py = float(p[0]), float(p[1])
    return all(ex * (py - ay) - ey * (px - ax) >= -1e-12 for ax, ay, ex, ey in edges or _edges(polygon))


def distance_to_boundary(polygon: np.ndarray, p: np.ndarray, edges=None) -> float:
    """Unsigned distance [m] from p to the polygon's boundary (edges)."""
    px, py = float(p[0]), float(p[1])
    best = math.inf
    for ax, ay, ex, ey in edges or _edges(polygon):
        ll = ex * ex + ey * ey
        t = 0.0 if ll < 1e-18 else min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / ll))
        best = min(best, math.hypot(ax + t * ex - px, ay + t * ey - py))
    return best


def ray_exit(polygon: np.ndarray, p: np.ndarray, direction: np.ndarray, edges=None) -> float:
    """Distance s >= 0 along unit ``direction`` from p (inside) to where it leaves the polygon.

    Returns 0 if p is on the boundary heading out, NaN if p is outside. One pass over the
    edges: the inside test of :func:`inside` and the exit point together.
    """
    edges = edges or _edges(polygon)
    if len(polygon) < 3:
        return math.nan
    px, py = float(p[0]), float(p[1])
    dx, dy = float(direction[0]), float(direction[1])
    best = None
    for ax, ay, ex, ey in edges:
        if not ex * (py - ay) - ey * (px - ax) >= -1e-12:
            return math.nan  # outside this edge (the test of inside())
        # p + s d = a + t e: solve the 2x2 system by Cramer's rule
        den = -dx * ey + dy * ex
        if abs(den) < 1e-15:
            continue
        rx, ry = ax - px, ay - py
        s_ = (-rx * ey + ry * ex) / den
        t = (dx * ry - dy * rx) / den
        if -1e-12 <= t <= 1 + 1e-12 and s_ >= -1e-12:
            best = s_ if best is None else max(best, s_)
    return best if best is not None else 0.0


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


def polygon_edges(polygon: np.ndarray) -> list[tuple[float, float, float, float]]:
    """Edges (ax, ay, ex, ey) of a polygon, to pass to :func:`balance_measures` when the
    same polygon is used many times."""
    return _edges(polygon)


def balance_measures(
    polygon: np.ndarray, com: np.ndarray, vel: np.ndarray, omega0: float, edges=None, *, trusted: bool = False
) -> BalanceMeasures:
    """DtB, TtBoS, MoS and XCoM for a BoS ``polygon`` (k, 2), CoM and velocity (>= 2,).

    ``edges``: :func:`polygon_edges` of the polygon, if already computed. The polygon's
    vertices may come in any order: their convex hull is the support (fewer than 3
    distinct points not on one line: no support, as with both feet in the air), and the
    CoM, velocity and ``omega0`` (> 0) are checked to be finite. ``trusted``: the caller
    passes its own counter-clockwise hull (:func:`hull_and_edges`, the controller's
    per-tick path), taken as given, unchecked.
    """
    if not trusted:
        polygon = convex_hull(polygon)
        for name, v in (("CoM", com), ("CoM velocity", vel)):
            a = np.asarray(v, float) if not isinstance(v, str) else np.array([])
            if a.ndim != 1 or a.size < 2 or not np.isfinite(a[:2]).all():
                raise PushRecoveryError(
                    f"balance_measures: the {name} must be finite (x, y[, z]) [m], got {short_repr(v)}"
                )
        check_range("omega0", check_real("omega0", omega0), 0.0, None, unit="1/s", lo_open=True)
    cx, cy, vx, vy = float(com[0]), float(com[1]), float(vel[0]), float(vel[1])
    x = np.array([cx + vx / omega0, cy + vy / omega0])
    speed = math.hypot(vx, vy)
    if len(polygon) < 3:  # no support at all (both feet in the air)
        return BalanceMeasures(-math.inf, -math.inf, -math.inf, x, False)
    e = edges or _edges(polygon)
    c = (cx, cy)
    if speed < 1e-9:
        is_in = inside(polygon, c, e)
        d = distance_to_boundary(polygon, c, e) * (1.0 if is_in else -1.0)
        return BalanceMeasures(d, math.inf if is_in else -math.inf, d, x, is_in)
    dtb = ray_exit(polygon, c, (vx / speed, vy / speed), e)  # NaN: the CoM is outside
    is_in = not math.isnan(dtb)
    if not is_in:
        dtb = -distance_to_boundary(polygon, c, e)
    mos = dtb - speed / omega0
    return BalanceMeasures(dtb, dtb / speed, mos, x, is_in)
