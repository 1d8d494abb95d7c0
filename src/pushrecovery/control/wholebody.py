"""Virtual forces at the whole-body CoM, supported by a stance foot (paper eqs. 11-12).

The paper applies velocity compensation F_VEL = -a_VEL v_CoM (eq. 11) and CoM driving
F_CoM = a_CoM (x_CoM,desired - x_CoM) (eq. 12) "through the joints from the standing foot
to the head". With the foot held still, the chain is rooted at the foot: a stance-leg
hinge k (whose child body in MuJoCo's pelvis-rooted tree lies toward the foot) turns
everything *except* its child subtree by -dtheta about its axis a_k, and a trunk hinge
turns its child subtree by +dtheta. The CoM Jacobian of that foot-rooted chain is

    stance leg:  J_k = -(M_k'/M) a_k x (c_k' - r_k),   M_k' c_k' = M c - M_k c_k
    trunk:       J_k =  (M_k /M) a_k x (c_k  - r_k)

(M_k, c_k: mass and CoM of the child subtree of hinge k, r_k its anchor, M c = sum of
all). Equivalently J_k = J_com,k - a_k x (c - r_k): the pelvis-rooted CoM Jacobian
(``mj_jacSubtreeCom``) minus the motion of the CoM point carried by the foot (``mj_jac``
of the point c on the foot body), which is how it is computed here (two MuJoCo calls per
tick instead of a few dozen small numpy operations). Note that (J_com - J_foot)^T F, the
pelvis-rooted difference, is not the same: it misses the term a_k x (c - p_foot) that
comes from the foot turning with the joint; a test checks the foot-rooted form against
finite differences with the foot held fixed.

The same machinery carries the body weight on the stance leg(s): F = -M g at the CoM on
the stance-leg hinges only (the trunk's share is the upper-body gravity compensation).
Every output is a joint torque; nothing acts on the free root.
"""

from __future__ import annotations

import mujoco
import numpy as np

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


def com_jacobian(model: mujoco.MjModel, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
    """(3, nv) Jacobian of the whole-body CoM, pelvis-rooted (``mj_jacSubtreeCom`` of the world)."""
    out = np.empty((3, model.nv)) if out is None else out
    mujoco.mj_jacSubtreeCom(model, data, out, 0)
    return out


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
        self.model = model
        self.leg_jnt = np.array(leg)
        self.trunk_jnt = np.array(trunk)
        self.leg_dof = model.jnt_dofadr[self.leg_jnt]
        self.trunk_dof = model.jnt_dofadr[self.trunk_jnt]
        self.leg_idx = np.array([dof_index[int(a)] for a in self.leg_dof])
        self.trunk_idx = np.array([dof_index[int(a)] for a in self.trunk_dof])
        self.foot = model.body(f"foot_{side}").id
        self._jcom = np.empty((3, model.nv))
        self._jfoot = np.empty((3, model.nv))
        self._jdiff = np.empty((3, model.nv))

    def jacobian(self, data: mujoco.MjData, jcom: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(3, 7) stance-leg and (3, 3) trunk columns of the foot-rooted CoM Jacobian.

        ``jcom``: :func:`com_jacobian` of this tick, if already computed (the two stance
        feet of double support share it).
        """
        if jcom is None:
            jcom = com_jacobian(self.model, data, self._jcom)
        mujoco.mj_jac(self.model, data, self._jfoot, None, data.subtree_com[0], self.foot)
        # whole rows, then one gather: cheaper than gathering both operands. The gather
        # gives numpy's column-major layout, as before; a row-major take() would change
        # the last bits of the products with these columns
        np.subtract(jcom, self._jfoot, out=self._jdiff)
        return self._jdiff[:, self.leg_dof], jcom[:, self.trunk_dof]

    def torques(self, data: mujoco.MjData, force: np.ndarray, trunk: bool = True, jac=None):
        """Torques (7,) on the stance leg and (3,) on the waist for a CoM force (3,) [N].

        ``jac``: the (leg, trunk) Jacobians of this tick, if already computed.
        """
        j_leg, j_trunk = jac if jac is not None else self.jacobian(data)
        return force @ j_leg, (force @ j_trunk if trunk else np.zeros(3))
