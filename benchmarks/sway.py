"""How far the body sways before it steps, people against the simulation, by direction.

    python benchmarks/sway.py runs/validation_s8/trials.csv

Reads the ``trials.csv`` of a ``pushrecovery validate`` run (session 8 or later) and prints
:func:`pushrecovery.analysis.validate.sway_table` as Markdown (``validate`` writes the same
table into ``validation.json`` and ``report.md``): for each push direction and intensity,
the medians over the trials where the person stood of the peak CoM speed before the step
and of the least time to the BoS boundary, with the step rates of people and simulation.
"""

from __future__ import annotations

import csv
import sys

from pushrecovery.analysis.validate import sway_markdown, sway_table

NEED = {"angle_deg", "intensity", "measured_step", "simulated_step", "simulated_min_ttbos_s"}


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python benchmarks/sway.py TRIALS_CSV", file=sys.stderr)
        return 2
    try:
        with open(argv[0], newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        print(f"error: cannot read {argv[0]!r}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    if not rows or not NEED <= rows[0].keys():
        print(f"error: {argv[0]}: not a trials.csv of pushrecovery validate (session 8 or later)", file=sys.stderr)
        return 2
    print("\n".join(sway_markdown(sway_table(rows))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
