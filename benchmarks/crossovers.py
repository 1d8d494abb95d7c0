"""Crossover steps on the trials: how often the body falls when it crosses over.

    python benchmarks/crossovers.py [--crossover-speed V] [--intensity H] [--workers 2] [--trials PATH]

Simulates the side and oblique trials (0, 45, 135 and 180 deg) of one intensity with the
shipped parameters, ``crossover_speed`` replaced by V (default 0.05 m/s: every lateral
step a crossover), and prints one Markdown row: trials, falls, runs not at rest, trials
where both people and simulation stepped, how many of those the simulation began with a
crossover, the step-type agreement with the people's ``CrossoverIndex`` there, and the
mean error of the whole-trial peak CoM speed there (simulated - measured).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from pushrecovery.analysis.validate import run_validation, summarize
from pushrecovery.data.trials import load_trials
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import default_params

LATERAL = (0.0, 45.0, 135.0, 180.0)


def row_figures(results: list[dict], params) -> dict:
    """The printed figures of one run: falls, runs not at rest, the trials where both
    stepped and the step-type agreement there as ``validate`` summarises them, plus how
    many of those began with a crossover and the mean peak-speed error there."""
    s = summarize(results, params)
    both = [r["row"] for r in results if r["row"]["measured_step"] and r["row"]["simulated_step"]]
    peak = [r for r in both if r["measured_peak_speed_m_s"] != ""]
    bias = (
        sum(r["simulated_peak_speed_m_s"] - r["measured_peak_speed_m_s"] for r in peak) / len(peak)
        if peak
        else float("nan")
    )
    return {
        "n": s["n_trials"],
        "fell": s["falls"],
        "not_rest": s["not_at_rest"],
        "both": s["crossover_agreement_n"],
        "crossed": sum(r["simulated_step_type"] == "crossover" for r in both),
        "agree": s["crossover_agreement"],
        "peak_bias": bias,
    }


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crossover-speed", type=float, default=0.05)
    ap.add_argument("--intensity", choices=("L", "M", "H"), default="H")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--trials", default=None)
    a = ap.parse_args(argv)
    try:
        if not a.crossover_speed >= 0.0:
            raise PushRecoveryError(f"--crossover-speed = {a.crossover_speed}: must be >= 0 m/s")
        trials = [t for t in load_trials(a.trials) if t.angle in LATERAL and t.intensity == a.intensity]
        params = dataclasses.replace(default_params(), crossover_speed=a.crossover_speed)
        t0 = time.perf_counter()
        results = run_validation(trials, params, workers=a.workers)
    except PushRecoveryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    f = row_figures(results, params)
    print(
        "| crossover_speed | trials | falls | not at rest | both stepped | first step a crossover | "
        "step-type agreement | peak speed error (m/s) | wall (s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print(
        f"| {a.crossover_speed:g} | {f['n']} | {f['fell']} | {f['not_rest']} | {f['both']} | {f['crossed']} | "
        f"{f['agree']:.3f} | {f['peak_bias']:+.3f} | {time.perf_counter() - t0:.0f} |"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
