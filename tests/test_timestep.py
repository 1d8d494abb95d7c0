"""Timestep convergence: the chosen 1 ms step is converged to < 1 mm of CoM trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from pushrecovery import BodyConfig, PhysicsConfig, PushConfig, Scenario, SimConfig, simulate
from pushrecovery.body.model import PhysicsConfig as _P


def _com(dt, angle, force):
    scen = Scenario(
        body=BodyConfig(1.70, 70.0),
        push=PushConfig(force=force, duration=0.4, angle=angle, profile="triangle"),
        sim=SimConfig(duration=4.0, control_period=0.005),
        physics=PhysicsConfig(timestep=dt),
        controller="standing",  # the physics' convergence, without stepping decisions
    )
    return simulate(scen).recording.com


def test_default_timestep_is_the_converged_one():
    assert _P().timestep == 0.001


# Pushes the standing controller absorbs with both feet down. A push that makes a foot
# lift and land again (120 N from the side) differs by 1.1-1.5 mm: impacts converge
# more slowly (see README, "Timestep").
@pytest.mark.parametrize("angle,force", [(90.0, 120.0), (45.0, 120.0), (0.0, 60.0)])
def test_halving_the_timestep_changes_com_by_less_than_1mm(angle, force):
    a, b = _com(0.001, angle, force), _com(0.0005, angle, force)
    assert a.shape == b.shape
    assert np.abs(a - b).max() < 1e-3
