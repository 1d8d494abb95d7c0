"""A population under pushes: who steps and who falls, by body size (a ``batch`` example).

    python benchmarks/population.py [--people 300] [--seed 0] [--out runs/population] [--workers 2]

Draws ``--people`` adults (height ~ N(1.70 m, 0.09 m), BMI ~ N(24, 3.5) kg/m², both cut
to the character's ranges), gives each one triangular push of 0.75 s from a direction
drawn from 0 / 45 / 90 / 135 / 180 deg with a peak force drawn uniformly from 60-160 N
(the trials' range and beyond), writes the table, runs it with ``pushrecovery batch`` and
prints one Markdown table: the share of people who stood, stepped and fell per height
and per mass tercile and per direction. Made-up people, not measured ones: an example of
what a crowd study does with the simulator, and a check that it runs at that scale.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from pushrecovery.analysis.batch import batch_spec, read_batch, run_batch
from pushrecovery.body import anthropometry as A
from pushrecovery.errors import PushRecoveryError

ANGLES = (0.0, 45.0, 90.0, 135.0, 180.0)


def draw_people(n: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < n:
        h = float(rng.normal(1.70, 0.09))
        m = float(rng.normal(24.0, 3.5)) * h * h
        if not (A.HEIGHT_RANGE_M[0] <= h <= A.HEIGHT_RANGE_M[1] and A.MASS_RANGE_KG[0] <= m <= A.MASS_RANGE_KG[1]):
            continue
        rows.append(
            {
                "id": f"p{len(rows):04d}",
                "height": f"{h:.3f}",
                "mass": f"{m:.1f}",
                "force": f"{rng.uniform(60.0, 160.0):.1f}",
                "duration": "0.75",
                "angle": f"{rng.choice(ANGLES):g}",
            }
        )
    return rows


def shares(rows: list[dict]) -> str:
    n = len(rows)
    parts = [sum(r["outcome"] == k for r in rows) / n for k in ("stood", "stepped", "fell")]
    return f"{n} | " + " | ".join(f"{p:.2f}" for p in parts)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--people", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/population")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    out = Path(a.out)
    try:
        if a.people < 1:
            raise PushRecoveryError(f"--people {a.people}: must be at least 1")
        out.mkdir(parents=True, exist_ok=True)
        table = out / "pushes.csv"
        people = draw_people(a.people, a.seed)
        with table.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(people[0]))
            w.writeheader()
            w.writerows(people)
        t0 = time.perf_counter()
        rows = read_batch(run_batch(batch_spec(table), out, workers=a.workers, progress=False))
    except PushRecoveryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    print("| group | people | stood | stepped | fell |")
    print("|---|---|---|---|---|")
    print(f"| all | {shares(rows)} |")
    for key, unit in (("height", "m"), ("mass", "kg")):
        x = np.array([float(r[key]) for r in rows])
        cuts = np.quantile(x, [1 / 3, 2 / 3])
        bins = np.digitize(x, cuts)
        for b in range(3):
            sel = [r for r, k in zip(rows, bins, strict=True) if k == b]
            lo, hi = x[bins == b].min(), x[bins == b].max()
            print(f"| {key} {lo:.2f}-{hi:.2f} {unit} | {shares(sel)} |")
    for ang in ANGLES:
        sel = [r for r in rows if float(r["angle"]) == ang]
        if sel:
            print(f"| push from {ang:g} deg | {shares(sel)} |")
    force = np.array([float(r["force"]) for r in rows])
    for lo, hi in ((60, 100), (100, 130), (130, 160)):
        sel = [r for r, f in zip(rows, force, strict=True) if lo <= f < hi or (hi == 160 and f == 160)]
        if sel:
            print(f"| peak force {lo}-{hi} N | {shares(sel)} |")
    print(f"\n{len(rows)} runs in {wall:.0f} s with {a.workers} workers; rows in {out / 'batch.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
