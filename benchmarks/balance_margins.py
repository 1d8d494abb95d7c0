"""How close to the edge of their support people and the simulation come, per direction.

    python benchmarks/balance_margins.py --rows RUN/trials.csv [--trials PATH]

``--rows``: the ``trials.csv`` of a ``pushrecovery validate`` run (any subset of the
table's trials). Prints Markdown tables:

1. per direction and intensity: trials, the step rates of people and simulation, the
   median minimum time to the BoS boundary (``MinTtb`` against the run's
   ``simulated_min_ttbos_s``) and their ratio, and people's median ``MinDtb`` (the least
   distance to the boundary along the CoM velocity) of the trials where they stood;
2. per direction, for the trials where people stepped: the medians of ``EscapeTtb``,
   ``EscapeDtb`` and ``EscapeMoS`` (the balance measures at the step decision, see the
   data's README) and of ``MaxSpeed`` (the peak CoM speed before the step), next to the
   simulation's peak speed before its step;
3. the simulated 1.70 m / 70 kg body's distance from its CoM to the edge of its support
   in quiet standing, along each push direction (the DtB a push in that direction
   starts from).

The step decision of the simulation (TtBoS < T) and of the reference model (T = 0.5 s on
the measured TtBoS) compare a threshold with these margins: where the simulated margins
are larger than people's for the same push, the threshold that gives people's step rate
is larger too, and it is reached earlier in the motion.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from pushrecovery.balance.support import ray_exit
from pushrecovery.body.character import make_character
from pushrecovery.body.model import BodyConfig
from pushrecovery.control.recovery import RecoveryController
from pushrecovery.data.trials import default_data_dir
from pushrecovery.params import default_params
from pushrecovery.push.push import direction_vector

ANGLES = (0.0, 45.0, 90.0, 135.0, 180.0)


def _float(x: str) -> float:
    try:
        return float(x)
    except ValueError:
        return math.nan


def _median(xs) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.median(xs)) if xs else math.nan


def _table_rows(trials_dir: Path) -> dict[tuple[str, str, str], dict]:
    with open(trials_dir / "trials.csv", newline="") as f:
        return {(r["Pseudo"], r["PushName"], r["SCIndex"]): r for r in csv.DictReader(f, delimiter=";")}


def standing_margins(height: float = 1.70, mass: float = 70.0) -> dict[float, float]:
    """DtB [m] of a body in quiet standing along each push direction [deg]: the distance
    from the CoM to the edge of the soles' hull along the direction the push drives it."""
    ch = make_character(BodyConfig(height, mass))
    d = ch.new_data()
    ctl = RecoveryController(ch, default_params())
    poly = ctl._support(d, {"r": True, "l": True})
    com = d.subtree_com[0][:2]
    return {a: ray_exit(poly, com, direction_vector(a)[:2]) for a in ANGLES}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", required=True, help="trials.csv of a validate run")
    ap.add_argument("--trials", default=None, help="trial table folder (default: ../shared/data/push-trials)")
    a = ap.parse_args()
    data = Path(a.trials) if a.trials else default_data_dir()
    try:
        table = _table_rows(data)
        with open(a.rows, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        print(f"balance_margins: {e}", file=sys.stderr)
        return 2
    for r in rows:
        r["table"] = table[(r["subject"], r["push_name"], r["sc_index"])]

    print(f"{len(rows)} trials of {a.rows}\n")
    print(
        "| angle | intensity | trials | step rate people / sim | MinTtb people / sim (s) | sim / people | people's MinDtb where they stood (m) |"
    )
    print("|---|---|---|---|---|---|---|")
    for ang in ANGLES:
        for i in "LMH":
            rr = [r for r in rows if float(r["angle_deg"]) == ang and r["intensity"] == i]
            if not rr:
                continue
            m = _median(_float(r["measured_min_ttbos_s"]) for r in rr)
            s = _median(_float(r["simulated_min_ttbos_s"]) for r in rr)
            stood = [_float(r["table"]["MinDtb"]) for r in rr if r["measured_step"] == "0"]
            print(
                f"| {ang:g} | {i} | {len(rr)} | {np.mean([r['measured_step'] == '1' for r in rr]):.2f} / "
                f"{np.mean([r['simulated_step'] == '1' for r in rr]):.2f} | {m:.2f} / {s:.2f} | {s / m:.1f} | "
                f"{_median(stood):.3f} |"
            )
    print(
        "\n| angle | people who stepped | EscapeTtb (s) | EscapeDtb (m) | EscapeMoS (m) | MaxSpeed (m/s) | sim: peak speed before its step (m/s), where it stepped |"
    )
    print("|---|---|---|---|---|---|---|")
    for ang in ANGLES:
        rr = [r for r in rows if float(r["angle_deg"]) == ang and r["measured_step"] == "1"]
        if not rr:
            continue
        med = {
            k: _median(_float(r["table"][k]) for r in rr) for k in ("EscapeTtb", "EscapeDtb", "EscapeMoS", "MaxSpeed")
        }
        sim = _median(_float(r["simulated_peak_speed_before_step_m_s"]) for r in rr if r["simulated_step"] == "1")
        print(
            f"| {ang:g} | {len(rr)} | {med['EscapeTtb']:.3f} | {med['EscapeDtb']:.3f} | {med['EscapeMoS']:.3f} | "
            f"{med['MaxSpeed']:.2f} | {sim:.2f} |"
        )
    print("\nSimulated 1.70 m / 70 kg body in quiet standing, DtB along the push direction (m):")
    print(", ".join(f"{ang:g} deg {dtb:.3f}" for ang, dtb in standing_margins().items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
