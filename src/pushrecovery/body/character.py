"""A compiled character: the MuJoCo model plus the ids the controllers need.

Controllers and readouts hold integer ids and index arrays resolved here once, never
names (names live in :mod:`pushrecovery.body.names`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from pushrecovery.body import anthropometry as A
from pushrecovery.body import names
from pushrecovery.body.joints import DOF_NAMES, DOFS
from pushrecovery.body.model import BodyConfig, PhysicsConfig, build_model, standing_qpos
from pushrecovery.errors import check_instance


@dataclass
class Character:
    """The model and its index maps. Build one with :func:`make_character`.

    Attributes:
        model: compiled model.
        body: size and contact options it was built from.
        physics: engine options.
        qadr: (25,) qpos address of each hinge, DOFS order.
        dadr: (25,) qvel/dof address of each hinge, DOFS order.
        jnt: (25,) joint id of each hinge.
        dof_body: (25,) id of the body each hinge moves.
        foot_bodies: (2,) body ids of the right and left feet.
        foot_geoms: (2,) geom ids of the soles.
        floor_geom: geom id of the floor, -1 without ground.
        com_height: whole-body CoM height in the standing pose [m].
        leg_length: hip-joint height in the standing pose, l of eq. 2 [m].
        kp0, kd0: (25,) PD gains of the compiled model's actuators (a controller changes
            the model's; a standing controller puts these back).
    """

    model: mujoco.MjModel
    body: BodyConfig
    physics: PhysicsConfig
    qadr: np.ndarray = field(init=False)
    dadr: np.ndarray = field(init=False)
    jnt: np.ndarray = field(init=False)
    dof_body: np.ndarray = field(init=False)
    foot_bodies: np.ndarray = field(init=False)
    foot_geoms: np.ndarray = field(init=False)
    floor_geom: int = field(init=False)
    com_height: float = field(init=False)
    leg_length: float = field(init=False)
    qpos_stand: np.ndarray = field(init=False)
    kp0: np.ndarray = field(init=False)
    kd0: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        m = self.model
        self.jnt = np.array([m.joint(n).id for n in DOF_NAMES])
        self.qadr = m.jnt_qposadr[self.jnt].copy()
        self.dadr = m.jnt_dofadr[self.jnt].copy()
        self.dof_body = m.jnt_bodyid[self.jnt].copy()
        act = np.array([m.actuator(n).id for n in DOF_NAMES])
        assert (act == np.arange(len(DOFS))).all(), "actuators must follow DOFS order"
        self.foot_bodies = np.array([m.body(n).id for n in names.FEET])
        self.foot_geoms = np.array([m.geom(n).id for n in names.FOOT_GEOMS])
        self.kp0 = m.actuator_gainprm[:, 0].copy()  # as control.pd.actuator_gains reads them
        self.kd0 = -m.actuator_biasprm[:, 2].copy()
        try:
            self.floor_geom = m.geom(names.FLOOR_GEOM).id
        except KeyError:
            self.floor_geom = -1
        self.qpos_stand = standing_qpos(m)
        d = mujoco.MjData(m)
        d.qpos[:] = self.qpos_stand
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        self.com_height = float(d.subtree_com[0][2])
        self.leg_length = A.HIP_HEIGHT * self.body.height

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return float(self.model.body_subtreemass[0])

    def body_id(self, name: str) -> int:
        """Id of body ``name``; a :class:`PushRecoveryError` lists the valid names."""
        from pushrecovery.errors import check_choice

        check_choice("body", name, names.BODIES)
        return self.model.body(name).id

    def new_data(self) -> mujoco.MjData:
        """MjData in the standing pose, at rest, kinematics computed."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = self.qpos_stand
        d.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, d)
        return d


def make_character(
    body: BodyConfig | None = None,
    physics: PhysicsConfig | None = None,
    kp: np.ndarray | None = None,
    kd: np.ndarray | None = None,
) -> Character:
    """Build and compile a character."""
    if body is not None:
        check_instance("make_character's body", body, BodyConfig)
    if physics is not None:
        check_instance("make_character's physics", physics, PhysicsConfig)
    body = body or BodyConfig()
    physics = physics or PhysicsConfig()
    return Character(build_model(body, physics, kp, kd), body, physics)
