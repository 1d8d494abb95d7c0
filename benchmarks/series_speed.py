"""The measured CoM speed of the one trial with a series, against the simulation's.

    python benchmarks/series_speed.py [--params FILE] [--trials PATH] [--every 0.1] [NAME=VALUE ...]

Simulates the trial that has a measured CoM series (``pushrecovery.data.series``; in the
shared data BAB0597A PH90_2) as a table trial (its fitted push), with the shipped
parameters or ``--params FILE`` overridden by ``NAME=VALUE`` pairs, and prints one
Markdown table: the horizontal CoM speed of the person (the series' Savitzky-Golay
velocity) and of the simulation, every ``--every`` seconds from the push onset, then
the step onsets and peak speeds of both.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from trial_check import params_and_trials  # a sibling script of benchmarks/

from pushrecovery.api import simulate
from pushrecovery.data.scenario import PUSH_START, trial_scenario
from pushrecovery.data.series import attach_series
from pushrecovery.data.trials import default_data_dir
from pushrecovery.errors import PushRecoveryError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None, help="parameter TOML (default: the shipped set)")
    ap.add_argument("--trials", default=None, help="trial table folder (default: ../shared/data/push-trials)")
    ap.add_argument("--every", type=float, default=0.1, help="table spacing [s]")
    ap.add_argument("overrides", nargs="*", help="NAME=VALUE parameter overrides")
    a = ap.parse_args(argv)
    try:
        if not a.every > 0:
            raise PushRecoveryError(f"--every {a.every}: must be > 0 s")
        params, trials = params_and_trials(a)
        trials = attach_series(trials, Path(a.trials) if a.trials else default_data_dir())
        with_series = [t for t in trials if t.series is not None]
        if not with_series:
            raise PushRecoveryError("no trial of the table has a measured CoM series")
    except PushRecoveryError as exc:
        print(f"series_speed: error: {exc}", file=sys.stderr)
        return 2
    trial = with_series[0]
    target = trial.series
    result = simulate(trial_scenario(trial, params=params))
    rec = result.recording
    sim_speed = np.hypot(rec.com_vel[:, 0], rec.com_vel[:, 1])
    meas_speed = np.hypot(target.velocity[:, 0], target.velocity[:, 1])
    dt_meas = target.window / (len(meas_speed) - 1)
    times = np.arange(0.0, target.window + 1e-9, a.every)
    cells_m = [f"{meas_speed[min(round(t / dt_meas), len(meas_speed) - 1)]:.2f}" for t in times]
    cells_s = []
    for t in times:
        i = round((PUSH_START + t) / (rec.time[1] - rec.time[0]))
        cells_s.append(f"{sim_speed[i]:.2f}" if i < len(sim_speed) else "–")
    print(f"{trial.subject} {trial.push_name}: horizontal CoM speed from the push onset (m/s)\n")
    print("| t after onset (s) | " + " | ".join(f"{t:.1f}" for t in times) + " |")
    print("|---" * (len(times) + 1) + "|")
    print("| person | " + " | ".join(cells_m) + " |")
    print("| simulation | " + " | ".join(cells_s) + " |")
    onset = result.summary["first_step_onset_s"]
    print(
        f"\nstep onset after the push onset: person {target.step_onset:.2f} s, simulation "
        + ("none" if onset is None else f"{onset:.2f} s")
        + f"; peak speed person {meas_speed.max():.2f} m/s, simulation {sim_speed[rec.time >= PUSH_START].max():.2f} m/s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
