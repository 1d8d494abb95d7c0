"""Whole-body readouts over (model, data) and the extrapolated centre of mass.

    XCoM = x_CoM + xdot_CoM / omega_0,   omega_0 = sqrt(g / l)      (paper eq. 2)

with l the leg length (Hof et al. 2005). Positions [m], velocities [m/s].
"""

from __future__ import annotations

import math

import mujoco
import numpy as np


def com_position(data: mujoco.MjData) -> np.ndarray:
    """(3,) whole-body CoM [m] (``subtree_com`` of the world body, set by mj_comPos)."""
    return data.subtree_com[0].copy()


def com_velocity(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(3,) whole-body CoM velocity [m/s] (runs ``mj_subtreeVel``)."""
    mujoco.mj_subtreeVel(model, data)
    return data.subtree_linvel[0].copy()


def omega0(leg_length: float, g: float = 9.81) -> float:
    """Eigenfrequency of the inverted pendulum sqrt(g / l) [1/s]; ``leg_length`` l [m] and
    ``g`` [m/s²] finite and > 0."""
    from pushrecovery.errors import check_range, check_real

    lo = check_range("leg length", check_real("leg length", leg_length), 0.0, None, unit="m", lo_open=True)
    return math.sqrt(check_range("g", check_real("g", g), 0.0, None, unit="m/s²", lo_open=True) / lo)


def xcom(com: np.ndarray, com_vel: np.ndarray, leg_length: float, g: float = 9.81) -> np.ndarray:
    """Horizontal XCoM (..., 2) [m] from CoM (..., >=2) [m] and velocity (..., >=2) [m/s]."""
    return np.asarray(com)[..., :2] + np.asarray(com_vel)[..., :2] / omega0(leg_length, g)
