"""Push profiles, impulse bookkeeping, direction convention, momentum balance."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import run
from pushrecovery import BodyConfig, PhysicsConfig, PushConfig, Scenario, SimConfig, simulate
from pushrecovery.body.character import make_character
from pushrecovery.errors import PushRecoveryError
from pushrecovery.params import default_params
from pushrecovery.push.profile import Profile, read_force_series, standard_profile
from pushrecovery.push.push import direction_vector, resolve_push


@pytest.mark.parametrize("kind,area", [("rectangle", 1.0), ("triangle", 0.5), ("half-sine", 2 / np.pi)])
def test_profile_area_and_cumulative(kind, area):
    p = standard_profile(kind)
    assert p.area == pytest.approx(area, rel=1e-12)
    u = np.linspace(0, 1, 20001)
    s = p.value(u)
    assert s.max() == pytest.approx(1.0, abs=1e-6)
    # the cumulative integral is the integral of the value
    num = np.concatenate([[0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(u))])
    np.testing.assert_allclose(p.cumulative(u), num, atol=1e-6)


@pytest.mark.parametrize("p,area", [(1.0, 2 / np.pi), (2.0, 0.5), (4.0, 3 / 8)])
def test_power_sine_area(p, area):
    prof = standard_profile("power-sine", exponent=p)
    assert prof.area == pytest.approx(area, rel=1e-6)  # the integral of sin(pi u)^p
    assert prof.value(0.5) == pytest.approx(1.0)
    u = np.linspace(0, 1, 20001)
    s = prof.value(u)
    num = np.concatenate([[0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(u))])
    np.testing.assert_allclose(prof.cumulative(u), num, atol=1e-6)


def test_push_gain_scales_the_applied_push(character):
    from pushrecovery.params import ModelParams

    res = simulate(
        Scenario(
            push=PushConfig(force=50, duration=0.3, profile="rectangle"),
            sim=SimConfig(duration=1.5),
            params=ModelParams(a_PUSH=1.8),
        ),
        character=character,
    )
    assert res.summary["push_impulse_applied_Ns"] == pytest.approx(1.8 * 50 * 0.3, rel=1e-9)
    assert res.summary["push_peak_force_N"] == pytest.approx(1.8 * 50)


def test_file_profile_cumulative_matches_trapezoid(tmp_path):
    vals = np.array([0.0, 10.0, 40.0, 35.0, 5.0, 0.0])
    f = tmp_path / "force.csv"
    f.write_text("force_N\n" + "\n".join(str(v) for v in vals) + "\n")
    series = read_force_series(f, rate=100.0)
    assert series.duration == pytest.approx(0.05)
    assert series.peak == 40.0
    prof = series.profile()
    u = np.linspace(0, 1, 5001)
    num = np.concatenate([[0], np.cumsum(0.5 * (prof.value(u)[1:] + prof.value(u)[:-1]) * np.diff(u))])
    np.testing.assert_allclose(prof.cumulative(u), num, atol=1e-6)
    # impulse of the series itself: trapezoid of the samples
    assert series.peak * series.duration * prof.area == pytest.approx(np.trapezoid(vals, dx=0.01))


def test_direction_convention():
    np.testing.assert_allclose(direction_vector(90), [0, 1, 0], atol=1e-12)  # from behind: forward
    np.testing.assert_allclose(direction_vector(0), [-1, 0, 0], atol=1e-12)  # CoM to -x
    np.testing.assert_allclose(direction_vector(180), [1, 0, 0], atol=1e-12)  # CoM to +x


@pytest.mark.parametrize("angle,axis,sign", [(90, 1, 1), (0, 0, -1), (180, 0, 1)])
def test_push_moves_com_the_documented_way(character, angle, axis, sign):
    res = simulate(
        Scenario(push=PushConfig(force=60, duration=0.3, angle=angle), sim=SimConfig(duration=1.5)),
        character=character,
    )
    k = int(round(1.3 / 0.005))  # just after the push
    assert sign * res.recording.com_vel[k, axis] > 0.02


@pytest.mark.parametrize(
    "push",
    [
        dict(force=100.0, duration=0.3, profile="rectangle"),
        dict(force=120.0, duration=0.4, profile="triangle"),
        dict(force=90.0, duration=0.37, profile="half-sine", start=1.0013),
        dict(impulse=15.0, duration=0.5, profile="triangle"),
    ],
)
def test_applied_impulse_equals_requested(character, push):
    physical = dataclasses.replace(default_params(), a_PUSH=1.0)  # no push gain
    res = simulate(Scenario(push=PushConfig(**push), sim=SimConfig(duration=2.0), params=physical), character=character)
    s = res.summary
    want = push.get("impulse") or push["force"] * push["duration"] * standard_profile(push["profile"]).area
    assert s["push_impulse_requested_Ns"] == pytest.approx(want, rel=1e-12)
    assert s["push_impulse_applied_Ns"] == pytest.approx(want, rel=1e-9)
    # the recorded force series integrates to the same impulse
    rec = res.recording
    assert np.linalg.norm(rec.push_force, axis=1).sum() * rec.dt == pytest.approx(want, rel=1e-9)


def test_recorded_ground_and_push_impulses_give_the_momentum_change():
    """With the floor: the horizontal impulses of the push and of the recorded ground
    reaction forces add up to the body's momentum change, through a side push with three
    steps and their impacts. The recorded forces are means over each tick's physics steps;
    the first step's values alone missed a third of the floor's impulse (25.7 of 38.7 N s)."""
    r = simulate(Scenario(push=PushConfig(force=100.0, duration=0.75, angle=0.0), sim=SimConfig(duration=5.0)))
    rec = r.recording
    assert r.summary["n_steps"] >= 2
    mass = float(r.character.model.body_mass.sum())
    dp = mass * (rec.com_vel[-1, :2] - rec.com_vel[0, :2])
    j_floor = rec.grf.sum(axis=1)[:, :2].sum(axis=0) * rec.dt
    j_push = rec.push_force[:, :2].sum(axis=0) * rec.dt
    assert np.linalg.norm(j_push) > 35.0
    # measured: 0.02 N s of 38.6 N s
    np.testing.assert_allclose(j_floor + j_push, dp, atol=0.01 * np.linalg.norm(j_push))


@pytest.mark.parametrize("angle", [90.0, 30.0])
def test_impulse_momentum_without_gravity_or_ground(angle):
    """With gravity and ground off, the push changes the total momentum by its impulse."""
    scen = Scenario(
        body=BodyConfig(1.70, 70.0),
        push=PushConfig(force=100.0, duration=0.3, angle=angle, profile="half-sine", start=0.5),
        sim=SimConfig(duration=1.0),
        physics=PhysicsConfig(gravity=False, ground=False),
    )
    res = simulate(scen)
    rec = res.recording
    M = res.character.mass
    dp = M * (rec.com_vel[-1] - rec.com_vel[0])  # [N·s]
    J = res.push.impulse * res.push.direction
    assert np.linalg.norm(dp - J) < 2e-3 * np.linalg.norm(J)  # measured 2.1e-4 (90 deg), 2.8e-4 (30 deg)


def test_small_push_from_behind_is_absorbed(character):
    res = run(character=character, force=20.0, duration=0.3, angle=90.0)
    assert res.summary["outcome"] == "stood"
    assert res.summary["n_steps"] == 0
    assert res.summary["time_to_rest_s"] is not None


def test_push_point_height_must_lie_on_the_body(character):
    with pytest.raises(PushRecoveryError, match="push point height 0.3 m is outside the thorax"):
        resolve_push(PushConfig(force=50, duration=0.3, point_height=0.3), character)


@pytest.mark.parametrize("body", ["foot_r", "shank_l", "pelvis", "head", "forearm_r"])
def test_push_body_without_a_height_is_pushed_at_its_middle(character, body):
    """No point height: the thorax keeps its pole height; any other body is pushed at the
    middle of its height in the standing pose, a point on it."""
    from pushrecovery.push.push import body_vertical_extent

    push = resolve_push(PushConfig(force=50, duration=0.3, body=body), character)
    d = character.new_data()
    bid = character.body_id(body)
    lo, hi = body_vertical_extent(character, bid, d)
    z = (d.xpos[bid] + d.xmat[bid].reshape(3, 3) @ push.local_point)[2]
    assert z == pytest.approx(0.5 * (lo + hi), abs=1e-9)


def test_thorax_default_push_point_is_the_pole_height(character):
    from pushrecovery.body.model import default_push_height

    push = resolve_push(PushConfig(force=50, duration=0.3), character)
    d = character.new_data()
    z = (d.xpos[push.body] + d.xmat[push.body].reshape(3, 3) @ push.local_point)[2]
    assert z == pytest.approx(default_push_height(character.body.height), abs=1e-9)


def test_push_point_range_of_a_foot_has_no_negative_zero(character):
    """The soles rest 0.1 mm into the floor: the foot's range reads 0.000, not -0.000."""
    with pytest.raises(PushRecoveryError, match=r"outside the foot_r \(0\.000-0\.\d{3} m above") as exc:
        resolve_push(PushConfig(force=50, duration=0.3, body="foot_r", point_height=0.5), character)
    assert "-0.000" not in str(exc.value)


@pytest.mark.parametrize("profile", ["rectangle", "triangle", "half-sine"])
def test_an_exponent_with_another_profile_is_refused(profile):
    with pytest.raises(PushRecoveryError, match=rf"push exponent 3.0 applies only to the power-sine.*'{profile}'"):
        PushConfig(force=50, profile=profile, exponent=3.0)
    # an explicit 2 (the power sine's default) would be ignored as well
    with pytest.raises(PushRecoveryError, match=rf"push exponent 2.0 applies only to the power-sine.*'{profile}'"):
        PushConfig(force=50, profile=profile, exponent=2.0)
    assert PushConfig(force=50, profile=profile).exponent is None  # none given: none recorded
    assert PushConfig(force=50, profile="power-sine").exponent == 2.0
    assert PushConfig(force=50, profile="power-sine", exponent=3.0).exponent == 3.0


def test_higher_push_point_tilts_the_trunk_more(character):
    """The offset moment (p - c) x F is applied: a push higher up pitches the body more."""
    pitch = []
    for z in (1.18, 1.38):
        res = simulate(
            Scenario(push=PushConfig(force=80, duration=0.3, point_height=z), sim=SimConfig(duration=1.4)),
            character=character,
        )
        qw = res.recording.qpos[:, 3:7]  # root quaternion (w, x, y, z)
        pitch.append(np.abs(2 * np.arcsin(np.clip(qw[:, 1], -1, 1))).max())
    assert pitch[1] > pitch[0]


def test_unknown_body_is_refused(character):
    with pytest.raises(PushRecoveryError, match="unknown body 'torso'"):
        resolve_push(PushConfig(force=50, duration=0.3, body="torso"), character)


def test_unit_profile_is_frozen():
    p = Profile("triangle")
    with pytest.raises(AttributeError):
        p.kind = "rectangle"


def test_make_character_is_reusable_across_pushes():
    ch = make_character()
    a = simulate(Scenario(push=PushConfig(force=30, duration=0.3), sim=SimConfig(duration=1.5)), character=ch)
    b = simulate(Scenario(push=PushConfig(force=30, duration=0.3), sim=SimConfig(duration=1.5)), character=ch)
    assert np.array_equal(a.recording.qpos, b.recording.qpos)


@pytest.mark.parametrize("kind", ["rectangle", "triangle", "half-sine", "power-sine"])
def test_tick_forces_equal_the_interval_means(character, kind):
    """The simulation loop's precomputed per-tick forces are the per-interval means."""
    exponent = 2.5 if kind == "power-sine" else None  # only the power sine has an exponent
    push = resolve_push(PushConfig(force=90, duration=0.43, start=0.61, profile=kind, exponent=exponent), character)
    t0 = np.arange(300) * 0.005
    expected = [push.mean_force(t, t + 0.005) for t in t0]
    np.testing.assert_allclose(push.mean_forces(t0, 0.005), expected, rtol=1e-12, atol=1e-12)
    # ... and those means are the integral of force_at (independent quadrature; mean_force
    # itself calls mean_forces)
    from scipy.integrate import quad

    def f(t):
        return float(push.force_at(t)) if push.start <= t <= push.end else 0.0

    def mean(t):
        kinks = [p for p in (push.start, push.end) if t < p < t + 0.005] or None
        return quad(f, t, t + 0.005, points=kinks)[0] / 0.005

    tol = 2e-3 if kind == "power-sine" else 1e-7  # the power sine's cumulative is tabulated
    np.testing.assert_allclose(push.mean_forces(t0, 0.005), [mean(t) for t in t0], rtol=tol, atol=tol)


# --------------------------------------------------------------------------- force files


def force_file(tmp_path, values, name="force.csv"):
    f = tmp_path / name
    f.write_text("\n".join(str(v) for v in values) + "\n")
    return f


def test_file_profile_without_duration_lasts_the_file(tmp_path, character):
    """No duration: the series at its sample rate ((n - 1) / rate); a duration stretches it."""
    vals = np.array([0.0, 20.0, 60.0, 80.0, 40.0, 10.0, 0.0])
    f = force_file(tmp_path, vals)
    assert PushConfig(profile="file", file=str(f)).duration is None
    push = resolve_push(PushConfig(profile="file", file=str(f), sample_rate=10.0), character)
    assert push.duration == pytest.approx(0.6)
    assert push.peak == 80.0
    assert push.impulse == pytest.approx(np.trapezoid(vals, dx=0.1))
    stretched = resolve_push(PushConfig(profile="file", file=str(f), sample_rate=10.0, duration=1.2), character)
    assert stretched.duration == 1.2
    assert stretched.impulse == pytest.approx(2 * push.impulse)
    # the analytic shapes keep their 0.4 s default
    assert PushConfig(force=50.0).duration == 0.4
    assert resolve_push(PushConfig(force=50.0), character).duration == 0.4


def test_force_file_that_is_not_text(tmp_path):
    f = tmp_path / "x.csv"
    f.write_bytes(b"\xff\xfe\x00\x01garbage")
    with pytest.raises(PushRecoveryError, match="UTF-8") as exc:
        read_force_series(f, rate=200.0)
    assert str(f) in str(exc.value) and "\n" not in str(exc.value)


def test_force_file_separated_by_semicolons_is_named(tmp_path):
    """One row of ';'-separated values was read as a header, then as no samples."""
    f = tmp_path / "semi.csv"
    f.write_text(";".join(str(v) for v in (0, 10, 40, 10, 0)) + "\n")
    with pytest.raises(PushRecoveryError, match=r"line 1: values separated by ';'"):
        read_force_series(f, rate=200.0)


def test_force_file_with_a_time_column_is_refused(tmp_path):
    f = tmp_path / "two.csv"
    f.write_text("time,force\n0,1\n0.1,2\n0.2,3\n")
    with pytest.raises(PushRecoveryError, match=r"line 2: 2 values in one row \(0, 1\)") as exc:
        read_force_series(f, rate=200.0)
    assert str(f) in str(exc.value) and "one force value in N per line" in str(exc.value)
    # one row of values (after a header) is the other documented layout
    g = tmp_path / "row.csv"
    g.write_text("force_N\n0, 10, 40, 10, 0\n")
    np.testing.assert_array_equal(read_force_series(g, rate=200.0).values, [0, 10, 40, 10, 0])


def test_force_file_peak_is_limited_like_force(tmp_path, character):
    f = force_file(tmp_path, [0.0, 10.0, 1e300, 5.0])
    with pytest.raises(PushRecoveryError, match=r"line 3: force 1e\+300 N is out of range.*at most 5000 N") as exc:
        resolve_push(PushConfig(profile="file", file=str(f)), character)
    assert str(f) in str(exc.value)
    # large raw values are fine once scaled to a peak force within the limit
    big = force_file(tmp_path, [0.0, 8000.0, 0.0], "big.csv")
    assert resolve_push(PushConfig(profile="file", file=str(big), force=100.0), character).peak == 100.0
    # ... but not when the impulse needs a peak above it
    with pytest.raises(PushRecoveryError, match=r"line 2: force 8000 N \(a peak of 20000 N once scaled to the impulse"):
        resolve_push(PushConfig(profile="file", file=str(big), impulse=100.0, duration=0.01), character)
    with pytest.raises(PushRecoveryError, match=r"push impulse 100 N·s over 0.01 s needs a peak force of 20000 N"):
        resolve_push(PushConfig(impulse=100.0, duration=0.01), character)


def test_missing_force_names_the_fields_and_the_flags(character):
    with pytest.raises(PushRecoveryError, match=r"push\.force \[N\] or push\.impulse.*--force N or --impulse"):
        resolve_push(PushConfig(duration=0.3), character)
    with pytest.raises(PushRecoveryError, match=r"push\.file \(--force-file PATH\)"):
        PushConfig(profile="file")


@pytest.mark.parametrize("rate", [-5.0, 0.0])
def test_a_sample_rate_that_is_not_positive_is_refused_with_any_profile(rate):
    with pytest.raises(PushRecoveryError, match="force sample rate"):
        PushConfig(force=10.0, sample_rate=rate)


def test_force_file_baseline_noise_below_zero_is_taken_as_zero(tmp_path):
    """A measured series dips a little below zero about its baseline (the shared trial's
    force reaches -0.98 N after a 148 N peak): such samples count as 0 N, while a sample
    below -2 % of the peak is a pull and is refused, naming its line."""
    from pushrecovery.push.profile import NEGATIVE_NOISE

    f = force_file(tmp_path, [-0.5, 0.2, 50.0, 100.0, 40.0, -1.9, 0.0])
    np.testing.assert_array_equal(read_force_series(f, rate=200.0).values, [0, 0.2, 50, 100, 40, 0, 0])
    g = force_file(tmp_path, [0.0, 50.0, 100.0, -2.1, 0.0], "pull.csv")
    with pytest.raises(PushRecoveryError, match=r"line 4: force -2\.1 N is a pull") as exc:
        read_force_series(g, rate=200.0)
    assert str(g) in str(exc.value) and "\n" not in str(exc.value)
    assert NEGATIVE_NOISE == 0.02
    h = force_file(tmp_path, [0.0, -1.0, -3.0], "none.csv")
    with pytest.raises(PushRecoveryError, match="need a positive peak"):
        read_force_series(h, rate=200.0)


def test_the_shared_measured_force_series_is_a_force_file():
    """The data folder's trial_force.csv (one row, 200 Hz) is usable as --force-file as it is."""
    from conftest import need_series

    s = read_force_series(need_series() / "trial_force.csv", rate=200.0)
    assert len(s.values) == 1074 and s.values.min() == 0.0 and 140.0 < s.peak < 160.0


def test_resolve_push_checks_its_gain_and_arguments(character):
    """The push gain a_PUSH multiplies the force: within its bounds (0.2-3), never a pull."""
    p = PushConfig(force=100.0, duration=0.3)
    assert resolve_push(p, character, gain=1.5).peak == pytest.approx(150.0)
    for gain, fragment in (
        (-1.0, "push gain = -1.0 is out of range"),
        (float("nan"), "push gain must be a finite"),
        (100.0, "push gain = 100.0 is out of range"),
        ("2", "push gain must be a number"),
    ):
        with pytest.raises(PushRecoveryError, match=fragment):
            resolve_push(p, character, gain=gain)
    with pytest.raises(PushRecoveryError, match="resolve_push's push must be a PushConfig"):
        resolve_push("x", character)
    with pytest.raises(PushRecoveryError, match="resolve_push needs a Character"):
        resolve_push(p, "x")


@pytest.mark.parametrize(
    "angle,words",
    [
        (90, "from behind"),
        (0, "from the right"),
        (180, "from the left"),
        (45, "from behind right"),
        (135, "from behind left"),
        (-90, "from the front"),
        (30, "at 30 deg"),
    ],
)
def test_direction_words_name_where_the_push_comes_from(angle, words):
    """In the data's convention the push drives the CoM along (-cos a, sin a): at 0 deg to
    -x (leftward), so it comes from the right; the words follow the same vector."""
    from pushrecovery.push.push import direction_vector, direction_words

    assert direction_words(angle) == words
    d = direction_vector(angle)
    a = np.radians(angle)
    np.testing.assert_allclose(d[:2], [-np.cos(a), np.sin(a)], atol=1e-12)  # from the right: toward -x
    assert abs(float(np.linalg.norm(d)) - 1.0) < 1e-12


@pytest.mark.parametrize("duration", [None, 0.5, 1.2])
def test_a_force_file_given_by_impulse_delivers_it_over_any_duration(tmp_path, character, duration):
    """A file profile scaled to an impulse delivers that impulse whether it keeps the
    file's own length or is stretched to another duration; the peak follows from the
    stretched length, the shape's area staying the file's."""
    f = tmp_path / "f.csv"
    f.write_text("\n".join(f"{v:g}" for v in [0, 20, 60, 100, 70, 30, 10, 0]))  # 8 samples at 20 Hz: 0.35 s
    series = read_force_series(f, 20.0)
    assert series.duration == pytest.approx(0.35)
    push = resolve_push(
        PushConfig(impulse=12.0, duration=duration, profile="file", file=str(f), sample_rate=20.0), character
    )
    assert push.duration == pytest.approx(duration if duration is not None else 0.35)
    assert push.impulse == pytest.approx(12.0, rel=1e-12)
    assert push.peak == pytest.approx(12.0 / (push.duration * series.profile().area), rel=1e-12)
