"""Validation against the human push trials (paper §7): one simulation per trial.

Each trial becomes a scenario (:func:`pushrecovery.data.scenario.trial_scenario`: the
subject's height and mass, the push's direction, peak, duration and impulse); the
simulations run in worker processes, each compiling one model per body size. Compared
with the measurements:

* step trigger: sensitivity, precision, accuracy, 'positive' meaning a step (§7.3) —
  a simulation "stepped" when its controller took at least one step;
* final CoM displacement (horizontal, from push onset to the end of the run) over the
  trials where the person stepped: MAE, RMSE, Pearson r;
* peak horizontal CoM speed: MAE;
* the same per push direction;
* lower-limb torques against the Anderson et al. (2007) limits T(θ, ω): the fraction of
  control ticks within the limit, per exertion (hip/knee extension and flexion, ankle
  plantar- and dorsiflexion), over all trials, from the push onset on (the quiet standing
  before it, a quarter of a run's ticks, would dilute the share over the limit);
* step type: among the trials where both stepped, the fraction whose first simulated
  step is of the human's kind (``CrossoverIndex`` 1: crossover, -1: side step); also
  over the side and oblique pushes alone (every person side-steps after a push from
  behind) with Cohen's kappa, which is 0 where the simulation takes one kind only;
* falls, and ``not_at_rest``: runs that did not fall but were still moving at the end
  (every person came to rest within the trial);
* the Brier score of the step prediction, mean (p - y)^2 over the trials with y = 1 when
  the person stepped and p the simulated probability of a step: with ``repeats`` > 1
  and noise (:class:`~pushrecovery.sim.variability.Variability`, seeds seed, seed + 1,
  ...) p is the fraction of the trial's runs that stepped (``simulated_step_probability``
  in ``trials.csv``); deterministic, p is 0 or 1 and the score is 1 - accuracy. Every
  other column and figure is that of the trial's first run (seed ``seed``).

CoM trajectories: the one trial with a measured CoM and force series is simulated many
times with varied body and push, and the runs' curves are tested against the measured
one with a one-sample SPM{t} on absolute time from the push onset
(:func:`pushrecovery.validation.trajectories.compare_trajectory`).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from pushrecovery.data.trials import CAPTURE_RATE, Trial, indices_by_body
from pushrecovery.errors import PushRecoveryError, check_instance, check_int, short_repr
from pushrecovery.params import ModelParams
from pushrecovery.sim.pool import worker_characters
from pushrecovery.sim.variability import Variability, check_repeats

ROW_COLUMNS = (
    "subject",
    "sc_index",
    "push_name",
    "angle_deg",
    "intensity",
    "height_m",
    "mass_kg",
    "impulse_Ns",
    "peak_force_N",
    "duration_s",
    "measured_step",
    "simulated_step",
    "simulated_outcome",
    "n_steps",
    "measured_displacement_m",
    "simulated_displacement_m",
    "measured_displacement_x_m",
    "measured_displacement_y_m",
    "simulated_displacement_x_m",
    "simulated_displacement_y_m",
    "measured_peak_speed_m_s",
    "simulated_peak_speed_m_s",
    "measured_peak_speed_before_step_m_s",
    "simulated_peak_speed_before_step_m_s",
    "measured_min_ttbos_s",
    "simulated_min_ttbos_s",
    "measured_step_onset_s",
    "simulated_step_onset_s",
    "velocity_rms_error_m_s",
    "step_onset_error_s",
    "simulated_time_to_rest_s",
    "measured_step_type",
    "simulated_step_type",
    "simulated_step_probability",
)
EXERTIONS = (
    "hip_extension",
    "hip_flexion",
    "knee_extension",
    "knee_flexion",
    "ankle_plantarflexion",
    "ankle_dorsiflexion",
)

REF_BODY = (70.0, 1.70)  #: body (mass [kg], height [m]) of the torque-surface figures


#: most trials of one body in one validation task: they share the quiet standing before
#: their pushes; more per task would leave a worker idle at the end of a small table
GROUP_TRIALS = 8


def _simulate_trial(trial: Trial, params: ModelParams, variability=None) -> dict:
    """One trial's simulation and comparison row (runs in a worker)."""
    return _simulate_trials((trial,), params, variability)[0]


def _simulate_job(job: tuple) -> list[dict]:
    """:func:`_simulate_trials` of one task, ``(trials, params, variability)``."""
    return _simulate_trials(*job)


def _simulate_trials(trials: tuple[Trial, ...], params: ModelParams, variability=None) -> list[dict]:
    """:func:`_simulate_trial` of each trial, in order; trials of one body share their
    quiet standing before the push (:func:`pushrecovery.api.simulate_many`; the same to the
    last bit as one run each)."""
    from pushrecovery.api import simulate_many
    from pushrecovery.data.scenario import trial_scenario, trial_sim_config

    scens = [trial_scenario(trial, sim=trial_sim_config(), params=params) for trial in trials]
    if variability is not None:
        scens = [dataclasses.replace(scen, variability=variability) for scen in scens]
    results = simulate_many(scens, characters=worker_characters())
    return [_trial_result(t, r) for t, r in zip(trials, results, strict=True)]


def trial_comparison(trial: Trial, result) -> dict:
    """The measured and simulated outcome of one trial's run (a :class:`~pushrecovery.api.Result`
    of its scenario): the row ``validate`` writes to ``trials.csv`` for it (columns
    :data:`ROW_COLUMNS`)."""
    return _trial_result(trial, result)["row"]


def _trial_result(trial: Trial, r) -> dict:
    """The comparison row, torque-limit counts and torque samples of one trial's run."""
    from pushrecovery.body.joints import DOF_NAMES
    from pushrecovery.data.scenario import run_series_errors
    from pushrecovery.validation.torque_limits import check_recording

    ch = r.character
    s, rec = r.summary, r.recording
    kinds = s.get("step_kinds", [])
    series = run_series_errors(trial, rec, s) or {}  # trials with a measured series only
    row = {
        "subject": trial.subject,
        "sc_index": trial.sc_index,  # with subject and push_name, identifies the trial
        "push_name": trial.push_name,
        "angle_deg": trial.angle,
        "intensity": trial.intensity,
        "height_m": trial.height,
        "mass_kg": trial.mass,
        "impulse_Ns": trial.impulse,
        "peak_force_N": trial.peak_force,
        "duration_s": trial.duration,
        "measured_step": int(trial.stepped),
        "simulated_step": int(s["n_steps"] > 0),
        "simulated_outcome": s["outcome"],
        "n_steps": s["n_steps"],
        "measured_displacement_m": math.hypot(trial.final_x, trial.final_y),
        "simulated_displacement_m": s["final_com_displacement_m"],
        # components in the lab frame of the data (x right, y forward: README, Conventions)
        "measured_displacement_x_m": trial.final_x,
        "measured_displacement_y_m": trial.final_y,
        "simulated_displacement_x_m": s["final_com_displacement_x_m"],
        "simulated_displacement_y_m": s["final_com_displacement_y_m"],
        # whole trial: MaxLinMom_xf / mass (empty without that column); before the step:
        # MaxSpeed (see Trial.max_speed)
        "measured_peak_speed_m_s": "" if trial.peak_speed is None else trial.peak_speed,
        "simulated_peak_speed_m_s": s["peak_com_speed_m_s"],
        "measured_peak_speed_before_step_m_s": trial.max_speed,
        "simulated_peak_speed_before_step_m_s": s["peak_com_speed_before_step_m_s"],
        # least time to the BoS boundary before the step (whole run without one): MinTtb
        "measured_min_ttbos_s": trial.min_ttb,
        "simulated_min_ttbos_s": "" if s["min_ttbos_before_step_s"] is None else s["min_ttbos_before_step_s"],
        # from the push's start; measured only where a force series gives it
        "measured_step_onset_s": "" if series.get("measured_step_onset") is None else series["measured_step_onset"],
        "simulated_step_onset_s": "" if s["first_step_onset_s"] is None else s["first_step_onset_s"],
        # RMS CoM velocity error over time against the measured series (eqs. 16-17)
        "velocity_rms_error_m_s": series.get("velocity_rms", ""),
        "step_onset_error_s": "" if series.get("step_onset_error") is None else series["step_onset_error"],
        # from push onset; empty: never at rest by the end of the 5 s run (or fell)
        "simulated_time_to_rest_s": "" if s["time_to_rest_s"] is None else s["time_to_rest_s"],
        "measured_step_type": {1: "crossover", -1: "side", 0: ""}[trial.crossover],
        # the first step's kind: side or crossover for a planned step; a first "step" that
        # is a foot lift no controller planned is "passive" (it matches neither of people's)
        "simulated_step_type": (kinds[0] if kinds[0] in ("side", "crossover", "passive") else "side") if kinds else "",
        "simulated_step_probability": float(s["n_steps"] > 0),  # over the repeats: run_validation
    }
    # from the push onset on: the quiet standing before it is not what the limits test
    push = r.scenario.push
    k0 = int(np.searchsorted(rec.time, push.start - 1e-9)) if push is not None else 0
    t_, q_, tau_ = rec.time[k0:], rec.angle[k0:], rec.torque[k0:]
    velocity = rec.qvel[k0:, ch.dadr]
    checks = check_recording(t_, q_, tau_, trial.mass, trial.height, DOF_NAMES, velocity)
    # every 10th tick of the hip, knee and ankle flexion hinges, torques scaled to the
    # reference body (T ∝ m h, so the comparison with its limit surface is unchanged)
    scale = (REF_BODY[0] * REF_BODY[1]) / (trial.mass * trial.height)
    samples = {}
    for joint in ("hip", "knee", "ankle"):
        cols = [DOF_NAMES.index(f"{joint}_{side}_flex") for side in ("r", "l")]
        samples[joint] = np.stack(
            [q_[::10, cols].ravel(), velocity[::10, cols].ravel(), scale * tau_[::10, cols].ravel()]
        )  # (3, n)
    within = {ex: [0, 0.0] for ex in EXERTIONS}
    for c in checks:
        if c.n:
            within[c.torque][0] += c.n
            within[c.torque][1] += c.n * c.fraction_within
    return {"row": row, "within": within, "samples": samples}


def run_validation(
    trials: list[Trial],
    params: ModelParams,
    workers: int = 1,
    progress: bool = False,
    variability: Variability | None = None,
    repeats: int = 1,
    scheduler=None,
) -> list[dict]:
    """Simulate every trial (``repeats`` times, seeds ``variability.seed`` + r); results
    in the trials' order, each that of its first run with the step probability over all.
    ``workers`` local processes, or the workers of the dask cluster ``scheduler`` (an
    address such as ``"tcp://host:8786"`` or a :class:`distributed.Client`)."""
    workers = check_int(f"workers = {workers!r}", workers, 1)
    if isinstance(trials, str | bytes) or not hasattr(trials, "__iter__"):
        raise PushRecoveryError(f"run_validation needs a list of trials (load_trials), got {short_repr(trials)}")
    trials = list(trials)
    for i, t in enumerate(trials):
        check_instance(f"run_validation's trial {i}", t, Trial, "load them with pushrecovery.data.load_trials")
    check_instance("run_validation's params", params, ModelParams)
    if variability is not None:
        check_instance("run_validation's variability", variability, Variability)
    check_repeats(repeats, variability)
    s0 = variability.seed if variability is not None else 0
    # one task per repeat and group of at most GROUP_TRIALS trials of one body
    tasks = [
        (
            idx[j : j + GROUP_TRIALS],
            r,
            dataclasses.replace(variability, seed=s0 + r) if variability is not None else None,
        )
        for idx in indices_by_body(trials)
        for j in range(0, len(idx), GROUP_TRIALS)
        for r in range(repeats)
    ]
    runs: dict[tuple[int, int], dict] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(trials) * repeats, desc="validate", unit="run")
    from pushrecovery.sim.pool import completed

    jobs = [(tuple(trials[i] for i in idx), params, v) for idx, _r, v in tasks]
    for k, results in completed(_simulate_job, jobs, workers, scheduler):
        idx, r, _v = tasks[k]
        for i, res in zip(idx, results, strict=True):
            runs[i, r] = res
        if bar is not None:
            bar.update(len(idx))
    if bar is not None:
        bar.close()
    results = []
    for i in range(len(trials)):
        first = runs[i, 0]
        first["row"]["simulated_step_probability"] = float(
            np.mean([runs[i, r]["row"]["simulated_step"] for r in range(repeats)])
        )
        results.append(first)
    return results


def _kappa(a: list[bool], b: list[bool]) -> float:
    """Cohen's kappa of two binary labellings of the same items: (p_o - p_e) / (1 - p_e),
    p_o the observed agreement, p_e the agreement expected from the two label rates; 0
    where the expected agreement is 1 (one labelling constant and matched), NaN without items."""
    if not a:
        return math.nan
    x, y = np.asarray(a, bool), np.asarray(b, bool)
    po = float(np.mean(x == y))
    pe = float(x.mean() * y.mean() + (1 - x.mean()) * (1 - y.mean()))
    return 0.0 if pe >= 1.0 else (po - pe) / (1.0 - pe)


def _type_agreement(rows: list[dict]) -> float:
    """The fraction of ``rows`` whose simulated first step has the people's type (NaN without rows)."""
    return float(np.mean([r["measured_step_type"] == r["simulated_step_type"] for r in rows])) if rows else math.nan


def row_outcome(row: dict) -> dict:
    """The calibration-cost outcome (:func:`pushrecovery.calibration.cost.simulate_task`'s
    keys) of one ``trials.csv`` row."""
    return {
        "stepped": bool(row["simulated_step"]),
        "displacement": row["simulated_displacement_m"],
        "peak_speed": row["simulated_peak_speed_m_s"],
        "pre_step_speed": row["simulated_peak_speed_before_step_m_s"],
        "outcome": row["simulated_outcome"],
        "at_rest": row["simulated_time_to_rest_s"] != "",
        # trials.csv of older versions have no series columns
        "velocity_rms": None if row.get("velocity_rms_error_m_s", "") == "" else float(row["velocity_rms_error_m_s"]),
        "step_onset_error": None if row.get("step_onset_error_s", "") == "" else float(row["step_onset_error_s"]),
    }


def _paired_errors(rows: list[dict], col: str) -> dict:
    """:func:`~pushrecovery.validation.metrics.displacement_errors` of measured vs
    simulated ``col`` over the rows that have both (``""``: not measured / not recorded)."""
    from pushrecovery.validation.metrics import displacement_errors

    kept = [r for r in rows if r["measured_" + col] != "" and r["simulated_" + col] != ""]
    return displacement_errors([r["measured_" + col] for r in kept], [r["simulated_" + col] for r in kept])


def _median(rows: list[dict], col: str) -> float | None:
    """Median of ``col`` over the rows where it is not empty; ``None`` if none is."""
    vals = [float(r[col]) for r in rows if r[col] != ""]
    return float(np.median(vals)) if vals else None


def _speed_errors(rows: list[dict], col: str) -> dict:
    """MAE [m/s], correlation and count of measured vs simulated ``col`` where measured."""
    e = _paired_errors(rows, col)
    return {"mae_m_s": e["mae_m"], "corr": e["corr"], "n": e["n"]}


def _ttbos_errors(rows: list[dict]) -> dict:
    """Least time to the BoS boundary before the step, measured (``MinTtb``) against
    simulated: MAE [s], correlation, and the medians of each where the person did and
    did not step."""
    e = _paired_errors(rows, "min_ttbos_s")
    out = {"mae_s": e["mae_m"], "corr": e["corr"], "n": e["n"]}
    kept = [r for r in rows if r["simulated_min_ttbos_s"] != ""]
    for name, stepped in (("stepped", 1), ("stood", 0)):
        grp = [r for r in kept if r["measured_step"] == stepped]
        for who in ("measured", "simulated"):
            m = _median(grp, f"{who}_min_ttbos_s")
            out[f"{who}_median_{name}_s"] = math.nan if m is None else m
    return out


def sway_table(rows: list[dict]) -> list[dict]:
    """How far bodies sway before they step, people against the simulation.

    One entry per push direction and intensity present in ``rows`` (``trials.csv`` rows,
    as written or as read back as strings): ``angle_deg``, ``intensity``, ``n``, the step
    rates ``step_rate_measured`` / ``step_rate_simulated`` over the cell, ``n_stood`` (the
    person stood), and over those the medians of the peak CoM speed before the step
    (``speed_before_step_measured_m_s`` / ``_simulated_m_s``: ``MaxSpeed`` and the
    simulation's) and of the least time to the BoS boundary (``min_ttbos_measured_s`` /
    ``_simulated_s``: ``MinTtb`` and the simulation's); ``None`` where no one stood.
    A body that resists a push more than people sways less: a lower speed and a longer
    TtBoS, and it needs a higher step threshold T to step as often as they do.
    """
    out = []
    for a in sorted({float(r["angle_deg"]) for r in rows}):
        for intensity in "LMH":
            cell = [r for r in rows if float(r["angle_deg"]) == a and r["intensity"] == intensity]
            if not cell:
                continue
            stood = [r for r in cell if int(r["measured_step"]) == 0]
            out.append(
                {
                    "angle_deg": a,
                    "intensity": intensity,
                    "n": len(cell),
                    "step_rate_measured": sum(int(r["measured_step"]) for r in cell) / len(cell),
                    "step_rate_simulated": sum(int(r["simulated_step"]) for r in cell) / len(cell),
                    "n_stood": len(stood),
                    "speed_before_step_measured_m_s": _median(stood, "measured_peak_speed_before_step_m_s"),
                    "speed_before_step_simulated_m_s": _median(stood, "simulated_peak_speed_before_step_m_s"),
                    "min_ttbos_measured_s": _median(stood, "measured_min_ttbos_s"),
                    "min_ttbos_simulated_s": _median(stood, "simulated_min_ttbos_s"),
                }
            )
    return out


def sway_markdown(table: list[dict]) -> list[str]:
    """:func:`sway_table` as the lines of a Markdown table."""
    lines = [
        "| angle | intensity | n | step rate people / sim | n stood | speed before the step [m/s] people / sim"
        " | least TtBoS [s] people / sim |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in table:
        lines.append(
            f"| {c['angle_deg']:g} | {c['intensity']} | {c['n']} | {c['step_rate_measured']:.2f} / "
            f"{c['step_rate_simulated']:.2f} | {c['n_stood']} | {_fmt(c['speed_before_step_measured_m_s'])} / "
            f"{_fmt(c['speed_before_step_simulated_m_s'])} | {_fmt(c['min_ttbos_measured_s'])} / "
            f"{_fmt(c['min_ttbos_simulated_s'])} |"
        )
    return lines


def _metrics(rows: list[dict]) -> dict:
    from pushrecovery.validation.metrics import confusion, displacement_breakdown, displacement_errors

    m = np.array([r["measured_step"] for r in rows], bool)
    s = np.array([r["simulated_step"] for r in rows], bool)
    cm = confusion(m, s)
    steppers = [r for r in rows if r["measured_step"]]
    disp = displacement_errors(
        [r["measured_displacement_m"] for r in steppers], [r["simulated_displacement_m"] for r in steppers]
    )
    parts = displacement_breakdown(
        [r["measured_displacement_m"] for r in steppers],
        [r["simulated_displacement_m"] for r in steppers],
        [bool(r["simulated_step"]) for r in steppers],
    )
    prob = np.array([r["simulated_step_probability"] for r in rows], float)
    return {
        "n_trials": len(rows),
        "step_trigger": {
            **{k: cm[k] for k in ("sensitivity", "precision", "accuracy", "tp", "fp", "tn", "fn")},
            "brier": float(np.mean((prob - m) ** 2)) if rows else math.nan,
        },
        # with where the error comes from: the trials the simulation stepped too, and those
        # it answered without a step (their share of the MAE is about the people's own
        # displacement: a body that stands ends near where it stood)
        "final_displacement": {**{k: disp[k] for k in ("mae_m", "rmse_m", "corr", "n")}, **parts},
        "peak_speed": _speed_errors(rows, "peak_speed_m_s"),
        "peak_speed_before_step": _speed_errors(rows, "peak_speed_before_step_m_s"),
        "min_ttbos": _ttbos_errors(rows),
        "falls": int(sum(r["simulated_outcome"] == "fell" for r in rows)),
        # recovered (no fall) but still moving at the end of the run; every person was at rest
        "not_at_rest": int(
            sum(
                r["simulated_outcome"] not in ("fell", "diverged") and r["simulated_time_to_rest_s"] == "" for r in rows
            )
        ),
    }


def subset_summary(results: list[dict], subjects) -> dict | None:
    """The headline metrics (:func:`_metrics`, overall and by direction) of the trials of
    ``subjects`` alone, with their names; None when no trial is theirs."""
    wanted = set(subjects)
    rows = [r["row"] for r in results if r["row"]["subject"] in wanted]
    if not rows:
        return None
    return {"subjects": sorted({r["subject"] for r in rows}), **_metrics(rows), "by_angle": _by_angle(rows)}


def _by_angle(rows: list[dict]) -> dict:
    """:func:`_metrics` of each push direction's rows, by angle ("0", "45", ...)."""
    groups = defaultdict(list)
    for r in rows:
        groups[f"{r['angle_deg']:g}"].append(r)
    return {a: _metrics(v) for a, v in sorted(groups.items(), key=lambda kv: float(kv[0]))}


def summarize(results: list[dict], params: ModelParams) -> dict:
    """The ``validation.json`` content."""
    rows = [r["row"] for r in results]
    out = _metrics(rows)
    out["by_angle"] = _by_angle(rows)
    out["sway"] = sway_table(rows)
    tot = {ex: [0, 0.0] for ex in EXERTIONS}
    for r in results:
        for ex, (n, w) in r["within"].items():
            tot[ex][0] += n
            tot[ex][1] += w
    out["torque_within_limits"] = {ex: (w / n if n else math.nan) for ex, (n, w) in tot.items()}
    both = [r for r in rows if r["measured_step"] and r["simulated_step"]]
    out["crossover_agreement"] = _type_agreement(both)
    out["crossover_agreement_n"] = len(both)
    # the same over the side and oblique pushes (after a push from behind every person
    # side-steps), with Cohen's kappa: 0 where one of the two takes one kind only
    lateral = [r for r in both if float(r["angle_deg"]) != 90.0]
    out["crossover_agreement_lateral"] = _type_agreement(lateral)
    out["crossover_agreement_lateral_n"] = len(lateral)
    out["crossover_kappa"] = _kappa(
        [r["measured_step_type"] == "crossover" for r in both], [r["simulated_step_type"] == "crossover" for r in both]
    )
    # of those trials, how many began with a crossover: people (CrossoverIndex 1), simulation
    out["crossover_counts"] = {
        "measured": sum(r["measured_step_type"] == "crossover" for r in both),
        "simulated": sum(r["simulated_step_type"] == "crossover" for r in both),
    }
    # trials with a measured CoM/force series: the velocity-trajectory and onset errors
    out["series_trials"] = [
        {
            "trial": f"{r['subject']} {r['push_name']}",
            "velocity_rms_error_m_s": r["velocity_rms_error_m_s"],
            "measured_step_onset_s": r["measured_step_onset_s"] if r["measured_step_onset_s"] != "" else None,
            "simulated_step_onset_s": r["simulated_step_onset_s"] if r["simulated_step_onset_s"] != "" else None,
        }
        for r in rows
        if r["velocity_rms_error_m_s"] != ""
    ]
    out["a_push"] = params.a_PUSH
    return out


def _clean(x):
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


#: what a validation writes (glob patterns): an earlier validation's files in the same
#: folder that this one does not write (a trajectory figure, a torque surface) are removed
VALIDATION_FILES = (
    "trials.csv", "validation.json", "report.md", "confusion.png", "displacement.png", "trajectory.png",
    "torque_*.png",
)  # fmt: skip


def write_validation(
    out: Path, results: list[dict], summary: dict, rejected: list[tuple[int, str]], trajectory=None
) -> None:
    """trials.csv, validation.json, figures and report.md into ``out``: all of them or,
    when a write fails, none (:func:`pushrecovery.io.run_folder.staged_output`).

    ``trajectory``: optional result of
    :func:`pushrecovery.validation.trajectories.compare_trajectory`, drawn as
    ``trajectory.png`` (its summary is ``summary["com_trajectory"]``).
    """
    from pushrecovery.io.run_folder import staged_output

    with staged_output(out, owned=VALIDATION_FILES) as tmp:
        _write_validation(tmp, results, summary, rejected, trajectory)


def _write_validation(out: Path, results, summary, rejected, trajectory) -> None:
    from pushrecovery.validation.metrics import plot_confusion, plot_scatter

    rows = [r["row"] for r in results]
    with (out / "trials.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=ROW_COLUMNS)
        w.writeheader()
        w.writerows(rows)
    (out / "validation.json").write_text(json.dumps(_clean(summary), indent=2) + "\n")
    m = np.array([r["measured_step"] for r in rows], bool)
    s = np.array([r["simulated_step"] for r in rows], bool)
    from pushrecovery.validation.metrics import confusion

    plot_confusion(confusion(m, s), out / "confusion.png")
    _torque_figures(out, results)
    st = [r for r in rows if r["measured_step"]]
    if st:
        plot_scatter(
            [r["measured_displacement_m"] for r in st],
            [r["simulated_displacement_m"] for r in st],
            out / "displacement.png",
            title="final CoM displacement, trials where the person stepped",
            apart=[not r["simulated_step"] for r in st],
            apart_label="the simulation did not step",
            label="the simulation stepped",
            marked=[r["simulated_outcome"] == "fell" for r in st],
            marked_label="the simulation fell (counted)",
        )
    if trajectory is not None:
        from pushrecovery.validation.trajectories import plot_trajectories

        info, time, curves, measured, spm = trajectory
        plot_trajectories(
            time, curves, measured, out / "trajectory.png", spm, title=info["trial"], fell=info.get("run_fell")
        )
    _report(out, summary, rejected, rows)


def _torque_figures(out: Path, results: list[dict], max_samples: int = 20000) -> None:
    """The paper's Fig. 10: each exertion's limit surface with the simulated samples."""
    from pushrecovery.validation.torque_limits import MAPPINGS, anderson_coordinates, plot_torque_surface

    rng = np.random.default_rng(0)
    for joint, mp in MAPPINGS.items():
        data = [r["samples"][joint] for r in results if "samples" in r]
        if not data:
            continue
        q, qd, tau = np.concatenate(data, axis=1)
        for exertion, mask in ((mp.negative, tau < 0), (mp.positive, tau >= 0)):
            idx = np.flatnonzero(mask)
            if idx.size > max_samples:
                idx = rng.choice(idx, max_samples, replace=False)
            theta, omega = anderson_coordinates(exertion, q[idx], qd[idx])
            plot_torque_surface(
                exertion,
                *REF_BODY,
                out / f"torque_{exertion}.png",
                theta=theta,
                omega=omega,
                torque=np.abs(tau[idx]),
                title=f"{exertion.replace('_', ' ')} (torques scaled to {REF_BODY[0]:g} kg, {REF_BODY[1]:g} m)",
            )


def _fmt(v) -> str:
    return (
        "n/a"
        if v is None or (isinstance(v, float) and not math.isfinite(v))
        else (f"{v:.3f}" if isinstance(v, float) else str(v))
    )


def _report(out: Path, s: dict, rejected, rows: list[dict] | None = None) -> None:
    st, fd = s["step_trigger"], s["final_displacement"]
    ps, pb, mt = s["peak_speed"], s["peak_speed_before_step"], s["min_ttbos"]
    run, split = s.get("run"), s.get("split")
    falls, nar = s["falls"], s.get("not_at_rest", 0)
    lines = [
        "# Validation against the human push trials",
        "",
        f"{s['n_trials']} trials"
        + (f" of {run['subjects']} subjects" if run else "")
        + f" simulated, push gain a_PUSH = {s['a_push']:g}; {falls} simulated fall{'' if falls == 1 else 's'}, "
        f"{nar} run{'' if nar == 1 else 's'} that did not fall but {'was' if nar == 1 else 'were'} still moving at "
        "the end (every person came to rest). Every figure below is over all of these trials unless it says otherwise.",
        "",
    ]
    if run:
        lines += [
            f"- command: `{run['command']}`",
            f"- parameters: {run['params']}",
            f"- trial table: `{run['trials']}` ({run['table_trials']} trials; sha256 {run['trials_sha256'][:16]}…)",
            f"- pushrecovery {run['pushrecovery_version']}",
            "",
        ]
    if split:
        lines += [
            f"Subjects held out by {split['rule']}: {', '.join(split['held_out_subjects'])}; the others "
            f"({len(split['calibration_subjects'])}) are its calibration subjects. The shipped parameters were "
            "calibrated on the calibration subjects' trials of the shared data, so over all trials the figures are "
            "partly in-sample; the held-out subjects' own figures are in the next section.",
            "",
        ]
    lines += _held_out_lines(s.get("held_out"))
    lines += [
        "## Step trigger ('positive' = a step)",
        "",
        f"sensitivity {_fmt(st['sensitivity'])}, precision {_fmt(st['precision'])}, accuracy {_fmt(st['accuracy'])} "
        f"(tp {st['tp']}, fp {st['fp']}, tn {st['tn']}, fn {st['fn']}); Brier score {_fmt(st['brier'])}"
        + (
            f" (step probabilities over {s['repeats']} noisy runs per trial)"
            if s.get("repeats", 1) > 1
            else " (deterministic: 1 - accuracy)"
        ),
        "",
        "![confusion](confusion.png)",
        "",
        "## Final CoM displacement (trials where the person stepped)",
        "",
        f"MAE {_fmt(fd['mae_m'])} m, RMSE {_fmt(fd['rmse_m'])} m, r {_fmt(fd['corr'])} (n = {fd['n']}"
        + (
            f"; counted with them, {k} trial{'' if k == 1 else 's'} where the simulation fell, its displacement that "
            "of the fallen body: the crosses in the figure)"
            if (k := sum(1 for r in (rows or []) if r["measured_step"] and r["simulated_outcome"] == "fell"))
            else ")"
        ),
        "",
        "| where the simulation | n | MAE [m] | mean error (sim - people) [m] | share of the MAE [m] |",
        "|---|---|---|---|---|",
        *(
            f"| {label} | {fd[k]['n']} | {_fmt(fd[k]['mae_m'])} | {_fmt(fd[k]['bias_m'])} | {_fmt(fd[k]['share_m'])} |"
            for k, label in (("both_stepped", "stepped too"), ("missed_steps", "did not step"))
        ),
        "",
        "![displacement](displacement.png)",
        "",
        "## Peak CoM speed and least time to the BoS boundary (all trials)",
        "",
        "The table's `MaxSpeed` and `MinTtb` stop at the step onset (whole trial without a step);",
        "its whole-trial peak speed is `MaxLinMom_xf` / mass.",
        "",
        "| measure | MAE | r | n |",
        "|---|---|---|---|",
        f"| peak speed, whole trial [m/s] | {_fmt(ps['mae_m_s'])} | {_fmt(ps['corr'])} | {ps['n']} |",
        f"| peak speed before the step [m/s] | {_fmt(pb['mae_m_s'])} | {_fmt(pb['corr'])} | {pb['n']} |",
        f"| least TtBoS before the step [s] | {_fmt(mt['mae_s'])} | {_fmt(mt['corr'])} | {mt['n']} |",
        "",
        f"Median least TtBoS, people / simulation: {_fmt(mt['measured_median_stepped_s'])} / "
        f"{_fmt(mt['simulated_median_stepped_s'])} s where the person stepped, "
        f"{_fmt(mt['measured_median_stood_s'])} / {_fmt(mt['simulated_median_stood_s'])} s where they stood.",
        "",
        "## By push direction",
        "",
        "| angle | n | sensitivity | precision | accuracy | Brier | disp. n (person stepped) | disp. MAE [m] | disp. r | peak-speed MAE [m/s] | before-step peak-speed MAE [m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for a, v in s["by_angle"].items():
        lines.append(
            f"| {a} | {v['n_trials']} | {_fmt(v['step_trigger']['sensitivity'])} | {_fmt(v['step_trigger']['precision'])}"
            f" | {_fmt(v['step_trigger']['accuracy'])} | {_fmt(v['step_trigger']['brier'])}"
            f" | {v['final_displacement'].get('n', 'n/a')} | {_fmt(v['final_displacement']['mae_m'])} | "
            f"{_fmt(v['final_displacement']['corr'])} | {_fmt(v['peak_speed']['mae_m_s'])} |"
            f" {_fmt(v['peak_speed_before_step']['mae_m_s'])} |"
        )
    lines += [
        "",
        "## Sway before the step, by direction and intensity",
        "",
        "Medians over the trials where the person stood; step rates over all trials of the cell.",
        "",
        *sway_markdown(s["sway"]),
    ]
    lines += ["", "## Lower-limb torques within the Anderson (2007) limits (fraction of ticks from the push onset)", ""]
    lines += [f"- {k}: {_fmt(v)}" for k, v in s["torque_within_limits"].items()]
    lines += [
        "",
        "Limit surfaces T(θ, ω) with a random 20 000 of every 10th simulated tick from the push onset "
        "(white under, red over; the counts in each legend are of that sample):",
        "",
    ]
    lines += [f"![{k}](torque_{k}.png)" for k in s["torque_within_limits"] if (out / f"torque_{k}.png").exists()]
    xo = s.get("crossover_counts", {})
    lines += [
        "",
        "## Step type: side step or crossover (trials where person and simulation stepped)",
        "",
        f"Agreement of the first step's type (`crossover_agreement`): {_fmt(s['crossover_agreement'])} over "
        f"{s['crossover_agreement_n']} trials; of them the people began {xo.get('measured', 'n/a')} with a crossover "
        f"and the simulation {xo.get('simulated', 'n/a')}. Over the side and oblique pushes alone (after a push "
        f"from behind every person side-steps): {_fmt(s.get('crossover_agreement_lateral', math.nan))} over "
        f"{s.get('crossover_agreement_lateral_n', 'n/a')} trials; Cohen's kappa "
        f"{_fmt(s.get('crossover_kappa', math.nan))}"
        + (
            " (the simulation took no crossover: the agreement is the share of people who side-stepped)."
            if xo.get("simulated") == 0
            else "."
        ),
        "",
    ]
    tr = s.get("com_trajectory")
    if tr is None:
        lines += [
            "",
            "CoM trajectory: no measured CoM series with its force series next to the trials (or --trajectory-runs 0).",
        ]
    else:
        spm = tr["spm"]
        verdict = (
            f"not run (it needs at least {tr.get('spm_min_runs', 2)} runs that did not fall, and curves with a spread)"
            if spm is None
            else ("differ" if spm["h0_rejected"] else "no difference found")
        )
        where = (
            ""
            if not spm or not spm["clusters"]
            else " over "
            + ", ".join(
                f"{a / CAPTURE_RATE:.2f}-{b / CAPTURE_RATE:.2f} s (simulated {'above' if sign > 0 else 'below'}, "
                f"p {'< 0.001' if pv < 0.001 else f'= {pv:.3f}'})"
                for (a, b, pv), sign in zip(
                    spm["clusters"], spm.get("cluster_signs", [1] * len(spm["clusters"])), strict=True
                )
            )
        )
        if spm and "threshold" in spm:
            df = spm.get("df") or ()
            where += f" (critical t* = {spm['threshold']:.2f}" + (
                f", df = {df[-1]:g}; alpha = {spm['alpha']:g}, two-tailed)" if df else ")"
            )
        lines += [
            "",
            "## CoM trajectory of the trial with a measured series (paper Figs. 11-12)",
            "",
            f"{tr['trial']} ({tr['body']['height_m']:g} m, {tr['body']['mass_kg']:g} kg), pushed with the measured force "
            f"series; {tr['runs']} runs with a varied push (spreads assumed, not measured: s.d. of the direction {tr['spread_sd']['angle_deg']:g} deg, height "
            f"{tr['spread_sd']['height_m']:g} m, force {tr['spread_sd']['force_scale']:g}): "
            + ", ".join(f"{v} {k}" for k, v in tr["outcomes"].items())
            + f". Mean, s.d. and the SPM test are over the {tr.get('statistics_over', 'runs')}. "
            f"Displacement after {tr['window_s']:.2f} s: measured {tr['measured_final_m']:.3f} m, simulated "
            f"{tr['simulated_final_mean_m']:.3f} ± {tr['simulated_final_sd_m']:.3f} m; RMS difference of the mean "
            f"{tr['rms_difference_m']:.3f} m. SPM{{t}} one-sample test against the measured curve: {verdict}{where}.",
            "",
            "![trajectory](trajectory.png)",
        ]
    for st in s.get("series_trials", []):
        ms, ss = st["measured_step_onset_s"], st["simulated_step_onset_s"]
        lines += [
            "",
            f"{st['trial']} as a table trial (fitted push): RMS CoM velocity error over time against its measured "
            f"series {st['velocity_rms_error_m_s']:.3f} m/s (the calibration's eqs. 16-17 term); step onset after the "
            f"push's start: measured {_fmt(ms)} s (its force series' onset plus the simulated pulse's rise to 5 % "
            f"of its peak), simulated {_fmt(ss)} s.",
        ]
    lines += _disagreements(rows or [])
    if rejected:
        lines += ["", "## Rows not simulated", ""] + [f"- row {r}: {why}" for r, why in rejected]
    lines += ["", "## Terms", ""] + [f"- **{t}**: {m}." for t, m in TERMS]
    (out / "report.md").write_text("\n".join(lines) + "\n")


#: trials listed in the report's table of the largest displacement errors
WORST_SHOWN = 10


def _held_out_lines(h: dict | None) -> list[str]:
    """The report's section of the held-out subjects' own figures, overall and by direction."""
    if not h:
        return []
    lines = [
        f"## Held-out subjects ({', '.join(h['subjects'])}: {h['n_trials']} trials)",
        "",
        "| trials | n | sensitivity | precision | accuracy | displacement n (person stepped) | MAE [m] | r |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, v in (("all", h), *((f"{a} deg", v) for a, v in h["by_angle"].items())):
        st, fd = v["step_trigger"], v["final_displacement"]
        lines.append(
            f"| {label} | {v['n_trials']} | {_fmt(st['sensitivity'])} | {_fmt(st['precision'])} | "
            f"{_fmt(st['accuracy'])} | {fd.get('n', 'n/a')} | {_fmt(fd['mae_m'])} | {_fmt(fd['corr'])} |"
        )
    return [*lines, ""]


#: the report's closing glossary: (term, meaning)
TERMS = (
    (
        "angle",
        "push direction in the horizontal plane: 90 deg from behind (the body driven forward, +y), 0 and "
        "180 deg the two side pushes (driving the CoM to -x and +x), 45 and 135 deg oblique from behind",
    ),
    ("intensity L / M / H", "the trial table's low, medium and high push intensities (PushName PL / PM / PH)"),
    ("trial id SUBJECT/SC/PUSHNAME", "the subject, the condition SCIndex (0 or 1) and the push's name"),
    (
        "a step, 'positive'",
        "the person (StepIndex) or the simulation took at least one step; sensitivity, "
        "precision and accuracy count a step as positive (paper §7.3)",
    ),
    ("final displacement", "the horizontal distance of the CoM at the end of the trial from where it stood"),
    (
        "share of the MAE",
        "each part's sum of absolute errors over all the trials where the person stepped: the "
        "two parts add up to the MAE",
    ),
    (
        "Brier score",
        "mean squared difference of the simulated step probability and the person's step (0 or 1); "
        "for a deterministic run 1 - accuracy",
    ),
    (
        "TtBoS",
        "time to the boundary of the base of support: the distance along the CoM velocity to the "
        "boundary over the speed (paper eq. 4); MinTtb is the table's least value before the step",
    ),
    (
        "MaxSpeed, MaxLinMom_xf",
        "the table's peak CoM speed up to the step onset, and its whole-trial peak "
        "linear momentum (divided by the mass: the whole-trial peak speed)",
    ),
    ("a_PUSH", "the push gain: the simulated push is a_PUSH times the measured one (1: physical)"),
    (
        "side step, crossover",
        "the first step's type: a crossover crosses the stance leg (CrossoverIndex 1); "
        "every other step, forward and backward ones included, is a 'side step' (CrossoverIndex -1), as in the table",
    ),
    (
        "Anderson limit",
        "the maximum joint torque T(theta, omega) of Anderson et al. 2007 at the joint's angle "
        "and velocity; its fast eccentric branch falls to 0 for some exertions, where any torque counts as over",
    ),
)


def _disagreements(rows: list[dict]) -> list[str]:
    """The report's table of the people who stepped with the largest displacement errors,
    each with the id that ``pushrecovery simulate --trial`` takes to show its run."""
    st = [r for r in rows if r["measured_step"]]
    if not st:
        return []
    worst = sorted(st, key=lambda r: -abs(r["simulated_displacement_m"] - r["measured_displacement_m"]))[:WORST_SHOWN]
    lines = [
        "",
        f"## The largest displacement errors ({len(worst)} of the {len(st)} trials where the person stepped)",
        "",
        "| trial | angle | people: displacement [m] | simulation: outcome, steps, displacement [m] | error "
        "(sim - people) [m] |",
        "|---|---|---|---|---|",
    ]
    for r in worst:
        lines.append(
            f"| {r['subject']}/{r['sc_index']}/{r['push_name']} | {r['angle_deg']:g} | "
            f"{r['measured_displacement_m']:.3f} | {r['simulated_outcome']}, {r['n_steps']}, "
            f"{r['simulated_displacement_m']:.3f} | {r['simulated_displacement_m'] - r['measured_displacement_m']:+.3f} |"
        )
    lines += ["", "Watch one: `pushrecovery simulate --trial SUBJECT/SC/PUSHNAME --out DIR` (its video and summary)."]
    return lines


__all__ = ["run_validation", "summarize", "write_validation"]
