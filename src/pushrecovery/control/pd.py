"""Joint PD control (paper eq. 1) carried by MuJoCo position actuators.

    tau = Kp (theta_d - theta) + Kd (thetadot_d - thetadot) + tau_ff

MuJoCo's position actuator applies ``kp (u - q) - kv qdot`` at every physics step, and
with the ``implicitfast`` integrator its damping is integrated implicitly, so stiff gains
stay stable at a 1 ms step (an explicit Python D term blew up within ~30 steps at these
gains). The control ``u`` is set once per control tick so that the actuator reproduces
eq. 1 exactly, with the feed-forward torques of the Jacobian-transpose terms included::

    u = theta_d + (Kd thetadot_d + tau_ff) / Kp

The actuator's force range then clamps the *total* joint torque to the human limit.
"""

from __future__ import annotations

import mujoco
import numpy as np


def actuator_gains(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(Kp, Kd) of the position actuators, (nu,) each [N·m/rad, N·m·s/rad]."""
    return model.actuator_gainprm[:, 0].copy(), -model.actuator_biasprm[:, 2].copy()


def set_actuator_gains(model: mujoco.MjModel, kp: np.ndarray, kd: np.ndarray) -> None:
    """Write (nu,) gains into the compiled model's position actuators."""
    model.actuator_gainprm[:, 0] = kp
    model.actuator_biasprm[:, 1] = -kp
    model.actuator_biasprm[:, 2] = -kd


def pd_control(
    kp: np.ndarray,
    kd: np.ndarray,
    target: np.ndarray,
    target_vel: np.ndarray | None = None,
    tau_ff: np.ndarray | None = None,
) -> np.ndarray:
    """Actuator controls ``u`` (nu,) that realise eq. 1 plus ``tau_ff`` [N·m]."""
    u = target.copy()
    if target_vel is not None:
        u += kd * target_vel / kp
    if tau_ff is not None:
        u += tau_ff / kp
    return u


class PDControl:
    """:func:`pd_control` with the gain ratios precomputed, writing into ``ctrl`` in place."""

    def __init__(self, kp: np.ndarray, kd: np.ndarray):
        self.inv_kp = 1.0 / kp
        self.kd_over_kp = kd / kp
        self._u = np.zeros_like(kp)

    def write(self, ctrl: np.ndarray, target: np.ndarray, target_vel, tau_ff: np.ndarray) -> None:
        """ctrl[:] = target + (Kd/Kp) target_vel + tau_ff / Kp."""
        u = self._u
        np.multiply(tau_ff, self.inv_kp, out=u)
        u += target
        if target_vel is not None:
            u += self.kd_over_kp * target_vel
        ctrl[:] = u
