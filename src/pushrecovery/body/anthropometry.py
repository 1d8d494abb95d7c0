"""Anthropometric tables: segment masses, lengths, centres of mass and inertias.

Source: D. A. Winter, *Biomechanics and Motor Control of Human Movement* (4th ed., 2009),
Table 4.1, for the mass fractions, centre-of-mass positions and radii of gyration, and
the segment lengths and landmark heights as fractions of body height H that Winter gives
in his Fig. 4.1 (after Drillis & Contini). Every number of the body model is a row here;
:mod:`pushrecovery.body.model` only assembles them.

Where Winter is silent (widths and depths of the trunk and limbs, the split of the trunk
between pelvis, abdomen and thorax along the spine), the values are ours and are marked
"chosen"; they are set so that the standing whole-body CoM lies at 0.55-0.57 H, as it does
in adults.

The character faces +y, +x is its right, +z is up (see README "Conventions").
"""

from __future__ import annotations

from dataclasses import dataclass

#: Heights the proportional tables are meant for [m]. Winter's fractions come from
#: adults; outside this range (children, extreme stature) the proportions are wrong.
HEIGHT_RANGE_M = (1.40, 2.10)
#: Body masses accepted [kg] and body-mass index accepted [kg/m^2].
MASS_RANGE_KG = (30.0, 200.0)
BMI_RANGE = (10.0, 60.0)

#: Landmark heights above the floor in upright standing, fractions of H (Winter Fig. 4.1).
SHOULDER_HEIGHT = 0.818
HIP_HEIGHT = 0.530  # greater trochanter ~ hip joint centre
KNEE_HEIGHT = 0.285
ANKLE_HEIGHT = 0.039
#: Spine landmarks (chosen): L4-L5 disc and T12-L1 disc heights, fractions of H.
L4L5_HEIGHT = 0.600
T12L1_HEIGHT = 0.680
#: Widths, fractions of H (Winter): bi-trochanteric hip width and bi-acromial width.
HIP_WIDTH = 0.191
SHOULDER_WIDTH = 0.259


@dataclass(frozen=True)
class Segment:
    """One rigid segment of the body.

    Attributes:
        name: body name in the model (side suffix ``_l``/``_r`` added for paired segments).
        mass: fraction of total body mass [-].
        length: segment length along its long axis, fraction of H [-].
        com: CoM distance from the proximal end, fraction of the segment length [-].
        rg: radius of gyration about the CoM for the transverse axes, fraction of
            the segment length [-]; ``None`` where Winter gives none (box formula used).
        width: extent along x (lateral), fraction of H [-].
        depth: extent along y (antero-posterior), fraction of H [-].
        paired: True for segments that exist on both sides.
    """

    name: str
    mass: float
    length: float
    com: float
    rg: float | None
    width: float
    depth: float
    paired: bool = False


# Trunk segments' proximal end is the upper end (Winter's convention for the trunk),
# limbs' proximal end is the end nearer the trunk. Foot: length is heel-to-toe, the
# "width" is the mediolateral width and the "depth" column holds the foot height.
SEGMENTS: tuple[Segment, ...] = (
    #        name          mass    length                       com    rg     width  depth
    Segment("pelvis", 0.142, L4L5_HEIGHT - HIP_HEIGHT, 0.105, None, HIP_WIDTH, 0.100),
    Segment("abdomen", 0.139, T12L1_HEIGHT - L4L5_HEIGHT, 0.44, None, 0.165, 0.105),
    Segment("thorax", 0.216, SHOULDER_HEIGHT - T12L1_HEIGHT, 0.82, None, 0.160, 0.115),
    Segment("head", 0.081, 0.130, 1.000, 0.495, 0.110, 0.110),
    Segment("upper_arm", 0.028, 0.186, 0.436, 0.322, 0.050, 0.050, paired=True),
    Segment("forearm", 0.022, 0.146 + 0.108, 0.682, 0.468, 0.040, 0.040, paired=True),
    Segment("thigh", 0.100, HIP_HEIGHT - KNEE_HEIGHT, 0.433, 0.323, 0.085, 0.085, paired=True),
    Segment("shank", 0.0465, KNEE_HEIGHT - ANKLE_HEIGHT, 0.433, 0.302, 0.055, 0.055, paired=True),
    Segment("foot", 0.0145, 0.152, 0.50, 0.475, 0.055, ANKLE_HEIGHT, paired=True),
)

#: Fraction of the foot length behind the ankle joint (heel), chosen [-].
HEEL_FRACTION = 0.25
#: Lateral position of the shoulder joint centre, fraction of H: half the bi-acromial
#: width less half an upper-arm width, so the arm's outer face lies on the acromion.
SHOULDER_JOINT_X = SHOULDER_WIDTH / 2 - 0.025
#: Lateral position of the hip joint centre, fraction of H: half the hip width less half
#: a thigh width, so the thigh's outer face lies on the trochanter.
HIP_JOINT_X = HIP_WIDTH / 2 - 0.085 / 2


def segment(name: str) -> Segment:
    """Return the table row named ``name`` (without side suffix)."""
    for s in SEGMENTS:
        if s.name == name:
            return s
    raise KeyError(name)


def mass_fraction_total() -> float:
    """Sum of all mass fractions, paired segments counted twice (1.0 for Winter's table)."""
    return sum(s.mass * (2 if s.paired else 1) for s in SEGMENTS)
