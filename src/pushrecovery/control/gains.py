"""Joint PD gains: one (Kp, Kd) pair per joint, shared by all its DoFs (paper eq. 1).

Gains are data rows for a reference body (70 kg, 1.75 m) and scale with the body:
the gravity torque a joint resists grows as m·g·H, so Kp ∝ m·H; segment inertias grow
as m·H², so keeping the damping ratio Kd / (2·sqrt(Kp·I)) constant needs Kd ∝ m·H^1.5.

The reference values are our starting values, chosen so that the character stands
quietly under PD plus gravity compensation; the calibration issue fits them (the
reference implementation's calibrated set is listed in shared/REFERENCE-FACTS.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pushrecovery.body.joints import DOFS

REF_MASS = 70.0  #: [kg]
REF_HEIGHT = 1.75  #: [m]


@dataclass(frozen=True)
class GainRow:
    """Gains of one joint kind at the reference body [N·m/rad, N·m·s/rad]."""

    joint: str
    kp: float
    kd: float


GAINS: tuple[GainRow, ...] = (
    GainRow("waist", 700.0, 80.0),
    GainRow("hip", 700.0, 80.0),
    GainRow("knee", 900.0, 80.0),
    GainRow("ankle", 800.0, 150.0),
    GainRow("shoulder", 60.0, 6.0),
    GainRow("elbow", 30.0, 3.0),
)


def joint_kind(joint: str) -> str:
    """'hip_r' -> 'hip'; 'waist' -> 'waist'."""
    return joint[:-2] if joint[-2:] in ("_r", "_l") else joint


def gain_scale(mass: float, height: float) -> tuple[float, float]:
    """Multipliers (for Kp, for Kd) from the reference body to (mass [kg], height [m])."""
    sm, sh = mass / REF_MASS, height / REF_HEIGHT
    return sm * sh, sm * sh**1.5


def gains_for(rows: tuple[GainRow, ...] | dict[str, tuple[float, float]], mass: float, height: float):
    """(25,) Kp and Kd arrays in DOFS order for a body of ``mass`` and ``height``."""
    table = {r.joint: (r.kp, r.kd) for r in rows} if not isinstance(rows, dict) else rows
    skp, skd = gain_scale(mass, height)
    kp = np.array([table[joint_kind(d.joint)][0] for d in DOFS]) * skp
    kd = np.array([table[joint_kind(d.joint)][1] for d in DOFS]) * skd
    return kp, kd


def default_gains(body) -> tuple[np.ndarray, np.ndarray]:
    """Default (Kp, Kd), (25,) each, for a :class:`~pushrecovery.body.model.BodyConfig`."""
    return gains_for(GAINS, body.mass, body.height)
