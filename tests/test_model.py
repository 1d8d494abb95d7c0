"""The generated body: mass, proportions, symmetry, joints, contacts (issue: foundation)."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from pushrecovery.body import anthropometry as A
from pushrecovery.body import names
from pushrecovery.body.character import make_character
from pushrecovery.body.joints import DOF_NAMES, DOFS, JOINT_NAMES
from pushrecovery.body.model import BodyConfig, build_model, model_xml
from pushrecovery.control.base import Controller

SIZES = [(1.50, 45.0), (1.50, 110.0), (1.75, 70.0), (2.00, 45.0), (2.00, 110.0)]


@pytest.mark.parametrize("height,mass", SIZES)
def test_total_mass_equals_requested(height, mass):
    m = build_model(BodyConfig(height, mass))
    assert abs(m.body_subtreemass[0] - mass) / mass < 1e-9


def test_structure_14_limbs_11_joints_25_dof(character):
    m = character.model
    assert m.nbody - 1 == 14
    assert {m.body(i).name for i in range(1, m.nbody)} == set(names.BODIES)
    assert len(JOINT_NAMES) == 11
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == 25 and m.nu == 25 and m.nv == 31
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    # every actuator drives a hinge, none the free root
    assert all(m.actuator_trnid[a, 0] in hinges for a in range(m.nu))
    # no body gravity compensation anywhere (it would lift the root)
    assert np.all(m.body_gravcomp == 0)


def _standing(height, mass):
    ch = make_character(BodyConfig(height, mass))
    d = ch.new_data()
    return ch, d


@pytest.mark.parametrize("height", [1.55, 1.80, 2.0])
def test_segment_lengths_and_landmarks_match_table(height):
    ch, d = _standing(height, 70.0)
    m = ch.model
    H = height

    def joint_pos(name):
        return d.xanchor[m.joint(name).id]

    for side in names.SIDES:
        hip, knee, ankle = (joint_pos(f"{j}_{side}_flex") for j in ("hip", "knee", "ankle"))
        shoulder, elbow = joint_pos(f"shoulder_{side}_flex"), joint_pos(f"elbow_{side}_flex")
        assert np.linalg.norm(hip - knee) == pytest.approx(0.245 * H, rel=1e-6)
        assert np.linalg.norm(knee - ankle) == pytest.approx(0.246 * H, rel=1e-6)
        assert np.linalg.norm(shoulder - elbow) == pytest.approx(0.186 * H, rel=1e-6)
        # landmark heights, soles on the floor (the standing pose lifts 0.1 mm)
        assert hip[2] == pytest.approx(A.HIP_HEIGHT * H, abs=2e-4)
        assert knee[2] == pytest.approx(A.KNEE_HEIGHT * H, abs=2e-4)
        assert ankle[2] == pytest.approx(A.ANKLE_HEIGHT * H, abs=2e-4)
        assert shoulder[2] == pytest.approx(A.SHOULDER_HEIGHT * H, abs=2e-4)
        foot = m.geom(f"foot_{side}_geom")
        assert 2 * foot.size[1] == pytest.approx(0.152 * H)
        assert 2 * foot.size[0] == pytest.approx(0.055 * H)
        assert 2 * foot.size[2] == pytest.approx(0.039 * H)
        forearm = m.geom(f"forearm_{side}_geom")
        assert 2 * forearm.size[2] == pytest.approx((0.146 + 0.108) * H)
        # sole on the floor
        assert d.geom_xpos[foot.id][2] - foot.size[2] == pytest.approx(0.0, abs=2e-4)
    head = m.geom("head_geom")
    assert 2 * (head.size[0] + head.size[1]) == pytest.approx(0.130 * H)
    top = d.geom_xpos[head.id][2] + head.size[0] + head.size[1]
    assert top == pytest.approx(H, abs=2e-4)


@pytest.mark.parametrize("height,mass", SIZES)
def test_standing_com_height_fraction(height, mass):
    ch, d = _standing(height, mass)
    assert 0.55 <= d.subtree_com[0][2] / height <= 0.57


#: Winter's Table 4.1 mass fractions of the 14 bodies (forearm and hand together: 0.016 +
#: 0.006), written out here rather than read from the module they check
WINTER_MASS = {
    "pelvis": 0.142,
    "abdomen": 0.139,
    "thorax": 0.216,
    "head": 0.081,
    "upper_arm": 0.028,
    "forearm": 0.022,
    "thigh": 0.100,
    "shank": 0.0465,
    "foot": 0.0145,
}


def test_segment_masses_follow_winter(character):
    m = character.model
    M = character.mass
    assert sum(f * (1 if k in ("pelvis", "abdomen", "thorax", "head") else 2) for k, f in WINTER_MASS.items()) == (
        pytest.approx(1.0)
    )
    for seg in A.SEGMENTS:
        for name in [f"{seg.name}_{s}" for s in names.SIDES] if seg.paired else [seg.name]:
            assert m.body(name).mass[0] == pytest.approx(WINTER_MASS[seg.name] * M, rel=1e-12)
    assert m.body_mass.sum() == pytest.approx(M, rel=1e-12)


def test_left_and_right_are_mirror_images(character):
    m = character.model
    d = character.new_data()
    mirror = np.diag([-1.0, 1.0, 1.0])
    for name in names.BODIES:
        if name.endswith("_l"):
            continue
        if not name.endswith("_r"):
            # unpaired bodies sit on the midline
            assert d.xipos[m.body(name).id][0] == pytest.approx(0.0, abs=1e-12)
            continue
        r, left = m.body(name), m.body(name[:-2] + "_l")
        assert r.mass[0] == left.mass[0]
        np.testing.assert_allclose(r.inertia, left.inertia)
        np.testing.assert_allclose(mirror @ d.xipos[r.id], d.xipos[left.id], atol=1e-12)
        np.testing.assert_allclose(mirror @ d.xpos[r.id], d.xpos[left.id], atol=1e-12)
    for dof in DOFS:
        if "_r_" not in dof.name:
            continue
        jr, jl = m.joint(dof.name), m.joint(dof.name.replace("_r_", "_l_"))
        np.testing.assert_allclose(jr.range, jl.range)
        # a rotation axis is a pseudo-vector: under x -> -x it maps to (ax, -ay, -az)
        np.testing.assert_allclose(d.xaxis[jl.id], -mirror @ d.xaxis[jr.id], atol=1e-12)
        ar, al = m.actuator(dof.name), m.actuator(dof.name.replace("_r_", "_l_"))
        np.testing.assert_allclose(ar.forcerange, al.forcerange)
        assert ar.gainprm[0] == al.gainprm[0]


def test_mirrored_motion_flexes_both_knees_the_same_way(character):
    """Positive knee flexion bends both knees backwards (heel behind the knee)."""
    m = character.model
    d = character.new_data()
    for side in names.SIDES:
        d.qpos[m.joint(f"knee_{side}_flex").qposadr[0]] = 0.5
    mujoco.mj_kinematics(m, d)
    for side in names.SIDES:
        knee = d.xanchor[m.joint(f"knee_{side}_flex").id]
        ankle = d.xanchor[m.joint(f"ankle_{side}_flex").id]
        assert ankle[1] < knee[1] - 0.1


def test_human_ranges_of_motion(character):
    m = character.model
    for side in names.SIDES:
        lo, hi = m.joint(f"knee_{side}_flex").range
        assert lo == 0.0 and hi > 2.0  # no knee hyperextension
        lo, hi = m.joint(f"elbow_{side}_flex").range
        assert lo == 0.0
    assert all(m.jnt_limited[j] for j in range(1, m.njnt))


def _collides(m, g1, g2):
    return bool((m.geom_contype[g1] & m.geom_conaffinity[g2]) or (m.geom_contype[g2] & m.geom_conaffinity[g1]))


@pytest.mark.parametrize("leg_contact", [False, True])
def test_collision_filter(leg_contact):
    m = build_model(BodyConfig(leg_contact=leg_contact))
    floor = m.geom(names.FLOOR_GEOM).id
    body_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] > 0 and m.geom_contype[g]]
    legs = {side: {m.body(b).id for b in names.leg_bodies(side)} for side in names.SIDES}
    for g in body_geoms:
        assert _collides(m, g, floor), m.geom(g).name
    for g1, g2 in itertools.combinations(body_geoms, 2):
        b1, b2 = m.geom_bodyid[g1], m.geom_bodyid[g2]
        opposite_legs = (b1 in legs["r"] and b2 in legs["l"]) or (b1 in legs["l"] and b2 in legs["r"])
        assert _collides(m, g1, g2) == (leg_contact and opposite_legs), (m.geom(g1).name, m.geom(g2).name)


def test_friction_is_human_like():
    # a fresh model: a controller sets the shared fixture's foot friction from its S
    ch = make_character(BodyConfig())
    m = ch.model
    for g in ch.foot_geoms:
        assert 0.6 <= m.geom_friction[g][0] <= 1.0


def test_model_xml_round_trips():
    # a fresh model: controllers set the shared fixture's actuator gains and friction
    character = make_character(BodyConfig())
    xml = model_xml(character.body)
    m2 = mujoco.MjModel.from_xml_string(xml)
    assert m2.nq == character.model.nq and m2.nu == character.model.nu
    # MuJoCo's XML writer keeps 6 significant digits
    assert m2.body_subtreemass[0] == pytest.approx(character.mass, rel=1e-5)
    np.testing.assert_allclose(m2.actuator_gainprm[:, 0], character.model.actuator_gainprm[:, 0], rtol=1e-5)
    np.testing.assert_allclose(m2.jnt_range, character.model.jnt_range, rtol=1e-5)


def test_dof_order_is_the_actuator_order(character):
    m = character.model
    assert [m.actuator(i).name for i in range(m.nu)] == list(DOF_NAMES)
    assert [m.joint(int(j)).name for j in character.jnt] == list(DOF_NAMES)


def test_controller_base_is_abstract():
    with pytest.raises(NotImplementedError):
        Controller().control(None, 0.0)


def test_the_video_camera_films_every_push_from_the_front_and_across_it():
    """For any push direction the camera stands in front of the body (it faces +y) and
    looks across the push, 70 or 110 deg from its heading."""
    import math

    from pushrecovery.push.push import direction_vector
    from pushrecovery.viz.video import camera_azimuth

    for angle in range(0, 360, 15):
        az = camera_azimuth(float(angle))
        assert math.sin(math.radians(az)) < 0, angle  # looks toward -y: from in front
        heading = math.degrees(math.atan2(direction_vector(angle)[1], direction_vector(angle)[0]))
        off = abs((az - heading + 180.0) % 360.0 - 180.0)
        assert off in (pytest.approx(70.0), pytest.approx(110.0)), (angle, az)
