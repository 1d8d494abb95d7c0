"""Time series recorded at every control tick, preallocated, plus their tabular form."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pushrecovery.body.joints import DOF_NAMES, N_DOF
from pushrecovery.body.names import FEET


@dataclass
class Recording:
    """Arrays of length n (ticks). Units: s, m, m/s, rad, rad/s, N, N·m.

    ``extras`` holds controller scalars (balance measures etc.) by name.
    """

    time: np.ndarray  # (n,)
    qpos: np.ndarray  # (n, nq)
    qvel: np.ndarray  # (n, nv)
    com: np.ndarray  # (n, 3)
    com_vel: np.ndarray  # (n, 3)
    xcom: np.ndarray  # (n, 2)
    angle: np.ndarray  # (n, 25) joint angles, DOFS order
    target: np.ndarray  # (n, 25) PD targets
    # (n, 25) applied actuator torques (after limits), mean over the tick's physics steps
    # (the run's last tick, and a tick the run stopped at: its first step's, the rest unsimulated)
    torque: np.ndarray
    push_force: np.ndarray  # (n, 3) push force applied over the tick
    foot_pos: np.ndarray  # (n, 2, 3) sole centre of right, left foot
    foot_yaw: np.ndarray  # (n, 2) foot heading about z [rad]
    foot_contact: np.ndarray  # (n, 2) bool: sole touches the floor at the tick's first physics step (grf: tick mean)
    grf: np.ndarray  # (n, 2, 3) ground reaction force on each foot, world axes [N], mean over the tick
    state: np.ndarray  # (n,) int locomotion state
    # (n, nsensordata) raw MuJoCo sensor values at the tick's first physics step (the feet's forces: tick means)
    sensordata: np.ndarray
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    n: int = 0

    @classmethod
    def allocate(cls, n: int, nq: int, nv: int, nsensor: int = 7) -> Recording:
        z = np.zeros
        return cls(
            time=z(n),
            qpos=z((n, nq)),
            qvel=z((n, nv)),
            com=z((n, 3)),
            com_vel=z((n, 3)),
            xcom=z((n, 2)),
            angle=z((n, N_DOF)),
            target=z((n, N_DOF)),
            torque=z((n, N_DOF)),
            push_force=z((n, 3)),
            foot_pos=z((n, 2, 3)),
            foot_yaw=z((n, 2)),
            foot_contact=np.zeros((n, 2), bool),
            grf=z((n, 2, 3)),
            state=np.zeros(n, int),
            sensordata=z((n, nsensor)),
        )

    def trim(self) -> Recording:
        """A copy holding only the ticks written."""
        k = self.n
        out = {name: getattr(self, name)[:k].copy() for name in _ARRAYS}
        return Recording(**out, extras={a: v[:k].copy() for a, v in self.extras.items()}, n=k)

    @property
    def dt(self) -> float:
        """Recording period [s]."""
        return float(self.time[1] - self.time[0]) if self.n > 1 else 0.0

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns with units in the names (the trajectory file's layout)."""
        c: dict[str, np.ndarray] = {"time_s": self.time}
        for i, a in enumerate("xyz"):
            c[f"com_{a}_m"] = self.com[:, i]
        for i, a in enumerate("xyz"):
            c[f"com_vel_{a}_m_s"] = self.com_vel[:, i]
        c["xcom_x_m"], c["xcom_y_m"] = self.xcom[:, 0], self.xcom[:, 1]
        for i, a in enumerate("xyz"):
            c[f"push_force_{a}_N"] = self.push_force[:, i]
        c["state"] = self.state.astype(float)
        for f, foot in enumerate(FEET):
            for i, a in enumerate("xyz"):
                c[f"{foot}_{a}_m"] = self.foot_pos[:, f, i]
            c[f"{foot}_yaw_rad"] = self.foot_yaw[:, f]
            c[f"{foot}_contact"] = self.foot_contact[:, f].astype(float)
            for i, a in enumerate("xyz"):
                c[f"{foot}_grf_{a}_N"] = self.grf[:, f, i]
        for j, name in enumerate(DOF_NAMES):
            c[f"q_{name}_rad"] = self.angle[:, j]
        for j, name in enumerate(DOF_NAMES):
            c[f"target_{name}_rad"] = self.target[:, j]
        for j, name in enumerate(DOF_NAMES):
            c[f"torque_{name}_Nm"] = self.torque[:, j]
        for name, v in self.extras.items():
            c[name] = v
        for i in range(self.qpos.shape[1]):
            c[f"qpos_{i}"] = self.qpos[:, i]
        for i in range(self.qvel.shape[1]):
            c[f"qvel_{i}"] = self.qvel[:, i]
        return c


_ARRAYS = (
    "time",
    "qpos",
    "qvel",
    "com",
    "com_vel",
    "xcom",
    "angle",
    "target",
    "torque",
    "push_force",
    "foot_pos",
    "foot_yaw",
    "foot_contact",
    "grf",
    "state",
    "sensordata",
)
