"""Quiet standing and the no-external-support invariant."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from conftest import run
from pushrecovery.body.character import make_character
from pushrecovery.body.model import BodyConfig
from pushrecovery.control.standing import StandingController
from pushrecovery.push.push import PushConfig, resolve_push
from pushrecovery.sim.config import SimConfig
from pushrecovery.sim.simulation import Simulation


def test_stands_ten_seconds_still(character):
    r = run(sim_duration=10.0, character=character)
    rec = r.recording
    assert r.summary["outcome"] == "stood"
    assert r.events.warnings == {}
    drift = np.linalg.norm(rec.com - rec.com[0], axis=1).max()
    assert drift < 0.01, f"CoM moved {drift * 1e3:.2f} mm"
    # the soles neither slide nor twist
    slide = np.linalg.norm(rec.foot_pos[:, :, :2] - rec.foot_pos[0, :, :2], axis=2).max()
    assert slide < 1e-3, f"feet slid {slide * 1e3:.3f} mm"
    assert np.abs(rec.foot_yaw - rec.foot_yaw[0]).max() < 1e-3
    assert rec.foot_contact.all()
    # the floor carries the body weight, shared between the feet
    weight = character.mass * 9.81
    total = rec.grf[-1, :, 2].sum()
    assert total == pytest.approx(weight, rel=0.01)
    assert rec.grf[-1, 0, 2] == pytest.approx(rec.grf[-1, 1, 2], rel=0.01)


@pytest.mark.parametrize("height", [1.50, 1.75, 2.00])
@pytest.mark.parametrize("mass", [45.0, 110.0])
def test_all_sizes_build_and_stand(height, mass):
    r = run(height, mass, sim_duration=3.0)
    assert r.summary["outcome"] == "stood"
    assert r.events.warnings == {}
    assert np.linalg.norm(r.recording.com[:, :2] - r.recording.com[0, :2], axis=1).max() < 0.01


class _Watch(StandingController):
    """Standing controller that records what acts on the free root at every tick."""

    def __init__(self, ch):
        super().__init__(ch)
        self.max_root = 0.0
        self.max_other_xfrc = 0.0

    def control(self, data, t):
        # qfrc_actuator / qfrc_passive / qfrc_applied hold the previous physics step's values
        root = np.concatenate([data.qfrc_actuator[:6], data.qfrc_passive[:6], data.qfrc_applied[:6]])
        self.max_root = max(self.max_root, float(np.abs(root).max()))
        others = np.delete(data.xfrc_applied, self.push_body, axis=0)
        self.max_other_xfrc = max(self.max_other_xfrc, float(np.abs(others).max()))
        return super().control(data, t)


@pytest.mark.parametrize("force", [0.0, 80.0])
def test_no_external_support_on_the_root(force):
    ch = make_character(BodyConfig())
    assert np.all(ch.model.body_gravcomp == 0)
    ctl = _Watch(ch)
    push = resolve_push(PushConfig(force=force, duration=0.4, angle=45), ch) if force else None
    ctl.push_body = push.body if push else ch.model.body("thorax").id
    Simulation(ch, ctl, push, SimConfig(duration=3.0)).run()
    assert ctl.max_root == 0.0
    assert ctl.max_other_xfrc == 0.0


def test_feed_forward_never_reaches_the_root(character):
    """The controller's commands map to hinge actuators only: actuator moment arms on
    the free root's dofs are zero."""
    m = character.model
    d = character.new_data()
    mujoco.mj_forward(m, d)
    moment = np.zeros((m.nu, m.nv))
    mujoco.mju_sparse2dense(moment, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
    assert np.all(moment[:, :6] == 0)


def test_stop_after_rest_ends_a_quiet_run_early(character):
    from pushrecovery import PushConfig, Scenario, simulate

    # 10 s: the calibrated (soft) ankle takes about 5 s to bring the body back to rest
    push = PushConfig(force=58.0, duration=0.58, angle=90.0)
    full = simulate(Scenario(push=push, sim=SimConfig(duration=10.0)), character=character).summary
    short = simulate(
        Scenario(push=push, sim=SimConfig(duration=10.0, stop_after_rest=1.0)), character=character
    ).summary
    assert short["simulated_time_s"] < full["simulated_time_s"] - 1.0
    for key in ("outcome", "n_steps", "time_to_rest_s", "peak_com_speed_m_s"):
        assert short[key] == full[key], key
    # at rest one second after the push has ended, and not before
    assert short["simulated_time_s"] >= push.start + push.duration + 1.0
    assert abs(short["final_com_displacement_m"] - full["final_com_displacement_m"]) < 0.005
