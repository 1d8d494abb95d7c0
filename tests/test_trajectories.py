"""CoM trajectory comparison: SPM one-sample test on synthetic curves with a known
answer, and the measured series of the shared data (skipped without it)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import need_series, run_cli
from pushrecovery.data import load_trials
from pushrecovery.errors import PushRecoveryError
from pushrecovery.validation.trajectories import (
    SPM_MIN_RUNS,
    compare_trajectory,
    identify_trial,
    measured_trajectory,
    plot_trajectories,
    spm_one_sample,
)


def _curves(shift: float, n: int = 12, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n noisy copies of a smooth curve, the middle third raised by ``shift``."""
    x = np.linspace(0.0, 1.0, 101)
    datum = np.sin(np.pi * x)
    bump = shift * np.exp(-(((x - 0.5) / 0.08) ** 2))
    rng = np.random.default_rng(seed)
    noise = np.cumsum(rng.normal(scale=0.01, size=(n, x.size)), axis=1)
    return datum + bump + noise - noise.mean(axis=0) + rng.normal(scale=0.02, size=(n, 1)), datum


def test_spm_one_sample_finds_a_known_difference_and_only_there():
    Y, datum = _curves(0.5)
    r = spm_one_sample(Y, datum)
    assert r["h0_rejected"] and r["clusters"]
    assert all(35 <= a and b <= 65 for a, b, _ in r["clusters"])  # around the bump at node 50
    assert all(s == 1 for s in r["cluster_signs"])  # the curves lie above the datum there
    same, datum = _curves(0.0)
    assert not spm_one_sample(same, datum)["h0_rejected"]


def test_spm_one_sample_refuses_bad_input():
    Y, datum = _curves(0.0)
    with pytest.raises(PushRecoveryError, match="at least 2 curves"):
        spm_one_sample(Y[:1], datum)
    with pytest.raises(PushRecoveryError, match="must be \\(n, T\\)"):
        spm_one_sample(Y, datum[:-1])
    bad = Y.copy()
    bad[0, 3] = np.nan
    with pytest.raises(PushRecoveryError, match="finite"):
        spm_one_sample(bad, datum)


def test_measured_series_is_identified_with_its_table_row():
    root = need_series()
    m = measured_trajectory(root)
    assert m.time[0] == 0.0 and m.displacement[0] == 0.0
    assert 140.0 < m.peak_force < 160.0 and 35.0 < m.impulse < 45.0  # the README's figures
    assert 0.9 < m.final_displacement < 1.2
    t = identify_trial(load_trials(root), m)
    assert t.angle == 90.0  # pushed from behind, the CoM travels along +y
    assert abs(t.peak_force - m.peak_force) / m.peak_force < 0.02
    assert abs(t.impulse - m.impulse) / m.impulse < 0.02


def test_compare_trajectory_and_figure(tmp_path):
    root = need_series()
    n = SPM_MIN_RUNS + 3  # a run or two of this trial fall
    info, time, curves, measured, spm = compare_trajectory(root, load_trials(root), n=n, window=1.0)
    assert curves.shape == (n, time.size) and measured.shape == time.shape
    assert np.all(curves[:, 0] == 0.0)
    assert sum(info["outcomes"].values()) == n
    # the push phase: the simulated CoM moves forward as the measured one does
    k = int(np.searchsorted(time, 0.5))
    assert np.all(curves[:, k] > 0.05) and measured[k] > 0.05
    assert sum(not f for f in info["run_fell"]) >= SPM_MIN_RUNS
    assert spm is not None and spm["t"].shape == time.shape
    png = plot_trajectories(time, curves, measured, tmp_path / "t.png", spm, title=info["trial"])
    assert png.stat().st_size > 10_000
    # the statistics are over the runs that did not fall
    fell = np.array(info["run_fell"], bool)
    assert fell.shape == (n,) and fell.sum() == info["outcomes"].get("fell", 0)
    assert info["simulated_final_mean_m"] == pytest.approx(curves[~fell, -1].mean())


def test_too_few_runs_get_no_spm_test():
    """With a handful of runs the SPM test is not run: its critical t is so large that only
    the first samples, where no curve has any spread yet, could pass it."""
    root = need_series()
    info, *_, spm = compare_trajectory(root, load_trials(root), n=3, window=0.5)
    assert spm is None and info["spm"] is None and info["spm_min_runs"] == SPM_MIN_RUNS


def test_fallen_runs_are_drawn_apart_from_the_band(tmp_path, monkeypatch):
    """A run that fell is a dashed line of its own, not part of the mean ± s.d.; the SPM
    clusters are labelled by their sign."""
    time = np.linspace(0.0, 1.0, 201)
    curves = np.array([0.30 * time, 0.32 * time, 0.31 * time, -0.9 * time])
    spm = {
        "clusters": [(10.0, 40.0, 0.01), (100.0, 150.0, 0.02)],
        "cluster_signs": [1, -1],
        "h0_rejected": True,
        "alpha": 0.05,
    }
    png = plot_trajectories(
        time, curves, 0.25 * time, tmp_path / "f.png", spm, title="t", fell=[False, False, False, True]
    )
    assert png.stat().st_size > 10_000
    from pushrecovery.validation import trajectories as tr

    figs = []
    monkeypatch.setattr(tr, "save_figure", lambda fig, path, **kw: figs.append(fig))
    plot_trajectories(time, curves, 0.25 * time, tmp_path / "g.png", spm, title="t", fell=[False, False, False, True])
    ax = figs[0].axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    # the band's mean is of the three runs that stood; the one that fell is its own dashed line
    np.testing.assert_allclose(lines["simulated mean ± s.d. (n = 3 that did not fall)"].get_ydata(), 0.31 * time)
    fell = lines["fell (1)"]
    assert fell.get_linestyle() == "--"
    np.testing.assert_allclose(fell.get_ydata(), -0.9 * time)
    np.testing.assert_allclose(lines["measured"].get_ydata(), 0.25 * time)
    # the clusters are shaded by sign, each over its span of samples (dt = 5 ms)
    spans = {p.get_label(): p for p in ax.patches if not p.get_label().startswith("_")}
    assert set(spans) == {"SPM cluster: simulated above measured", "SPM cluster: simulated below measured"}
    above = spans["SPM cluster: simulated above measured"]  # a Rectangle since matplotlib 3.9, a Polygon before
    xs = (above.get_patch_transform().transform(above.get_path().vertices))[:, 0]
    assert (xs.min(), xs.max()) == pytest.approx((0.05, 0.2))
    assert "H0 rejected" in ax.get_title()


def test_validate_cli_writes_the_trajectory_section(tmp_path):
    root = need_series()
    out = tmp_path / "v"
    argv = ["validate", "--trials", root, "--limit", "1", "--trajectory-runs", "2", "--workers", "1"]
    rc, _, err = run_cli([*argv, "--out", out, "--quiet"])
    assert rc == 0, err
    assert (out / "trajectory.png").is_file()
    assert "## CoM trajectory" in (out / "report.md").read_text()
    rc, _, err = run_cli([*argv[:-4], "--trajectory-runs", "-1", "--out", tmp_path / "w", "--quiet"])
    assert rc == 2 and "--trajectory-runs -1" in err and not (tmp_path / "w").exists()
