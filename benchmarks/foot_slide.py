"""Do the feet on the ground stay where they are? Slide of the stance feet over trials.

    python benchmarks/foot_slide.py [--n 60] [--trials PATH] [--params FILE] [NAME=VALUE ...]

Simulates a stratified sample (``pushrecovery.data.stratified_sample``, seed 5) of the
high- and medium-intensity trials of the calibration subjects and measures, from the
recorded sole centres (horizontal; a foot rolling onto an edge moves its centre little, one
sliding or turning about its heel or toe moves it):

* **single stance**: how far the stance foot travels while the other leg swings (the
  foot that carries the body);
* **after touch-down**: how far the trailing foot (the stance foot of the step that just
  ended) travels from where it was at touch-down, while the body stands on both feet
  (at most the next 0.4 s, until the next step starts). This foot is unloaded as the body
  moves onto the new one;
* **loaded double stance**: foot travel over ticks where the foot carries at least a
  quarter of the body weight (its recorded vertical ground reaction force);
* **single stance, turn**: how far the stance foot turns about the vertical while the
  other leg swings (its recorded heading; a foot that rolls onto one corner of its sole
  touches the floor at a point, which has no torsional friction, and can spin there).

Prints mean, 90th percentile and largest value of each [cm; the turn in deg].
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from trial_check import params_and_trials  # a sibling script of benchmarks/

from pushrecovery.api import simulate
from pushrecovery.body.character import make_character
from pushrecovery.control.base import STANDING, STEP_LEFT, STEP_RIGHT
from pushrecovery.data.scenario import trial_scenario, trial_sim_config
from pushrecovery.data.trials import stratified_sample, subject_split

AFTER_TOUCHDOWN = 0.4  # [s]


def foot_travel(rec) -> dict[str, list[float]]:
    """Per-event foot travel [m] of one recorded run (see the module docstring)."""
    st, fp, grf = rec.state, rec.foot_pos[:, :, :2], rec.grf[:, :, 2]
    dt = float(rec.time[1] - rec.time[0])
    weight = float(np.median(grf[: max(2, int(0.4 / dt))].sum(axis=1)))  # quiet standing
    out = {"single stance": [], "after touch-down": [], "loaded double stance": [], "single stance, turn": []}
    yaw = np.unwrap(rec.foot_yaw, axis=0)
    n = len(st)
    k = 1
    while k < n:
        s = st[k]
        if s in (STEP_RIGHT, STEP_LEFT) and st[k - 1] != s:  # a swing starts
            j = 1 if s == STEP_RIGHT else 0  # stance foot: left while the right swings
            e = k
            while e < n and st[e] == s:
                e += 1
            seg = fp[k:e, j]
            out["single stance"].append(float(np.hypot(*(seg - seg[0]).T).max()))
            out["single stance, turn"].append(float(np.degrees(np.abs(yaw[k:e, j] - yaw[k, j]).max())))
            if e < n and st[e] == STANDING:  # touch-down: the stance foot now trails
                f = e
                while f < min(n, e + int(AFTER_TOUCHDOWN / dt)) and st[f] == STANDING:
                    f += 1
                w = fp[e:f, j] - fp[e, j]
                out["after touch-down"].append(float(np.hypot(*w.T).max()) if len(w) else 0.0)
            k = e
        else:
            k += 1
    for j in (0, 1):
        loaded = (st[1:] == STANDING) & (st[:-1] == STANDING) & (grf[1:, j] > 0.25 * weight)
        step = np.hypot(*(fp[1:, j] - fp[:-1, j]).T)
        if loaded.any():
            out["loaded double stance"].append(float(step[loaded].sum()))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60, help="trials in the sample")
    ap.add_argument("--trials", default=None, help="trial table folder (default: ../shared/data/push-trials)")
    ap.add_argument("--params", default=None, help="parameter TOML (default: the shipped set)")
    ap.add_argument("overrides", nargs="*", help="NAME=VALUE parameter overrides")
    a = ap.parse_args(argv)
    params, trials = params_and_trials(a)
    cal = subject_split(trials, 0.3, 0)[0]  # the calibrate CLI's default split
    pool = [t for t in cal if t.intensity in ("M", "H")]
    sample = stratified_sample(pool, a.n, 5) if a.n < len(pool) else pool
    sim = trial_sim_config()
    chars: dict = {}
    events: dict[str, list[float]] = {}
    for tr in sample:
        sc = trial_scenario(tr, sim=sim, params=params)
        ch = chars.get(sc.body) or chars.setdefault(sc.body, make_character(sc.body))
        r = simulate(sc, character=ch)
        for k, v in foot_travel(r.recording).items():
            events.setdefault(k, []).extend(v)
    print(f"{len(sample)} trials (medium and high pushes of the calibration subjects):")
    for k, v in events.items():
        deg = k.endswith("turn")
        x, unit = (np.array(v), "deg") if deg else (np.array(v) * 100, "cm")
        if len(x):
            print(
                f"  {k:22s} {len(x):4d} events: mean {x.mean():5.2f} {unit}, p90 {np.percentile(x, 90):5.2f} {unit}, "
                f"max {x.max():5.2f} {unit}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
