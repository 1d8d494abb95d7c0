"""The human push trials: table and series loaders, subject split, trial pushes and scenarios.

The measured data is third-party human-subject data and is never copied here: the tests
read it from ``$PUSHRECOVERY_DATA`` or ``../shared/data/push-trials`` next to the
repository and skip when it is absent. Malformed-file tests write small synthetic files.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from statistics import median

import numpy as np
import pytest

from pushrecovery import SimConfig, simulate
from pushrecovery.data import (
    Trial,
    default_data_dir,
    load_series,
    load_trials,
    power_sine_profile,
    stratified_sample,
    subject_split,
    trial_push,
    trial_scenario,
)
from pushrecovery.data.scenario import PUSH_START, shape_comparison
from pushrecovery.data.trials import REQUIRED_COLUMNS
from pushrecovery.errors import PushRecoveryError
from pushrecovery.push.push import direction_vector, resolve_push

REPO = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    env = os.environ.get("PUSHRECOVERY_DATA")
    return Path(env) if env else REPO / ".." / "shared" / "data" / "push-trials"


def need_data(name: str = "trials.csv") -> Path:
    p = data_dir() / name
    if not p.is_file():
        pytest.skip(f"the push-trial data ({p}) is absent: set PUSHRECOVERY_DATA to its folder")
    return p


@pytest.fixture(scope="module")
def real_trials() -> list[Trial]:
    return load_trials(need_data())


# ---------------------------------------------------------------- synthetic table

# Made-up values (not measured data), one row per dict; "Extra" is an unused column.
SYNTH = [
    dict(Pseudo="AAA01", SCIndex="0", PushName="PL90_1", angle="90", mass="70.0", height="1.75", StepIndex="0",
         Impulse="15.0", MaxForce="50.0", PerturbationDuration="0.6", StepFrame="1200", MinTtb="0.8",
         MaxSpeed="0.2", CrossoverIndex="0", Final_CoM_x="0.01", Final_CoM_y="0.05", Extra="x"),
    dict(Pseudo="AAA01", SCIndex="1", PushName="PH0_2", angle="0", mass="70.0", height="1.75", StepIndex="2",
         Impulse="30.0", MaxForce="90.0", PerturbationDuration="0.75", StepFrame="400", MinTtb="0.1",
         MaxSpeed="0.5", CrossoverIndex="1.0", Final_CoM_x="-0.3", Final_CoM_y="0.4", Extra="y"),
    dict(Pseudo="BBB02", SCIndex="0", PushName="PM135_1", angle="135", mass="55.5", height="1.6", StepIndex="2",
         Impulse="20.0", MaxForce="70.0", PerturbationDuration="0.65", StepFrame="500", MinTtb="0.3",
         MaxSpeed="0.4", CrossoverIndex="-1.0", Final_CoM_x="0.2", Final_CoM_y="0.1", Extra="z"),
]  # fmt: skip


def write_table(path: Path, rows: list[dict], sep: str = ";", drop: str | None = None) -> Path:
    cols = [c for c in rows[0] if c != drop]
    lines = [sep.join(cols)] + [sep.join(r[c] for c in cols) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def bad_rows(row: int, **changes) -> list[dict]:
    rows = [dict(r) for r in SYNTH]
    rows[row - 1].update(changes)
    return rows


def test_default_data_dir(monkeypatch, tmp_path):
    monkeypatch.setenv("PUSHRECOVERY_DATA", str(tmp_path))
    assert default_data_dir() == tmp_path
    monkeypatch.delenv("PUSHRECOVERY_DATA")
    assert default_data_dir() == (REPO / ".." / "shared" / "data" / "push-trials").resolve()


def test_synthetic_table_loads(tmp_path):
    path = write_table(tmp_path / "trials.csv", SYNTH)
    trials = load_trials(path)
    assert load_trials(tmp_path) == trials  # a folder means its trials.csv
    assert [t.row for t in trials] == [1, 2, 3]
    a, b, c = trials
    assert (a.subject, a.sc_index, a.push_name, a.intensity, a.angle) == ("AAA01", 0, "PL90_1", "L", 90.0)
    assert (a.mass, a.height, a.stepped, a.step_onset, a.crossover) == (70.0, 1.75, False, None, 0)
    assert (a.impulse, a.peak_force, a.duration) == (15.0, 50.0, 0.6)
    assert a.area_ratio == pytest.approx(0.5)
    assert (b.intensity, b.stepped, b.step_onset, b.crossover) == ("H", True, 2.0, 1)
    assert b.final_displacement == pytest.approx(0.5)
    assert (c.intensity, c.crossover, c.min_ttb, c.max_speed) == ("M", -1, 0.3, 0.4)
    assert c.peak_speed is None  # no MaxLinMom_xf column
    ok, rejected = load_trials(path, strict=False)
    assert ok == trials and rejected == []


def check_error(path: Path, fragments: list[str]) -> None:
    with pytest.raises(PushRecoveryError) as exc:
        load_trials(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert str(path) in msg
    for f in fragments:
        assert f in msg, msg


def test_missing_column(tmp_path):
    path = write_table(tmp_path / "t.csv", SYNTH, drop="MaxForce")
    check_error(path, ["header", "missing column 'MaxForce'"])
    with pytest.raises(PushRecoveryError, match="missing column"):
        load_trials(path, strict=False)  # a file-level error raises in both modes


def test_wrong_delimiter(tmp_path):
    path = write_table(tmp_path / "t.csv", SYNTH, sep=",")
    check_error(path, ["header", "must be ';'-separated", "column 'Pseudo,SCIndex"])
    with pytest.raises(PushRecoveryError, match="';'-separated"):
        load_trials(path, strict=False)


@pytest.mark.parametrize(
    "row,change,fragments",
    [
        (2, {"mass": "nan"}, ["row 2 (line 3)", "column 'mass'", "not a finite number"]),
        (1, {"Impulse": "inf"}, ["row 1", "column 'Impulse'", "not a finite number"]),
        (3, {"MaxForce": "abc"}, ["row 3", "column 'MaxForce'", "'abc' is not a number"]),
        (1, {"height": "1,75"}, ["row 1", "column 'height'", "decimal separator"]),
        (2, {"MinTtb": ""}, ["row 2", "column 'MinTtb'", "empty value"]),
        (3, {"angle": "100"}, ["row 3", "column 'angle'", "100 is not one of 0, 45, 90, 135, 180"]),
        (1, {"StepIndex": "1"}, ["row 1", "column 'StepIndex'", "not one of 0, 2"]),
        (2, {"Impulse": "-3"}, ["row 2", "column 'Impulse'", "out of range"]),
        (2, {"MaxForce": "-90"}, ["row 2", "column 'MaxForce'", "out of range"]),
        (2, {"PerturbationDuration": "0"}, ["row 2", "column 'PerturbationDuration'", "out of range"]),
        (1, {"height": "2.5"}, ["row 1", "column 'height'", "between 1.4 and 2.1 m"]),
        (1, {"mass": "250"}, ["row 1", "column 'mass'", "between 30 and 200 kg"]),
        (
            1,
            {"mass": "35", "height": "2.0"},
            ["row 1", "columns 'mass', 'height'", "body-mass index", "between 10 and 60 kg/m^2"],
        ),
        (1, {"Impulse": "40"}, ["row 1", "column 'Impulse'", "1.333 x MaxForce x PerturbationDuration"]),
        (1, {"Impulse": "3"}, ["row 1", "column 'Impulse'", "0.100 x MaxForce", "0.15-0.95", "push-shape family"]),
        (2, {"CrossoverIndex": "0"}, ["row 2", "column 'CrossoverIndex'", "contradicts StepIndex 2"]),
        (3, {"PushName": "PX135_1"}, ["row 3", "column 'PushName'", "'PX135_1'"]),
        (3, {"PushName": "PM45_1"}, ["row 3", "column 'PushName'", "names angle 45"]),
        (2, {"StepFrame": "nan"}, ["row 2", "column 'StepFrame'"]),
    ],
)
def test_bad_value(tmp_path, row, change, fragments):
    path = write_table(tmp_path / "t.csv", bad_rows(row, **change))
    check_error(path, fragments)
    trials, rejected = load_trials(path, strict=False)  # reported, not dropped silently
    assert [t.row for t in trials] == [r for r in (1, 2, 3) if r != row]
    assert len(rejected) == 1 and rejected[0][0] == row
    assert fragments[1] in rejected[0][1]


def test_optional_peak_momentum_column(tmp_path):
    rows = [dict(r, MaxLinMom_xf=m) for r, m in zip(SYNTH, ("14.0", "56.0", "33.3"), strict=True)]
    trials = load_trials(write_table(tmp_path / "t.csv", rows))
    assert [t.peak_speed for t in trials] == pytest.approx([0.2, 0.8, 0.6])
    rows[1]["MaxLinMom_xf"] = "-1"
    check_error(write_table(tmp_path / "t.csv", rows), ["row 2", "column 'MaxLinMom_xf'", "out of range"])


def test_non_stepper_step_frame_is_ignored(tmp_path):
    path = write_table(tmp_path / "t.csv", bad_rows(1, StepFrame="nan"))
    assert load_trials(path)[0].step_onset is None


def test_row_with_missing_cells_and_empty_files(tmp_path):
    path = tmp_path / "t.csv"
    write_table(path, SYNTH)
    path.write_text(path.read_text() + "CCC03;0;PL0_1\n")
    check_error(path, ["row 4 (line 5)", "has 3 values, the header has 17 columns"])
    assert [r for r, _ in load_trials(path, strict=False)[1]] == [4]
    path.write_text("")
    check_error(path, ["header", "empty"])
    path.write_text(";".join(REQUIRED_COLUMNS) + "\n")
    check_error(path, ["row 1", "no data rows"])
    with pytest.raises(PushRecoveryError, match="cannot read trial table"):
        load_trials(tmp_path / "absent.csv")


def test_missing_default_data_says_where_to_point(tmp_path, monkeypatch):
    """No data at the default folder: the error names it and both ways to give another."""
    monkeypatch.setenv("PUSHRECOVERY_DATA", str(tmp_path / "none"))
    with pytest.raises(PushRecoveryError, match=r"no push-trial data at .*none.*\(\$PUSHRECOVERY_DATA\)") as exc:
        load_trials()
    assert "--trials" in str(exc.value) and "\n" not in str(exc.value)


# ---------------------------------------------------------------- series


def test_series_synthetic(tmp_path):
    p = tmp_path / "trial_com.csv"
    p.write_text("0,1,2,3\n4,5,6,7\n8,9,10,11\n")
    np.testing.assert_array_equal(load_series(p), np.arange(12.0).reshape(3, 4))
    col = tmp_path / "force.csv"
    col.write_text("0\n1.5\n3\n")
    np.testing.assert_array_equal(load_series(col), [[0.0, 1.5, 3.0]])
    cases = [
        ("0,1,2,3\n4,nan,6,7\n8,9,10,11\n", ["row 2, column 2", "not a finite number"]),
        ("0,1,2,3\n4,5,x,7\n8,9,10,11\n", ["row 2, column 3", "'x' is not a number"]),
        ("0,1,2,3\n4,5,6\n8,9,10,11\n", ["row 2", "3 samples, but row 1 has 4"]),
        ("0,1,2,3\n4,5,6,7\n", ["2 row(s)", "expected 3"]),
        ("0;1;2;3\n4;5;6;7\n8;9;10;11\n", ["row 1", "must be ','-separated"]),
    ]
    for text, fragments in cases:
        p.write_text(text)
        with pytest.raises(PushRecoveryError) as exc:
            load_series(p)
        msg = str(exc.value)
        assert str(p) in msg and "\n" not in msg
        for f in fragments:
            assert f in msg, msg
    col.write_text("0\ninf\n3\n")
    with pytest.raises(PushRecoveryError, match=r"row 2, column 1: 'inf'"):
        load_series(col)


def test_series_real():
    com = load_series(need_data("trial_com.csv"))
    force = load_series(need_data("trial_force.csv"))
    assert com.shape == (3, 1074) and force.shape == (1, 1074)
    assert force.max() == pytest.approx(148, abs=1)
    assert np.trapezoid(np.clip(force[0], 0, None), dx=1 / 200) == pytest.approx(40, abs=1)
    assert com[1, -1] - com[1, 0] == pytest.approx(1.07, abs=0.03)  # y is the push direction
    for k in "LMH":
        s = load_series(need_data(f"com_{k}.csv"))
        assert s.shape[0] == 6 and 900 <= s.shape[1] <= 1150
        assert np.median(s[2]) == pytest.approx(0.98, abs=0.05)  # CoM height


# ---------------------------------------------------------------- real table


def test_real_table_facts(real_trials):
    trials = real_trials
    assert len(trials) == 818
    assert load_trials(need_data(), strict=False)[1] == []
    assert len({t.subject for t in trials}) == 14
    assert sorted({t.angle for t in trials}) == [0, 45, 90, 135, 180]
    for t in trials:  # one body per subject
        first = next(u for u in trials if u.subject == t.subject)
        assert (t.height, t.mass) == (first.height, first.mass)

    def rate(ts):
        return sum(t.stepped for t in ts) / len(ts)

    by_int = {k: [t for t in trials if t.intensity == k] for k in "LMH"}
    rates = [rate(by_int[k]) for k in "LMH"]
    assert rates[0] < rates[1] < rates[2]
    assert rates == pytest.approx([0.19, 0.50, 0.79], abs=0.08)
    by_angle = {a: rate([t for t in trials if t.angle == a]) for a in (0, 45, 90, 135, 180)}
    assert max(by_angle, key=by_angle.get) == 90
    assert [median(t.impulse for t in by_int[k]) for k in "LMH"] == pytest.approx([14, 22, 33], rel=0.15)
    assert [median(t.peak_force for t in by_int[k]) for k in "LMH"] == pytest.approx([53, 67, 86], rel=0.1)
    assert 0.4 < median(t.area_ratio for t in trials) < 0.55
    steppers = [t for t in trials if t.stepped]
    assert all(t.step_onset is not None and t.crossover in (-1, 1) for t in steppers)
    assert all(t.crossover == -1 for t in steppers if t.angle == 90)
    assert all(t.crossover == 0 and t.step_onset is None for t in trials if not t.stepped)
    acc = sum((t.min_ttb < 0.5) == t.stepped for t in trials) / len(trials)
    assert acc == pytest.approx(0.90, abs=0.05)


def test_max_speed_stops_at_the_step_onset(real_trials):
    """The table's MaxSpeed is the peak CoM speed before the step: in the one trial with
    a CoM series it is the peak of the series up to StepFrame, not of the whole series
    (whose peak is MaxLinMom_xf / mass); without a step the two columns agree."""
    from scipy.signal import savgol_filter

    t = next(u for u in real_trials if (u.subject, u.sc_index, u.push_name) == ("BAB0597A", 0, "PH90_2"))
    com = load_series(need_data("trial_com.csv"))
    speed = np.hypot(*savgol_filter(com[:2], 41, 3, deriv=1, delta=1 / 200, axis=1))
    k = round(t.step_onset * 200)
    assert speed[:k].max() == pytest.approx(t.max_speed, abs=0.01)
    assert speed.max() == pytest.approx(t.peak_speed, abs=0.02)
    assert speed.max() > 1.5 * t.max_speed
    ratio = [t.max_speed / t.peak_speed for t in real_trials if not t.stepped]
    assert median(ratio) == pytest.approx(1.0, abs=0.01)
    assert median(t.max_speed / t.peak_speed for t in real_trials if t.stepped) < 0.8


# ---------------------------------------------------------------- subject split


def synthetic_trials(n_subjects: int = 10, per_subject: int = 3) -> list[Trial]:
    base = synthetic_trial()
    return [
        dataclasses.replace(base, subject=f"S{i:02d}", row=i * per_subject + j + 1)
        for i in range(n_subjects)
        for j in range(per_subject)
    ]


def synthetic_trial() -> Trial:
    return Trial("S", 0, "PM90_1", "M", 90.0, 70.0, 1.75, False, 20.0, 70.0, 0.6, None, 0.8, 0.3, 0.0, 0.1, 0)


@pytest.mark.parametrize("source", ["synthetic", "real"])
def test_subject_split(source, request):
    trials = synthetic_trials() if source == "synthetic" else request.getfixturevalue("real_trials")
    n_subj = len({t.subject for t in trials})
    cal, val = subject_split(trials, 0.3, seed=1)
    s_cal, s_val = {t.subject for t in cal}, {t.subject for t in val}
    assert not s_cal & s_val
    assert len(cal) + len(val) == len(trials)
    assert len(s_val) == round(0.3 * n_subj)
    assert subject_split(trials, 0.3, seed=1) == (cal, val)
    assert {frozenset(t.subject for t in subject_split(trials, 0.3, seed=s)[1]) for s in range(6)} != {frozenset(s_val)}
    for bad in (0.0, 1.0, float("nan")):
        with pytest.raises(PushRecoveryError, match="validation fraction"):
            subject_split(trials, bad, seed=1)


def test_stratified_sample_spreads_over_directions_and_outcomes(real_trials):
    pick = stratified_sample(real_trials, 10, seed=0)
    assert len(pick) == len(set(id(t) for t in pick)) == 10
    angles = [t.angle for t in pick]
    assert sorted(set(angles)) == [0.0, 45.0, 90.0, 135.0, 180.0]
    assert all(angles.count(a) == 2 for a in set(angles))
    assert 4 <= sum(t.stepped for t in pick) <= 6  # alternating steppers and non-steppers
    assert len({t.intensity for t in pick}) == 3
    assert stratified_sample(real_trials, 10, seed=0) == pick  # deterministic
    assert stratified_sample(real_trials, 10, seed=1) != pick
    everything = stratified_sample(real_trials, 10_000, seed=0)  # capped at the pool, no repeats
    assert sorted(t.row for t in everything) == sorted(t.row for t in real_trials)
    with pytest.raises(PushRecoveryError, match="sample size 0"):
        stratified_sample(real_trials, 0, seed=0)


# ---------------------------------------------------------------- trial pushes


def check_push(trial: Trial, character) -> None:
    cfg = trial_push(trial)
    assert (cfg.profile, cfg.start, cfg.angle) == ("power-sine", PUSH_START, trial.angle)
    push = resolve_push(cfg, character)
    u = np.linspace(0.0, 1.0, 4001)
    force = push.force_at(push.start + u * push.duration)
    measured_impulse = push.mean_force(push.start - 0.1, push.end + 0.1) * (push.duration + 0.2)
    assert force.max() == pytest.approx(trial.peak_force, rel=0.01)
    assert push.duration == pytest.approx(trial.duration, rel=0.01)
    assert measured_impulse == pytest.approx(trial.impulse, rel=0.01)
    assert np.trapezoid(force, u * push.duration) == pytest.approx(trial.impulse, rel=0.01)
    assert push.impulse == pytest.approx(trial.impulse, rel=1e-9)  # exact by construction
    np.testing.assert_allclose(push.direction, direction_vector(trial.angle))


def test_real_trial_pushes(real_trials, character):
    for t in real_trials[:50]:
        check_push(t, character)


@pytest.mark.parametrize("ratio", np.linspace(0.35, 0.65, 7))
def test_synthetic_trial_pushes(ratio, character):
    base = synthetic_trial()
    for peak, duration in ((40.0, 0.45), (120.0, 1.2)):
        t = dataclasses.replace(base, peak_force=peak, duration=duration, impulse=ratio * peak * duration)
        check_push(t, character)
    prof = power_sine_profile(ratio)
    assert prof.area == pytest.approx(ratio, rel=1e-12)
    u = np.linspace(0, 1, 201)
    np.testing.assert_allclose(prof.value(u), prof.value(1 - u), atol=1e-12)  # symmetric
    assert prof.value(0.5) == 1.0


def test_area_ratio_outside_the_family_is_refused():
    with pytest.raises(PushRecoveryError, match="area ratio"):
        power_sine_profile(1.2)


def test_shape_comparison_favours_power_sine():
    need_data("trial_force.csv")
    res = shape_comparison(data_dir())
    tab = res["table"]["shapes"]
    assert tab["power-sine"]["rms"] < tab["triangle"]["rms"] < tab["half-sine"]["rms"]
    assert tab["power-sine"]["rms"] == pytest.approx(9.4, abs=0.3)
    assert tab["power-sine"]["impulse"] == pytest.approx(res["table"]["impulse"], rel=1e-9)


def test_trial_scenario_simulates():
    path = data_dir() / "trials.csv"
    trial = load_trials(path)[0] if path.is_file() else synthetic_trial()
    scen = trial_scenario(trial, sim=SimConfig(duration=5.0))
    assert (scen.body.height, scen.body.mass) == (trial.height, trial.mass)
    res = simulate(scen)
    assert res.recording.time[-1] > trial.duration + PUSH_START  # the whole push was applied
    # the simulated push is the trial's times the push gain a_PUSH
    assert res.summary["push_impulse_applied_Ns"] == pytest.approx(scen.params.a_PUSH * trial.impulse, rel=0.01)
    assert res.push.peak == pytest.approx(scen.params.a_PUSH * trial.peak_force, rel=1e-12)


def test_validate_of_a_table_without_one_simulable_row_is_an_error(tmp_path):
    """Every row rejected: one line naming the table, the count and the first reason;
    exit status 2 and no output folder (not a report of 0 trials)."""
    from conftest import run_cli

    rows = [dict(r, mass="nan") for r in SYNTH]
    path = write_table(tmp_path / "trials.csv", rows)
    out = tmp_path / "val"
    rc, stdout, err = run_cli(["validate", "--trials", path, "--out", out, "--quiet", "--skip-bad-rows"])
    assert rc == 2 and stdout == ""
    assert err.count("\n") == 1, err
    assert "can be simulated: 3 rejected, the first (row 1) because column 'mass': 'nan'" in err
    assert not out.exists()


@pytest.mark.parametrize("command", ["validate", "calibrate"])
def test_a_malformed_row_stops_validate_and_calibrate(tmp_path, command):
    """One bad row in an otherwise good table: by default the one-line error naming the
    file, row and column, status 2, nothing written (a malformed data file is bad input);
    ``--skip-bad-rows`` is how to run the rest."""
    from conftest import run_cli

    rows = [dict(r) for r in SYNTH]
    rows[1]["mass"] = "nan"
    path = write_table(tmp_path / "trials.csv", rows)
    out = tmp_path / "out"
    rc, stdout, err = run_cli([command, "--trials", path, "--out", out, "--quiet"])
    assert rc == 2 and stdout == ""
    assert err.count("\n") == 1, err
    assert f"{path}: row 2" in err and "column 'mass': 'nan'" in err and "--skip-bad-rows" in err
    assert not out.exists()


def test_validate_skips_bad_rows_only_when_asked(tmp_path):
    """``--skip-bad-rows``: the bad row is reported on stderr and in report.md, the others
    are simulated (status 0)."""
    from conftest import run_cli

    rows = [dict(r) for r in SYNTH]
    rows[1]["mass"] = "nan"
    path = write_table(tmp_path / "trials.csv", rows)
    out = tmp_path / "val"
    argv = ["validate", "--trials", path, "--out", out, "--quiet", "--skip-bad-rows", "--workers", "1"]
    rc, _, err = run_cli([*argv, "--trajectory-runs", "0"])
    assert rc == 0, err
    assert f"row 2 of {path} not simulated: column 'mass': 'nan'" in err
    assert json.loads((out / "validation.json").read_text())["n_trials"] == len(SYNTH) - 1
    assert "row 2: column 'mass': 'nan'" in (out / "report.md").read_text()


@pytest.mark.parametrize("subjects", [",", ""])
def test_validate_with_no_subject_named_is_an_error(tmp_path, subjects):
    from conftest import run_cli

    path = write_table(tmp_path / "trials.csv", SYNTH)
    out = tmp_path / "val"
    rc, stdout, err = run_cli(["validate", "--trials", path, "--subjects", subjects, "--out", out, "--quiet"])
    assert rc == 2 and stdout == "" and err.count("\n") == 1, err
    assert f"--subjects {subjects!r}: name at least one subject" in err and not out.exists()


@pytest.mark.parametrize("command", ["validate", "calibrate"])
def test_an_output_folder_that_is_the_data_folder_is_refused(tmp_path, command):
    """validate's table and the trial table are both trials.csv: writing the report into
    the data's folder would destroy the input. One line, exit 2, the table unchanged."""
    from conftest import run_cli

    path = write_table(tmp_path / "trials.csv", SYNTH)
    before = path.read_bytes()
    for trials in (tmp_path, path):
        rc, stdout, err = run_cli([command, "--trials", trials, "--out", tmp_path, "--quiet"])
        assert rc == 2 and stdout == "" and err.count("\n") == 1, err
        assert "is the trial data's folder" in err and "--out" in err
        assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trials.csv"]


@pytest.mark.parametrize("command", ["validate", "calibrate"])
def test_an_output_folder_that_holds_the_linked_table_is_refused(tmp_path, command):
    """--trials through a symbolic link: the folder of the table it points to is the data's
    folder too."""
    from conftest import run_cli

    real = tmp_path / "real"
    real.mkdir()
    path = write_table(real / "trials.csv", SYNTH)
    before = path.read_bytes()
    link = tmp_path / "link"
    link.mkdir()
    (link / "trials.csv").symlink_to(path)
    for trials in (link, link / "trials.csv"):
        rc, stdout, err = run_cli([command, "--trials", trials, "--out", real, "--quiet"])
        assert rc == 2 and stdout == "" and err.count("\n") == 1, err
        assert "is the trial data's folder" in err
        assert path.read_bytes() == before


def test_a_negative_trajectory_run_count_is_refused_before_any_simulation(tmp_path, monkeypatch):
    import pushrecovery.analysis.validate as validate
    from conftest import run_cli

    def never(*a, **k):
        raise AssertionError("simulated before the options were checked")

    monkeypatch.setattr(validate, "run_validation", never)
    path = write_table(tmp_path / "trials.csv", SYNTH)
    rc, stdout, err = run_cli(["validate", "--trials", path, "--trajectory-runs", "-1", "--out", tmp_path / "v"])
    assert rc == 2 and err.count("\n") == 1 and "--trajectory-runs -1" in err, err
    assert not (tmp_path / "v").exists()


@pytest.mark.parametrize("command", ["validate", "calibrate"])
def test_an_output_path_that_leads_into_the_data_folder_is_refused(tmp_path, command):
    """--out data/new/.. does not exist yet but is the data folder once made."""
    from conftest import run_cli

    path = write_table(tmp_path / "trials.csv", SYNTH)
    before = path.read_bytes()
    rc, _, err = run_cli([command, "--trials", tmp_path, "--out", f"{tmp_path}/new/..", "--quiet"])
    assert rc == 2 and err.count("\n") == 1 and "is the trial data's folder" in err, err
    assert path.read_bytes() == before


def test_the_split_and_sample_helpers_name_bad_arguments():
    from pushrecovery.data.trials import stratified_sample, subject_split

    trials = [
        Trial(f"S{i}", 0, "PL90_1", "L", 90.0, 70.0, 1.7, bool(i % 2), 15.0, 55.0, 0.6, None, 0.8, 0.2, 0.0, 0.02, 0)
        for i in range(4)
    ]
    for args, message in (
        ((trials, "0.3", 0), "validation fraction = '0.3': must be a number between 0 and 1"),
        ((trials, 0.3, -1), "seed = -1: must be an integer >= 0"),
        (([1, 2], 0.3, 0), r"subject_split: the trials must be Trials \(from load_trials\), got 1"),
    ):
        with pytest.raises(PushRecoveryError, match=message):
            subject_split(*args)
    for args, message in (
        ((trials, 2.5, 0), "sample size 2.5: must be an integer >= 1"),
        ((trials, 3, 1.5), "seed = 1.5"),
        (([trials[0], "S1"], 3, 0), r"stratified_sample: the trials must be Trials \(from load_trials\), got 'S1'"),
    ):
        with pytest.raises(PushRecoveryError, match=message):
            stratified_sample(*args)
    with pytest.raises(PushRecoveryError, match="load_trials needs a trial table or its folder, got 3"):
        load_trials(3)
