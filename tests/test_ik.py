"""Leg inverse kinematics: reachable targets reached, unreachable ones clamped."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pushrecovery.ik.leg import LegGeometry, leg_fk, leg_ik

GEOM = LegGeometry(0.4165, 0.4182)


def _rot(rng):
    """A foot orientation turned about all three axes (R[2][0] not 0: a y component)."""
    a, b, c = rng.uniform(-0.3, 0.3, 3)
    cz, sz = np.cos(a), np.sin(a)
    cx, sx = np.cos(b), np.sin(b)
    cy, sy = np.cos(c), np.sin(c)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return Rz @ Rx @ Ry


@pytest.mark.parametrize("side", ["r", "l"])
def test_reachable_targets_reached_exactly(side):
    """Reachable targets are reached (the issue asks for 1 cm; the analytic solution is
    exact to rounding, so a wrong link length would show)."""
    rng = np.random.default_rng(1 if side == "r" else 2)
    for _ in range(200):
        target = np.array([rng.uniform(-0.25, 0.25), rng.uniform(-0.35, 0.45), -rng.uniform(0.45, 0.8)])
        if np.linalg.norm(target) > 0.99 * GEOM.reach:
            continue
        R = _rot(rng)
        sol = leg_ik(GEOM, target, R, side)
        a, Rf = leg_fk(GEOM, sol.as_array(), side)
        assert not sol.clamped
        assert np.linalg.norm(a - target) < 1e-9  # analytic: measured 4.7e-16 m
        assert np.abs(Rf - R).max() < 1e-9


@pytest.mark.parametrize("target", [[0.0, 0.0, -2.0], [0.5, 0.9, -0.2], [0.0, 0.0, 0.0], [0.0, 0.0, -0.01]])
def test_unreachable_targets_clamped_not_nan(target):
    sol = leg_ik(GEOM, np.array(target), None, "r")
    angles = sol.as_array()
    assert np.isfinite(angles).all()
    assert sol.clamped
    a, _ = leg_fk(GEOM, angles, "r")
    # the foot goes as far as it can in the asked direction
    d = np.asarray(target, float)
    if np.linalg.norm(d) > GEOM.reach:
        assert np.linalg.norm(a) == pytest.approx(GEOM.reach, rel=1e-6)
        assert a @ d / np.linalg.norm(d) == pytest.approx(np.linalg.norm(a), rel=1e-6)
    else:  # too near the hip: as near as the knee allows, |L1 - L2| + 5 % of the reach
        near = abs(GEOM.thigh - GEOM.shank) + 0.05 * GEOM.reach
        assert np.linalg.norm(a) == pytest.approx(near, rel=1e-6)
        if np.linalg.norm(d) > 0:
            assert a @ d / np.linalg.norm(d) == pytest.approx(np.linalg.norm(a), rel=1e-6)
        else:
            np.testing.assert_allclose(a / np.linalg.norm(a), [0.0, 0.0, -1.0], atol=1e-9)  # straight down


def test_the_knee_is_kept_off_its_stop():
    """min_knee: a straight-leg target bends the knee to min_knee, not less; a target that
    bends it more is reached as asked."""
    straight = leg_ik(GEOM, np.array([0.0, 0.0, -0.999 * GEOM.reach]), None, "r", min_knee=0.2)
    assert straight.as_array()[3] == pytest.approx(0.2)
    bent_target = np.array([0.0, 0.1, -0.7])
    bent = leg_ik(GEOM, bent_target, None, "r", min_knee=0.2)
    assert bent.as_array()[3] > 0.2
    np.testing.assert_allclose(leg_fk(GEOM, bent.as_array(), "r")[0], bent_target, atol=1e-9)


@pytest.mark.parametrize("side", ["r", "l"])
def test_fk_matches_the_mujoco_model(character, side):
    m = character.model
    d = character.new_data()
    names = [
        f"hip_{side}_flex",
        f"hip_{side}_abd",
        f"hip_{side}_rot",
        f"knee_{side}_flex",
        f"ankle_{side}_flex",
        f"ankle_{side}_inv",
        f"ankle_{side}_rot",
    ]
    angles = np.array([0.4, 0.2, 0.3, 0.8, 0.2, -0.1, 0.15])
    for n, a in zip(names, angles, strict=True):
        d.qpos[m.joint(n).qposadr[0]] = a
    mujoco.mj_kinematics(m, d)
    Rp = d.xmat[m.body("pelvis").id].reshape(3, 3)
    hip, ankle = d.xanchor[m.joint(names[0]).id], d.xanchor[m.joint(names[4]).id]
    H = character.body.height
    a, Rf = leg_fk(LegGeometry(0.245 * H, 0.246 * H), angles, side)
    np.testing.assert_allclose(a, Rp.T @ (ankle - hip), atol=1e-12)
    np.testing.assert_allclose(Rf, Rp.T @ d.xmat[m.body(f"foot_{side}").id].reshape(3, 3), atol=1e-12)
