"""Validation pipeline on synthetic trials with known measured answers."""

from __future__ import annotations

import dataclasses
import json

import pytest

from conftest import run_cli
from pushrecovery.analysis.validate import run_validation, summarize, write_validation
from pushrecovery.data.trials import Trial
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import default_params
from pushrecovery.sim.variability import Variability


def _trial(**kw) -> Trial:
    base = Trial("S1", 0, "PL90_1", "L", 90.0, 70.0, 1.70, False, 15.0, 55.0, 0.6, None, 0.8, 0.2, 0.0, 0.02, 0)
    return dataclasses.replace(base, **kw)


TRIALS = [
    _trial(),  # small push, the person stood: the model stands too
    _trial(
        subject="S2",
        push_name="PH90_1",
        intensity="H",
        stepped=True,
        impulse=42.0,
        peak_force=150.0,
        duration=0.75,
        step_onset=1.3,
        final_y=0.5,
        crossover=-1,
        max_speed=0.9,
    ),
]


@pytest.fixture(scope="module")
def results():
    return run_validation(TRIALS, default_params(), workers=1)


def test_rows_and_summary(results, tmp_path):
    rows = [r["row"] for r in results]
    assert [r["measured_step"] for r in rows] == [0, 1]
    assert rows[0]["simulated_step"] == 0 and rows[0]["simulated_outcome"] == "stood"
    assert rows[1]["simulated_step"] == 1  # a 150 N, 0.75 s push from behind is stepped
    s = summarize(results, default_params())
    st = s["step_trigger"]
    assert (st["tp"], st["fp"], st["tn"], st["fn"]) == (1, 0, 1, 0)
    assert st["accuracy"] == 1.0 and st["brier"] == 0.0  # deterministic: Brier = 1 - accuracy
    assert s["final_displacement"]["n"] == 1
    assert s["final_displacement"]["mae_m"] == pytest.approx(abs(rows[1]["simulated_displacement_m"] - 0.5))
    fd = s["final_displacement"]
    assert (fd["both_stepped"]["n"], fd["missed_steps"]["n"]) == (1, 0)  # the one stepper was stepped
    assert fd["both_stepped"]["share_m"] + fd["missed_steps"]["share_m"] == pytest.approx(fd["mae_m"])
    assert set(s["by_angle"]) == {"90"}
    tw = s["torque_within_limits"]
    assert set(tw) == {
        f"{j}_{e}" for j, e in (("hip", "extension"), ("hip", "flexion"), ("knee", "extension"), ("knee", "flexion"))
    } | {"ankle_plantarflexion", "ankle_dorsiflexion"}
    assert all(0.85 <= v <= 1.0 for v in tw.values())  # measured 0.895 (dorsiflexion) to 0.995
    assert s["a_push"] == default_params().a_PUSH
    write_validation(tmp_path, results, s, [(7, "example rejected row")])
    for f in (
        "trials.csv",
        "validation.json",
        "report.md",
        "confusion.png",
        "displacement.png",
        "torque_ankle_plantarflexion.png",
        "torque_knee_extension.png",
        "torque_hip_flexion.png",
    ):
        assert (tmp_path / f).is_file(), f
    assert json.loads((tmp_path / "validation.json").read_text())["n_trials"] == 2
    report = (tmp_path / "report.md").read_text()
    assert "row 7: example rejected row" in report
    # the one person who stepped, as the trial id simulate --trial takes, with both outcomes
    assert "## The largest displacement errors (1 of the 1 trials where the person stepped)" in report
    assert f"| {rows[1]['subject']}/{rows[1]['sc_index']}/{rows[1]['push_name']} | 90 | 0.500 |" in report
    assert f"{rows[1]['simulated_displacement_m']:.3f} |" in report


def test_a_write_that_fails_leaves_the_folder_as_it_was(results, tmp_path, monkeypatch):
    """A figure that cannot be written (a full disk) after trials.csv and validation.json
    were: one-line error naming the folder, and none of the new files in it."""
    import errno

    import pushrecovery.validation.metrics as metrics

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(metrics, "plot_scatter", full_disk)
    out = tmp_path / "val"
    out.mkdir()
    (out / "trials.csv").write_text("an earlier validation\n")
    with pytest.raises(PushRecoveryError, match=r"'.*val' cannot be written: No space left on device"):
        write_validation(out, results, summarize(results, default_params()), [])
    assert [p.name for p in out.iterdir()] == ["trials.csv"]
    assert (out / "trials.csv").read_text() == "an earlier validation\n"


def test_an_earlier_validations_figures_do_not_stay(results, tmp_path):
    """A trajectory figure or torque surface of an earlier validation in the folder,
    which this one does not draw, is removed; other files stay."""
    from pushrecovery.io.run_folder import MARKER

    out = tmp_path / "val"
    write_validation(out, results, summarize(results, default_params()), [])
    # an earlier validation that also drew these two (its marker lists them)
    for name in ("trajectory.png", "torque_old_exertion.png", "mine.txt"):
        (out / name).write_text("earlier\n")
    marker = json.loads((out / MARKER).read_text())
    marker["files"] += ["trajectory.png", "torque_old_exertion.png"]
    (out / MARKER).write_text(json.dumps(marker))
    write_validation(out, results, summarize(results, default_params()), [])
    names = {p.name for p in out.iterdir()}
    assert "mine.txt" in names and "trials.csv" in names
    assert "trajectory.png" not in names and "torque_old_exertion.png" not in names


def test_files_no_earlier_run_wrote_are_kept_run_after_run(results, tmp_path):
    """Files named like a validation's figures that pushrecovery did not write stay, in a
    folder of the user's own and after any number of validations into it."""
    out = tmp_path / "val"
    out.mkdir()
    for name in ("trajectory.png", "torque_my_analysis.png"):
        (out / name).write_text("mine\n")
    for _ in range(2):
        write_validation(out, results, summarize(results, default_params()), [])
        assert (out / "trajectory.png").read_text() == "mine\n"
        assert (out / "torque_my_analysis.png").read_text() == "mine\n"


def test_parallel_equals_serial(results):
    par = run_validation(TRIALS, default_params(), workers=2)
    assert [r["row"] for r in par] == [r["row"] for r in results]


def test_cli_reports_a_malformed_table(tmp_path):
    bad = tmp_path / "trials.csv"
    bad.write_text("a,b,c\n1,2,3\n")
    rc, _, err = run_cli(["validate", "--trials", bad, "--out", tmp_path / "out"])
    assert rc == 2 and "pushrecovery: error:" in err and str(bad) in err
    assert not (tmp_path / "out").exists()


def test_repeats_give_step_probabilities_and_their_brier_score():
    """A push at the model's step threshold (the low-intensity median from behind) with
    perceived-velocity noise: the probability is the fraction of runs that stepped, the
    rows are those of each trial's first run, and the Brier score is computed by hand."""
    near = _trial(peak_force=58.0, duration=0.58, impulse=58.0 * 0.58 * 0.5)
    noise = Variability(seed=0, velocity_noise=0.03)
    res = run_validation([near, TRIALS[1]], default_params(), workers=2, variability=noise, repeats=4)
    first = run_validation([near], default_params(), variability=noise)[0]["row"]
    runs = [
        run_validation([near], default_params(), variability=dataclasses.replace(noise, seed=k))[0] for k in range(4)
    ]
    p = sum(r["row"]["simulated_step"] for r in runs) / 4
    rows = [r["row"] for r in res]
    assert rows[0]["simulated_step_probability"] == p
    assert {k: v for k, v in rows[0].items() if k != "simulated_step_probability"} == {
        k: v for k, v in first.items() if k != "simulated_step_probability"
    }
    q = rows[1]["simulated_step_probability"]
    s = summarize(res, default_params())
    assert s["step_trigger"]["brier"] == pytest.approx(((p - 0.0) ** 2 + (q - 1.0) ** 2) / 2)
    with pytest.raises(PushRecoveryError, match="without noise"):
        run_validation(TRIALS, default_params(), repeats=2)


def test_sway_table_on_hand_made_rows():
    """Step rates over each cell; medians over the trials where the person stood; rows as
    written (numbers) or read back from trials.csv (strings) give the same table."""
    from pushrecovery.analysis.validate import sway_markdown, sway_table

    def row(angle, intensity, m_step, s_step, m_speed, s_speed, m_ttb, s_ttb):
        return {
            "angle_deg": angle,
            "intensity": intensity,
            "measured_step": m_step,
            "simulated_step": s_step,
            "measured_peak_speed_before_step_m_s": m_speed,
            "simulated_peak_speed_before_step_m_s": s_speed,
            "measured_min_ttbos_s": m_ttb,
            "simulated_min_ttbos_s": s_ttb,
        }

    rows = [
        row(0.0, "L", 0, 0, 0.10, 0.05, 1.0, 2.0),
        row(0.0, "L", 0, 1, 0.20, 0.07, 0.8, 1.6),
        row(0.0, "L", 0, 0, 0.30, 0.09, 0.6, ""),  # no simulated TtBoS recorded
        row(0.0, "L", 1, 1, 0.90, 0.50, 0.1, 0.2),  # a stepper: in the rates only
        row(90.0, "H", 1, 1, 0.50, 0.30, 0.2, 0.4),
    ]
    table = sway_table(rows)
    assert [(c["angle_deg"], c["intensity"], c["n"], c["n_stood"]) for c in table] == [
        (0.0, "L", 4, 3),
        (90.0, "H", 1, 0),
    ]
    lat = table[0]
    assert (lat["step_rate_measured"], lat["step_rate_simulated"]) == (0.25, 0.5)
    assert lat["speed_before_step_measured_m_s"] == pytest.approx(0.20)
    assert lat["speed_before_step_simulated_m_s"] == pytest.approx(0.07)
    assert lat["min_ttbos_measured_s"] == pytest.approx(0.8)
    assert lat["min_ttbos_simulated_s"] == pytest.approx(1.8)  # median of the two recorded
    assert table[1]["speed_before_step_measured_m_s"] is None  # no one stood
    as_read = [{k: (str(v) if not isinstance(v, str) else v) for k, v in r.items()} for r in rows]
    assert sway_table(as_read) == table
    lines = sway_markdown(table)
    assert len(lines) == 4 and "| 0 | L | 4 | 0.25 / 0.50 | 3 | 0.200 / 0.070 | 0.800 / 1.800 |" in lines
    assert "n/a / n/a" in lines[3]


def test_torque_limits_count_the_ticks_from_the_push_onset_on():
    """The Anderson check and the figures' samples start at the push: the quiet standing
    before it (1 s of a trial's run) is not counted."""
    import numpy as np

    from pushrecovery import simulate
    from pushrecovery.analysis.validate import EXERTIONS, _trial_result
    from pushrecovery.data.scenario import trial_scenario

    trial = TRIALS[0]
    r = simulate(trial_scenario(trial, params=default_params()))
    res = _trial_result(trial, r)
    k0 = int(np.searchsorted(r.recording.time, r.scenario.push.start - 1e-9))
    after = r.recording.n - k0
    assert 0 < k0 < r.recording.n
    hip = [ex for ex in EXERTIONS if ex.startswith("hip")]
    assert len(hip) == 2 and sum(res["within"][ex][0] for ex in hip) == 2 * after  # both sides, every tick
    assert res["samples"]["hip"].shape == (3, 2 * len(range(0, after, 10)))


def test_run_validation_checks_its_arguments():
    from pushrecovery.analysis.validate import run_validation
    from pushrecovery.errors import PushRecoveryError
    from pushrecovery.params import default_params

    for args, kw, fragment in (
        (("abc", default_params()), {}, "needs a list of trials"),
        (([None], default_params()), {}, "run_validation's trial 0 must be a Trial"),
        (([], "x"), {}, "run_validation's params must be a ModelParams"),
        (([], default_params()), dict(variability="x"), "run_validation's variability must be a Variability"),
        (([], default_params()), dict(workers="1"), "workers = '1': must be an integer >= 1"),
    ):
        with pytest.raises(PushRecoveryError, match=fragment):
            run_validation(*args, **kw)


def test_the_report_says_how_it_was_run_and_scores_the_held_out_subjects_alone(results, tmp_path):
    """validation.json's run / split / held_out (the CLI fills the first two) become the
    report's record of the command, parameters and data, the split, and a section of the
    held-out subjects' own figures; the report ends with its terms."""
    from pushrecovery.analysis.validate import subset_summary

    held = subset_summary(results, ["S2"])
    assert held["subjects"] == ["S2"] and held["n_trials"] == 1
    assert held["step_trigger"]["tp"] == 1 and set(held["by_angle"]) == {"90"}
    assert subset_summary(results, ["nobody"]) is None
    s = summarize(results, default_params())
    s["run"] = {
        "command": "pushrecovery validate --out x",
        "params": "the shipped calibrated set",
        "trials": "t/trials.csv",
        "trials_sha256": "0" * 64,
        "table_trials": 2,
        "subjects": 2,
        "pushrecovery_version": "0.1.0",
    }
    s["split"] = {"rule": "a rule", "calibration_subjects": ["S1"], "held_out_subjects": ["S2"]}
    s["held_out"] = held
    write_validation(tmp_path, results, s, [])
    report = (tmp_path / "report.md").read_text()
    assert "2 trials of 2 subjects simulated" in report and "0 simulated falls" in report
    assert "- command: `pushrecovery validate --out x`" in report and "sha256 0000000000000000" in report
    assert "Subjects held out by a rule: S2; the others (1)" in report
    assert "## Held-out subjects (S2: 1 trials)" in report and "| 90 deg | 1 | 1.000 |" in report
    assert report.rstrip().splitlines()[-1].startswith("- **Anderson limit**")


def test_the_report_gives_the_spm_tests_threshold_and_p_values(tmp_path):
    """The SPM sentence states each cluster's p, the critical t* and the degrees of freedom
    (the shipped validation's summary, docs/validation_calibrated.json, as the input)."""
    import re
    from pathlib import Path

    from pushrecovery.analysis.validate import _report

    s = json.loads((Path(__file__).resolve().parents[1] / "docs" / "validation_calibrated.json").read_text())
    assert s["com_trajectory"]["spm"]["clusters"], "the shipped validation's SPM test found clusters"
    _report(tmp_path, s, [], [])
    report = (tmp_path / "report.md").read_text()
    assert re.search(r"\(simulated (above|below), p (< 0\.001|= 0\.\d{3})\)", report)
    assert re.search(r"critical t\* = \d+\.\d\d, df = \d+; alpha = 0\.05, two-tailed", report)
    assert "spreads assumed, not measured" in report
