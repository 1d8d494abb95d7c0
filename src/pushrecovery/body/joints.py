"""The 11 actuated joints and their 25 degrees of freedom.

Split (the paper's 14 limbs, 11 joints, 25 DoF): 1-DoF knees and elbows; 3-DoF hips,
ankles, shoulders and one trunk joint (the waist, pelvis-abdomen, at L4-L5). The
abdomen-thorax connection and the neck are rigid.

Each 3-DoF joint is three hinges composed in the order flexion (about x), then
abduction / bending (about y), then axial rotation (about z), all in the child body's
frame. Axes are given for the right side; the left side is the mirror image
(x -> -x), under which a rotation axis (ax, ay, az) becomes (ax, -ay, -az), so every
named direction keeps its sign on both sides.

Sign conventions (positive values):
    waist_flex: trunk bends forward;  waist_bend: trunk bends to the right;
    waist_twist: trunk turns to the left (counter-clockwise seen from above);
    hip_flex: thigh swings forward;   hip_abd: thigh moves away from the midline;
    hip_rot: internal rotation;       knee_flex: knee flexion (0 = straight, no
    hyperextension);                  ankle_flex: dorsiflexion (toes up);
    ankle_inv: inversion (sole turns inwards); ankle_rot: toes turn inwards;
    shoulder_flex: arm forward;       shoulder_abd: arm away from the body;
    shoulder_rot: internal rotation;  elbow_flex: elbow flexion.

Ranges of motion [rad] are those of healthy adults (AAOS averages, rounded); torque
limits are fractions of m·g·H [-]. For the hip, knee and ankle flexion/extension they are
Anderson et al. (2007)'s C1 peaks (young men); the others are chosen from the same
order of magnitude of measured maxima.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Dof:
    """One hinge.

    Attributes:
        name: suffix of the hinge name (``hip_r`` + ``_flex`` -> ``hip_r_flex``).
        axis: hinge axis in the child body frame, right side [-].
        range: (lower, upper) joint limit [rad].
        torque: (lower, upper) torque limit as a fraction of m·g·H [-].
    """

    name: str
    axis: tuple[float, float, float]
    range: tuple[float, float]
    torque: tuple[float, float]


@dataclass(frozen=True)
class Joint:
    """A joint: the child body it moves and its hinges, composed in order."""

    name: str
    body: str
    dofs: tuple[Dof, ...]
    paired: bool = False


X, NX, Y, NY, Z = (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)

JOINTS: tuple[Joint, ...] = (
    Joint(
        "waist",
        "abdomen",
        (
            Dof("flex", NX, (-0.50, 1.20), (-0.15, 0.15)),
            Dof("bend", Y, (-0.50, 0.50), (-0.12, 0.12)),
            Dof("twist", Z, (-0.60, 0.60), (-0.06, 0.06)),
        ),
    ),
    Joint(
        "hip",
        "thigh",
        (
            Dof("flex", X, (-0.35, 2.10), (-0.161, 0.113)),
            Dof("abd", NY, (-0.50, 0.80), (-0.10, 0.10)),
            Dof("rot", Z, (-0.70, 0.70), (-0.05, 0.05)),
        ),
        paired=True,
    ),
    Joint("knee", "shank", (Dof("flex", NX, (0.0, 2.40), (-0.163, 0.087)),), paired=True),
    Joint(
        "ankle",
        "foot",
        (
            Dof("flex", X, (-0.87, 0.35), (-0.095, 0.033)),
            Dof("inv", Y, (-0.35, 0.60), (-0.03, 0.03)),
            Dof("rot", Z, (-0.50, 0.50), (-0.02, 0.02)),
        ),
        paired=True,
    ),
    Joint(
        "shoulder",
        "upper_arm",
        (
            Dof("flex", X, (-0.90, 3.00), (-0.06, 0.06)),
            Dof("abd", NY, (-0.30, 3.00), (-0.05, 0.05)),
            Dof("rot", Z, (-1.20, 1.20), (-0.03, 0.03)),
        ),
        paired=True,
    ),
    Joint("elbow", "forearm", (Dof("flex", X, (0.0, 2.50), (-0.04, 0.04)),), paired=True),
)


def mirror_axis(axis: tuple[float, float, float]) -> tuple[float, float, float]:
    """Axis of the left-side hinge for a right-side ``axis`` (reflection x -> -x)."""
    ax, ay, az = axis
    return (ax, -ay, -az)


@dataclass(frozen=True)
class DofInstance:
    """A hinge of the built character (side resolved)."""

    name: str  # e.g. "hip_r_flex"
    joint: str  # e.g. "hip_r"
    body: str  # e.g. "thigh_r"
    axis: tuple[float, float, float]
    range: tuple[float, float]
    torque: tuple[float, float]


def dof_instances() -> tuple[DofInstance, ...]:
    """All 25 hinges in model order (waist, then right and left leg, then arms)."""
    out: list[DofInstance] = []
    by_name = {j.name: j for j in JOINTS}
    order = [("waist", None)]
    order += [(j, s) for s in ("r", "l") for j in ("hip", "knee", "ankle")]
    order += [(j, s) for s in ("r", "l") for j in ("shoulder", "elbow")]
    for jname, side in order:
        j = by_name[jname]
        full = jname if side is None else f"{jname}_{side}"
        body = j.body if side is None else f"{j.body}_{side}"
        for d in j.dofs:
            axis = d.axis if side != "l" else mirror_axis(d.axis)
            out.append(DofInstance(f"{full}_{d.name}", full, body, axis, d.range, d.torque))
    return tuple(out)


DOFS = dof_instances()
DOF_NAMES = tuple(d.name for d in DOFS)
JOINT_NAMES = tuple(dict.fromkeys(d.joint for d in DOFS))
N_DOF = len(DOFS)
assert N_DOF == 25 and len(JOINT_NAMES) == 11


def joint_ranges() -> np.ndarray:
    """(25, 2) joint limits [rad] in model order."""
    return np.array([d.range for d in DOFS])
