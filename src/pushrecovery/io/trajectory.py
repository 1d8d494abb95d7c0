"""The trajectory file: one CSV, one row per control tick, units in the column names.

Column names follow ``<quantity>_<axis>_<unit>``: ``time_s``, ``com_x_m``,
``com_vel_y_m_s``, ``push_force_y_N``, ``q_hip_r_flex_rad``, ``torque_knee_l_flex_Nm``,
``foot_r_contact`` (0/1), ``state`` (0 standing, 1 step right, 2 step left, 3 fallen),
then the raw MuJoCo state ``qpos_0..`` and ``qvel_0..`` (enough to replay the run).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from pushrecovery.errors import PushRecoveryError
from pushrecovery.sim.recording import Recording


def write_trajectory(rec: Recording, path: Path) -> None:
    """Write ``rec`` as CSV to ``path``."""
    cols = rec.columns()
    names = list(cols)
    table = np.column_stack([np.asarray(cols[n], float) for n in names])
    with path.open("w", newline="") as fh:
        fh.write(",".join(names) + "\n")
        np.savetxt(fh, table, delimiter=",", fmt="%.10g")


def read_trajectory(path: str | Path) -> dict[str, np.ndarray]:
    """Read a trajectory CSV back as named columns."""
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            header = next(csv.reader(fh))
    except (OSError, StopIteration) as exc:
        raise PushRecoveryError(f"cannot read trajectory {str(p)!r}: {exc}") from None
    data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header):
        raise PushRecoveryError(f"{p}: {data.shape[1]} values per row but {len(header)} column names")
    return {n: data[:, i] for i, n in enumerate(header)}
