"""The paper-budget calibration, timed against the host's raw ``mj_step`` speed.

    python benchmarks/calibration_budget.py --out runs/cal_budget [--optimizer cma] [--trials PATH]
        [--reference-rate STEPS_PER_S]

Runs ``pushrecovery calibrate --particles 20 --iters 50 --max-trials 10 --seed 0
--workers 2`` (the paper's budget: 20 particles x 50 iterations x 10 trials) in a
subprocess, and measures, right before and right after it on one core, the raw
``mj_step`` rate of the 1.70 m / 70 kg character (zero controls from quiet standing, as
``bench_loop.py``). Prints the wall and CPU time of the calibration, the two raw rates,
and the calibration's cost in raw steps, N = wall x (mean raw rate): the number of raw
``mj_step`` calls one core makes in the same time. It assumes that the calibration slows
down with the host as raw stepping does, and that the host's speed at the two ends stands
for the whole run; when the two rates differ much, the host changed speed during the run
and N is rough (session 12 measured 20,230 before and 34,105 after). From it, the raw rate a host needs for the
calibration to finish within the 30 min target (N / 1800 s), and with
``--reference-rate R`` the wall time projected to a host of R raw steps/s (N / R).

The same code on this host has taken 14 to 36 min for this budget (BENCHMARKS.md): the
host's speed per CPU-second moves by up to 2x between sessions and by a quarter within
minutes, so the wall time alone does not say whether the code got faster. The result
(cost, parameters) is the same for the same code and seed, whatever the host's speed.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

from bench_loop import raw_rate

from pushrecovery.body.character import make_character
from pushrecovery.body.model import BodyConfig


def host_rate(n_steps: int = 20000, repeats: int = 3) -> float:
    """Median raw ``mj_step`` rate [steps/s] of the 1.70 m / 70 kg character, one core."""
    ch = make_character(BodyConfig())
    raw_rate(ch, 2000)  # warm up
    return statistics.median(raw_rate(ch, n_steps) for _ in range(repeats))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="calibration output folder (must not exist)")
    ap.add_argument("--optimizer", default=None, help="pso or cma (default: calibrate's default)")
    ap.add_argument("--trials", default=None, help="trial table folder (default: calibrate's default)")
    ap.add_argument("--reference-rate", type=float, default=None, help="raw steps/s of a host to project to")
    a = ap.parse_args(argv)
    out = Path(a.out)
    if out.exists():
        print(f"benchmark: --out {out} exists: give a new folder", file=sys.stderr)
        return 2
    if a.reference_rate is not None and not a.reference_rate > 0:
        print(f"benchmark: --reference-rate {a.reference_rate}: must be > 0 steps/s", file=sys.stderr)
        return 2
    cmd = [sys.executable, "-m", "pushrecovery", "calibrate", "--particles", "20", "--iters", "50"]
    cmd += ["--max-trials", "10", "--seed", "0", "--workers", "2", "--out", str(out), "--quiet"]
    if a.optimizer:
        cmd += ["--optimizer", a.optimizer]
    if a.trials:
        cmd += ["--trials", a.trials]
    before = host_rate()
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, check=False)
    wall = time.perf_counter() - t0
    after = host_rate()
    if proc.returncode != 0:
        print(f"benchmark: calibrate exited with status {proc.returncode}", file=sys.stderr)
        return proc.returncode
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    doc = json.loads((out / "calibration.json").read_text())
    rate = 0.5 * (before + after)
    n_raw = wall * rate
    print(f"calibrate: {' '.join(cmd[1:])}")
    print(f"wall {wall / 60:.2f} min, user CPU {use.ru_utime / 60:.2f} min, system {use.ru_stime / 60:.2f} min")
    print(f"raw mj_step rate before / after: {before:,.0f} / {after:,.0f} steps/s (one core)")
    print(f"cost in raw steps: {n_raw / 1e6:.1f} million; within 30 min at a raw rate >= {n_raw / 1800:,.0f} steps/s")
    if a.reference_rate is not None:
        print(f"projected to a host of {a.reference_rate:,.0f} raw steps/s: {n_raw / a.reference_rate / 60:.2f} min")
    print(f"result: optimizer {doc['optimizer']}, cost {doc['cost']!r}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
