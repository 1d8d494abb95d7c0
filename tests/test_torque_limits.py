"""Anderson et al. (2007) torque limits: formula, branches, conventions, plots.

Expected values are worked out by hand from the Table 3 constants (young men) and
written out; the function under test never produces them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pushrecovery.body.joints import DOF_NAMES, DOFS
from pushrecovery.errors import PushRecoveryError
from pushrecovery.validation.torque_limits import (
    MAPPINGS,
    ROWS,
    TABLE,
    anderson_coordinates,
    anderson_limit,
    check_recording,
    fraction_within,
    plot_torque_surface,
    torque_limit,
    velocity_factor,
    within_limits,
)

M, H = 70.0, 1.70
MGH = 70.0 * 9.81 * 1.70  # = 1167.39 N·m
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_table_is_the_reference_table():
    expected = {
        "hip_extension": (0.161, 0.958, 0.932, 1.578, 3.190, 0.242),
        "hip_flexion": (0.113, 0.738, -0.214, 2.095, 4.267, 0.218),
        "knee_extension": (0.163, 1.258, 1.133, 1.517, 3.952, 0.095),
        "knee_flexion": (0.087, 0.869, 0.522, 2.008, 5.233, 0.304),
        "ankle_plantarflexion": (0.095, 1.391, 0.408, 0.987, 3.558, 0.295),
        "ankle_dorsiflexion": (0.033, 1.510, -0.187, 0.699, 1.940, 0.828),
    }
    assert [r.name for r in TABLE] == list(expected)
    assert {r.joint for r in TABLE} == set(MAPPINGS)
    for name, cs in expected.items():
        r = ROWS[name]
        assert (r.c1, r.c2, r.c3, r.c4, r.c5, r.c6) == cs


def test_model_torque_ranges_are_the_c1_peaks():
    """joints.py bounds the leg flexion hinges by (−C1 extension, +C1 flexion) · m·g·H."""
    checked = 0
    for d in DOFS:
        joint, *_side, dof = d.name.split("_")
        if joint in MAPPINGS and dof == MAPPINGS[joint].dof:
            mp = MAPPINGS[joint]
            assert d.torque == (-ROWS[mp.negative].c1, ROWS[mp.positive].c1)
            checked += 1
    assert checked == 6


def test_peak_isometric_knee_extension_by_hand():
    # θ = C3 = 1.133 rad, ω = 0: cos 0 = 1, f(0) = 1 → T = C1·m·g·h
    expected = 0.163 * 70.0 * 9.81 * 1.70  # = 190.28457 N·m
    assert expected == pytest.approx(190.28457)
    assert anderson_limit("knee_extension", 1.133, 0.0, M, H) == pytest.approx(expected, rel=1e-12)


def test_hip_extension_standing_isometric_by_hand():
    # θ = 0 (upright): cos(0.958·(0 − 0.932)) = cos(−0.892856) = 0.627190
    expected = 0.161 * 1167.39 * 0.6271901  # = 117.8802 N·m
    assert anderson_limit("hip_extension", 0.0, 0.0, M, H) == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(117.8802, abs=1e-3)


def test_knee_flexion_concentric_by_hand():
    # θ = 0.3, ω = 2 rad/s:
    #   cos(0.869·(0.3 − 0.522)) = cos(−0.192918) = 0.981449
    #   2·C4·C5 = 2·2.008·5.233 = 21.015728
    #   f = (21.015728 + 2·(5.233 − 6.024)) / (21.015728 + 2·(10.466 − 8.032))
    #     = 19.433728 / 25.883728 = 0.750809
    angle = math.cos(0.869 * (0.3 - 0.522))
    f = (21.015728 + 2.0 * (5.233 - 6.024)) / (21.015728 + 2.0 * (10.466 - 8.032))
    assert angle == pytest.approx(0.981449, abs=1e-6)
    assert f == pytest.approx(0.750809, abs=1e-6)
    expected = 0.087 * MGH * angle * f  # = 74.8397 N·m
    assert anderson_limit("knee_flexion", 0.3, 2.0, M, H) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(74.8397, abs=1e-3)


def test_dorsiflexion_eccentric_by_hand():
    # θ = C3 = −0.187, ω = −1 rad/s:
    #   2·C4·C5 = 2·0.699·1.940 = 2.71212
    #   f = (2.71212 + (1.940 − 2.097)) / (2.71212 + (3.880 − 2.796)) · (1 + 0.828)
    #     = 2.55512 / 3.79612 · 1.828 = 1.230404
    f = (2.71212 + (1.940 - 2.097)) / (2.71212 + (3.880 - 2.796)) * (1.0 + 0.828)
    assert f == pytest.approx(1.230404, abs=1e-6)
    expected = 0.033 * MGH * f  # = 47.3999 N·m
    assert anderson_limit("ankle_dorsiflexion", -0.187, -1.0, M, H) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(47.3999, abs=1e-3)


def test_hip_extension_eccentric_by_hand():
    # ω = −1: (10.06764 − 1.544) / (10.06764 + 0.068) · 1.242 = 1.044469  (2·1.578·3.19 = 10.06764)
    f = (10.06764 + (3.190 - 4.734)) / (10.06764 + (6.380 - 6.312)) * (1.0 + 0.242)
    assert f == pytest.approx(1.044469, abs=1e-6)
    assert velocity_factor("hip_extension", -1.0) == pytest.approx(f, rel=1e-12)


@pytest.mark.parametrize("name", list(ROWS))
def test_concentric_branch(name):
    r = ROWS[name]
    assert velocity_factor(name, 0.0) == 1.0
    # C4 and C5 are the speeds at 75 % and 50 % of isometric torque.
    assert velocity_factor(name, r.c4) == pytest.approx(0.75, rel=1e-12)
    assert velocity_factor(name, r.c5) == pytest.approx(0.5, rel=1e-12)
    w = np.linspace(0.0, 25.0, 2001)
    assert np.all(np.diff(velocity_factor(name, w)) < 0.0)
    # No singularity: the concentric denominator's slope 2·C5 − 4·C4 is positive.
    assert 2 * r.c5 - 4 * r.c4 > 0


@pytest.mark.parametrize("name", ["hip_extension", "hip_flexion", "knee_flexion", "ankle_dorsiflexion"])
def test_eccentric_branch_above_isometric_up_to_its_peak(name):
    r = ROWS[name]
    assert r.c6 > (r.c5 - r.c4) / (2 * r.c4 * r.c5)  # the condition for f > 1 just below ω = 0
    w = np.linspace(-8.0, 0.0, 8001)[:-1]
    f = velocity_factor(name, w)
    i = int(np.argmax(f))
    assert 1.0 < f[i] < 1.4 and -6.0 < w[i] < -0.5
    assert np.all(f[i:] > 1.0)  # between the peak and ω = 0
    assert np.all(np.diff(f[i:]) < 0.0)  # rising from 1 as ω goes eccentric
    assert np.all(np.diff(f[: i + 1]) > 0.0)  # and falling again beyond the peak


def test_eccentric_branch_of_knee_extension_and_plantarflexion_dips():
    """With the published means these two fall below isometric when lengthening."""
    w = np.linspace(-10.0, 0.0, 1001)[:-1]
    assert np.all(velocity_factor("knee_extension", w) < 1.0)
    # Plantarflexion, ω = −1: 2·0.987·3.558 = 7.023492;
    #   (7.023492 + 0.597) / (7.023492 + 3.168) · 1.295 = 0.968311
    f = (7.023492 + 0.597) / (7.023492 + 3.168) * 1.295
    assert f == pytest.approx(0.968311, abs=1e-6)
    assert velocity_factor("ankle_plantarflexion", -1.0) == pytest.approx(f, rel=1e-12)
    assert f < 1.0


def test_zero_where_the_cosine_is_negative():
    # knee extension, θ = −0.5: 1.258·(−0.5 − 1.133) = −2.054 rad, cos = −0.465 < 0
    assert math.cos(1.258 * (-0.5 - 1.133)) < 0
    assert anderson_limit("knee_extension", -0.5, 0.0, M, H) == 0.0
    # hip flexion, θ = 2.5: 0.738·(2.5 + 0.214) = 2.003 rad > π/2
    assert anderson_limit("hip_flexion", 2.5, 1.0, M, H) == 0.0
    # edge of the lobe: θ = C3 + π/(2·C2) gives ~0, just inside is positive
    r = ROWS["ankle_plantarflexion"]
    edge = r.c3 + math.pi / (2 * r.c2)
    assert anderson_limit("ankle_plantarflexion", edge - 1e-3, 0.0, M, H) > 0.0
    assert anderson_limit("ankle_plantarflexion", edge + 1e-3, 0.0, M, H) == 0.0


def test_zero_beyond_the_maximum_concentric_speed():
    # hip extension: f = 0 at ω_max = 2·C4·C5 / (3·C4 − C5) = 10.06764 / 1.544 = 6.5205 rad/s
    assert anderson_limit("hip_extension", 0.932, 6.4, M, H) > 0.0
    assert anderson_limit("hip_extension", 0.932, 6.7, M, H) == 0.0


def test_vectorised():
    theta = np.linspace(-0.5, 2.0, 12).reshape(3, 4)
    omega = np.linspace(-3.0, 3.0, 4)  # broadcasts over rows
    t = anderson_limit("knee_flexion", theta, omega, M, H)
    assert t.shape == (3, 4)
    assert np.all(t >= 0.0)
    for i in range(3):
        for j in range(4):
            assert t[i, j] == anderson_limit("knee_flexion", theta[i, j], omega[j], M, H)


def test_scales_with_mass_and_height():
    a = anderson_limit("hip_flexion", 0.2, 1.0, 70.0, 1.70)
    b = anderson_limit("hip_flexion", 0.2, 1.0, 140.0, 1.70)
    c = anderson_limit("hip_flexion", 0.2, 1.0, 70.0, 1.87)
    assert b == pytest.approx(2.0 * a)
    assert c == pytest.approx(1.1 * a)


def test_bad_inputs():
    with pytest.raises(PushRecoveryError, match="knee_extension"):
        anderson_limit("knee_ext", 0.0, 0.0, M, H)
    with pytest.raises(PushRecoveryError, match="mass"):
        anderson_limit("knee_extension", 0.0, 0.0, 0.0, H)
    with pytest.raises(PushRecoveryError, match="hip, knee, ankle"):
        within_limits("elbow", 0.0, 0.0, 1.0, M, H)


def test_angle_mapping():
    # A 90° knee flexion is Anderson's knee angle π/2 (0 = straight) for both surfaces.
    for name in ("knee_extension", "knee_flexion"):
        theta, _ = anderson_coordinates(name, math.pi / 2, 0.0)
        assert theta == pytest.approx(1.5707963)
    # Hip flexion angle as it is (0 = upright, + = thigh forward).
    assert anderson_coordinates("hip_extension", 0.5, 0.0)[0] == pytest.approx(0.5)
    assert anderson_coordinates("hip_flexion", -0.2, 0.0)[0] == pytest.approx(-0.2)
    # Ankle: 0 = standing, foot at 90° to the shank = Anderson's neutral; + dorsiflexion.
    assert anderson_coordinates("ankle_plantarflexion", 0.0, 0.0)[0] == 0.0
    assert anderson_coordinates("ankle_dorsiflexion", 0.2, 0.0)[0] == pytest.approx(0.2)
    assert anderson_coordinates("ankle_plantarflexion", -0.3, 0.0)[0] == pytest.approx(-0.3)


def test_velocity_mapping_concentric_is_positive():
    # Knee extending (dq/dt < 0) under an extension torque: concentric, ω > 0.
    assert anderson_coordinates("knee_extension", 1.0, -2.0)[1] == pytest.approx(2.0)
    # Knee flexing under an extension torque (landing): eccentric, ω < 0.
    assert anderson_coordinates("knee_extension", 1.0, 2.0)[1] == pytest.approx(-2.0)
    # Hip flexing under a flexion torque: concentric.
    assert anderson_coordinates("hip_flexion", 0.3, 1.5)[1] == pytest.approx(1.5)
    # Ankle plantarflexing (dq/dt < 0) under a plantarflexion torque (push-off): concentric.
    assert anderson_coordinates("ankle_plantarflexion", 0.1, -3.0)[1] == pytest.approx(3.0)
    assert anderson_coordinates("ankle_dorsiflexion", 0.1, -3.0)[1] == pytest.approx(-3.0)


def test_within_limits_picks_the_surface_by_torque_sign():
    # Knee at θ = 0.522, isometric:
    #   extension limit 0.163·cos(1.258·(0.522 − 1.133))·mgh = 0.163·0.718858·mgh = 0.11717·mgh
    #   flexion limit   0.087·cos(0)·mgh = 0.087·mgh
    tau = 0.1 * MGH
    assert within_limits("knee", 0.522, 0.0, -tau, M, H)  # extension: 0.1 < 0.117
    assert not within_limits("knee", 0.522, 0.0, +tau, M, H)  # flexion: 0.1 > 0.087
    assert torque_limit("knee", 0.522, 0.0, -tau, M, H) == pytest.approx(0.163 * 0.7188581 * MGH, rel=1e-6)
    assert torque_limit("knee", 0.522, 0.0, +tau, M, H) == pytest.approx(0.087 * MGH, rel=1e-12)
    # Ankle in standing: plantarflexion limit 0.095·cos(1.391·(−0.408))·mgh = 0.095·0.843232·mgh = 93.52 N·m
    ok = within_limits("ankle", np.zeros(4), np.zeros(4), np.array([-90.0, -100.0, 30.0, 40.0]), M, H)
    # dorsiflexion limit 0.033·cos(1.510·0.187)·mgh = 0.033·0.960398·mgh = 37.00 N·m
    assert ok.tolist() == [True, False, True, False]
    # Zero torque is always within, even where T = 0.
    assert within_limits("knee", -0.5, 0.0, 0.0, M, H)


def test_within_limits_uses_the_velocity_of_the_selected_surface():
    # Hip at θ = 0.932 (hip-extension peak), extension torque 0.165·mgh > C1 = 0.161:
    # over the isometric limit, but under it when lengthening at ω = −1 (f = 1.0445).
    tau = -0.165 * MGH  # 0.161·1.0445 = 0.16816 > 0.165
    assert not within_limits("hip", 0.932, 0.0, tau, M, H)
    assert within_limits("hip", 0.932, +1.0, tau, M, H)  # flexing under extension torque: eccentric
    assert not within_limits("hip", 0.932, -1.0, tau, M, H)  # extending: concentric, f < 1


def test_fraction_within():
    q = np.zeros(4)
    assert fraction_within("ankle", q, q, np.array([-90.0, -100.0, 30.0, 40.0]), M, H) == 0.5
    assert math.isnan(fraction_within("ankle", [], [], [], M, H))


def test_check_recording():
    n = 50
    t = np.linspace(0.0, 0.49, n)
    angle = np.zeros((n, len(DOF_NAMES)))
    torque = np.zeros((n, len(DOF_NAMES)))
    k = DOF_NAMES.index("ankle_r_flex")
    torque[:, k] = -90.0
    torque[:10, k] = -100.0  # over the 93.52 N·m standing plantarflexion limit
    rows = {(c.dof, c.torque): c for c in check_recording(t, angle, torque, M, H, DOF_NAMES)}
    assert len(rows) == 12  # 6 hinges × 2 exertions
    pf = rows[("ankle_r_flex", "ankle_plantarflexion")]
    assert pf.n == n and pf.fraction_within == pytest.approx(0.8)
    assert pf.worst_ratio == pytest.approx(100.0 / (0.095 * 0.8432324 * MGH), rel=1e-6)
    df = rows[("ankle_r_flex", "ankle_dorsiflexion")]
    assert df.n == 0 and math.isnan(df.fraction_within)
    assert rows[("knee_l_flex", "knee_flexion")].fraction_within == 1.0


def test_no_torque_is_within_a_limit_of_zero():
    """A joint that exerts nothing is within its limit even where the limit itself is 0
    (moving faster than the muscles' maximum concentric speed)."""
    t = np.array([0.0, 0.01])
    angle = np.zeros((2, len(DOF_NAMES)))
    torque = np.zeros((2, len(DOF_NAMES)))
    vel = np.zeros((2, len(DOF_NAMES)))
    k = DOF_NAMES.index("ankle_r_flex")
    vel[:, k] = [20.0, 0.0]  # past the maximum concentric speed (limit 0), and still
    theta, omega = anderson_coordinates("ankle_dorsiflexion", angle[:, k], vel[:, k])
    limits = anderson_limit("ankle_dorsiflexion", theta, omega, M, H)
    assert min(limits) == 0.0 < max(limits)
    rows = {(c.dof, c.torque): c for c in check_recording(t, angle, torque, M, H, DOF_NAMES, velocity=vel)}
    df = rows[("ankle_r_flex", "ankle_dorsiflexion")]  # a torque of 0 counts as the positive exertion
    assert df.n == 2 and df.fraction_within == 1.0 and df.worst_ratio == 0.0


def test_plot_torque_surface(tmp_path):
    rng = np.random.default_rng(1)
    q = rng.uniform(0.0, 1.2, 200)
    qd = rng.uniform(-4.0, 4.0, 200)
    tau = -rng.uniform(0.0, 200.0, 200)
    theta, omega = anderson_coordinates("knee_extension", q, qd)
    png = plot_torque_surface("knee_extension", M, H, tmp_path / "knee.png", theta=theta, omega=omega, torque=tau)
    assert png.read_bytes()[:8] == PNG_MAGIC
    png2 = plot_torque_surface("ankle_dorsiflexion", M, H, tmp_path / "bare.png")
    assert png2.read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize(
    "theta,omega,fragment",
    [
        (0.5, math.inf, "angular velocity must be finite"),
        (math.nan, 0.0, "joint angle must be finite"),
        ("abc", 0.0, "joint angle must be numbers"),
        ([0.1, 0.2, 0.3], [0.0, 1.0], "do not broadcast"),
    ],
)
def test_the_limit_formula_refuses_what_has_no_value(theta, omega, fragment):
    with pytest.raises(PushRecoveryError, match=fragment):
        anderson_limit("knee_extension", theta, omega, 70.0, 1.70)
    with pytest.raises(PushRecoveryError, match="mass must be a number"):
        anderson_limit("knee_extension", 0.5, 0.0, "70", 1.70)


def test_a_recordings_time_axis_must_increase_and_a_diverged_sample_is_outside():
    n = 5
    q, tau = np.zeros((n, len(DOF_NAMES))), np.full((n, len(DOF_NAMES)), -10.0)
    for t in (np.zeros(n), -np.arange(n) * 0.005, np.array([0.0, 0.005, np.nan, 0.015, 0.02])):
        with pytest.raises(PushRecoveryError, match="time must be"):
            check_recording(t, q, tau, 70.0, 1.70, DOF_NAMES)
    with pytest.raises(PushRecoveryError, match="dof_names must be"):
        check_recording(np.arange(n) * 0.005, q, tau, 70.0, 1.70, None)
    bad = q.copy()
    bad[2, :] = np.nan  # a run that diverged: that sample is not within the limit
    c = check_recording(np.arange(n) * 0.005, bad, tau, 70.0, 1.70, DOF_NAMES, velocity=np.zeros_like(q))[0]
    assert c.n == n and c.fraction_within == pytest.approx(0.8)


def test_the_surface_legend_says_how_far_over_the_samples_are(tmp_path, monkeypatch):
    """Over-limit samples: the legend gives the largest |tau| / T where T > 0 and how many
    are over a T of 0 (the formula's zero)."""
    import pushrecovery.validation.torque_limits as tl

    figs = []
    monkeypatch.setattr(tl, "save_figure", lambda fig, path, **kw: figs.append(fig))
    th, w = np.array([1.0, 1.0, 1.0]), np.array([0.0, 0.0, 0.0])
    lim = float(anderson_limit("knee_extension", 1.0, 0.0, 70.0, 1.70))
    theta_zero = float(ROWS["knee_extension"].c3) + math.pi / float(ROWS["knee_extension"].c2)  # cos < 0: T = 0
    plot_torque_surface(
        "knee_extension",
        70.0,
        1.70,
        tmp_path / "k.png",
        theta=np.append(th, theta_zero),
        omega=np.append(w, 0.0),
        torque=np.array([0.5 * lim, 1.5 * lim, 2.0 * lim, 10.0]),
    )
    labels = [t.get_text() for t in figs[0].axes[0].get_legend().get_texts()]
    assert "under T (1)" in labels
    assert "over T (3, at most 2.00 T, 1 where T = 0)" in labels
