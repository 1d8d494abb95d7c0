"""Foot-rooted CoM Jacobian (eqs. 11-12) against finite differences with the foot held."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pushrecovery.control.wholebody import FootRootedChain, com_jacobian


def _com_in_foot_frame(m, q, foot):
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    R = d.xmat[foot].reshape(3, 3)
    return R.T @ (d.subtree_com[0] - d.xpos[foot])


@pytest.mark.parametrize("side,seed", [("r", 0), ("l", 1)])
def test_foot_rooted_jacobian_matches_finite_differences(character, side, seed):
    m = character.model
    d = character.new_data()
    rng = np.random.default_rng(seed)
    lo, hi = m.jnt_range[character.jnt].T
    d.qpos[character.qadr] = lo + (hi - lo) * rng.uniform(0.3, 0.7, size=len(lo))
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    idx = {int(a): i for i, a in enumerate(character.dadr)}
    chain = FootRootedChain(m, side, idx)
    j_leg, j_trunk = chain.jacobian(d)
    foot = m.body(f"foot_{side}").id
    R0 = d.xmat[foot].reshape(3, 3)
    eps = 1e-6
    for k, j in enumerate([*chain.leg_jnt, *chain.trunk_jnt]):
        qp, qm = d.qpos.copy(), d.qpos.copy()
        qp[m.jnt_qposadr[j]] += eps
        qm[m.jnt_qposadr[j]] -= eps
        fd = R0 @ (_com_in_foot_frame(m, qp, foot) - _com_in_foot_frame(m, qm, foot)) / (2 * eps)
        col = j_leg[:, k] if k < 7 else j_trunk[:, k - 7]
        np.testing.assert_allclose(col, fd, atol=1e-7)


def test_torques_are_the_transposed_jacobian(character):
    m = character.model
    d = character.new_data()
    chain = FootRootedChain(m, "r", {int(a): i for i, a in enumerate(character.dadr)})
    F = np.array([10.0, -30.0, 700.0])
    t_leg, t_trunk = chain.torques(d, F)
    j_leg, j_trunk = chain.jacobian(d)
    np.testing.assert_allclose(t_leg, F @ j_leg)
    np.testing.assert_allclose(t_trunk, F @ j_trunk)
    # an upward force at the CoM of a body standing upright on a foot needs almost no
    # ankle torque: the CoM is nearly above the ankle
    assert abs(chain.torques(d, np.array([0.0, 0.0, 686.0]))[0][0]) < 686.0 * 0.01


def test_shared_com_jacobian_gives_the_same_columns(character):
    """Double support passes one pelvis-rooted CoM Jacobian to both feet's chains."""
    m = character.model
    d = character.new_data()
    idx = {int(a): i for i, a in enumerate(character.dadr)}
    jcom = com_jacobian(m, d)
    for side in ("r", "l"):
        chain = FootRootedChain(m, side, idx)
        own, shared = chain.jacobian(d), chain.jacobian(d, jcom=jcom)
        np.testing.assert_array_equal(own[0], shared[0])
        np.testing.assert_array_equal(own[1], shared[1])
