"""Virtual forces at the whole-body CoM, supported by a stance foot (paper eqs. 11-12).

The paper applies velocity compensation F_VEL = -a_VEL v_CoM (eq. 11) and CoM driving
F_CoM = a_CoM (x_CoM,desired - x_CoM) (eq. 12) "through the joints from the standing foot
to the head". With the foot held still, the chain is rooted at the foot: a stance-leg
hinge k (whose child body in MuJoCo's pelvis-rooted tree lies toward the foot) turns
everything *except* its child subtree by -dtheta about its axis a_k, and a trunk hinge
turns its child subtree by +dtheta. The CoM Jacobian of that foot-rooted chain is

    stance leg:  J_k = -(M_k'/M) a_k x (c_k' - r_k),   M_k' c_k' = M c - M_k c_k
    trunk:       J_k =  (M_k /M) a_k x (c_k  - r_k)

(M_k, c_k: mass and CoM of the child subtree of hinge k, from ``subtree_com``; r_k the
anchor), and tau_k = J_k . F. Note that (J_com - J_foot)^T F, the pelvis-rooted
difference, is not the same: it misses the term a_k x (c - p_foot) that comes from the
foot turning with the joint; a test checks the foot-rooted form against finite
differences with the foot held fixed.

The same machinery carries the body weight on the stance leg(s): F = -M g at the CoM on
the stance-leg hinges only (the trunk's share is the upper-body gravity compensation).
Every output is a joint torque; nothing acts on the free root.
"""

from __future__ import annotations

import mujoco
import numpy as np

from pushrecovery.body import names

_LEG_DOFS = (
    "ankle_{s}_flex",
    "ankle_{s}_inv",
    "ankle_{s}_rot",
    "knee_{s}_flex",
    "hip_{s}_flex",
    "hip_{s}_abd",
    "hip_{s}_rot",
)
_TRUNK_DOFS = ("waist_flex", "waist_bend", "waist_twist")


class FootRootedChain:
    """Hinges from one stance foot to the head and the CoM Jacobian through them.

    Args:
        model: compiled character.
        side: stance foot, 'r' or 'l'.
        dof_index: map from dof address to position in the controller's (25,) arrays.
    """

    def __init__(self, model: mujoco.MjModel, side: str, dof_index: dict[int, int]):
        leg = [model.joint(n.format(s=side)).id for n in _LEG_DOFS]
        trunk = [model.joint(n).id for n in _TRUNK_DOFS]
        self.leg_jnt = np.array(leg)
        self.trunk_jnt = np.array(trunk)
        self.leg_child = model.jnt_bodyid[self.leg_jnt]
        self.trunk_child = model.jnt_bodyid[self.trunk_jnt]
        self.leg_idx = np.array([dof_index[int(model.jnt_dofadr[j])] for j in leg])
        self.trunk_idx = np.array([dof_index[int(model.jnt_dofadr[j])] for j in trunk])
        self.M = float(model.body_subtreemass[model.body(names.ROOT_BODY).id])
        self.leg_msub = model.body_subtreemass[self.leg_child].copy()
        self.trunk_msub = model.body_subtreemass[self.trunk_child].copy()
        self.root = model.body(names.ROOT_BODY).id

    def leg_columns(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Axes (7, 3) and moment vectors (7, 3) of the stance-leg hinges.

        The CoM Jacobian column is J_k = -(1/M) a_k x w_k with
        w_k = M c - M_k c_k - (M - M_k) r_k.
        """
        c = data.subtree_com[self.root]
        sub = data.subtree_com[self.leg_child]  # (7, 3)
        r = data.xanchor[self.leg_jnt]
        a = data.xaxis[self.leg_jnt]
        w = self.M * c[None, :] - self.leg_msub[:, None] * sub - (self.M - self.leg_msub)[:, None] * r
        return a, w

    def jacobian(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(3, 7) stance-leg and (3, 3) trunk columns of the foot-rooted CoM Jacobian."""
        a, w = self.leg_columns(data)
        j_leg = -cross_rows(a, w).T / self.M
        r = data.xanchor[self.trunk_jnt]
        at = data.xaxis[self.trunk_jnt]
        ct = data.subtree_com[self.trunk_child]
        j_trunk = (self.trunk_msub[:, None] * cross_rows(at, ct - r)).T / self.M
        return j_leg, j_trunk

    def torques(self, data: mujoco.MjData, force: np.ndarray, trunk: bool = True, jac=None):
        """Torques (7,) on the stance leg and (3,) on the waist for a CoM force (3,) [N].

        ``jac``: the (leg, trunk) Jacobians of this tick, if already computed.
        """
        j_leg, j_trunk = jac if jac is not None else self.jacobian(data)
        return force @ j_leg, (force @ j_trunk if trunk else np.zeros(3))


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ~20x more on small arrays)."""
    out = np.empty_like(b)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out
