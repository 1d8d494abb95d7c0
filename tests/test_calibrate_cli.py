"""`pushrecovery calibrate` end to end on a tiny budget (needs the trial data)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from conftest import run_cli
from pushrecovery.params import load_params

DATA = Path(os.environ.get("PUSHRECOVERY_DATA", Path(__file__).resolve().parents[1].parent / "shared/data/push-trials"))


def test_calibrate_cli_tiny(tmp_path):
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    out = tmp_path / "cal"
    argv = [
        "calibrate",
        "--trials",
        DATA,
        "--names",
        "a_VEL",
        "--max-trials",
        "2",
        "--particles",
        "2",
        "--iters",
        "1",
        "--sim-duration",
        "2.5",
        "--angles",
        "90",
        "--workers",
        "1",
        "--out",
        out,
        "--weights",
        "w_rest=0.5",
        "--quiet",
    ]
    rc, _, err = run_cli(argv)
    assert rc == 0, err
    meta = json.loads((out / "calibration.json").read_text())
    assert meta["names"] == ["a_VEL"] and len(meta["history"]) == 1
    assert meta["weights"]["w_rest"] == 0.5 and meta["weights"]["w_step"] == 1.0
    assert not set(meta["calibration_subjects"]) & set(meta["validation_subjects"])
    p = load_params(out / "params.toml")
    assert p.a_VEL == pytest.approx(meta["values"][0])
    assert (out / "history.png").is_file()
    # resuming the finished run returns at once with the same result
    rc, _, _ = run_cli(argv)
    assert rc == 0 and json.loads((out / "calibration.json").read_text())["values"] == meta["values"]
    # resuming with another problem: one line naming what differs, both values, and how to go on
    before = sorted((f.name, f.read_bytes()) for f in out.iterdir())
    other = list(argv)
    other[argv.index("--particles") + 1], other[argv.index("--weights") + 1] = "3", "w_rest=0.4"
    rc, _, err = run_cli(other)
    assert rc == 2 and err.count("\n") == 1, err
    assert (
        f"checkpoint {out / 'checkpoint_cma.json'} belongs to another calibration: n_particles 2 there, 3 now; "
        "weights.w_rest 0.5 there, 0.4 now; start afresh with --no-resume" in err
    ), err
    assert sorted((f.name, f.read_bytes()) for f in out.iterdir()) == before  # nothing written


def test_calibrate_cli_refuses_bad_weights(tmp_path):
    for arg, msg in (
        ("w_nope=1", "'w_nope' is not a cost weight"),
        ("w_rest", "must read NAME=VALUE"),
        ("w_rest=-1", "'w_rest=-1': VALUE must be a finite number from 0 to 1e+06"),
        ("w_step=nan", "'w_step=nan': VALUE must be a finite number from 0 to 1e+06"),
        ("w_step=inf", "'w_step=inf': VALUE must be a finite number"),
        ("w_step=1,w_step=2", "w_step is given twice"),
    ):
        rc, _, err = run_cli(["calibrate", "--names", "a_VEL", "--weights", arg, "--out", tmp_path / "x"])
        assert rc == 2 and msg in err, err
        assert not (tmp_path / "x").exists()


def test_calibrate_cli_refuses_unknown_parameter(tmp_path):
    rc, _, err = run_cli(["calibrate", "--names", "bogus", "--out", tmp_path / "x"])
    assert rc == 2 and "unknown parameter 'bogus'" in err


@pytest.mark.parametrize("names", ["T", "kp_hip,a_VEL", "S"])
def test_joint_stage_refuses_what_its_cost_cannot_inform(tmp_path, names):
    """The joint stage's cost (tracking error + effort) compares with no measurement: it
    calibrates joint gains only, and a model parameter is refused before anything runs."""
    bad = [n for n in names.split(",") if not n.startswith(("kp_", "kd_"))][0]
    missing = tmp_path / "no-such-trials"  # were the names let through, the run would stop here
    argv = ["calibrate", "--stage", "joint", "--names", names, "--trials", missing, "--out", tmp_path / "x"]
    rc, out, err = run_cli(argv)
    assert rc == 2 and out == "" and err.count("\n") == 1, err
    assert f"--stage joint cannot calibrate {bad}: " in err and "allowed are kp_waist, kd_waist" in err
    assert "kd_elbow" in err and not (tmp_path / "x").exists()


def test_joint_stage_takes_the_gains_and_the_model_stage_any_parameter(tmp_path):
    from pushrecovery.calibration.cost import JOINT_STAGE_PARAMS

    assert all(n.startswith(("kp_", "kd_")) for n in JOINT_STAGE_PARAMS) and len(JOINT_STAGE_PARAMS) == 18
    missing = tmp_path / "no-such-trials"  # the names pass; the run then stops at the missing table
    for stage, names in (("joint", "kp_hip,kd_swing_knee"), ("joint", None), ("model", "T,kp_ankle")):
        argv = ["calibrate", "--stage", stage, "--trials", missing, "--out", tmp_path / "x"]
        rc, _, err = run_cli(argv + (["--names", names] if names else []))
        assert rc == 2 and "cannot calibrate" not in err and str(missing) in err, err


def test_the_joint_stage_runs_end_to_end(tmp_path):
    """``--stage joint`` (eqs. 13-15) on a tiny budget: it writes its files, and the cost it
    reports is the joint-stage cost of the gains it wrote (a check of the model stage's
    weights type once stopped it before any simulation)."""
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    out = tmp_path / "joint"
    argv = ["calibrate", "--stage", "joint", "--trials", DATA, "--names", "kp_hip,kd_hip", "--particles", "2"]
    argv += ["--iters", "1", "--max-trials", "2", "--sim-duration", "2", "--workers", "1", "--out", out, "--quiet"]
    rc, _, err = run_cli(argv)
    assert rc == 0, err
    assert {"params.toml", "calibration.json", "history.png"} <= {p.name for p in out.iterdir()}
    doc = json.loads((out / "calibration.json").read_text())
    p = load_params(out / "params.toml")
    assert doc["stage"] == "joint" and [p.kp_hip, p.kd_hip] == doc["values"]
    from pushrecovery.calibration.cost import JointStageWeights, combine, simulate_task
    from pushrecovery.data.scenario import trial_sim_config
    from pushrecovery.data.trials import load_trials

    assert set(doc["weights"]) == set(vars(JointStageWeights()))
    chosen = [t for t in load_trials(DATA) if f"{t.subject}/{t.push_name}/SC{t.sc_index}" in doc["trials"]]
    assert len(chosen) == 2
    outcomes = [simulate_task((t, p, trial_sim_config(2.0))) for t in chosen]
    assert doc["cost"] == pytest.approx(combine(chosen, outcomes, JointStageWeights()), rel=1e-6)


def test_a_lost_dask_scheduler_is_a_one_line_error():
    """A scheduler gone mid-calibration (a real one, closed while its tasks run): one line
    that says the checkpoint is kept, not distributed's traceback."""
    import threading
    import time

    from distributed import LocalCluster

    from pushrecovery.calibration.cost import DaskEvaluator
    from pushrecovery.errors import PushRecoveryError

    cluster = LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=":0"
    )
    ev = DaskEvaluator(cluster.scheduler_address)
    timer = threading.Timer(0.5, cluster.close)
    timer.start()
    try:
        with pytest.raises(PushRecoveryError, match="lost the dask scheduler .* run the same command again to resume"):
            ev.map(time.sleep, [2.0, 2.0])
    finally:
        timer.join()
        cluster.close()
        ev.close()


def test_validate_subject_filter(tmp_path):
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    rc, _, err = run_cli(["validate", "--trials", DATA, "--subjects", "NOPE", "--out", tmp_path / "v"])
    assert rc == 2 and "unknown subject(s) NOPE" in err
    from pushrecovery.data.trials import load_trials

    first = load_trials(DATA)[0].subject
    rc, _, err = run_cli(
        [
            "validate",
            "--trials",
            DATA,
            "--subjects",
            first,
            "--limit",
            "2",
            "--trajectory-runs",
            "0",
            "--workers",
            "1",
            "--out",
            tmp_path / "v",
            "--quiet",
        ]
    )
    assert rc == 0, err
    rows = (tmp_path / "v" / "trials.csv").read_text().splitlines()[1:]
    assert len(rows) == 2 and all(r.startswith(first + ",") for r in rows)


def test_calibrate_cli_bounds_narrow_the_search(tmp_path):
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    out = tmp_path / "cal"
    argv = ["calibrate", "--trials", DATA, "--names", "a_VEL,a_PUSH", "--bounds", "a_PUSH=0.8:1.25,a_VEL=30:31"]
    argv += ["--max-trials", "1", "--particles", "3", "--iters", "1", "--sim-duration", "2.5", "--angles", "90"]
    rc, _, err = run_cli([*argv, "--workers", "1", "--out", out, "--quiet"])
    assert rc == 0, err
    a_vel, a_push = json.loads((out / "calibration.json").read_text())["values"]
    assert 30.0 <= a_vel <= 31.0 and 0.8 <= a_push <= 1.25


def test_calibrate_cli_keeps_the_push_physical_unless_told(tmp_path):
    """Without --bounds the push gain is searched over 0.8-1.25 (a physical push), not its
    whole range 0.2-3; --bounds widens it. The search ranges are recorded."""
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    argv = ["calibrate", "--trials", DATA, "--names", "a_PUSH", "--max-trials", "1", "--particles", "3"]
    argv += ["--iters", "1", "--sim-duration", "2.5", "--angles", "90", "--workers", "1", "--quiet"]
    for extra, want in (([], [0.8, 1.25]), (["--bounds", "a_PUSH=0.5:2"], [0.5, 2.0])):
        out = tmp_path / f"cal{len(extra)}"
        rc, _, err = run_cli([*argv, *extra, "--out", out])
        assert rc == 0, err
        meta = json.loads((out / "calibration.json").read_text())
        assert meta["bounds"] == {"a_PUSH": want}
        assert want[0] <= meta["values"][0] <= want[1]


@pytest.mark.parametrize(
    "bounds,message",
    [
        ("a_PUSH=0.8", "must read NAME=LO:HI"),
        ("T=0.2:0.9", "'T' is not a calibrated parameter"),
        ("a_VEL=x:3", "LO and HI must be numbers"),
        ("a_VEL=50:10", "must be increasing"),
        ("a_VEL=-5:10", "[-5, 10] N·s/m must be increasing and within [0, 400] N·s/m"),
        ("a_VEL=5:10,a_VEL=20:30", "a_VEL is given twice"),
    ],
)
def test_calibrate_cli_refuses_bad_bounds(tmp_path, bounds, message):
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    out = tmp_path / "x"
    argv = ["calibrate", "--trials", DATA, "--names", "a_VEL,a_PUSH", "--bounds", bounds, "--out", out, "--quiet"]
    rc, _, err = run_cli(argv)
    assert rc == 2 and message in err, err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def _synthetic_table(tmp_path: Path) -> Path:
    from test_trials import SYNTH, write_table

    return write_table(tmp_path / "trials.csv", SYNTH)


@pytest.mark.parametrize(
    "angles, fragment",
    [("x", "give comma-separated directions from 0, 45, 90, 135, 180"), ("0,33", "33 is not a trial direction")],
)
def test_bad_angles_are_one_line_errors(tmp_path, angles, fragment):
    out = tmp_path / "cal"
    rc, stdout, err = run_cli(["calibrate", "--trials", _synthetic_table(tmp_path), "--angles", angles, "--out", out])
    assert rc == 2 and stdout == "" and err.count("\n") == 1, err
    assert fragment in err and not out.exists()


def test_an_unreachable_scheduler_is_a_one_line_error_and_writes_nothing(tmp_path):
    import dask
    import distributed  # noqa: F401  (its config defaults must exist before they are overridden and restored)

    out = tmp_path / "cal"
    argv = ["calibrate", "--trials", _synthetic_table(tmp_path), "--scheduler", "tcp://127.0.0.1:1"]
    argv += ["--particles", "2", "--iters", "1", "--max-trials", "1", "--out", out]
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        rc, stdout, err = run_cli(argv)
    assert rc == 2 and stdout == "" and err.count("\n") == 1, err
    assert "cannot reach the dask scheduler at 'tcp://127.0.0.1:1'" in err
    assert not out.exists()


def test_a_scheduler_that_is_not_an_address_is_a_one_line_error(tmp_path):
    out = tmp_path / "cal"
    argv = ["calibrate", "--trials", _synthetic_table(tmp_path), "--scheduler", "notanaddress"]
    argv += ["--particles", "2", "--iters", "1", "--max-trials", "1", "--out", out]
    rc, stdout, err = run_cli(argv)
    assert rc == 2 and stdout == "" and err.count("\n") == 1, err
    assert "--scheduler 'notanaddress' is not a scheduler address" in err and not out.exists()


@pytest.mark.parametrize("seed", ["-1", "4294967296", "x"])
def test_a_seed_out_of_range_is_a_one_line_error(tmp_path, seed):
    out = tmp_path / "cal"
    argv = ["calibrate", "--trials", _synthetic_table(tmp_path), "--seed", seed, "--out", out]
    rc, stdout, err = run_cli(argv)
    assert rc == 2 and stdout == "" and err.count("\n") == 1, err
    assert "0 to 4294967295" in err and not out.exists()


def test_a_weight_that_would_overflow_the_cost_is_refused(tmp_path):
    rc, _, err = run_cli(["calibrate", "--weights", "w_step=1e308", "--out", tmp_path / "x"])
    assert rc == 2 and "from 0 to 1e+06" in err and not (tmp_path / "x").exists(), err


def test_calibrate_cli_refuses_to_restart_over_an_old_pickle_checkpoint(tmp_path):
    """A run folder of a version whose CMA-ES checkpoint was a pickle: resuming there
    would silently start afresh, so it is a one-line error (the pickle is not read)."""
    if not (DATA / "trials.csv").is_file():
        pytest.skip(f"the push-trial data ({DATA}) is absent: set PUSHRECOVERY_DATA to its folder")
    out = tmp_path / "cal"
    out.mkdir()
    (out / "checkpoint_cma.pkl").write_bytes(b"\x80\x04not read")
    rc, _, err = run_cli(["calibrate", "--trials", DATA, "--names", "a_VEL", "--iters", "1", "--out", out])
    assert rc == 2 and "checkpoint_cma.pkl is a checkpoint (a pickle) of an older pushrecovery" in err, err
    assert err.count("\n") == 1 and sorted(p.name for p in out.iterdir()) == ["checkpoint_cma.pkl"]


def test_the_weights_help_states_the_costs_own_defaults():
    """calibrate --help names each weight's default as the cost's dataclasses have it."""
    import argparse
    import dataclasses
    import re

    from pushrecovery.calibration.cost import CostWeights, JointStageWeights
    from pushrecovery.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    text = next(a.help for a in sub.choices["calibrate"]._actions if "--weights" in a.option_strings)
    model = dataclasses.asdict(CostWeights())
    assert all(v == (10.0 if k == "w_fall" else 1.0) for k, v in model.items())  # "w_fall 10 and the others 1"
    assert "w_fall 10 and the others 1" in text
    joint = re.search(r"joint stage (w_angle .*?), w_fall (\S+)\)", text)
    stated = dict(pair.split() for pair in joint.group(1).split(", "))
    stated["w_fall"] = joint.group(2)
    assert {k: float(v) for k, v in stated.items()} == dataclasses.asdict(JointStageWeights())
