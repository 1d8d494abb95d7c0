"""What every controller gives the simulation loop once per control tick."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Locomotion states (paper Fig. 4), recorded as integers.
STANDING, STEP_RIGHT, STEP_LEFT, FALLEN = 0, 1, 2, 3
STATE_NAMES = {STANDING: "standing", STEP_RIGHT: "step_right", STEP_LEFT: "step_left", FALLEN: "fallen"}


@dataclass
class Command:
    """Joint-level command of one control tick, (25,) arrays in DOFS order.

    Attributes:
        target: PD target angles theta_d [rad].
        target_vel: PD target velocities thetadot_d [rad/s], or None for zero.
        tau_ff: feed-forward joint torques (Jacobian-transpose terms) [N·m].
        state: locomotion state (STANDING, STEP_RIGHT, STEP_LEFT, FALLEN).
        kp, kd: when not None, the actuator gains to use from this tick on (the stance
            and swing gain sets) [N·m/rad, N·m·s/rad].
    """

    target: np.ndarray
    target_vel: np.ndarray | None
    tau_ff: np.ndarray
    state: int = STANDING
    kp: np.ndarray | None = None  # new (25,) actuator gains from this tick on, or None
    kd: np.ndarray | None = None


class Controller:
    """Base class: ``reset`` once per run, then ``control`` once per tick.

    ``perceives_com``: whether the controller estimates the CoM state, so that a run's
    sensory noise (:mod:`pushrecovery.sim.variability`) can act on it; the simulation
    then sets ``perception`` (an object with ``apply(com, vel)``) before the run.
    """

    perceives_com = False
    perception = None

    def reset(self, data) -> None:  # pragma: no cover - default does nothing
        """Prepare for a run starting from ``data``."""

    def control(self, data, t: float) -> Command:
        """Command for the state in ``data`` (kinematics of the current step) at time t [s]."""
        raise NotImplementedError

    def extras(self) -> dict[str, float]:
        """Scalars to record this tick (e.g. balance measures); empty by default."""
        return {}
