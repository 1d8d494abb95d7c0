"""How hard do the simulated feet land, and how fast do the legs move? A fixed check.

    python benchmarks/plausibility.py [--n 60] [--params FILE] [--trials PATH]
                                      [--workers 2] [NAME=VALUE ...]

Simulates a stratified sample (``pushrecovery.data.stratified_sample``, seed 5) of the
high-intensity (PH) trials of all subjects with the shipped parameters (or ``--params
FILE``) overridden by ``NAME=VALUE`` pairs, and prints, over the runs that stepped and
those that did not (falls left out), from the push onset on:

- the peak vertical ground reaction force of both feet together, in body weights, as
  recorded at each control tick (the mean over its five 1 ms physics steps) and as a
  25 ms moving mean (5 ticks, about what a force plate filtered at 20-40 Hz reports);
- the peak angular speed [rad/s] of the knee, hip and ankle flexion joints (finite
  differences of the recorded angles).

For scale, not asserted: in walking the vertical force peaks at about 1.1-1.3 body
weights and the knee's angular speed at about 5-7 rad/s.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from trial_check import add_set_arguments, params_and_trials, set_label  # noqa: E402

from pushrecovery.api import simulate_many  # noqa: E402
from pushrecovery.body.joints import DOFS  # noqa: E402
from pushrecovery.data.scenario import trial_scenario  # noqa: E402
from pushrecovery.data.trials import stratified_sample  # noqa: E402

G = 9.81
JOINTS = {
    "knee": ("knee_r_flex", "knee_l_flex"),
    "hip": ("hip_r_flex", "hip_l_flex"),
    "ankle": ("ankle_r_flex", "ankle_l_flex"),
}
FILTER_TICKS = 5  # 25 ms at the 5 ms control period


def _names() -> list[str]:
    return [d if isinstance(d, str) else d.name for d in DOFS]


def run_metrics(result, mass: float, onset: float) -> dict:
    """Peak GRF [body weights] raw and filtered, peak joint speeds [rad/s], after ``onset``."""
    rec = result.recording
    n = rec.n
    i0 = int(np.searchsorted(rec.time[:n], onset))
    fz = rec.grf[:n, :, 2].sum(axis=1) / (mass * G)
    smooth = np.convolve(fz, np.ones(FILTER_TICKS) / FILTER_TICKS, mode="same")
    speed = np.abs(np.gradient(rec.angle[:n], rec.time[:n], axis=0))[i0:]
    names = _names()
    out = {"grf": float(fz[i0:].max()), "grf_25ms": float(smooth[i0:].max())}
    for joint, pair in JOINTS.items():
        out[joint] = float(max(speed[:, names.index(j)].max() for j in pair))
    out["stepped"] = bool(result.summary["n_steps"])
    out["fell"] = result.summary["outcome"] == "fell"
    return out


def _chunk(job):
    trials, params = job
    scenarios = [trial_scenario(t, params=params) for t in trials]
    results = simulate_many(scenarios)
    return [run_metrics(r, t.mass, s.push.start) for t, s, r in zip(trials, scenarios, results, strict=True)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60, help="high-intensity trials in the sample")
    add_set_arguments(ap)
    a = ap.parse_args(argv)
    params, trials = params_and_trials(a)
    pool = [t for t in trials if t.push_name.startswith("PH")]
    sample = stratified_sample(pool, a.n, 5) if a.n < len(pool) else pool
    t0 = time.perf_counter()
    jobs = [(sample[k :: a.workers], params) for k in range(a.workers)]
    ctx = mp.get_context("fork")
    with ctx.Pool(a.workers) as p:
        rows = [m for chunk in p.map(_chunk, jobs) for m in chunk]
    wall = time.perf_counter() - t0
    falls = sum(r["fell"] for r in rows)
    print(f"{set_label(a)}: {len(rows)} high-intensity trials, {falls} falls, {wall:.0f} s")
    for label, group in (("stepped", True), ("no step", False)):
        g = [r for r in rows if r["stepped"] == group and not r["fell"]]
        if not g:
            continue
        parts = []
        for key, unit in (("grf", "BW"), ("grf_25ms", "BW"), ("knee", "rad/s"), ("hip", "rad/s"), ("ankle", "rad/s")):
            v = np.array([r[key] for r in g])
            parts.append(f"{key} {np.median(v):.2f} / {np.percentile(v, 90):.2f} / {v.max():.2f} {unit}")
        print(f"  {label} ({len(g)}), median / p90 / max: " + "; ".join(parts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
