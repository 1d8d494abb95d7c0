"""Jacobian-transpose torques (paper eqs. 8-9): a virtual force realised by joints.

A force F [N] at a point p is produced by the joint torques tau_k = J_k^T F, with
J_k = d p / d theta_k (eq. 8-9). Which joints take part is the choice that makes it
"internal": in the tree rooted at the pelvis,

* a limb's own weight is carried by the joints between the limb and the pelvis (its
  ancestors), which is exactly ``J_p^T F`` restricted to those hinges;
* a force at the whole-body CoM supported by a stance foot is carried by the joints on
  the path foot -> pelvis -> point: tau = (J_p - J_foot)^T F restricted to those hinges
  (MuJoCo's Jacobians are 3 x nv in world axes, and J_p - J_foot is the Jacobian of p
  seen from the foot; :class:`pushrecovery.control.wholebody.FootRootedChain`).

Nothing is ever written on the free root's 6 DoFs.
"""

from __future__ import annotations

import mujoco
import numpy as np


def point_jacobian(model: mujoco.MjModel, data: mujoco.MjData, body: int, point: np.ndarray) -> np.ndarray:
    """(3, nv) translational Jacobian of world ``point`` [m] fixed to ``body``."""
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jac(model, data, jacp, None, point, body)
    return jacp


def com_jacobian(model: mujoco.MjModel, data: mujoco.MjData, body: int = 0) -> np.ndarray:
    """(3, nv) Jacobian of the CoM of the subtree of ``body`` (0: whole body)."""
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSubtreeCom(model, data, jacp, body)
    return jacp


def chain_dofs(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Dof addresses of the hinges between ``body`` and the root (free joint excluded)."""
    out = []
    b = body
    while b > 0:
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                out.append(model.jnt_dofadr[j])
        b = model.body_parentid[b]
    return np.array(sorted(out), dtype=int)


def transpose_torques(jac: np.ndarray, force: np.ndarray, dofs: np.ndarray, nv: int) -> np.ndarray:
    """(nv,) generalized force tau = J^T F on ``dofs`` only, zero elsewhere."""
    tau = np.zeros(nv)
    tau[dofs] = jac[:, dofs].T @ force
    return tau
