"""Measured series as calibration targets: the velocity-trajectory (eqs. 16-17) and
step-onset terms, on hand-made cases, on simulated "measurements" with known parameters,
and on the shared data (skipped without it)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from conftest import need_series, run_cli
from pushrecovery.calibration.cost import CostWeights, simulate_task, trial_error
from pushrecovery.data.scenario import PUSH_START, trial_sim_config
from pushrecovery.data.series import (
    SeriesTarget,
    attach_series,
    measured_trajectory,
    onset_offset,
    series_errors,
)
from pushrecovery.data.trials import CAPTURE_RATE, Trial, calibration_sample, load_trials
from pushrecovery.params import default_params
from pushrecovery.push.profile import Profile


def _trial(**kw) -> Trial:
    base = Trial("S", 0, "PH90_1", "H", 90.0, 70.0, 1.75, True, 40.0, 148.0, 0.6, 3.3, 0.2, 0.8, 0.0, 1.0, -1)
    return dataclasses.replace(base, **kw)


def test_series_errors_on_known_cases():
    n = 201  # 1 s at 200 Hz
    v = np.column_stack([np.zeros(n), np.linspace(0.0, 1.0, n)])
    target = SeriesTarget(velocity=v, step_onset=0.4)
    assert target.window == pytest.approx(1.0)
    # a simulation on a coarser clock, 0.25 s before the onset, with the same velocity
    t = np.arange(0.0, 2.0, 0.004)
    onset = 0.25
    sim = np.column_stack([np.zeros_like(t), t - onset, np.zeros_like(t)])  # linear: interpolation is exact
    e = series_errors(target, t, sim, onset, 0.4)
    assert e["velocity_rms"] == pytest.approx(0.0, abs=1e-9) and e["step_onset_error"] == pytest.approx(0.0)
    # a constant error (0.3, 0.4) m/s: RMS of its norm, 0.5 m/s; onset 0.1 s late
    e = series_errors(target, t, sim + np.array([0.3, 0.4, 9.0]), onset, 0.5)
    assert e["velocity_rms"] == pytest.approx(0.5) and e["step_onset_error"] == pytest.approx(0.1)
    # no step on one side: no onset error (the step-mismatch term pays)
    assert series_errors(target, t, sim, onset, None)["step_onset_error"] is None
    assert series_errors(dataclasses.replace(target, step_onset=None), t, sim, onset, 0.4)["step_onset_error"] is None


def test_onset_offset_is_the_first_5_percent_sample():
    assert onset_offset(Profile("rectangle"), 0.6) == 0.0
    # triangle: s = 2u rises past 0.05 at u = 0.025
    assert onset_offset(Profile("triangle"), 0.8) == pytest.approx(0.025 * 0.8, abs=0.8 / 2000)
    # power sine: sin(pi u)^p = 0.05 at u = asin(0.05^(1/p)) / pi
    p = Profile("power-sine", exponent=2.87)
    assert onset_offset(p, 0.63) == pytest.approx(math.asin(0.05 ** (1 / 2.87)) / math.pi * 0.63, abs=0.63 / 2000)


def test_trial_error_adds_the_series_terms_only_where_a_series_is():
    target = SeriesTarget(velocity=np.zeros((10, 2)), step_onset=0.6)
    plain = _trial()
    with_series = dataclasses.replace(plain, series=target)
    assert plain == with_series  # the series is no part of a trial's identity
    o = {
        "outcome": "stepped",
        "stepped": True,
        "displacement": plain.final_displacement,
        "pre_step_speed": plain.max_speed,
        "peak_speed": None,
        "at_rest": True,
        "velocity_rms": 0.3,
        "step_onset_error": 0.2,
    }
    w = CostWeights(w_trajectory=2.0, w_onset=5.0)
    assert trial_error(plain, o, w) == 0.0
    assert trial_error(with_series, o, w) == pytest.approx(2.0 * 0.3 + 5.0 * 0.2)
    assert trial_error(with_series, {**o, "step_onset_error": None}, w) == pytest.approx(0.6)
    assert trial_error(with_series, o, CostWeights(w_trajectory=0.0, w_onset=0.0)) == 0.0


def test_calibration_sample_takes_the_series_trials_first():
    trials = [_trial(subject=f"S{i}", angle=a, push_name=f"PH{a:g}_1") for i, a in enumerate((0.0, 45.0, 90.0, 135.0))]
    marked = dataclasses.replace(trials[2], series=SeriesTarget(velocity=np.zeros((3, 2)), step_onset=None))
    pool = [*trials[:2], marked, trials[3]]
    got = calibration_sample(pool, 2, seed=0)
    assert len(got) == 2 and got[0] is marked and got[1] is not marked
    assert calibration_sample(pool, 1, seed=0) == [marked]
    assert len(calibration_sample(pool, 9, seed=0)) == 4


def test_the_term_is_zero_at_the_parameters_that_made_the_series_and_grows_away_from_them():
    """A "measured" series simulated with known parameters (its velocity sampled from the
    recording at the instants the push force first exceeds 5 % of its peak and on):
    the same parameters reproduce it, others do not."""
    from pushrecovery.api import simulate
    from pushrecovery.data.scenario import trial_scenario

    trial = _trial(peak_force=110.0, impulse=33.0, duration=0.6)
    known = default_params()
    res = simulate(trial_scenario(trial, sim=trial_sim_config(), params=known))
    rec = res.recording
    f = np.linalg.norm(rec.push_force, axis=1)
    k = int(np.argmax(f > 0.05 * f.max()))
    onset = rec.time[k]
    assert PUSH_START < onset < PUSH_START + 0.1 * trial.duration
    grid = onset + np.arange(int(2.0 * CAPTURE_RATE) + 1) / CAPTURE_RATE
    vel = np.column_stack([np.interp(grid, rec.time, rec.com_vel[:, i]) for i in range(2)])
    step = res.summary["first_step_onset_s"]
    assert step is not None
    target = SeriesTarget(velocity=vel, step_onset=step - (onset - PUSH_START))
    measured = dataclasses.replace(trial, series=target)
    o = simulate_task((measured, known, trial_sim_config()))
    # the control tick (5 ms) bounds the onset instant found from the recording
    assert o["velocity_rms"] < 0.02 and o["step_onset_error"] < 0.006
    # doubled velocity compensation (0.3 times it, this test's perturbation until session
    # 23, changes the series by 2.4 cm/s rms only since the first swing has none of it)
    other = dataclasses.replace(known, a_VEL=2.0 * known.a_VEL)
    o2 = simulate_task((measured, other, trial_sim_config()))
    assert o2["velocity_rms"] > 5 * max(o["velocity_rms"], 0.005)


def test_shared_series_is_attached_to_its_trial():
    root = need_series()
    trials = attach_series(load_trials(root), root)
    marked = [t for t in trials if t.series is not None]
    assert [(t.subject, t.push_name) for t in marked] == [("BAB0597A", "PH90_2")]
    s = marked[0].series
    m = measured_trajectory(root)
    # its step onset: StepFrame on the series' clock, minus the push onset
    assert s.step_onset == pytest.approx(marked[0].step_onset - m.onset)
    assert 0.4 < s.step_onset < 0.8
    # the measured velocity peaks at the trial's whole-trial peak speed (MaxLinMom_xf / mass)
    assert np.hypot(*s.velocity.T).max() == pytest.approx(marked[0].peak_speed, rel=0.02)
    assert 2.0 < s.window <= 3.0
    # a table without that trial gets no series (no near match)
    rest = [t for t in load_trials(root) if t.subject != "BAB0597A"]
    assert all(t.series is None for t in attach_series(rest, root))
    # the cost of the shipped parameters on it: finite and positive velocity error
    o = simulate_task((marked[0], default_params(), trial_sim_config()))
    assert 0.0 < o["velocity_rms"] < 2.0


def test_calibrate_holdout_puts_the_series_trial_into_the_cost(tmp_path):
    root = need_series()
    out = tmp_path / "cal"
    argv = ["calibrate", "--trials", root, "--names", "a_VEL", "--holdout", "CHA0296A,DEL0696A"]
    argv += ["--max-trials", "1", "--particles", "2", "--iters", "1", "--workers", "1", "--out", out, "--quiet"]
    rc, _, err = run_cli(argv)
    assert rc == 0, err
    meta = json.loads((out / "calibration.json").read_text())
    assert meta["validation_subjects"] == ["CHA0296A", "DEL0696A"]
    assert meta["trials"] == meta["series_trials"] == ["BAB0597A/PH90_2/SC0"]  # the name alone is two trials
    assert "velocity-trajectory and step-onset terms on" in (out / "params.toml").read_text()
    for bad, msg in (("NOPE", "unknown subject"), (",", "name at least one subject")):
        bad_argv = ["calibrate", "--trials", root, "--names", "a_VEL", "--holdout", bad, "--out", tmp_path / "x"]
        rc, _, err = run_cli([*bad_argv, "--quiet"])
        assert rc == 2 and msg in err and not (tmp_path / "x").exists()


def test_validation_rows_carry_the_series_errors_and_cost_as_the_calibration_does():
    root = need_series()
    from pushrecovery.analysis.validate import ROW_COLUMNS, _simulate_trial, row_outcome

    trial = next(t for t in attach_series(load_trials(root), root) if t.series is not None)
    params = default_params()
    row = _simulate_trial(trial, params)["row"]
    assert set(row) == set(ROW_COLUMNS)
    # both onsets from the simulated pulse's start; their difference is the onset error
    assert row["measured_step_onset_s"] > trial.series.step_onset
    assert abs(row["measured_step_onset_s"] - row["simulated_step_onset_s"]) == pytest.approx(row["step_onset_error_s"])
    assert row["velocity_rms_error_m_s"] > 0.0
    # the same trial cost from the row as from the calibration's own simulation
    direct = simulate_task((trial, params, trial_sim_config()))
    assert trial_error(trial, row_outcome(row)) == pytest.approx(trial_error(trial, direct), rel=1e-12)
    # a trial without a series: those columns stay empty
    plain = dataclasses.replace(trial, series=None)
    row = _simulate_trial(plain, params)["row"]
    assert row["measured_step_onset_s"] == row["velocity_rms_error_m_s"] == row["step_onset_error_s"] == ""


def test_series_files_that_do_not_fit_together_are_refused(tmp_path):
    from pushrecovery.errors import PushRecoveryError

    t = _trial()
    assert attach_series([t], tmp_path) == [t]  # no series in the folder: nothing attached
    rows = [",".join(f"{0.01 * i:g}" for i in range(60)) for _ in range(3)]
    (tmp_path / "trial_com.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "trial_force.csv").write_text(",".join(["0"] * 10 + ["50"] * 30) + "\n")
    with pytest.raises(PushRecoveryError, match="40 samples.*60: the two series must share one 200 Hz clock"):
        attach_series([t], tmp_path)
    (tmp_path / "trial_force.csv").write_text(",".join(["0"] * 20 + ["50"] * 40) + "\n")
    # they fit, but no trial of the list has that push (50 N, 10 N·s): none gets the series
    assert attach_series([t], tmp_path)[0].series is None
    (tmp_path / "trial_force.csv").write_text(",".join(["-3"] * 20 + ["-1.5"] * 40) + "\n")
    with pytest.raises(
        PushRecoveryError, match=r"trial_force.csv: the force series has no positive value \(its largest is -1.5 N\)"
    ):
        attach_series([t], tmp_path)


def test_a_series_name_that_is_a_folder_is_an_error(tmp_path):
    """A folder named like a series file is not 'no series here'."""
    from pushrecovery.data.series import COM_FILE, FORCE_FILE, has_series
    from pushrecovery.errors import PushRecoveryError

    (tmp_path / COM_FILE).write_text("0\n")
    (tmp_path / FORCE_FILE).mkdir()
    with pytest.raises(PushRecoveryError, match=f"{FORCE_FILE}: is not a file"):
        has_series(tmp_path)
    assert not has_series(tmp_path / "elsewhere")


@pytest.mark.parametrize("present", ["trial_com.csv", "trial_force.csv"])
def test_a_series_file_without_its_partner_is_an_error(tmp_path, present):
    """One of the pair alone (a file lost in a copy) is not 'no series here'."""
    from pushrecovery.data.series import COM_FILE, FORCE_FILE, has_series
    from pushrecovery.errors import PushRecoveryError

    (tmp_path / present).write_text("0\n")
    missing = FORCE_FILE if present == COM_FILE else COM_FILE
    with pytest.raises(PushRecoveryError, match=f"{present} has no partner {missing}"):
        has_series(tmp_path)


def test_a_table_without_the_series_trial_draws_no_trajectory_figure(tmp_path):
    """The series in a folder belong to one trial; a table that lacks it (here three rows
    of another subject) gets no trajectory comparison, not a comparison with the nearest
    other trial (a 0° push compared with the measured push from behind)."""
    root = need_series()
    lines = (root / "trials.csv").read_text().splitlines()
    head, rows = lines[0], [r for r in lines[1:] if r.split(";")[0] == "DEL0696A"][:3]
    folder = tmp_path / "table"
    folder.mkdir()
    (folder / "trials.csv").write_text("\n".join([head, *rows]) + "\n")
    for name in ("trial_com.csv", "trial_force.csv"):
        (folder / name).symlink_to(root / name)
    out = tmp_path / "v"
    rc, _, err = run_cli(
        ["validate", "--trials", folder, "--trajectory-runs", 2, "--workers", 1, "--out", out, "--quiet"]
    )
    assert rc == 0, err
    assert "no trajectory figure: no trial of" in err
    summary = json.loads((out / "validation.json").read_text())
    assert summary.get("com_trajectory") is None and summary["series_trials"] == []
    assert not list(out.glob("trajectory*.png"))
