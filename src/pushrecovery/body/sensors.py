"""Where each recorded sensor sits in ``data.sensordata``.

The model carries (see :func:`pushrecovery.body.model.build_spec`): per-foot contact
sensors (number of sole-floor contacts and their net force, world axes), the number of
floor contacts of the whole body, the whole-body CoM and its velocity, the sole centres
and the feet's forward axes. Sensors that need the floor are absent without ground.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


def _slice(m: mujoco.MjModel, name: str) -> slice | None:
    try:
        s = m.sensor(name)
    except KeyError:
        return None
    a = int(s.adr[0])
    return slice(a, a + int(s.dim[0]))


@dataclass(frozen=True)
class SensorMap:
    """Slices into ``sensordata`` (``None`` where the sensor is absent)."""

    grf: tuple[slice | None, slice | None]  # right, left: [found, fx, fy, fz]
    floor_contacts: slice | None
    com: slice
    com_vel: slice
    sole_pos: tuple[slice, slice]
    foot_fwd: tuple[slice, slice]

    @classmethod
    def of(cls, m: mujoco.MjModel) -> SensorMap:
        return cls(
            grf=(_slice(m, "grf_r"), _slice(m, "grf_l")),
            floor_contacts=_slice(m, "floor_contacts"),
            com=_slice(m, "com"),
            com_vel=_slice(m, "com_vel"),
            sole_pos=(_slice(m, "sole_pos_r"), _slice(m, "sole_pos_l")),
            foot_fwd=(_slice(m, "foot_fwd_r"), _slice(m, "foot_fwd_l")),
        )

    @property
    def has_ground(self) -> bool:
        return self.floor_contacts is not None

    def non_foot_contacts(self, sd: np.ndarray) -> float:
        """Number of floor contacts of bodies other than the feet."""
        return sd[self.floor_contacts.start] - sd[self.grf[0].start] - sd[self.grf[1].start]
