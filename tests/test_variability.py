"""Sensory and motor noise: reproducible, of the stated size, joint torques only."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushrecovery import PushConfig, PushRecoveryError, Scenario, SimConfig, Variability, simulate
from pushrecovery.api import load_scenario, make_controller
from pushrecovery.push.push import resolve_push
from pushrecovery.sim.simulation import Simulation
from pushrecovery.sim.variability import OUNoise

PUSH = PushConfig(force=75.0, duration=0.66, angle=90.0)


def _run(character, variability=None, sim_duration=2.5, controller="recovery"):
    push = PUSH if sim_duration > PUSH.start + PUSH.duration else None  # short runs: quiet standing
    scen = Scenario(
        push=push, sim=SimConfig(duration=sim_duration), controller=controller, variability=variability or Variability()
    )
    return simulate(scen, character=character)


def test_ou_noise_has_the_stated_spread_and_correlation_time():
    rng = np.random.default_rng(3)
    dt, tau, sigma = 0.005, 0.1, 0.4
    p = OUNoise(rng, 4, sigma, dt, tau)
    x = np.array([p.sample() for _ in range(60000)])  # 300 s of 4 processes
    assert np.std(x) == pytest.approx(sigma, rel=0.05)
    lag = round(tau / dt)
    r = np.mean([np.corrcoef(x[:-lag, i], x[lag:, i])[0, 1] for i in range(4)])
    assert r == pytest.approx(math.exp(-1.0), abs=0.05)  # autocorrelation e^-1 one tau later


def test_zero_noise_is_the_deterministic_model(character):
    a = _run(character)
    b = _run(character, Variability(seed=7))  # a seed alone changes nothing
    assert np.array_equal(a.recording.qpos, b.recording.qpos)
    assert np.array_equal(a.recording.torque, b.recording.torque)


def test_a_seed_reproduces_its_run_and_another_seed_differs(character):
    v = Variability(seed=1, velocity_noise=0.02, torque_noise=0.05)
    a, b = _run(character, v), _run(character, v)
    c = _run(character, Variability(seed=2, velocity_noise=0.02, torque_noise=0.05))
    assert np.array_equal(a.recording.qpos, b.recording.qpos)
    assert not np.array_equal(a.recording.qpos, c.recording.qpos)
    assert a.summary["inputs"]["variability"]["seed"] == 1


def test_motor_noise_is_signal_dependent_and_never_on_the_root(character):
    """The noise enters through the actuators: the free root gets no actuator, passive or
    applied force besides the push, and a larger noise gives larger torque deviations."""
    base = _run(character)
    dev = []
    for level in (0.02, 0.1):
        r = _run(character, Variability(seed=0, torque_noise=level))
        n = 150  # quiet standing, before the push (0.75 s): no decision amplifies the noise yet
        dev.append(float(np.std(r.recording.torque[:n] - base.recording.torque[:n])))
    assert 0.0 < dev[0] < dev[1]
    assert dev[1] / dev[0] == pytest.approx(5.0, rel=0.3)  # the noise scales with its level
    # signal-dependent: std = torque_noise |tau|, none on a joint without torque
    from pushrecovery.sim.variability import MotorNoise

    mn = MotorNoise(np.random.default_rng(0), Variability(torque_noise=0.1, noise_time=0.005), 3, 0.005)
    x = np.array([mn.torques(np.array([0.0, 10.0, -100.0])) for _ in range(20000)])
    assert np.all(x[:, 0] == 0.0)
    assert np.std(x[:, 1]) == pytest.approx(1.0, rel=0.05) and np.std(x[:, 2]) == pytest.approx(10.0, rel=0.05)

    class Probe:
        def __init__(self, inner):
            self.inner, self.max_root = inner, 0.0
            self.perceives_com, self.perception = inner.perceives_com, None

        def reset(self, d):
            self.inner.reset(d)

        def control(self, d, t):
            self.inner.perception = self.perception
            root = np.concatenate([d.qfrc_actuator[:6], d.qfrc_passive[:6]])
            self.max_root = max(self.max_root, float(np.abs(root).max()))
            return self.inner.control(d, t)

        def extras(self):
            return self.inner.extras()

    scen = Scenario(push=PUSH, sim=SimConfig(duration=2.0), variability=Variability(seed=0, torque_noise=0.2))
    probe = Probe(make_controller(scen, character))
    Simulation(character, probe, resolve_push(scen.push, character), scen.sim, scen.variability).run()
    assert probe.max_root == 0.0


def test_sensory_noise_changes_what_the_controller_sees_not_the_physics_before_it_acts(character):
    """The perceived CoM state is noisy from the first tick; the true state is the same
    until the noisy decisions feed back through the joints."""
    a = _run(character, sim_duration=0.5)
    b = _run(character, Variability(seed=4, velocity_noise=0.05), sim_duration=0.5)
    assert np.array_equal(a.recording.qpos[0], b.recording.qpos[0])
    assert not np.array_equal(a.recording.extras["mos_m"], b.recording.extras["mos_m"])

    class Probe:  # the controller, with perception noise on, never writes the true state
        def __init__(self, inner):
            self.inner, self.perceives_com, self.perception = inner, inner.perceives_com, None
            self.max_change = 0.0

        def reset(self, d):
            self.inner.reset(d)

        def extras(self):
            return self.inner.extras()

        def control(self, d, t):
            self.inner.perception = self.perception
            before = np.concatenate([d.qpos, d.qvel, d.sensordata])
            cmd = self.inner.control(d, t)
            after = np.concatenate([d.qpos, d.qvel, d.sensordata])
            self.max_change = max(self.max_change, float(np.abs(after - before).max()))
            return cmd

    v = Variability(seed=4, velocity_noise=0.05, position_noise=0.01)
    scen = Scenario(push=PUSH, sim=SimConfig(duration=2.0), variability=v)
    probe = Probe(make_controller(scen, character))
    Simulation(character, probe, resolve_push(scen.push, character), scen.sim, scen.variability).run()
    assert probe.perception is not None and probe.max_change == 0.0


def test_sensory_noise_needs_a_controller_that_perceives_the_com(character):
    with pytest.raises(PushRecoveryError, match="velocity / position noise needs a controller"):
        _run(character, Variability(velocity_noise=0.02), controller="standing")
    _run(character, Variability(torque_noise=0.02), controller="standing", sim_duration=1.0)  # motor noise: fine


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": -1}, "seed = -1"),
        ({"seed": 1.5}, "seed = 1.5"),
        ({"velocity_noise": -0.1}, "velocity noise = -0.1"),
        ({"torque_noise": float("nan")}, "torque noise"),
        ({"noise_time": 0.0}, "noise correlation time = 0.0"),
    ],
)
def test_bad_variability_is_refused(kwargs, match):
    with pytest.raises(PushRecoveryError, match=match):
        Variability(**kwargs)


def test_variability_from_a_config_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[push]\nforce = 80\nduration = 0.5\n[variability]\nseed = 3\nvelocity_noise = 0.02\n")
    scen, _ = load_scenario(f)
    assert scen.variability == Variability(seed=3, velocity_noise=0.02)
    f.write_text("[variability]\nsed = 3\n")
    with pytest.raises(PushRecoveryError, match="sed"):
        load_scenario(f)
