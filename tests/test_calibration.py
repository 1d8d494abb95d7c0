"""Calibration: cost, PSO parameter recovery, checkpoint/resume, dask evaluation, CMA-ES.

The "measured" trials are simulated with known parameters, so that the calibration has
an exact answer; simulations are short (2.5 s, push at 1 s) to keep the file fast.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import pickle
import shutil

import numpy as np
import pytest

from pushrecovery import SimConfig
from pushrecovery.calibration import (
    CostWeights,
    DaskEvaluator,
    LocalEvaluator,
    calibrate,
    optimize,
    particle_costs,
    simulate_task,
    trial_cost,
    write_history_plot,
)
from pushrecovery.calibration.cost import trial_error
from pushrecovery.data.trials import Trial
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import ModelParams

SIM = SimConfig(duration=2.5)
# the base model: the parameters not calibrated here; its stiffer ankle (kd 150) keeps the
# first synthetic push an ankle-strategy trial at the known parameters
BASE = ModelParams(kd_ankle=150.0)
KNOWN = dataclasses.replace(BASE, a_PUSH=1.3, a_VEL=60.0)
NAMES = ("a_PUSH", "a_VEL")
BOUNDS = ((0.8, 20.0), (2.2, 140.0))  # the known values are off the centre (1.5, 80)
SEED, N_PARTICLES, ITERS = 2, 6, 3
# the synthetic "measurements" come from 2.5 s runs, cut before the stepping one is at
# rest: the rest penalty would charge the known parameters for the cut
WEIGHTS = CostWeights(w_rest=0.0)


def synthetic_trial() -> Trial:
    return Trial("S", 0, "PM90_1", "M", 90.0, 70.0, 1.75, False, 20.0, 70.0, 0.6, None, 0.8, 0.3, 0.0, 0.1, 0)


def measured(trial: Trial, params: ModelParams) -> Trial:
    """``trial`` with its outcome fields replaced by the simulator's for ``params``."""
    o = simulate_task((trial, params, SIM))
    return dataclasses.replace(
        trial,
        stepped=o["stepped"],
        step_onset=1.5 if o["stepped"] else None,
        crossover=-1 if o["stepped"] else 0,
        max_speed=o["pre_step_speed"],  # MaxSpeed: the peak before the step
        peak_speed=o["peak_speed"],  # MaxLinMom_xf / mass: over the whole trial
        final_x=0.0,
        final_y=o["displacement"],
    )


@pytest.fixture(scope="module")
def trials() -> list[Trial]:
    base = synthetic_trial()
    out = [measured(dataclasses.replace(base, impulse=i, peak_force=f), KNOWN) for i, f in ((20.0, 70.0), (30.0, 90.0))]
    assert [t.stepped for t in out] == [False, True]  # one ankle-strategy trial, one stepping trial
    return out


@pytest.fixture(scope="module")
def runs(trials, tmp_path_factory):
    """An uninterrupted PSO run, and one stopped after 1 iteration then resumed (in a
    scratch working folder, to see that pyswarms leaves no report.log)."""
    folder = tmp_path_factory.mktemp("calibration")
    kw = dict(n_particles=N_PARTICLES, seed=SEED, bounds=BOUNDS, sim=SIM, optimizer="pso", weights=WEIGHTS)
    np.random.seed(12345)
    caller_rng = np.random.get_state()
    with contextlib.chdir(folder), LocalEvaluator(2) as ev:
        full = calibrate(trials, NAMES, BASE, iters=ITERS, evaluator=ev, checkpoint=folder / "full.json", **kw)
        first = calibrate(trials, NAMES, BASE, iters=1, evaluator=ev, checkpoint=folder / "part.json", **kw)
        ckpt_1 = json.loads((folder / "part.json").read_text())
        resumed = calibrate(trials, NAMES, BASE, iters=ITERS, evaluator=ev, checkpoint=folder / "part.json", **kw)
    after = np.random.get_state()
    return {
        "folder": folder,
        "full": full,
        "first": first,
        "ckpt_1": ckpt_1,
        "resumed": resumed,
        "caller_rng_kept": all(np.array_equal(a, b) for a, b in zip(caller_rng, after, strict=True)),
        "kw": kw,
    }


def test_cost_terms(trials):
    w = CostWeights(w_step=2.0, w_displacement=3.0, w_speed=5.0, w_fall=100.0, w_rest=7.0)
    stood, stepped = trials
    same = {
        "outcome": "stood",
        "stepped": False,
        "displacement": stood.final_displacement,
        "peak_speed": stood.peak_speed,
        "pre_step_speed": stood.max_speed,
    }
    assert trial_error(stood, same, w) == 0.0
    # a step where the person stood: mismatch + displacement (now counted) + speed
    o = {"outcome": "stepped", "stepped": True, "displacement": stood.final_displacement + 0.1}
    o |= {"peak_speed": 0.0, "pre_step_speed": 0.0}
    assert trial_error(stood, o, w) == pytest.approx(2.0 + 3.0 * 0.1 + 5.0 * stood.max_speed + stood.peak_speed)
    o = {
        "outcome": "fell",
        "stepped": True,
        "displacement": stepped.final_displacement,
        "peak_speed": stepped.peak_speed,
        "pre_step_speed": stepped.max_speed,
    }
    assert trial_error(stepped, o, w) == 100.0
    # still moving at the end of the run: the rest penalty (a fall pays only its own)
    o = {**o, "outcome": "stepped", "at_rest": False}
    assert trial_error(stepped, o, w) == 7.0
    assert trial_error(stepped, {**o, "outcome": "fell"}, w) == 100.0
    # the table's MaxSpeed is compared with the peak before the step, and its whole-trial
    # peak (MaxLinMom_xf / mass, where known) with the run's peak
    w = CostWeights(w_speed=5.0, w_peak_speed=3.0)
    o = {"outcome": "stepped", "stepped": True, "displacement": stepped.final_displacement, "at_rest": True}
    assert trial_error(stepped, {**o, "pre_step_speed": stepped.max_speed, "peak_speed": stepped.peak_speed}, w) == 0.0
    o = {**o, "pre_step_speed": stepped.max_speed + 0.1, "peak_speed": stepped.peak_speed - 0.2}
    assert trial_error(stepped, o, w) == pytest.approx(5.0 * 0.1 + 3.0 * 0.2)
    unknown = dataclasses.replace(stepped, peak_speed=None)
    assert trial_error(unknown, o, w) == pytest.approx(5.0 * 0.1)  # no whole-trial peak measured
    assert (
        trial_cost(KNOWN, trials, sim=SIM, weights=WEIGHTS) == 0.0
    )  # the known parameters reproduce the "measurements"
    with pytest.raises(PushRecoveryError, match="cost weight w_fall"):
        CostWeights(w_fall=-1.0)


def test_pso_recovers_known_parameters(runs):
    full, first = runs["full"], runs["first"]
    assert full.names == NAMES and len(full.history) == ITERS
    assert list(full.history) == sorted(full.history, reverse=True)  # best so far
    assert full.cost == full.history[-1] < first.cost == full.history[0]  # improved on the initial swarm's best
    span = np.subtract(BOUNDS[1], BOUNDS[0])
    known = KNOWN.as_vector(NAMES)
    err_first = np.linalg.norm((np.array(first.vector) - known) / span)
    err_full = np.linalg.norm((np.array(full.vector) - known) / span)
    assert err_full < err_first  # moved toward the known parameters
    assert abs(full.params.a_PUSH - KNOWN.a_PUSH) < 0.05
    assert full.params.as_vector(NAMES).tolist() == list(full.vector)
    assert dataclasses.replace(full.params, a_PUSH=1.0, a_VEL=40.0) == BASE  # others kept
    assert runs["caller_rng_kept"]  # the caller's numpy global RNG is left as it was
    assert list(runs["folder"].iterdir()) and not (runs["folder"] / "report.log").exists()
    png = write_history_plot(full, runs["folder"] / "history.png")
    assert png.stat().st_size > 1000


def test_checkpoint_resume_is_exact(runs, trials):
    full, resumed, ck = runs["full"], runs["resumed"], runs["ckpt_1"]
    assert ck["iteration"] == 1 and len(ck["history"]) == 1
    assert {"position", "velocity", "pbest_pos", "pbest_cost", "best_pos", "best_cost", "rng"} <= set(ck)
    assert resumed.history == full.history
    assert resumed.vector == full.vector and resumed.params == full.params and resumed.cost == full.cost
    folder, kw = runs["folder"], runs["kw"]
    final = json.loads((folder / "full.json").read_text())
    assert final == json.loads((folder / "part.json").read_text())  # the whole swarm state, RNG included
    # a finished checkpoint returns at once; another problem's checkpoint is refused
    again = calibrate(trials, NAMES, BASE, iters=ITERS, evaluator=None, checkpoint=folder / "full.json", **kw)
    assert again == full
    # the refusal names what differs, with the checkpoint's value and this run's, and how to go on
    ckpt = folder / "full.json"
    with pytest.raises(PushRecoveryError, match="belongs to another calibration") as e:
        calibrate(trials, NAMES, BASE, iters=ITERS, checkpoint=ckpt, **{**kw, "seed": 3})
    assert f"another calibration: seed {SEED} there, 3 now; start afresh with --no-resume" in str(e.value)
    assert "give another --out" in str(e.value) and "\n" not in str(e.value)
    other = dataclasses.replace(BASE, kd_ankle=120.0)
    with pytest.raises(PushRecoveryError) as e:
        calibrate(trials, NAMES, other, iters=ITERS, checkpoint=ckpt, **{**kw, "bounds": ((0.9, 20.0), BOUNDS[1])})
    assert ": bounds.a_PUSH [0.8, 2.2] there, [0.9, 2.2] now; base_params.kd_ankle 150 there, 120 now; " in str(e.value)
    label = f"S/PM90_1/SC0 #{hashlib.sha256(repr(trials[1]).encode()).hexdigest()[:8]}"
    with pytest.raises(
        PushRecoveryError, match=rf"trials \['S/PM90_1/SC0 #\w{{8}}', '{label}'\] there, \['{label}'\] now"
    ):
        calibrate(trials[1:], NAMES, BASE, iters=ITERS, checkpoint=ckpt, **kw)
    # a checkpoint of a version that kept no summary: the possible causes
    old = json.loads(ckpt.read_text())
    del old["problem"]
    (folder / "old.json").write_text(json.dumps(old))
    with pytest.raises(
        PushRecoveryError, match=r"another calibration \(trials, parameters, bounds, seed, .*--no-resume"
    ):
        calibrate(trials, NAMES, BASE, iters=ITERS, checkpoint=folder / "old.json", **{**kw, "seed": 3})
    msg = f"has already run {ITERS} iterations, more than iters = 1: give --iters {ITERS} or more to continue it"
    with pytest.raises(PushRecoveryError, match=msg + r" \(iters in Python\), or --no-resume to start over"):
        calibrate(trials, NAMES, BASE, iters=1, checkpoint=ckpt, **kw)


def test_without_resume_a_checkpoint_is_started_over(runs, trials):
    """resume=False (--no-resume) ignores a checkpoint, even another calibration's, runs
    afresh and leaves its own checkpoint in the file."""
    folder, kw = runs["folder"], runs["kw"]
    ckpt = folder / "restart.json"
    shutil.copy(folder / "full.json", ckpt)  # a finished run of seed SEED
    other = {**kw, "seed": SEED + 1}
    fresh = calibrate(trials, NAMES, BASE, iters=1, checkpoint=ckpt, resume=False, **other)
    assert len(fresh.history) == 1
    assert json.loads(ckpt.read_text())["iteration"] == 1
    # the file is now that run's: it resumes with its seed and is refused with the old one
    assert calibrate(trials, NAMES, BASE, iters=1, checkpoint=ckpt, **other) == fresh
    with pytest.raises(PushRecoveryError, match="belongs to another calibration"):
        calibrate(trials, NAMES, BASE, iters=1, checkpoint=ckpt, **kw)


def test_dask_gives_the_local_costs(trials):
    from distributed import Client, LocalCluster

    X = np.array([[1.1, 40.0], [1.6, 90.0]])
    with LocalEvaluator(2) as ev:
        local = particle_costs(X, NAMES, BASE, trials, ev, sim=SIM)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        with DaskEvaluator(cluster.scheduler_address) as dev:
            remote = particle_costs(X, NAMES, BASE, trials, dev, sim=SIM)
        with Client(cluster) as client:
            single = trial_cost(
                dataclasses.replace(BASE, a_PUSH=1.1, a_VEL=40.0), trials, sim=SIM, evaluator=DaskEvaluator(client)
            )
    assert np.all(np.isfinite(local)) and local[0] != local[1]
    np.testing.assert_array_equal(remote, local)
    assert single == local[0]


def test_cma_resume_is_exact_and_one_parameter_works(trials, tmp_path):
    """CMA-ES (the default optimizer): stopped after 1 iteration and resumed, it ends as an
    uninterrupted run; one parameter alone (padded with an ignored coordinate) is searched
    within its bounds."""
    kw = dict(n_particles=4, seed=SEED, bounds=BOUNDS, sim=SIM, weights=WEIGHTS)
    with LocalEvaluator(2) as ev:
        full = calibrate(trials, NAMES, BASE, iters=3, evaluator=ev, checkpoint=tmp_path / "full.json", **kw)
        calibrate(trials, NAMES, BASE, iters=1, evaluator=ev, checkpoint=tmp_path / "part.json", **kw)
        resumed = calibrate(trials, NAMES, BASE, iters=3, evaluator=ev, checkpoint=tmp_path / "part.json", **kw)
        one = calibrate(trials[1:], NAMES[:1], BASE, 3, 1, SEED, ev, bounds=((0.8,), (2.2,)), sim=SIM)
    assert full.optimizer == "cma" and len(full.history) == 3
    assert json.loads((tmp_path / "part.json").read_text()) == json.loads((tmp_path / "full.json").read_text())
    assert resumed.history == full.history and resumed.vector == full.vector and resumed.cost == full.cost
    assert one.optimizer == "cma" and len(one.vector) == 1 and 0.8 <= one.vector[0] <= 2.2
    assert math.isfinite(one.cost)


def test_cma_one_iteration(trials, tmp_path):
    ckpt = tmp_path / "cma.json"
    with LocalEvaluator(2) as ev:
        r = calibrate(trials[1:], NAMES, BASE, 4, 1, SEED, ev, checkpoint=ckpt, optimizer="cma", bounds=BOUNDS, sim=SIM)
    assert r.optimizer == "cma" and len(r.history) == 1 and math.isfinite(r.cost)
    assert all(lo <= v <= hi for v, lo, hi in zip(r.vector, *BOUNDS, strict=True))
    state = json.loads(ckpt.read_text())
    assert state["iteration"] == 1 and state["best_cost"] == r.cost
    assert np.array(state["asked"]).shape == (1, 4, len(NAMES)) and min(state["costs"][0]) == r.cost


def _each_refused(ckpt, good: str, cases: dict, resume) -> None:
    """For each case (bytes to write, or a change to the parsed checkpoint ``good``, and
    the message it must give), write the checkpoint and check that ``resume()`` refuses it
    with that one-line error."""
    for name, (change, message) in cases.items():
        if isinstance(change, bytes):
            ckpt.write_bytes(change)
        else:
            doc = json.loads(good)
            change(doc)
            ckpt.write_text(json.dumps(doc))
        with pytest.raises(PushRecoveryError, match=message) as err:
            resume()
        assert "\n" not in str(err.value), name


def test_a_cma_checkpoint_is_replayed_not_unpickled(trials, tmp_path, monkeypatch):
    """The CMA-ES checkpoint is JSON replayed through ask/tell: a pickle (the earlier
    format) is refused unread, and a stored generation that the strategy does not ask
    again, or a truncated one, is a one-line error, not a silent divergence."""
    kw = dict(n_particles=4, seed=SEED, bounds=BOUNDS, sim=SIM, optimizer="cma")
    ckpt = tmp_path / "cma.json"
    with LocalEvaluator(2) as ev:
        calibrate(trials[1:], NAMES, BASE, iters=1, evaluator=ev, checkpoint=ckpt, **kw)
        good = ckpt.read_text()
        limit = len(good) + 10  # a checkpoint's size limit, as small as the test allows
        monkeypatch.setattr(optimize, "CHECKPOINT_MAX_BYTES", limit)
        cases = {
            "pickle": (pickle.dumps({"format": "pushrecovery-calibration-cma/1"}), "is a pickle written by an older"),
            "moved": (lambda d: d["asked"][0][0].__setitem__(0, 0.123), "generation 1 asked again differs"),
            "short": (lambda d: d["asked"][0].pop(), "is malformed"),
            "history": (lambda d: d.update(history=[]), "is malformed"),
            "iteration text": (lambda d: d.update(iteration="1"), "iteration count '1' is not an integer"),
            "no iteration": (lambda d: d.pop("iteration"), "iteration count None"),
            "best_x short": (lambda d: d.update(best_x=d["best_x"][:1]), "best point, best cost or history"),
            "best_cost forged": (lambda d: d.update(best_cost=-1.0), "best point, best cost or history"),
            "history null": (lambda d: d.update(history=[None]), "best point, best cost or history"),
            "cost text": (lambda d: d["costs"][0].__setitem__(0, str(d["costs"][0][0])), "is malformed"),
            "cost null": (lambda d: d["costs"][0].__setitem__(0, None), "is malformed"),
            "empty": (b"", "is not a cma checkpoint"),
            "list": (b"[]", "is not a cma calibration checkpoint"),
            "huge": (b" " * (limit + 1), f"is {limit + 1} bytes, more than a checkpoint's {limit}"),
        }
        _each_refused(
            ckpt, good, cases, lambda: calibrate(trials[1:], NAMES, BASE, iters=2, evaluator=ev, checkpoint=ckpt, **kw)
        )


def test_a_malformed_pso_checkpoint_is_a_one_line_error(trials, tmp_path):
    """Hand-edited or corrupted PSO checkpoints: arrays of the wrong shape or of strings,
    a random state that is not a Mersenne twister's, a bad iteration count."""
    kw = dict(n_particles=3, seed=SEED, bounds=BOUNDS, sim=SIM, optimizer="pso")
    ckpt = tmp_path / "pso.json"
    with LocalEvaluator(2) as ev:
        calibrate(trials[1:], NAMES, BASE, iters=1, evaluator=ev, checkpoint=ckpt, **kw)
        good = ckpt.read_text()
        cases = {
            "position text": (lambda d: d.update(position="abc"), "position do not fit"),
            "velocity short": (lambda d: d["velocity"].pop(), "velocity do not fit"),
            "best_pos null": (lambda d: d["best_pos"].__setitem__(0, None), "best_pos do not fit"),
            "best_cost text": (lambda d: d.update(best_cost="0.5"), "best_cost do not fit"),
            "history long": (lambda d: d["history"].append(1.0), "history do not fit"),
            "rng keys": (lambda d: d["rng"]["keys"].pop(), "rng do not fit"),
            "rng name": (lambda d: d["rng"].update(name="PCG64"), "rng do not fit"),
            "iteration": (lambda d: d.update(iteration=1.5), "iteration count 1.5 is not an integer"),
        }
        _each_refused(
            ckpt, good, cases, lambda: calibrate(trials[1:], NAMES, BASE, iters=2, evaluator=ev, checkpoint=ckpt, **kw)
        )


def test_bad_arguments(trials):
    with pytest.raises(PushRecoveryError, match="unknown parameter"):
        calibrate(trials, ("a_PUSH", "nope"), iters=1)
    with pytest.raises(PushRecoveryError, match="within"):
        calibrate(trials, ("a_PUSH",), iters=1, bounds=((0.0,), (2.0,)))
    with pytest.raises(PushRecoveryError, match="optimizer"):
        calibrate(trials, ("a_PUSH",), iters=1, optimizer="ga")
    with pytest.raises(PushRecoveryError, match=r"calibrate: the trials must be Trials \(from load_trials\), got 3"):
        calibrate([trials[0], 3], ("a_PUSH",), iters=1)
    with pytest.raises(PushRecoveryError, match="calibrate: no trials to calibrate on"):
        calibrate([], ("a_PUSH",), iters=1)


def test_a_checkpoint_that_cannot_be_written_keeps_the_last_one(tmp_path, monkeypatch):
    """A full disk while the checkpoint is replaced: a one-line error, the previous
    checkpoint whole (a resume starts from it) and no partial file beside it."""
    import errno
    import os

    from pushrecovery.calibration.optimize import _atomic_write
    from pushrecovery.errors import PushRecoveryError

    ckpt = tmp_path / "checkpoint_cma.json"
    _atomic_write(ckpt, b"iteration 3")

    def full_disk(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(
        PushRecoveryError, match="cannot write checkpoint .*: No space left on device; the previous one is unchanged"
    ):
        _atomic_write(ckpt, b"iteration 4")
    assert ckpt.read_bytes() == b"iteration 3"
    assert [p.name for p in tmp_path.iterdir()] == [ckpt.name]


def test_model_stage_outcomes_do_not_read_the_tick_means(trials):
    """The calibration's model stage simulates without the per-step means of the
    torques and ground forces (``tick_means=False``): every outcome its cost reads is
    the same as with them, to the last bit; only the joint stage's effort differs."""
    for trial in trials:
        with_means = simulate_task((trial, KNOWN, SIM))
        first_steps = simulate_task((trial, KNOWN, dataclasses.replace(SIM, tick_means=False)))
        assert {k: v for k, v in with_means.items() if k != "effort"} == {
            k: v for k, v in first_steps.items() if k != "effort"
        }
        assert with_means["effort"] != first_steps["effort"]
        assert trial_error(trial, with_means, WEIGHTS) == trial_error(trial, first_steps, WEIGHTS)
