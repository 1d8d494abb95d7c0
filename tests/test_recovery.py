"""Behaviour of the balance-recovery controller on pushes from the human trials' range,
with the package's default (calibrated) parameters."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, simulate
from pushrecovery.api import make_controller
from pushrecovery.body.anthropometry import HIP_JOINT_X
from pushrecovery.body.character import make_character
from pushrecovery.body.model import SOLE_TORSION_ARM
from pushrecovery.body.names import leg_bodies
from pushrecovery.control import recovery
from pushrecovery.control.base import STANDING, STEP_LEFT, STEP_RIGHT
from pushrecovery.data.scenario import trial_sim_config
from pushrecovery.params import default_params
from pushrecovery.push.push import resolve_push
from pushrecovery.sim.simulation import Simulation
from pushrecovery.sim.variability import Variability

LOW = dict(force=58.0, duration=0.58)  # median low-intensity push of the trials
HIGH = dict(force=100.0, duration=0.75)  # median high-intensity push


def _run(angle, push, character=None, **kw):
    return simulate(
        Scenario(push=PushConfig(angle=angle, **push), sim=SimConfig(duration=5.0), **kw), character=character
    )


@pytest.mark.parametrize("force", [40.0, 58.0])
def test_low_pushes_from_behind_are_absorbed_without_a_step(character, force):
    r = _run(90.0, dict(force=force, duration=0.58), character)
    assert r.summary["outcome"] == "stood"
    assert r.summary["n_steps"] == 0
    assert r.summary["time_to_rest_s"] is not None
    assert np.all(r.recording.state == STANDING)  # no swing was ever started
    if force == 40.0:  # 58 N dips to 0.981 s < T = 0.988 s for 10 ticks: the micro-step filter holds it
        assert np.nanmin(r.recording.extras["ttbos_s"]) > default_params().T  # never below the threshold
    assert r.summary["peak_com_speed_before_step_m_s"] == r.summary["peak_com_speed_m_s"]  # no step


@pytest.mark.parametrize("angle", [90.0, 0.0, 180.0])
def test_high_pushes_trigger_a_step(character, angle):
    r = _run(angle, HIGH, character)
    assert r.summary["n_steps"] >= 1
    ttb = r.recording.extras["ttbos_s"]
    onset = r.summary["first_step_onset_s"]
    k = int(np.searchsorted(r.recording.time, r.push.start + onset))
    assert np.min(ttb[: k + 1]) < default_params().T  # the step came after TtBoS crossed the threshold
    assert r.summary["outcome"] != "diverged"
    # the peak speed before the step (the trial table's MaxSpeed) stops at the lift-off
    rec = r.recording
    speed = np.hypot(rec.com_vel[:, 0], rec.com_vel[:, 1])
    k0 = int(np.searchsorted(rec.time, r.push.start - 1e-12))
    assert r.summary["peak_com_speed_before_step_m_s"] == pytest.approx(speed[k0:k].max())
    assert r.summary["peak_com_speed_before_step_m_s"] <= r.summary["peak_com_speed_m_s"]
    assert r.summary["min_ttbos_before_step_s"] == pytest.approx(ttb[k0:k].min())  # like the table's MinTtb


@pytest.mark.parametrize("angle,loaded", [(0.0, STEP_LEFT), (180.0, STEP_RIGHT)])
def test_lateral_step_kind_follows_the_lateral_speed(character, angle, loaded):
    """A lateral push is answered by the unloaded leg crossing over when the CoM moves
    sideways faster than ``crossover_speed`` at the trigger, else by the loaded leg
    stepping out; the kind is recorded. (0 deg drives the CoM to -x: the left leg is
    loaded.)"""
    unloaded = STEP_RIGHT if loaded == STEP_LEFT else STEP_LEFT
    for speed, kind, leg in ((0.05, "crossover", unloaded), (2.0, "side", loaded)):
        params = dataclasses.replace(default_params(), crossover_speed=speed)
        r = _run(angle, HIGH, character, params=params)
        assert r.summary["step_kinds"][0] == kind
        states = r.recording.state
        assert states[np.argmax(states != STANDING)] == leg


#: a trial's high side push (CRR1297A PH0_1, SC 1: 77 N, 0.895 s power sine from 0 deg) and
#: its subject's body
TRIAL_SIDE_PUSH = PushConfig(
    force=77.3946097840273, duration=0.895, angle=0.0, profile="power-sine", exponent=1.764320065815353
)
TRIAL_SIDE_BODY = BodyConfig(1.70, 63.6)


#: a trial's high oblique push (LEL1191A PH45_2, SC 0: 91 N, 0.735 s power sine from 45 deg)
#: and its subject's body
TRIAL_OBLIQUE_PUSH = PushConfig(
    force=90.72361769228195, duration=0.735, angle=45.0, profile="power-sine", exponent=3.2665007729631266
)
TRIAL_OBLIQUE_BODY = BodyConfig(1.69, 70.9)


@pytest.mark.parametrize("case", ["trial oblique push", "45 deg"])
def test_step_kinds_name_the_controller_s_own_swings(character, case):
    """A detected step is labelled side / crossover / closing only if the controller swung
    that foot while it was in the air (from 0.05 s before its lift-off to its touch-down);
    else it is "passive". After the trial's oblique push the left leg steps and the
    trailing right foot lifts for a moment 0.03 s after the touch-down and lands 4.9 cm
    away, no step planned (under a 1 mm/s velocity dither 7 of 7 runs: 4-5 cm). Until
    session 29 the case was the trial's side push of ``TRIAL_SIDE_PUSH``, the trailing foot
    dragged 3 cm just before the controller lifted it for the step-in (and until session
    23 the high median push from behind); since session 29 the soles have torsional
    friction and after side pushes such lifts are rare and marginal: that push takes its
    two steps with none, and the clearest side push (CRR1297A PH180_2, a 5.9 cm lift just
    before the step-in) loses it in 7 of 7 dithered runs. At 45 deg the second foot lifts
    0.05 s before the controller starts its step, which is still that step."""
    if case == "45 deg":
        r = _run(45.0, HIGH, character)
    else:
        r = simulate(Scenario(body=TRIAL_OBLIQUE_BODY, push=TRIAL_OBLIQUE_PUSH, sim=trial_sim_config()))
    rec = r.recording
    swung_by_controller = []
    for st in r.summary["steps"]:
        k0, k1 = np.searchsorted(rec.time, [st["liftoff_s"] - 0.05, st["touchdown_s"]])
        own = STEP_RIGHT if st["foot"] == "right" else STEP_LEFT
        swung = bool(np.any(rec.state[k0:k1] == own))
        swung_by_controller.append(swung)
        assert (st["kind"] != "passive") == swung, st
    assert any(swung_by_controller)
    if case == "45 deg":
        assert r.summary["step_kinds"][:2] == ["side", "side"]
    else:
        assert not all(swung_by_controller)  # the trailing foot's lift, no step planned


def test_push_far_beyond_the_human_range_is_a_detected_fall(character):
    r = _run(90.0, dict(force=300.0, duration=1.0), character)
    assert r.summary["outcome"] == "fell"
    assert r.summary["fall_reason"]
    assert r.summary["diverged_time_s"] is None
    # the run stops one second after the fall
    assert r.summary["simulated_time_s"] == pytest.approx(r.summary["fall_time_s"] + 1.0, abs=0.01)


class _LegContactWatch:
    """Wraps a controller; records the deepest contact between the two legs."""

    def __init__(self, inner, model):
        self.inner = inner
        self.right = {model.body(b).id for b in leg_bodies("r")}
        self.left = {model.body(b).id for b in leg_bodies("l")}
        self.model = model
        self.deepest = 0.0
        self.n_contacts = 0
        # the legs' overlap measured geometrically, whether or not the solver sees a contact
        geoms = [
            [g for g in range(model.ngeom) if model.geom_bodyid[g] in ids and model.geom_contype[g]]
            for ids in (self.right, self.left)
        ]
        self.pairs = [(a, b) for a in geoms[0] for b in geoms[1]]
        self.min_distance = np.inf  # signed [m]: < 0 is an overlap
        self._fromto = np.zeros(6)

    def reset(self, data):
        self.inner.reset(data)

    def extras(self):
        return self.inner.extras()

    def control(self, d, t):
        m = self.model
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if (b1 in self.right and b2 in self.left) or (b1 in self.left and b2 in self.right):
                self.n_contacts += 1
                self.deepest = max(self.deepest, -float(c.dist))
        for a, b in self.pairs:
            self.min_distance = min(self.min_distance, mujoco.mj_geomDistance(m, d, a, b, 0.05, self._fromto))
        return self.inner.control(d, t)


@pytest.mark.parametrize("angle", [0.0, 45.0, 135.0, 180.0])
def test_legs_never_interpenetrate_on_side_pushes(angle):
    ch = make_character(BodyConfig())
    scen = Scenario(push=PushConfig(angle=angle, **HIGH), sim=SimConfig(duration=4.0))
    watch = _LegContactWatch(make_controller(scen, ch), ch.model)
    Simulation(ch, watch, resolve_push(scen.push, ch), scen.sim).run()
    assert watch.deepest < 0.01, f"legs overlapped by {watch.deepest * 1e3:.1f} mm"
    assert watch.min_distance > -0.01, f"legs overlapped by {-watch.min_distance * 1e3:.1f} mm"


@pytest.mark.parametrize("angle", [0.0, 45.0, 135.0, 180.0])
def test_crossover_steps_recover_the_high_median_push_without_the_legs_overlapping(character, angle):
    """With every lateral step a crossover (``crossover_speed`` 0.05 m/s), the high median
    push is recovered from each side and oblique direction: the swing foot passes the
    stance ankle at a clearance, the crossed legs slide on each other, and the crossed-behind
    leg then uncrosses. (Before session 10's path and leg friction all four fell.)"""
    ch = character
    params = dataclasses.replace(default_params(), crossover_speed=0.05)
    scen = Scenario(push=PushConfig(angle=angle, **HIGH), sim=SimConfig(duration=5.0), params=params)
    watch = _LegContactWatch(make_controller(scen, ch), ch.model)
    _, events = Simulation(ch, watch, resolve_push(scen.push, ch), scen.sim).run()
    kinds = watch.inner.step_kinds
    assert kinds[0] == "crossover"
    assert events.fall_time is None, f"fell at {events.fall_time:.2f} s after steps {kinds}"
    assert watch.n_contacts > 0  # the crossed legs slide on each other
    assert watch.deepest < 0.01, f"legs overlapped by {watch.deepest * 1e3:.1f} mm"
    assert watch.min_distance > -0.01, f"legs overlapped by {-watch.min_distance * 1e3:.1f} mm"


def test_only_the_first_step_of_a_response_crosses_over(character):
    """A step from standing after a step is never a crossover, however fast the body moves
    sideways (a re-step at a touch-down never is either): the same state that makes the
    first step a crossover makes a later one a side step."""
    params = dataclasses.replace(default_params(), crossover_speed=0.05)
    ctrl = make_controller(Scenario(params=params), character)
    sole = {"r": np.array([0.09, 0.06]), "l": np.array([-0.09, 0.06])}
    fz = {"r": 350.0, "l": 350.0}
    vel, com = np.array([0.5, 0.0, 0.0]), np.array([0.0, 0.0, 0.95])
    assert not ctrl.sm.stepped
    assert ctrl._choose(vel, fz, sole, com) == ("l", True)
    ctrl.sm.begin("l")  # a step has started: from now on the body has stepped
    assert ctrl.sm.stepped
    assert ctrl._choose(vel, fz, sole, com) == ("r", False)


def test_leg_contact_is_on_by_default():
    m = make_character(BodyConfig()).model
    thigh_r, thigh_l = m.geom("thigh_r_geom").id, m.geom("thigh_l_geom").id
    assert (
        m.geom_contype[thigh_r] & m.geom_conaffinity[thigh_l] or m.geom_contype[thigh_l] & m.geom_conaffinity[thigh_r]
    )
    assert m.geom_type[thigh_r] == mujoco.mjtGeom.mjGEOM_CAPSULE


@pytest.mark.parametrize("S", [0.25, 0.75])
def test_stickiness_is_the_foot_friction(S):
    """S sets the friction of the foot-floor contacts themselves, below the floor's own
    friction too (S > 0.5): with equal geom priorities MuJoCo would take the larger."""
    from pushrecovery.control.recovery import stickiness_friction
    from pushrecovery.params import ModelParams

    ch = make_character(BodyConfig(friction=0.8))
    make_controller(Scenario(params=ModelParams(S=S)), ch)
    mu = stickiness_friction(S, 0.8)
    assert ch.model.geom_friction[ch.foot_geoms[0], 0] == pytest.approx(mu)
    d = ch.new_data()  # the standing pose, feet on the floor
    mujoco.mj_forward(ch.model, d)
    feet = set(int(g) for g in ch.foot_geoms)
    found = [d.contact[i] for i in range(d.ncon) if {int(d.contact[i].geom1), int(d.contact[i].geom2)} & feet]
    assert found, "the standing feet touch the floor"
    for c in found:
        assert c.friction[0] == pytest.approx(mu) and c.friction[1] == pytest.approx(mu)
        # torsional friction (condim 4) set with mu: a slippery sole also turns easily
        assert c.dim == 4 and c.friction[2] == pytest.approx(mu * SOLE_TORSION_ARM)
    assert stickiness_friction(0.5, 0.8) == pytest.approx(0.8)
    assert stickiness_friction(1.0, 0.8) == pytest.approx(0.05)


def test_the_stance_foot_does_not_spin_on_a_corner_in_a_side_step(character):
    """After the median high side push the loaded leg side-steps, lifting fast: the swing
    gives the body a vertical angular momentum the stance foot must hold. Rolled onto one
    corner of its box sole, a point contact without torsional friction spun there (20 deg
    before session 29); with the soles' torsional friction (SOLE_TORSION_ARM) each foot's
    heading stays within a few degrees (measured 4.6 deg)."""
    r = _run(0.0, HIGH, character)
    assert r.summary["n_steps"] >= 1 and r.summary["fall_time_s"] is None
    yaw = np.degrees(np.unwrap(r.recording.foot_yaw, axis=0))  # (n, 2) [deg]
    assert np.max(np.abs(yaw - yaw[0])) < 8.0


def test_saved_model_has_the_runs_sole_friction(tmp_path):
    """model.xml of a run is the model simulated: the soles carry the friction S gave them."""
    from pushrecovery.control.recovery import stickiness_friction
    from pushrecovery.io.config_file import OutputConfig
    from pushrecovery.params import ModelParams

    r = simulate(
        Scenario(push=PushConfig(force=20.0, duration=0.2), sim=SimConfig(duration=1.2), params=ModelParams(S=0.75))
    )
    r.save(tmp_path / "run", OutputConfig(video=False, plots=False))
    m = mujoco.MjModel.from_xml_string((tmp_path / "run" / "model.xml").read_text())
    for g in r.character.foot_geoms:
        name = mujoco.mj_id2name(r.character.model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
        mu = stickiness_friction(0.75, 0.8)
        assert m.geom(name).friction[0] == pytest.approx(mu)
        assert m.geom(name).friction[1] == pytest.approx(mu * SOLE_TORSION_ARM)  # torsional, with mu
        assert m.geom(name).condim[0] == 4
        assert m.geom(name).priority[0] > m.geom_priority[0]  # over the floor's


#: 5th-95th percentile of the final CoM displacement of the people who stepped after a
#: high-intensity push from behind (56 trials of ../shared/data/push-trials) [m]
HUMAN_PH90_DISPLACEMENT = (0.309, 1.172)


@pytest.mark.parametrize("force", [90.0, 100.0, 120.0])
def test_high_pushes_from_behind_are_recovered(character, force):
    """Over the high-intensity range from behind the character steps and comes to rest."""
    r = _run(90.0, dict(force=force, duration=0.75), character)
    assert r.summary["outcome"] == "stepped"
    assert r.summary["n_steps"] >= 1
    assert r.summary["time_to_rest_s"] is not None


@pytest.mark.parametrize("force", [90.0, 100.0, 120.0])
def test_high_pushes_from_behind_end_as_far_as_people_do(character, force):
    """After a high-intensity push from behind the character ends as far from where it
    stood as the people who stepped did (5th-95th percentile). Until session 30 the body
    stopped behind its lead foot after one step at 90 and 100 N (0.233 and 0.255 m; strict
    xfails): the trailing leg now walks on (walk_on_gap), as people's did."""
    r = _run(90.0, dict(force=force, duration=0.75), character)
    lo, hi = HUMAN_PH90_DISPLACEMENT
    assert lo <= r.summary["final_com_displacement_m"] <= hi


def test_the_trailing_leg_walks_on_over_the_lead_foot(character):
    """After the median high push from behind the first step lands with the CoM still
    heading for the lead foot and its XCoM reaching the lead sole: the trailing leg steps
    on at once (``walk_on_gap``, session 30), a walking step's width (WALK_ON_WIDTH hip
    widths) beside the lead foot and ahead of it, and the body ends farther from where it
    stood, at rest, without a fall. With ``walk_on_gap`` 1 (the paper's stepping) the body
    stops behind its lead foot after the one step (0.255 m; people who stepped: 0.31-1.17 m)."""
    walk = _run(90.0, HIGH, character)
    stop = _run(90.0, HIGH, character, params=dataclasses.replace(default_params(), walk_on_gap=1.0))
    assert stop.summary["n_steps"] == 1 and stop.summary["time_to_rest_s"] is not None
    assert walk.summary["outcome"] == "stepped" and walk.summary["time_to_rest_s"] is not None
    first, second = walk.summary["steps"][:2]
    assert first == stop.summary["steps"][0]  # the same first step
    assert second["foot"] != first["foot"] and second["liftoff_s"] - first["touchdown_s"] < 0.05
    rec = walk.recording
    k = int(np.searchsorted(rec.time, second["touchdown_s"]))
    walked, lead = (0, 1) if second["foot"] == "right" else (1, 0)  # foot_pos: right, left
    fwd = rec.foot_pos[k, walked, 1] - rec.foot_pos[k, lead, 1]  # the body faces +y
    side = abs(rec.foot_pos[k, walked, 0] - rec.foot_pos[k, lead, 0])
    hip_width = 2 * HIP_JOINT_X * 1.70  # RecoveryController.hip_width of the 1.70 m body
    assert fwd > 0.1
    assert side == pytest.approx(recovery.WALK_ON_WIDTH * hip_width, abs=0.015)
    assert walk.summary["final_com_displacement_m"] > stop.summary["final_com_displacement_m"] + 0.1


#: 5th-95th percentile of the final CoM displacement of the people who stepped after a
#: high-intensity push from each side / oblique direction (../shared/data/push-trials,
#: 37-44 trials each) [m]
HUMAN_PH_DISPLACEMENT = {0.0: (0.313, 1.055), 45.0: (0.261, 0.827), 135.0: (0.127, 0.866), 180.0: (0.319, 0.787)}


@pytest.mark.parametrize("angle", [0.0, 45.0, 135.0, 180.0])
def test_high_lateral_and_oblique_pushes_are_recovered(character, angle):
    """The high-intensity median push from the side and at 45 / 135 deg is stepped
    through without a fall and the character comes to rest within the 5 s."""
    r = _run(angle, HIGH, character)
    assert r.summary["outcome"] == "stepped"
    assert r.summary["n_steps"] >= 1
    assert r.summary["time_to_rest_s"] is not None


@pytest.mark.parametrize("angle", [0.0, 45.0, 135.0, 180.0])
def test_high_lateral_and_oblique_pushes_end_as_far_as_people_do(character, angle):
    """After the high-intensity median push from the side and at 45 / 135 deg the
    character ends as far from where it stood as the people who stepped (5th-95th
    percentile)."""
    r = _run(angle, HIGH, character)
    lo, hi = HUMAN_PH_DISPLACEMENT[angle]
    assert lo <= r.summary["final_com_displacement_m"] <= hi


def _peak_speed_after(r, t0: float) -> float:
    """Largest horizontal CoM speed of a run from time ``t0`` on [m/s]."""
    rec = r.recording
    v = np.hypot(rec.com_vel[:, 0], rec.com_vel[:, 1])
    return float(v[rec.time >= t0].max())


@pytest.mark.parametrize("angle", [90.0, 0.0])
def test_after_a_step_the_body_stays_at_rest(character, angle):
    """After the high push from behind (three steps, feet staggered) or from the side (two)
    the CoM stays still from 1.5 s after the last touch-down to 8 s. Without the after-step
    CoM driving (a_hold = 0) the body pushed from the side creeps off its hold point for
    seconds and steps again late: the mechanism, not luck, holds it. (From behind it now
    rests without it too: until session 23 it crept there as well, a stance foot that had
    pivoted under the swing being twisted back to its old heading.)"""

    def run(params):
        sc = Scenario(push=PushConfig(angle=angle, **HIGH), sim=SimConfig(duration=8.0), params=params)
        return simulate(sc, character=character)

    held = run(default_params())
    assert held.summary["outcome"] == "stepped"
    t_rest = held.summary["steps"][-1]["touchdown_s"] + 1.5
    assert _peak_speed_after(held, t_rest) < 0.05  # the rest speed
    if angle == 0.0:
        free = run(dataclasses.replace(default_params(), a_hold=0.0))
        assert free.summary["outcome"] != "fell"
        assert free.summary["n_steps"] > held.summary["n_steps"]
        assert _peak_speed_after(free, t_rest) > 0.05


def test_a_stance_foot_that_pivoted_under_the_swing_is_planted_where_it_turned():
    """A trial's high side push (BAB0597A PH0_2, SC 0: 112 N, 0.725 s power sine from 0 deg,
    1.74 m / 68.2 kg), four steps (left, right, left, right): under the last step's swing
    the left (stance) foot pivots 7.9 deg, to a heading of 10.5 deg at the touch-down. It
    is planted at that heading, so in the double stance its leg holds it there (0.8 deg
    at most from it; its ankle rotation far from its torque limit, 0.39 of it from 0.3 s
    after the touch-down) and the body comes to rest. Until session 23 the leg held the
    heading the foot had landed with and twisted the foot back on the floor, the ankle
    rotation at its limit for seconds (7 deg back on session 22's code, measured on this
    test's trial until session 29, GEC0801A PH90_2: 97 N from behind, the right foot
    pivoting 14 deg under the second step); with a_hold 300 the body then crept off its
    hold point and stepped again at 4.8 s. Since session 29 the soles have torsional
    friction and such pivots are rare: of the 818 trials' runs 4 end with the last
    step's stance foot turned more than 8 deg (this one, 10.5 deg, the most), and
    GEC0801A PH90_2 now ends in four steps, none turning the stance foot more than
    2.4 deg. The run is one trajectory of a chaotic loop: under a 1 mm/s velocity dither
    2 of 7 runs take these four steps and turn the foot 8.8-9.0 deg, 4 stop after two."""
    from pushrecovery.body.joints import DOF_NAMES, DOFS
    from pushrecovery.body.model import G

    push = PushConfig(
        force=112.10780803696255, duration=0.725, angle=0.0, profile="power-sine", exponent=2.2768495238651236
    )
    body = BodyConfig(1.74, 68.2)
    r = simulate(Scenario(body=body, push=push, sim=trial_sim_config()))
    s, rec = r.summary, r.recording
    assert [st["foot"] for st in s["steps"]] == ["left", "right", "left", "right"]
    liftoff, touchdown = s["steps"][-1]["liftoff_s"], s["steps"][-1]["touchdown_s"]
    k0, k = (int(i) for i in np.searchsorted(rec.time, [liftoff, touchdown]))
    turned = np.degrees(rec.foot_yaw[k, 1])  # the left foot, the stance foot of that swing
    assert abs(turned) > 8.0
    assert abs(turned - np.degrees(rec.foot_yaw[k0, 1])) > 6.0  # it turned under the swing
    after = np.degrees(rec.foot_yaw[k:, 1])
    assert np.max(np.abs(after - turned)) < 2.0  # not twisted back
    rot = [DOF_NAMES.index(f"ankle_{side}_rot") for side in ("r", "l")]
    limit = max(map(abs, DOFS[rot[0]].torque)) * body.mass * G * body.height  # the model's, m g H fraction
    k_late = int(np.searchsorted(rec.time, touchdown + 0.3))
    assert np.max(np.abs(rec.torque[k_late:, rot])) < 0.5 * limit
    assert s["time_to_rest_s"] is not None and s["fall_time_s"] is None


@pytest.mark.parametrize("height,mass", [(1.55, 50.0), (1.55, 100.0), (1.95, 50.0), (1.95, 100.0)])
def test_high_push_from_behind_recovered_across_body_sizes(height, mass):
    r = simulate(
        Scenario(body=BodyConfig(height, mass), push=PushConfig(angle=90.0, **HIGH), sim=SimConfig(duration=5.0))
    )
    assert r.summary["outcome"] in ("stood", "stepped")
    assert r.summary["time_to_rest_s"] is not None


def test_micro_step_filter_passes_over_a_com_outside_the_support(character):
    """A slow body (StepTime = a2 + b2 |v| < T_f) does not step while its CoM is inside
    the support (the paper's micro-step filter), but does, taking T_f, once the CoM has
    left it: otherwise a body creeping over the edge of its feet falls without a step."""
    import mujoco

    from pushrecovery.control.recovery import RecoveryController
    from pushrecovery.stepping.foot_target import step_time

    p = default_params()
    vel = np.array([0.0, 0.02, 0.0])  # 2 cm/s forward
    T_f = step_time(p.a2, p.b2, 0.02) + 0.05  # the filter stops a step this slow
    ctl = RecoveryController(character, dataclasses.replace(p, T_f=T_f))
    d = mujoco.MjData(character.model)
    d.qpos[:] = character.qpos_stand
    mujoco.mj_forward(character.model, d)
    com = d.subtree_com[0].copy()
    _, _, sole = ctl._feet(d)
    assert not ctl._start_step("r", False, 1.0, d, com, vel, sole)
    assert ctl.plan is None
    assert ctl._start_step("r", False, 1.0, d, com, vel, sole, must_step=True)
    assert ctl.plan.duration == pytest.approx(T_f)


def test_from_a_wide_stance_the_trailing_foot_steps_in(character):
    """After a side step (feet wide apart, the CoM past their middle) a further lateral
    step is taken by the trailing foot; from a normal stance the loaded (leading) leg
    steps out, or the unloaded one crosses over when fast."""
    params = dataclasses.replace(default_params(), crossover_speed=1.0)
    ctl = make_controller(Scenario(params=params), character)
    ctl.yaw = 0.0  # facing +y: 'right' is +x
    fz = {"r": 400.0, "l": 300.0}
    v = np.array([0.3, 0.0, 0.0])  # moving right
    wide = {"r": np.array([0.45, 0.06, 0.0]), "l": np.array([-0.09, 0.06, 0.0])}
    assert ctl._choose(v, fz, wide, np.array([0.30, 0.0, 0.9])) == ("l", False)  # past the middle
    assert ctl._choose(v, fz, wide, np.array([0.05, 0.0, 0.9])) == ("r", False)  # not yet
    narrow = {"r": np.array([0.09, 0.06, 0.0]), "l": np.array([-0.09, 0.06, 0.0])}
    assert ctl._choose(v, fz, narrow, np.array([0.05, 0.0, 0.9])) == ("r", False)  # side step out
    assert ctl._choose(4 * v, fz, narrow, np.array([0.05, 0.0, 0.9])) == ("l", True)  # crossover
    # legs crossed (the left foot right of the right one, after a crossover): the right
    # leg, now behind, uncrosses on its own side; it is not a crossover again
    crossed = {"r": np.array([0.09, 0.06, 0.0]), "l": np.array([0.25, 0.20, 0.0])}
    assert ctl._choose(4 * v, fz, crossed, np.array([0.15, 0.05, 0.9])) == ("r", False)


@pytest.mark.parametrize("angle,force", [(90.0, 90.0), (0.0, HIGH["force"])])
def test_closing_step_brings_the_feet_back_under_the_body(character, angle, force):
    """With closing steps on (feet farther apart than closing_distance H after the
    recovery), the feet end within that distance and the body comes to rest without a
    fall. After a 90 N push from behind (one step, the feet staggered) the trailing foot
    comes up beside the lead foot once the weight has been shifted onto it (a closing
    step). After the high side push the trailing foot's step-in, quick since session 19,
    already brings it within about 0.2 m of the lead foot, and no closing step is needed.
    (Closing steps are off in the shipped set: closing_distance = 0.6, see the README.
    Until session 23 the test took the median high push from behind and a_hold = 0; with
    the shipped set of session 23 that push ends in three steps with the feet 0.2 m apart,
    which needs no closing step.)"""
    # without walking on (walk_on_gap 1): after 90 N the trailing leg would walk on
    # instead, and the closing step would follow a late side step (session 30)
    params = dataclasses.replace(default_params(), closing_distance=0.15, walk_on_gap=1.0)
    # 8 s: the closing step follows the rest after the recovery steps
    push = PushConfig(angle=angle, force=force, duration=HIGH["duration"])
    r = simulate(Scenario(push=push, sim=SimConfig(duration=8.0), params=params), character=character)
    s = r.summary
    if angle == 90.0:
        assert s["step_kinds"][-1] == "closing"
    else:
        assert s["step_kinds"] == ["side", "side"]  # a side step out, the step-in under the body
    assert s["outcome"] == "stepped" and s["time_to_rest_s"] is not None
    feet = r.recording.foot_pos[-1]
    assert np.hypot(*(feet[0, :2] - feet[1, :2])) < 0.15 * 1.70


def test_softer_ankles_before_the_first_step_let_the_body_sway_more(character):
    """``ankle_damping_before_step`` scales only the stance ankles' damping before any
    step: the low side push (which the defaults absorb) sways the body faster with
    less of it, and a value of 1 is the paper's controller, bit for bit."""
    base = default_params()
    same = _run(0.0, LOW, character, params=dataclasses.replace(base, ankle_damping_before_step=1.0))
    ref = _run(0.0, LOW, character, params=base)
    assert np.array_equal(same.recording.com, ref.recording.com)
    soft = _run(0.0, LOW, character, params=dataclasses.replace(base, ankle_damping_before_step=0.3))
    assert ref.summary["n_steps"] == 0
    assert soft.summary["peak_com_speed_before_step_m_s"] > 1.2 * ref.summary["peak_com_speed_before_step_m_s"]
    assert soft.summary["outcome"] in ("stood", "stepped")  # no fall


def test_no_velocity_compensation_before_the_first_step_lets_the_body_yield(character):
    """``vel_comp_before_step`` scales eq. 11's velocity compensation in double stance
    before any step: at 1 it is the paper's controller, bit for bit; at 0 the low push
    from behind moves the body faster before it would step, and it still recovers."""
    base = default_params()
    ref = _run(90.0, LOW, character, params=base)
    same = _run(90.0, LOW, character, params=dataclasses.replace(base, vel_comp_before_step=1.0))
    assert np.array_equal(same.recording.com, ref.recording.com)
    free = _run(90.0, LOW, character, params=dataclasses.replace(base, vel_comp_before_step=0.0))
    before = "peak_com_speed_before_step_m_s"
    assert free.summary[before] > 1.1 * ref.summary[before]
    assert free.summary["outcome"] in ("stood", "stepped")  # no fall


#: a high push from behind past the median (100 N) that the paper's controller takes in one
#: step and the body without velocity compensation in the swing in two (see below)
HIGH_110 = dict(force=110.0, duration=0.75)


def test_without_velocity_compensation_in_the_swing_the_body_steps_on_farther(character):
    """``vel_comp_in_swing`` scales eq. 11's velocity compensation through the stance leg
    while the other swings (1, the shipped value, is the paper's controller; the shipped
    set drops it in the first step's swing only, see the next test): at 0 the body keeps
    its speed into every step (peak 0.637 m/s against 0.567), and after a 110 N, 0.75 s
    push from behind it steps on (a second step of 0.47 m where the paper's controller
    stops after one, its trailing foot lifting passively) and ends 0.449 m from where it
    stood against 0.257 m (1.75x), at rest, without a fall. Since session 29 the soles have
    torsional friction: after the median high push (100 N) both now take one step and end
    0.255 / 0.236 m away (1.08x; 1.10x at 104 N); 105-113 N give 1.57-1.85x (at 106 and
    109 N still moving at 5 s), and under a 1 mm/s velocity dither 8 of 8 runs at 110 N
    keep 1.72-1.81x (one still moving)."""
    base = default_params()
    assert base.vel_comp_in_swing == 1.0
    # the paper's stepping: no velocity-compensation change in the first swing, and no
    # walking on (walk_on_gap 1, see test_the_trailing_leg_walks_on_over_the_lead_foot),
    # which would take the second step in both runs
    paper = dataclasses.replace(base, vel_comp_in_first_swing=1.0, walk_on_gap=1.0)
    ref = _run(90.0, HIGH_110, character, params=paper)
    free = _run(90.0, HIGH_110, character, params=dataclasses.replace(paper, vel_comp_in_swing=0.0))
    # the same decision: the swing's braking starts only once the first foot is up
    assert free.summary["first_step_onset_s"] == ref.summary["first_step_onset_s"]
    assert free.summary["peak_com_speed_m_s"] > 1.05 * ref.summary["peak_com_speed_m_s"]
    assert free.summary["final_com_displacement_m"] > 1.5 * ref.summary["final_com_displacement_m"]
    assert free.summary["outcome"] == "stepped" and free.summary["time_to_rest_s"] is not None


def test_without_velocity_compensation_in_the_first_swing_only_the_body_steps_on_farther(character):
    """``vel_comp_in_first_swing`` scales eq. 11 in the swing of the first step only (1 is
    the paper's controller; the shipped set has 0 since session 23): against the paper's,
    the runs are the same until the first foot lifts, and after a 110 N, 0.75 s push from
    behind the body steps on (two steps against one) and ends 0.447 m from where it stood
    against 0.257 m (1.74x), at rest, without a fall. Since session 29 the soles have
    torsional friction: after the median high push (100 N) the shipped set takes one step
    as the paper's and ends 0.255 m away against 0.236 m (1.08x); 105-113 N give
    1.58-1.80x (at 106 and 109 N still moving at 5 s), and under a 1 mm/s velocity dither
    8 of 8 runs at 110 N keep 1.65-1.79x (one still moving)."""
    assert default_params().vel_comp_in_first_swing == 0.0
    # without walking on (walk_on_gap 1), which would take the second step in both runs
    base = dataclasses.replace(default_params(), walk_on_gap=1.0)
    ref = _run(90.0, HIGH_110, character, params=dataclasses.replace(base, vel_comp_in_first_swing=1.0))
    free = _run(90.0, HIGH_110, character, params=base)
    k = int(np.argmax(ref.recording.state != STANDING))  # the first tick of the first swing
    assert k > 0 and free.recording.state[k] == ref.recording.state[k]
    # the same state up to the tick whose command starts the swing
    assert np.array_equal(free.recording.com[: k + 1], ref.recording.com[: k + 1])
    assert not np.array_equal(free.recording.com, ref.recording.com)
    assert free.summary["peak_com_speed_m_s"] > 1.05 * ref.summary["peak_com_speed_m_s"]
    assert free.summary["final_com_displacement_m"] > 1.5 * ref.summary["final_com_displacement_m"]
    assert free.summary["outcome"] == "stepped" and free.summary["time_to_rest_s"] is not None


def test_a_step_delay_lifts_the_foot_that_long_after_the_decision(character):
    """``step_delay`` puts a reaction time between the step decision (TtBoS below T) and
    the lift-off of a step from standing: after the high median push from behind, the
    first swing starts the delay later (to one control tick) than without it, the body
    still recovers, and until the decision the runs are the same."""
    base = default_params()
    ref = _run(90.0, HIGH, character, params=base)
    late = _run(90.0, HIGH, character, params=dataclasses.replace(base, step_delay=0.15))
    t = ref.recording.time
    k_ref = int(np.argmax(ref.recording.state != STANDING))
    k_late = int(np.argmax(late.recording.state != STANDING))
    assert k_ref > 0 and k_late > 0
    assert t[k_late] - t[k_ref] == pytest.approx(0.15, abs=0.006)
    # the decision is taken at the same tick, on the same state
    assert np.array_equal(ref.recording.com[: k_ref + 1], late.recording.com[: k_ref + 1])
    assert late.recording.extras["ttbos_s"][k_ref] < base.T
    assert late.summary["outcome"] == "stepped" and late.summary["n_steps"] >= 1
    # the body moves faster by its lift-off than the paper's controller lets it
    assert late.summary["peak_com_speed_before_step_m_s"] > ref.summary["peak_com_speed_before_step_m_s"]


def test_no_step_is_counted_after_a_fall(character):
    """Feet that move on the floor after the fall are not steps (the summary's steps all
    lift off before the fall time)."""
    r = _run(135.0, dict(force=500.0, duration=0.5), character)
    s = r.summary
    assert s["outcome"] == "fell" and s["fall_time_s"] is not None
    assert s["n_steps"] == len(s["steps"]) >= 1
    assert all(st["liftoff_s"] <= s["fall_time_s"] for st in s["steps"])
    from pushrecovery.sim.summary import detect_steps

    assert len(detect_steps(r.recording)) > s["n_steps"]  # the recording has later foot moves


def test_a_standing_run_after_a_recovery_one_has_the_bodys_sole_friction():
    """The recovery controller sets the soles' friction from S on the character's model; a
    standing controller built on the same character sets them back to the body's."""
    from pushrecovery.control.standing import StandingController
    from pushrecovery.params import ModelParams

    ch = make_character(BodyConfig(friction=0.8))
    make_controller(Scenario(params=ModelParams(S=0.75)), ch)
    assert ch.model.geom_friction[ch.foot_geoms[0], :2] == pytest.approx([0.4, 0.4 * SOLE_TORSION_ARM])
    StandingController(ch)
    assert ch.model.geom_friction[ch.foot_geoms, 0] == pytest.approx([0.8, 0.8])
    assert ch.model.geom_friction[ch.foot_geoms, 1] == pytest.approx([0.8 * SOLE_TORSION_ARM] * 2)


def test_the_low_level_simulation_takes_a_push_config(character):
    """Simulation resolves a PushConfig on its character as given (no a_PUSH gain), and
    refuses anything that is not a push."""
    from pushrecovery.control.recovery import RecoveryController
    from pushrecovery.errors import PushRecoveryError
    from pushrecovery.params import default_params
    from pushrecovery.push.push import resolve_push
    from pushrecovery.sim import Simulation

    cfg = PushConfig(force=60.0, duration=0.3)
    sim = Simulation(character, RecoveryController(character, default_params()), cfg, SimConfig(duration=1.5))
    assert sim.push.peak == pytest.approx(resolve_push(cfg, character).peak) == pytest.approx(60.0)
    with pytest.raises(PushRecoveryError, match="push must be a PushConfig, a resolved Push or None, not str"):
        Simulation(character, RecoveryController(character, default_params()), "60 N", SimConfig())


def test_a_foot_dragged_before_any_step_does_not_leave_the_body_creeping():
    """A trial's high side push (LIC1296A PH180_2, SC 0: 65 N, 0.82 s power sine from 180°,
    1.635 m / 62.3 kg) drags the unloaded left foot 7.9 cm before any step. The body then
    stands where no step put it: it is held as after a step (hold point, re-step gate),
    the gate holds steps back, and the right leg steps at 2.25 s; the body comes to rest.
    Before, on the PD targets alone, such a body crept backward at 2-4 cm/s and had not
    come to rest by the end of the 5 s run (measured on this test's trial until session
    29, CRR1297A PH180_1, 73 N: it stepped backward at 4.9 s). Since session 29 the soles
    have torsional friction: CRR1297A PH180_1 drags that foot 1.8 cm only, and steps
    twice; here the drag holds under a 1 mm/s velocity dither (5 of 5 runs: 6.9-7.8 cm)."""
    # the trial's push to the last digit: near a step decision the closed loop is chaotic
    push = PushConfig(
        force=65.2777029328833,
        duration=0.8200000000000001,
        angle=180.0,
        profile="power-sine",
        exponent=1.980913714869354,
    )
    r = simulate(Scenario(body=BodyConfig(1.635, 62.3), push=push, sim=trial_sim_config()))
    rec, s = r.recording, r.summary
    planned = [st for st in s["steps"] if st["kind"] != "passive"]
    k = int(np.searchsorted(rec.time, planned[0]["liftoff_s"] if planned else rec.time[-1]))
    left = rec.foot_pos[:k, 1, :2]
    assert np.max(np.hypot(*(left - left[0]).T)) > 0.03  # the foot was dragged before any step
    # the drag counted as the first step: the re-step gate held steps back (step_ttbos_s
    # 99 while TtBoS itself is finite) before any planned step, which it never does for a
    # body that has not stepped
    ex = rec.extras
    assert np.any((ex["step_ttbos_s"][:k] >= 99.0) & (ex["ttbos_s"][:k] < 99.0))
    assert s["time_to_rest_s"] is not None
    assert s["fall_time_s"] is None


def test_a_step_in_after_a_side_step_is_quick_and_the_body_comes_to_rest():
    """A trial's high side push (CRR1297A PH0_1, SC 1: 77 N, 0.895 s power sine from 0°,
    1.70 m / 63.6 kg): the left leg side-steps, then the right (trailing) leg steps in
    under the body while the CoM still moves left at about 0.5 m/s. A step-in takes eq. 7's
    time at zero speed (a2), shorter than eq. 7 gives at the body's speed, and the body
    comes to rest after the two steps. With eq. 7's time at its speed the step-in took
    0.33 s, the CoM was carried out over the left foot's outer edge, and after a foot lift
    at 2.25 s and a step at 3.6 s the body still moved at 0.4 m/s at the end of the run.
    (From session 23 to 28 the trailing foot was dragged 3 cm just before it lifted for
    the step-in, a passive step in the summary; since session 29 the soles have
    torsional friction, and in this run the foot is not dragged; passive steps are left out
    below all the same, since they are not what this test is about.)"""
    from pushrecovery.stepping.foot_target import step_time

    r = simulate(Scenario(body=TRIAL_SIDE_BODY, push=TRIAL_SIDE_PUSH, sim=trial_sim_config()))
    s, p = r.summary, r.scenario.params
    steps = [st for st in s["steps"] if st["kind"] != "passive"]
    assert [st["foot"] for st in steps] == ["left", "right"]
    step_in = steps[1]
    assert step_in["touchdown_s"] - step_in["liftoff_s"] < step_time(p.a2, p.b2, 0.5)
    assert s["time_to_rest_s"] is not None
    assert s["fall_time_s"] is None


def test_an_oblique_push_is_stepped_toward_by_the_leg_on_its_side():
    """A trial's high oblique push (DEL0696A PH135_2: 68 N, 0.775 s power sine from 135°,
    1.77 m / 67 kg) drives the CoM forward and to the right, sideways at 0.44 of its
    forward speed at the step decision. The right leg steps (the leg on the side the CoM
    heads) and the body comes to rest. Before session 18 such a step counted as a forward
    one, taken by the less-loaded left leg: the CoM was left to the right of the feet's
    line, crept right for 2.5 s and needed a second step at 3.6 s after the onset, and the
    run never came to rest."""
    push = PushConfig(
        force=68.0497179366342, duration=0.775, angle=135.0, profile="power-sine", exponent=1.635646949061708
    )
    r = simulate(Scenario(body=BodyConfig(1.77, 67.0), push=push, sim=trial_sim_config()))
    s = r.summary
    planned = [st for st in s["steps"] if st["kind"] != "passive"]
    assert planned and planned[0]["foot"] == "right"
    assert len(planned) == 1
    assert s["time_to_rest_s"] is not None and s["fall_time_s"] is None


@pytest.mark.parametrize("seed", [2, 4, 8])
def test_re_steps_after_a_noisy_push_from_behind_stay_forward(seed):
    """200 N for 0.4 s from behind (40 N·s) under a perceived-velocity noise of 0.02 m/s
    (the noisy balance map's): with the lateral threshold of the first step (0.4) for the
    re-steps too, these three seeds turned sideways after the first step and fell
    (BENCHMARKS.md, session 18); re-steps keep the threshold 0.5 and recover."""
    r = simulate(
        Scenario(
            push=PushConfig(force=200.0, duration=0.4, angle=90.0),
            sim=SimConfig(duration=5.0),
            variability=Variability(seed=seed, velocity_noise=0.02),
        )
    )
    assert r.summary["outcome"] == "stepped" and r.summary["fall_time_s"] is None
