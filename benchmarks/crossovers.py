"""Crossover steps on the trials: how often the body falls when it crosses over.

    python benchmarks/crossovers.py [--crossover-speed V] [--intensity H|all] [--angles 0,45,135,180]
                                    [--by-dv] [--dither K] [--workers 2] [--trials PATH]

Simulates the side and oblique trials (0, 45, 135 and 180 deg, or ``--angles``) of one
intensity (or all) with the shipped parameters, ``crossover_speed`` replaced by V (default
0.05 m/s: every lateral step a crossover), and prints one Markdown row: trials, falls,
runs not at rest, trials where both people and simulation stepped, how many of those the
simulation began with a crossover, the step-type agreement with the people's
``CrossoverIndex`` there, and the mean error of the whole-trial peak CoM speed there
(simulated - measured).

``--dither K`` runs the same trials K more times with a perceived-velocity noise of 1 mm/s
(seeds 0..K-1) and prints the falls and runs not at rest of each and their mean ± s.d.
over all K + 1 runs: near a step decision the closed loop is chaotic, and a difference in
falls smaller than that spread is not a difference.

``--by-dv`` also runs the same trials with the shipped parameters (side steps) and prints,
per band of the push's velocity change (impulse / mass), for both: the runs that stepped
or fell, the falls, the runs that took one step, and where person and simulation both
stepped and the simulation did not fall the final displacement's mean error (MAE, bias)
and the people's step types there.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

from pushrecovery.analysis.validate import run_validation, summarize
from pushrecovery.data.trials import load_trials
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import default_params
from pushrecovery.sim.variability import Variability

LATERAL = (0.0, 45.0, 135.0, 180.0)
#: bands of the push's velocity change impulse / mass [m/s] for --by-dv
DV_BANDS = ((0.0, 0.37), (0.37, 0.52), (0.52, 2.0))


def dv_rows(results: list[dict]) -> list[dict]:
    """Per band of DV_BANDS, the figures of ``--by-dv`` from validate's rows."""
    rows = [r["row"] for r in results]
    out = []
    for lo, hi in DV_BANDS:
        band = [r for r in rows if lo <= r["impulse_Ns"] / r["mass_kg"] < hi]
        moved = [r for r in band if r["simulated_step"] or r["simulated_outcome"] == "fell"]
        both = [r for r in band if r["measured_step"] and r["simulated_step"] and r["simulated_outcome"] != "fell"]
        err = [r["simulated_displacement_m"] - r["measured_displacement_m"] for r in both]
        out.append(
            {
                "band": f"{lo:g}-{hi:g}",
                "moved": len(moved),
                "fell": sum(r["simulated_outcome"] == "fell" for r in moved),
                "one_step": sum(r["n_steps"] == 1 and r["simulated_outcome"] != "fell" for r in moved),
                "both": len(both),
                "mae": sum(abs(e) for e in err) / len(err) if err else float("nan"),
                "bias": sum(err) / len(err) if err else float("nan"),
                "people": "/".join(str(sum(r["measured_step_type"] == k for r in both)) for k in ("crossover", "side")),
            }
        )
    return out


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
    ap.add_argument("--intensity", choices=("L", "M", "H", "all"), default="H")
    ap.add_argument("--angles", default=",".join(f"{a:g}" for a in LATERAL))
    ap.add_argument("--by-dv", action="store_true")
    ap.add_argument("--dither", type=int, default=0, metavar="K")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--trials", default=None)
    a = ap.parse_args(argv)
    try:
        if not a.crossover_speed >= 0.0:
            raise PushRecoveryError(f"--crossover-speed = {a.crossover_speed}: must be >= 0 m/s")
        if a.dither < 0:
            raise PushRecoveryError(f"--dither = {a.dither}: must be >= 0 runs")
        try:
            angles = {float(v) for v in a.angles.split(",")}
        except ValueError:
            raise PushRecoveryError(f"--angles = {a.angles!r}: must be directions in degrees, e.g. 45,135") from None
        trials = [t for t in load_trials(a.trials) if t.angle in angles and a.intensity in (t.intensity, "all")]
        if not trials:
            raise PushRecoveryError(f"no trials at --angles {a.angles} of intensity {a.intensity}")
        params = dataclasses.replace(default_params(), crossover_speed=a.crossover_speed)
        t0 = time.perf_counter()
        results = run_validation(trials, params, workers=a.workers)
        wall = time.perf_counter() - t0
        shipped = run_validation(trials, default_params(), workers=a.workers) if a.by_dv else None
        dithered = [
            run_validation(trials, params, workers=a.workers, variability=Variability(seed=k, velocity_noise=0.001))
            for k in range(a.dither)
        ]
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
        f"{f['agree']:.3f} | {f['peak_bias']:+.3f} | {wall:.0f} |"
    )
    if dithered:
        runs = [f] + [row_figures(r, params) for r in dithered]
        print()
        for k, g in enumerate(runs[1:]):
            print(f"dither seed {k}: falls {g['fell']}, not at rest {g['not_rest']}")
        for key, label in (("fell", "falls"), ("not_rest", "not at rest")):
            v = np.array([g[key] for g in runs], float)
            print(f"{label} over {len(runs)} runs: {v.mean():.1f} ± {v.std(ddof=1):.1f}")
    if shipped is not None:
        print()
        print(
            "| impulse / mass (m/s) | steps | stepped or fell | falls | one step | both stepped | "
            "displacement MAE, bias (m) | people: crossover / side |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for name, res in ((f"crossover_speed {a.crossover_speed:g}", results), ("shipped", shipped)):
            for b in dv_rows(res):
                print(
                    f"| {b['band']} | {name} | {b['moved']} | {b['fell']} | {b['one_step']} | {b['both']} | "
                    f"{b['mae']:.3f}, {b['bias']:+.3f} | {b['people']} |"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
