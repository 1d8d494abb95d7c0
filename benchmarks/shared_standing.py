"""Trials that share their quiet standing before the push, against one run each.

    python benchmarks/shared_standing.py [--set paper|validation] [--pairs 5] [--trials PATH]

``--set paper`` (default): the 10 trials of the paper-budget calibration (``calibrate
--max-trials 10 --seed 0``: the default subject split, 5 bodies), as one particle's
calibration tasks (:func:`pushrecovery.calibration.cost.body_tasks`). ``--set validation``:
the first 48 trials of the table in validation's groups (at most GROUP_TRIALS = 8
trials of one body).
One process, the shipped parameters. Interleaved pairs, alone (one
:func:`~pushrecovery.calibration.cost.simulate_task` per trial) then shared
(:func:`~pushrecovery.calibration.cost.simulate_tasks` per body); prints the simulated
control ticks of each, the median of the pairs' CPU-time ratio shared / alone, and
whether every outcome is the same to the last bit.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from pushrecovery.analysis.validate import GROUP_TRIALS
from pushrecovery.calibration.cost import body_tasks, simulate_task, simulate_tasks
from pushrecovery.data.scenario import trial_sim_config
from pushrecovery.data.series import attach_series
from pushrecovery.data.trials import calibration_sample, default_data_dir, load_trials, subject_split
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import default_params
from pushrecovery.sim import simulation


def _ticks(fn) -> tuple[object, int]:
    """``fn()`` and the control ticks it simulated (counted on Simulation._advance)."""
    count = [0]
    advance = simulation.Simulation._advance

    def counted(self, run, until):
        k0 = run.k
        advance(self, run, until)
        count[0] += run.k - k0

    simulation.Simulation._advance = counted
    try:
        return fn(), count[0]
    finally:
        simulation.Simulation._advance = advance


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=("paper", "validation"), default="paper")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--trials", default=None)
    a = ap.parse_args(argv)
    try:
        path = a.trials or default_data_dir()
        trials, _ = load_trials(path, strict=False)
        trials = attach_series(trials, path)
    except PushRecoveryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    params, sim = default_params(), trial_sim_config()
    if a.set == "paper":
        cal, _ = subject_split(trials, 0.3, seed=0)
        chosen = calibration_sample(cal, 10, seed=0)
        tasks, _ = body_tasks(chosen, params, sim)
    else:
        chosen = trials[:48]
        by_body, _ = body_tasks(chosen, params, sim)
        n = GROUP_TRIALS
        tasks = [(trs[j : j + n], p, s) for trs, p, s in by_body for j in range(0, len(trs), n)]
    order = [t for trs, _, _ in tasks for t in trs]

    def alone():
        return [simulate_task((t, params, sim)) for t in order]

    def shared():
        return [o for task in tasks for o in simulate_tasks(task)]

    ref, n_alone = _ticks(alone)
    got, n_shared = _ticks(shared)
    ratios = []
    for _ in range(a.pairs):
        c0 = time.process_time()
        alone()
        c1 = time.process_time()
        shared()
        c2 = time.process_time()
        ratios.append((c2 - c1) / (c1 - c0))
    print(f"{a.set}: {len(order)} trials, {len(tasks)} shared tasks")
    print(f"control ticks: alone {n_alone}, shared {n_shared} ({n_shared / n_alone:.3f})")
    print(
        f"CPU time shared / alone: median {statistics.median(ratios):.3f} "
        f"(pairs {', '.join(f'{r:.3f}' for r in ratios)})"
    )
    print(f"outcomes the same to the last bit: {got == ref}")
    return 0 if got == ref else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
