"""What does a parameter change do to the trial metrics? A quick, fixed check.

    python benchmarks/trial_check.py [--n 120] [--angle 90] [--held-out] [--params FILE]
                                     [--dither K [--dither-noise 0.001]]
                                     [--rows OUT.csv] [--against BEFORE.csv]
                                     [--trials PATH] [--workers 2] [NAME=VALUE ...]

Simulates a stratified sample (``pushrecovery.data.stratified_sample``, seed 5) of the
trials of the *calibration* subjects (the 10 not held out by the calibration's default
split, seed 0), or with ``--held-out`` of the 4 held-out subjects, with the shipped
parameters (or ``--params FILE``) overridden by ``NAME=VALUE`` pairs, and prints the
validation metrics of that sample: step trigger, displacement of the people who stepped
(MAE, r), peak-speed MAE, falls, runs not at rest, mean steps, and the calibration's mean
trial cost; where both stepped, the displacements (people's fitted on the simulation's:
the slope), how long each keeps its speed (displacement / whole-trial peak speed) and,
per direction, the mean final displacement's x (right) and y (forward) components; and per
direction the accuracy, the step rates and the peak CoM speed of the trials where both
stood, by intensity. With ``--dither K`` it first runs the sample K more times with a
perceived-velocity noise of 1 mm/s (seeds 0..K-1) and prints the mean and spread of the
headline figures: the closed loop is chaotic near a step decision, and a difference
between two parameter sets smaller than that spread is not a difference. ``--rows`` writes
the run's rows (``validate``'s ``trials.csv`` columns); ``--against`` compares the run trial
by trial with such a file of an earlier run of the same sample: a change that touches a few
trials is judged on those trials, where the other runs are the same to the last bit and
the dither's spread over all of them does not apply. The sample alternates people who
stepped and did not, so its accuracy is not the accuracy over all trials. Use it on calibration subjects to compare controller
changes, and keep the held-out subjects for the final check.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from pushrecovery.analysis.validate import ROW_COLUMNS, row_outcome, run_validation, summarize
from pushrecovery.calibration.cost import trial_error
from pushrecovery.data.trials import default_data_dir, load_trials, stratified_sample, subject_split
from pushrecovery.params import default_params, load_params
from pushrecovery.sim.variability import Variability


def add_set_arguments(ap: argparse.ArgumentParser) -> None:
    """The options that name the parameter set and the trials (read by
    :func:`params_and_trials`): ``--params``, ``--trials``, ``--workers``, ``NAME=VALUE``."""
    ap.add_argument("--params", default=None, help="parameter TOML (default: the shipped set)")
    ap.add_argument("--trials", default=None, help="trial table folder (default: ../shared/data/push-trials)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("overrides", nargs="*", help="NAME=VALUE parameter overrides")


def set_label(a: argparse.Namespace) -> str:
    """What the parsed arguments ran: the parameter file (or the shipped set) and overrides."""
    return " ".join([a.params or "(shipped)", *a.overrides])


def params_and_trials(a: argparse.Namespace):
    """The parameter set (``--params`` with the ``NAME=VALUE`` overrides) and the trials
    (``--trials``) a benchmark's parsed arguments name."""
    params = load_params(a.params) if a.params else default_params()
    over = {}
    for item in a.overrides:
        name, _, value = item.partition("=")
        over[name] = float(value)
    params = dataclasses.replace(params, **over)
    return params, load_trials(Path(a.trials) if a.trials else default_data_dir())


def headline(sample, res, s: dict) -> dict[str, float]:
    """The figures a controller change is judged by, of one run ``res`` of ``sample``
    (``s``: its :func:`summarize`)."""
    outcomes = [row_outcome(r["row"]) for r in res]
    st, fd = s["step_trigger"], s["final_displacement"]
    return {
        "acc": st["accuracy"],
        "sens": st["sensitivity"],
        "prec": st["precision"],
        "MAE": fd["mae_m"],
        "r": fd["corr"],
        "cost": float(np.mean([trial_error(t, o) for t, o in zip(sample, outcomes, strict=True)])),
        "falls": s["falls"],
        "not at rest": s["not_at_rest"],
    }


def dither(sample, params, a) -> None:
    """Print the headline figures of ``a.dither`` runs with a tiny perceived-velocity noise.

    The closed loop is chaotic near a step decision: a change of a parameter by 0.1 % moves
    the mean trial cost of the 582 calibration-subject trials by up to 0.04 (BENCHMARKS.md,
    session 17). A noise far below what people sense (1 mm/s against their 0.02 m/s,
    session 6) gives runs that differ only by that chaos; their spread is the size a
    difference between two parameter sets must exceed to mean anything.
    """
    rows = []
    for k in range(a.dither):
        v = Variability(seed=k, velocity_noise=a.dither_noise)
        res = run_validation(sample, params, workers=a.workers, variability=v)
        rows.append(headline(sample, res, summarize(res, params)))
        print(
            f"  dither seed {k}: "
            + " ".join(f"{n} {x:.3f}" if isinstance(x, float) else f"{n} {x}" for n, x in rows[-1].items())
        )
    parts = []
    for n in rows[0]:
        x = np.array([r[n] for r in rows], float)
        parts.append(f"{n} {x.mean():.3f} ± {x.std(ddof=1) if len(x) > 1 else 0.0:.3f}")
    print(f"  dither mean ± s.d. over {a.dither} runs ({a.dither_noise:g} m/s): " + " | ".join(parts))


#: the columns that say what the simulation did (a row "changed" when one of them did)
SIMULATED = tuple(c for c in ROW_COLUMNS if c.startswith("simulated_") or c == "n_steps")


def _key(row: dict) -> tuple[str, str, str]:
    return str(row["subject"]), str(row["sc_index"]), str(row["push_name"])


def paired(before: list[dict], after: list[dict], label: str) -> None:
    """Print what changed between two runs of the same sample, trial by trial (rows as
    ``trials.csv`` writes them: every value a string; :func:`main` has checked that both
    hold the same trials)."""
    old = {_key(r): r for r in before}
    pairs = [(old[_key(r)], r) for r in after]
    changed = [(b, r) for b, r in pairs if any(b[c] != r[c] for c in SIMULATED)]
    angles = sorted({float(r["angle_deg"]) for _, r in changed})
    per = ", ".join(f"{a:g}° {sum(float(r['angle_deg']) == a for _, r in changed)}" for a in angles)
    print(f"  against {label}: {len(changed)} of {len(pairs)} trials changed" + (f" ({per})" if per else ""))
    if not changed:
        return

    def flag(r, col):
        return r[col] == "1"

    def at_rest(r):
        return r["simulated_time_to_rest_s"] != "" or r["simulated_outcome"] == "fell"

    won = sum(flag(b, "measured_step") == flag(r, "simulated_step") != flag(b, "simulated_step") for b, r in changed)
    lost = sum(flag(b, "measured_step") == flag(b, "simulated_step") != flag(r, "simulated_step") for b, r in changed)
    steppers = [(b, r) for b, r in changed if flag(b, "measured_step")]
    parts = [
        f"step trigger: {won} trials now agree with the person, {lost} no longer do",
        f"not at rest {sum(not at_rest(b) for b, _ in changed)} -> {sum(not at_rest(r) for _, r in changed)}",
        f"falls {sum(b['simulated_outcome'] == 'fell' for b, _ in changed)}"
        f" -> {sum(r['simulated_outcome'] == 'fell' for _, r in changed)}",
    ]
    if steppers:

        def mae(i):
            return np.mean(
                [
                    abs(float(p[i]["simulated_displacement_m"]) - float(p[i]["measured_displacement_m"]))
                    for p in steppers
                ]
            )

        parts.append(f"displacement MAE of their {len(steppers)} steppers {mae(0):.3f} -> {mae(1):.3f} m")
    print("    " + "; ".join(parts))


def _as_written(row: dict) -> dict:
    """A row as csv.DictWriter writes and csv.DictReader reads it back."""
    return {c: "" if row[c] is None else str(row[c]) for c in ROW_COLUMNS}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=120, help="trials in the sample")
    ap.add_argument("--angle", type=float, default=None, help="only this push direction [deg]")
    ap.add_argument("--held-out", action="store_true", help="sample the held-out subjects instead")
    ap.add_argument(
        "--dither",
        type=int,
        default=0,
        help="K > 0: also run the sample K more times with a tiny sensory noise (seeds 0..K-1) and print"
        " the spread of the headline figures",
    )
    ap.add_argument(
        "--dither-noise", type=float, default=0.001, help="its perceived CoM velocity noise [m/s] (default 0.001)"
    )
    ap.add_argument("--rows", default=None, help="write the run's rows (trials.csv columns) to this CSV file")
    ap.add_argument(
        "--against",
        default=None,
        help="a --rows file of an earlier run of the same sample: what changed, trial by trial",
    )
    add_set_arguments(ap)
    a = ap.parse_args(argv)
    if a.dither < 0 or a.dither == 1:
        ap.error(f"--dither {a.dither}: must be 0 (off) or at least 2 (a spread needs two runs)")
    if a.dither and not 0.0 < a.dither_noise <= 1.0:
        ap.error(f"--dither-noise {a.dither_noise:g}: must be in (0, 1] m/s (0 turns the noise off: K identical runs)")
    before = None
    if a.against:
        try:
            with open(a.against, newline="") as fh:
                before = list(csv.DictReader(fh))
        except OSError as exc:
            ap.error(f"--against {a.against}: cannot read it: {exc.strerror or exc}")
        if not before or not set(ROW_COLUMNS) <= set(before[0]):
            ap.error(f"--against {a.against}: not a --rows file (trials.csv columns)")
    if a.rows and not Path(a.rows).resolve().parent.is_dir():
        ap.error(f"--rows {a.rows}: its folder does not exist")
    params, trials = params_and_trials(a)
    held = {t.subject for t in subject_split(trials, 0.3, 0)[1]}  # the calibrate CLI's default split
    pool = [t for t in trials if (t.subject in held) == a.held_out and (a.angle is None or t.angle == a.angle)]
    sample = stratified_sample(pool, a.n, 5) if a.n < len(pool) else pool
    if before is not None and sorted(_key(r) for r in before) != sorted(
        (t.subject, str(t.sc_index), t.push_name) for t in sample
    ):
        ap.error(f"--against {a.against}: its trials are not this sample's (same --n, --angle, --held-out?)")
    if a.dither > 0:
        dither(sample, params, a)
    t0 = time.perf_counter()
    res = run_validation(sample, params, workers=a.workers)
    wall = time.perf_counter() - t0
    s = summarize(res, params)
    rows = [r["row"] for r in res]
    h = headline(sample, res, s)
    both = [r for r in rows if r["measured_step"] and r["simulated_step"]]
    who = "held-out subjects " + ",".join(sorted(held)) if a.held_out else "calibration subjects"
    print(f"{set_label(a)}: {len(rows)} trials of the {who}, {wall:.0f} s")
    print(
        f"  step trigger acc {h['acc']:.3f} sens {h['sens']:.3f} prec {h['prec']:.3f}"
        f" | displacement MAE {h['MAE']:.3f} m r {h['r']:.3f} | peak speed MAE {s['peak_speed']['mae_m_s']:.3f}"
        f" m/s | falls {h['falls']} not at rest {h['not at rest']}"
        f" | mean steps {np.mean([r['n_steps'] for r in rows]):.2f} | mean trial cost {h['cost']:.3f}"
    )
    fd = s["final_displacement"]
    bs, ms = fd["both_stepped"], fd["missed_steps"]
    print(
        f"  displacement MAE {fd['mae_m']:.3f} m = {bs['share_m']:.3f} where both stepped ({bs['n']}: MAE"
        f" {bs['mae_m']:.3f}, bias {bs['bias_m']:+.3f} m) + {ms['share_m']:.3f} where the simulation did not"
        f" step ({ms['n']}: MAE {ms['mae_m']:.3f} m)"
    )
    if both:
        m = np.array([r["measured_displacement_m"] for r in both])
        sim = np.array([r["simulated_displacement_m"] for r in both])
        slope = np.polyfit(sim, m, 1)[0] if len(both) > 1 and np.ptp(sim) > 0 else float("nan")
        print(
            f"  both stepped ({len(both)}): people {m.mean():.3f} m, simulation {sim.mean():.3f} ± {sim.std():.3f} m,"
            f" people on simulation slope {slope:.2f}, mean steps {np.mean([r['n_steps'] for r in both]):.2f}"
        )
        peak = [r for r in both if r["measured_peak_speed_m_s"] != ""]
        if peak:
            # how long the body keeps its speed: displacement over whole-trial peak speed [s]
            ratio_m = np.median([r["measured_displacement_m"] / r["measured_peak_speed_m_s"] for r in peak])
            ratio_s = np.median([r["simulated_displacement_m"] / r["simulated_peak_speed_m_s"] for r in peak])
            print(
                f"  displacement / peak speed (median of {len(peak)}): people {ratio_m:.2f} s, simulation"
                f" {ratio_s:.2f} s; peak speed people {np.mean([r['measured_peak_speed_m_s'] for r in peak]):.2f},"
                f" simulation {np.mean([r['simulated_peak_speed_m_s'] for r in peak]):.2f} m/s"
            )
        # where each ends, per direction: mean final CoM displacement (x right, y forward)
        parts = []
        for angle in sorted({r["angle_deg"] for r in both}):
            g = [r for r in both if r["angle_deg"] == angle]
            mean = {
                k: np.mean([r[k] for r in g])
                for k in (
                    "measured_displacement_x_m",
                    "measured_displacement_y_m",
                    "simulated_displacement_x_m",
                    "simulated_displacement_y_m",
                )
            }
            parts.append(
                f"{angle:g}° ({len(g)}) people {mean['measured_displacement_x_m']:+.2f}, "
                f"{mean['measured_displacement_y_m']:+.2f} / simulation {mean['simulated_displacement_x_m']:+.2f}, "
                f"{mean['simulated_displacement_y_m']:+.2f}"
            )
        print("  where both stepped, mean final x, y [m]: " + "; ".join(parts))
    # per direction: step-trigger accuracy, step rates, and how fast the bodies that
    # stood moved before any step (validation.json's "sway"), people / simulation
    parts = []
    for angle, g in sorted(s["by_angle"].items(), key=lambda kv: float(kv[0])):
        sway = [w for w in s["sway"] if w["angle_deg"] == float(angle)]
        rate = [f"{w['intensity']} {w['step_rate_measured']:.2f}/{w['step_rate_simulated']:.2f}" for w in sway]
        speed = [
            f"{w['intensity']} {w['speed_before_step_measured_m_s']:.2f}/{w['speed_before_step_simulated_m_s']:.2f}"
            for w in sway
            if w["speed_before_step_measured_m_s"] is not None and w["speed_before_step_simulated_m_s"] is not None
        ]
        parts.append(
            f"{float(angle):g}°: acc {g['step_trigger']['accuracy']:.3f}; step rate {', '.join(rate)};"
            f" peak speed of who stood [m/s] {', '.join(speed) or '-'}"
        )
    print("  by direction (people/simulation):\n    " + "\n    ".join(parts))
    written = [_as_written(r) for r in rows]
    if before is not None:
        paired(before, written, a.against)
    if a.rows:
        with open(a.rows, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=ROW_COLUMNS)
            w.writeheader()
            w.writerows(written)
    return 0


if __name__ == "__main__":
    sys.exit(main())
