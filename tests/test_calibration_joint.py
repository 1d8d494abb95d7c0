"""Joint stage of the calibration (eqs. 13-15): tracking error plus effort."""

from __future__ import annotations

import pytest

from pushrecovery.calibration.cost import JointStageWeights, combine, joint_stage_error, simulate_task
from pushrecovery.data.trials import Trial
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import ModelParams
from pushrecovery.sim.config import SimConfig

TRIAL = Trial("S1", 0, "PL90_1", "L", 90.0, 70.0, 1.70, False, 15.0, 55.0, 0.6, None, 0.8, 0.2, 0.0, 0.02, 0)


def test_thresholds_and_weights():
    w = JointStageWeights(w_angle=100.0, h_angle=0.05, w_effort=2.0, h_effort=0.0, w_fall=10.0)
    ok = {"outcome": "stood", "angle_error": 0.04, "effort": 0.3}
    assert joint_stage_error(ok, w) == pytest.approx(2.0 * 0.3)  # tracking below threshold: effort only
    bad = {"outcome": "stood", "angle_error": 0.06, "effort": 0.3}
    assert joint_stage_error(bad, w) == pytest.approx(100.0 * 0.06 + 2.0 * 0.3)
    fell = {"outcome": "fell", "angle_error": 0.0, "effort": 0.0}
    assert joint_stage_error(fell, w) == pytest.approx(10.0)
    # a diverged run's integrals may be NaN: it costs the fall penalty, no NaN
    diverged = {"outcome": "diverged", "angle_error": float("nan"), "effort": 0.3}
    assert joint_stage_error(diverged, w) == pytest.approx(2.0 * 0.3 + 10.0)
    assert joint_stage_error({"outcome": "stood", "angle_error": 0.0, "effort": float("inf")}, w) == 10.0
    with pytest.raises(PushRecoveryError):
        JointStageWeights(w_angle=-1.0)


def test_stiffer_ankles_track_better_and_both_cost_effort():
    sim = SimConfig(duration=2.5)
    soft = simulate_task((TRIAL, ModelParams(kp_ankle=300.0), sim))
    stiff = simulate_task((TRIAL, ModelParams(kp_ankle=1500.0), sim))
    assert stiff["angle_error"] < soft["angle_error"]
    assert soft["angle_error"] > 0 and soft["effort"] > 0 and stiff["effort"] > 0
    # the stiffer ankle does not cost more effort here (1.96e-3 vs 2.25e-3 s): no trade-off
    # to claim; the effort term is the integral of (tau / m g H)^2
    assert stiff["effort"] == pytest.approx(1.96e-3, rel=0.05) and soft["effort"] == pytest.approx(2.25e-3, rel=0.05)
    w = JointStageWeights()
    assert combine([TRIAL], [soft], w) == pytest.approx(joint_stage_error(soft, w))
