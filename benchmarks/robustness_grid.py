"""How the controller fares over bodies and pushes around and beyond the human range.

    python benchmarks/robustness_grid.py [--out runs/robustness] [--workers 2] [--params FILE]
                                         [--sim-duration 8]

Writes the pushes table of a grid, 5 directions (0, 45, 90, 135, 180 deg) x 8 peak forces
(60, 80, 90, 100, 110, 120, 140, 160 N) x 3 durations (0.5, 0.75, 1.0 s) x 5 bodies
(1.55 m x 50 / 100 kg, 1.70 m x 70 kg, 1.95 m x 50 / 100 kg), 600 triangular pushes, runs
it with ``pushrecovery batch`` (so an interrupted run resumes) and prints one Markdown
table: per push duration and in all, how many runs stood, stepped and fell, how many
were still moving at the end, and how many took a step more than 3 s after the push onset
(4 s into the run).
The session-23 grid of BENCHMARKS.md, from the repository (that one ran each push for the
full 8 s; the batch stops a run 1 s after the body has come to rest).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
import time
from pathlib import Path

from pushrecovery.analysis.batch import batch_spec, read_batch, run_batch
from pushrecovery.cli import params_argument
from pushrecovery.errors import PushRecoveryError

ANGLES = (0.0, 45.0, 90.0, 135.0, 180.0)
FORCES = (60.0, 80.0, 90.0, 100.0, 110.0, 120.0, 140.0, 160.0)
DURATIONS = (0.5, 0.75, 1.0)
BODIES = ((1.55, 50.0), (1.55, 100.0), (1.70, 70.0), (1.95, 50.0), (1.95, 100.0))
#: a run's last step is "late" if it lifts off more than this after the push onset [s]
#: (after 4 s of the run: the body had recovered and set off again)
LATE_S = 3.0


def write_grid(path: Path) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["height", "mass", "force", "duration", "angle"])
        for d, a, f, (h, m) in itertools.product(DURATIONS, ANGLES, FORCES, BODIES):
            w.writerow([h, m, f, d, a])


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/robustness")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--params", default=None)
    ap.add_argument("--sim-duration", type=float, default=8.0)
    a = ap.parse_args(argv)
    out = Path(a.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        table = out / "pushes.csv"
        write_grid(table)
        spec = batch_spec(table, params_argument(a.params), sim_duration=a.sim_duration)
        t0 = time.perf_counter()
        rows = read_batch(run_batch(spec, out, workers=a.workers, progress=False))
    except PushRecoveryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    print("| push duration | runs | stood | stepped | fell | not at rest | late steps |")
    print("|---|---|---|---|---|---|---|")
    for d in (*DURATIONS, None):
        sel = [r for r in rows if d is None or float(r["duration"]) == d]
        n = {k: sum(r["outcome"] == k for r in sel) for k in ("stood", "stepped", "fell")}
        moving = sum(r["outcome"] != "fell" and r["time_to_rest_s"] == "" for r in sel)
        late = sum(
            r["outcome"] != "fell" and r["last_step_onset_s"] != "" and float(r["last_step_onset_s"]) > LATE_S
            for r in sel
        )
        label = "all" if d is None else f"{d:g} s"
        print(f"| {label} | {len(sel)} | {n['stood']} | {n['stepped']} | {n['fell']} | {moving} | {late} |")
    print(f"\nwall {wall:.0f} s with {a.workers} workers; rows in {out / 'batch.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
