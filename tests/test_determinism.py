"""Same inputs, bit-identical trajectory (dm_control's determinism test)."""

from __future__ import annotations

import numpy as np

from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, simulate


def test_same_inputs_bit_identical():
    scen = Scenario(
        body=BodyConfig(1.82, 84.0),
        push=PushConfig(force=90.0, duration=0.5, angle=135.0, profile="half-sine"),
        sim=SimConfig(duration=3.0),
    )
    a, b = simulate(scen), simulate(scen)  # two separately built models
    for name in ("qpos", "qvel", "torque", "push_force", "sensordata"):
        assert np.array_equal(getattr(a.recording, name), getattr(b.recording, name)), name
    assert a.summary == b.summary
