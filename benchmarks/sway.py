"""How far the body sways before it steps, people against the simulation, by direction.

    python benchmarks/sway.py runs/validation_s8/trials.csv

Reads the ``trials.csv`` of a ``pushrecovery validate`` run and prints, for each push
direction and intensity, the medians over the trials where the **person stood** of the
peak CoM speed before the step (the table's ``MaxSpeed``; the simulation's
``peak_com_speed_before_step_m_s``) and of the least time to the BoS boundary
(``MinTtb``; ``min_ttbos_before_step_s``), with the step rates of people and simulation
over all trials of the cell. A body that resists a push more than people sways less: lower
speed, longer TtBoS, and it needs a higher step threshold T to step as often as they do.
"""

from __future__ import annotations

import csv
import sys
from statistics import median

from pushrecovery.errors import PushRecoveryError


def _rows(path: str) -> list[dict]:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise PushRecoveryError(f"cannot read {path!r}: {exc.strerror or exc}") from None
    need = {"angle_deg", "intensity", "measured_step", "simulated_step", "simulated_min_ttbos_s"}
    if not rows or not need <= rows[0].keys():
        raise PushRecoveryError(f"{path}: not a trials.csv of pushrecovery validate (session 8 or later)")
    return rows


def _med(rows: list[dict], col: str) -> str:
    vals = [float(r[col]) for r in rows if r[col] != ""]
    return f"{median(vals):.3f}" if vals else "n/a"


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    try:
        rows = _rows(argv[0])
    except PushRecoveryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print("| angle | intensity | n | step rate people / sim | n stood | speed before the step [m/s] people / sim"
          " | least TtBoS [s] people / sim |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    angles = sorted({float(r["angle_deg"]) for r in rows})
    for a in angles:
        for intensity in "LMH":
            cell = [r for r in rows if float(r["angle_deg"]) == a and r["intensity"] == intensity]
            if not cell:
                continue
            stood = [r for r in cell if r["measured_step"] == "0"]
            rate_m = sum(r["measured_step"] == "1" for r in cell) / len(cell)
            rate_s = sum(r["simulated_step"] == "1" for r in cell) / len(cell)
            print(
                f"| {a:g} | {intensity} | {len(cell)} | {rate_m:.2f} / {rate_s:.2f} | {len(stood)} |"
                f" {_med(stood, 'measured_peak_speed_before_step_m_s')} / {_med(stood, 'simulated_peak_speed_before_step_m_s')} |"
                f" {_med(stood, 'measured_min_ttbos_s')} / {_med(stood, 'simulated_min_ttbos_s')} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
