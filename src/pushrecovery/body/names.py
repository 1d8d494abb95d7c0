"""Names of the model's elements, in one place. Controllers resolve them to ids once."""

from __future__ import annotations

SIDES = ("r", "l")

ROOT_BODY = "pelvis"
TRUNK_BODIES = ("pelvis", "abdomen", "thorax", "head")
LEG_BODIES = ("thigh", "shank", "foot")
ARM_BODIES = ("upper_arm", "forearm")

#: The 14 bodies (limbs) of the character, root first.
BODIES = (
    "pelvis",
    "abdomen",
    "thorax",
    "head",
    *(f"{b}_{s}" for s in SIDES for b in LEG_BODIES),
    *(f"{b}_{s}" for s in SIDES for b in ARM_BODIES),
)

FEET = ("foot_r", "foot_l")
FOOT_GEOMS = ("foot_r_geom", "foot_l_geom")
FLOOR_GEOM = "floor"
ROOT_JOINT = "root"
#: Default body that the push acts on (the experiment's pole hits the upper trunk).
PUSH_BODY = "thorax"
#: Bodies above the pelvis whose weight the upper-body gravity compensation carries.
UPPER_BODY = ("abdomen", "thorax", "head", "upper_arm_r", "forearm_r", "upper_arm_l", "forearm_l")


def leg_bodies(side: str) -> tuple[str, ...]:
    """Names of the thigh, shank and foot of ``side`` ('r' or 'l')."""
    return tuple(f"{b}_{side}" for b in LEG_BODIES)
