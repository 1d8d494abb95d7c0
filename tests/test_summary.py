"""The run summary's figures read off the recording they summarise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushrecovery import PushConfig, Scenario, SimConfig, simulate


@pytest.fixture(scope="module")
def side_push(character):
    """The high median push from 0 deg (the body is driven toward -x), stepped through."""
    return simulate(
        Scenario(push=PushConfig(force=100.0, duration=0.75, angle=0.0), sim=SimConfig(duration=5.0)),
        character=character,
    )


def test_the_displacement_and_its_components_are_the_coms_travel_since_the_push(side_push):
    r = side_push
    s, rec = r.summary, r.recording
    assert s["outcome"] == "stepped"
    k0 = int(np.searchsorted(rec.time, r.push.start - 1e-12))
    dx, dy = rec.com[rec.n - 1, :2] - rec.com[k0, :2]
    assert s["final_com_displacement_x_m"] == pytest.approx(dx, abs=1e-12)
    assert s["final_com_displacement_y_m"] == pytest.approx(dy, abs=1e-12)
    assert s["final_com_displacement_m"] == pytest.approx(math.hypot(dx, dy), abs=1e-12)
    # pushed from 0 deg the body goes toward -x: along the push is +|x| and more than the
    # sideways drift
    assert dx < -0.2
    assert s["final_com_displacement_along_push_m"] == pytest.approx(-dx, abs=1e-9)
    assert s["final_com_displacement_along_push_m"] > abs(dy)


def test_the_time_to_rest_is_when_the_com_last_slows_below_the_rest_speed(side_push):
    r = side_push
    s, rec = r.summary, r.recording
    rest = s["time_to_rest_s"]
    assert rest is not None and 0.5 < rest < rec.time[rec.n - 1] - r.push.start
    speed = np.hypot(rec.com_vel[: rec.n, 0], rec.com_vel[: rec.n, 1])
    t = rec.time[: rec.n]
    at = int(np.argmin(np.abs(t - (r.push.start + rest))))
    assert (speed[at:] < SimConfig().rest_speed).all()  # at rest from then on
    assert speed[at - 1] >= SimConfig().rest_speed  # and moving the tick before
