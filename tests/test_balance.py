"""Balance measures (eqs. 2-5) on hand-made cases with known answers."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from pushrecovery.balance.support import (
    balance_measures,
    convex_hull,
    distance_to_boundary,
    inside,
    ray_exit,
)

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_hull_of_two_rectangles_is_their_outline():
    a = np.array([[0, 0], [0.1, 0], [0.1, 0.25], [0, 0.25]], float)  # right foot
    b = a + [0.3, 0.2]  # left foot, ahead
    hull = convex_hull(np.concatenate([a, b, [[0.2, 0.2]]]))  # an interior point too
    assert len(hull) == 6
    assert {tuple(p) for p in hull} == {(0, 0), (0.1, 0), (0.4, 0.2), (0.4, 0.45), (0.3, 0.45), (0, 0.25)}
    # counter-clockwise: positive signed (shoelace) area
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0


def test_inside_and_boundary_distance():
    assert inside(SQUARE, np.array([0.5, 0.5]))
    assert not inside(SQUARE, np.array([1.5, 0.5]))
    assert distance_to_boundary(SQUARE, np.array([0.5, 0.2])) == pytest.approx(0.2)
    assert distance_to_boundary(SQUARE, np.array([1.5, 2.0])) == pytest.approx(math.hypot(0.5, 1.0))


@pytest.mark.parametrize(
    "p,d,expected",
    [
        ((0.5, 0.5), (1, 0), 0.5),
        ((0.2, 0.5), (-1, 0), 0.2),
        ((0.5, 0.5), (1 / math.sqrt(2), 1 / math.sqrt(2)), math.sqrt(0.5)),
        ((0.25, 0.5), (0, 1), 0.5),
    ],
)
def test_ray_exit(p, d, expected):
    assert ray_exit(SQUARE, np.array(p), np.array(d)) == pytest.approx(expected)


def test_ray_from_outside_is_nan():
    assert math.isnan(ray_exit(SQUARE, np.array([2.0, 0.5]), np.array([1.0, 0.0])))


def test_measures_inside_moving():
    # CoM at the centre, 0.5 m/s to +x, omega0 = 2: DtB 0.5 m, TtBoS 1 s, XCoM 0.25 m ahead
    bm = balance_measures(SQUARE, np.array([0.5, 0.5, 1.0]), np.array([0.5, 0.0, 0.0]), omega0=2.0)
    assert bm.inside
    assert bm.dtb == pytest.approx(0.5)
    assert bm.ttbos == pytest.approx(1.0)
    np.testing.assert_allclose(bm.xcom, [0.75, 0.5])
    assert bm.mos == pytest.approx(0.5 - 0.25)


def test_measures_xcom_beyond_boundary_gives_negative_mos():
    bm = balance_measures(SQUARE, np.array([0.8, 0.5]), np.array([1.0, 0.0]), omega0=2.0)
    assert bm.dtb == pytest.approx(0.2)
    assert bm.mos == pytest.approx(0.2 - 0.5)
    assert bm.ttbos == pytest.approx(0.2)


def test_measures_com_outside():
    bm = balance_measures(SQUARE, np.array([1.3, 0.5]), np.array([0.2, 0.0]), omega0=3.0)
    assert not bm.inside
    assert bm.dtb == pytest.approx(-0.3)
    assert bm.ttbos == pytest.approx(-1.5)
    assert bm.ttbos < 0.5  # below any threshold: a step


def test_measures_zero_velocity():
    bm = balance_measures(SQUARE, np.array([0.5, 0.3]), np.zeros(3), omega0=3.0)
    assert bm.ttbos == math.inf
    assert bm.dtb == pytest.approx(0.3) and bm.mos == pytest.approx(0.3)
    np.testing.assert_allclose(bm.xcom, [0.5, 0.3])


def test_measures_zero_velocity_outside():
    """A CoM at rest outside the support: no time left (-inf), the distance negative."""
    bm = balance_measures(SQUARE, np.array([1.2, 0.5]), np.zeros(3), omega0=3.0)
    assert not bm.inside
    assert bm.ttbos == -math.inf
    assert bm.dtb == pytest.approx(-0.2) and bm.mos == pytest.approx(-0.2)


def test_a_ray_from_the_boundary_heading_inward_crosses_the_support():
    """From a point on an edge, heading inward, the exit is the opposite edge (the farthest
    crossing, not the start point); heading outward it is 0."""
    assert ray_exit(SQUARE, np.array([0.0, 0.5]), np.array([1.0, 0.0])) == pytest.approx(1.0)
    assert ray_exit(SQUARE, np.array([0.0, 0.5]), np.array([-1.0, 0.0])) == pytest.approx(0.0)
    d = np.array([1.0, 1.0]) / math.sqrt(2.0)
    assert ray_exit(SQUARE, np.array([0.0, 0.0]), d) == pytest.approx(math.sqrt(2.0))  # corner to corner


def test_measures_without_support():
    bm = balance_measures(np.zeros((0, 2)), np.array([0.5, 0.5]), np.array([0.1, 0.0]), omega0=3.0)
    assert bm.ttbos == -math.inf and not bm.inside


def test_a_polygon_in_any_vertex_order_is_its_convex_hull():
    """Given without edges, the support is the hull of the vertices: a clockwise square
    holds its centre, and points on one line or one point repeated are no support."""
    from pushrecovery.balance.readouts import omega0

    w = omega0(1.0)
    cw = balance_measures(SQUARE[::-1], np.array([0.5, 0.5]), np.array([0.2, 0.0]), w)
    ccw = balance_measures(SQUARE, np.array([0.5, 0.5]), np.array([0.2, 0.0]), w)
    assert cw.inside and cw.dtb == pytest.approx(ccw.dtb) == pytest.approx(0.5)
    for degenerate in (np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), np.zeros((3, 2))):
        bm = balance_measures(degenerate, np.array([5.0, 0.0]), np.array([1.0, 0.0]), w)
        assert not bm.inside and bm.dtb == -math.inf


@pytest.mark.parametrize(
    "args,fragment",
    [
        ((SQUARE, [0.5, 0.5], [0.2, 0.0], 0.0), "omega0 = 0.0 1/s is out of range"),
        ((SQUARE, [0.5, 0.5], [0.2, 0.0], -3.0), "omega0 = -3.0 1/s is out of range"),
        ((SQUARE, [0.5, 0.5], [0.2, 0.0], math.nan), "omega0 must be a finite number"),
        ((SQUARE, [math.nan, 0.5], [0.2, 0.0], 3.0), "the CoM must be finite"),
        ((SQUARE, [0.5], [0.2, 0.0], 3.0), "the CoM must be finite"),
        ((SQUARE, [0.5, 0.5], [math.inf, 0.0], 3.0), "the CoM velocity must be finite"),
        ((np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), [0.5, 0.5], [0.2, 0.0], 3.0), "an (n, 2) array"),
        ((np.array([[0.0, 0.0], [1.0, 0.0], [math.nan, 1.0]]), [0.5, 0.5], [0.2, 0.0], 3.0), "must be finite"),
    ],
)
def test_balance_measures_refuse_what_has_no_answer(args, fragment):
    from pushrecovery.errors import PushRecoveryError

    with pytest.raises(PushRecoveryError, match=re.escape(fragment)):
        balance_measures(np.asarray(args[0], float), np.asarray(args[1], float), np.asarray(args[2], float), args[3])


def test_omega0_needs_a_positive_leg_length():
    from pushrecovery.balance.readouts import omega0, xcom
    from pushrecovery.errors import PushRecoveryError

    assert omega0(9.81 / 4.0) == pytest.approx(2.0)
    for bad in (0.0, -1.0, math.inf):
        with pytest.raises(PushRecoveryError, match="leg length"):
            omega0(bad)
    with pytest.raises(PushRecoveryError, match="leg length = 0.0 m"):
        xcom([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0)
