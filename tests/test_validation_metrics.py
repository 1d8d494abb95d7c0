"""Validation metrics: confusion matrix, displacement errors, SPM{t}, resampling, plots."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from pushrecovery.errors import PushRecoveryError
from pushrecovery.validation.metrics import (
    confusion,
    curves_and_spm_axes,
    displacement_breakdown,
    displacement_errors,
    mae,
    plot_confusion,
    plot_mean_sd,
    plot_scatter,
    plot_spm_t,
    resample_curves,
    spm_ttest2,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
T = 101


def test_known_confusion_matrix():
    # 10 paired trials: 4 both step (TP), 1 only simulated (FP), 3 neither (TN), 2 only measured (FN)
    measured = np.array([1, 1, 1, 1, 0, 0, 0, 0, 1, 1], bool)
    simulated = np.array([1, 1, 1, 1, 1, 0, 0, 0, 0, 0], bool)
    cm = confusion(measured, simulated)
    assert (cm["tp"], cm["fp"], cm["tn"], cm["fn"], cm["n"]) == (4, 1, 3, 2, 10)
    assert cm["sensitivity"] == pytest.approx(4 / 6)  # tp / (tp + fn)
    assert cm["precision"] == pytest.approx(4 / 5)  # tp / (tp + fp)
    assert cm["specificity"] == pytest.approx(3 / 4)  # tn / (tn + fp)
    assert cm["accuracy"] == pytest.approx(7 / 10)  # (tp + tn) / n


def test_confusion_accepts_0_1_and_lists():
    cm = confusion([1, 0, 1], [1, 1, 0])
    assert (cm["tp"], cm["fp"], cm["tn"], cm["fn"]) == (1, 1, 0, 1)


def test_confusion_zero_denominators_are_nan():
    cm = confusion(np.zeros(3, bool), np.zeros(3, bool))  # nobody steps
    assert (cm["tp"], cm["fp"], cm["tn"], cm["fn"]) == (0, 0, 3, 0)
    assert math.isnan(cm["sensitivity"]) and math.isnan(cm["precision"])
    assert cm["accuracy"] == 1.0 and cm["specificity"] == 1.0
    empty = confusion(np.zeros(0, bool), np.zeros(0, bool))
    assert empty["n"] == 0
    assert all(math.isnan(empty[k]) for k in ("sensitivity", "precision", "specificity", "accuracy"))
    cm = confusion(np.ones(2, bool), np.ones(2, bool))  # everybody steps
    assert math.isnan(cm["specificity"]) and cm["sensitivity"] == 1.0


def test_confusion_rejects_bad_input():
    with pytest.raises(PushRecoveryError, match="same length"):
        confusion([True, False], [True])
    with pytest.raises(PushRecoveryError, match="booleans"):
        confusion([0, 2], [1, 1])


def test_known_displacement_errors():
    measured = np.array([0.1, 0.2, 0.3, 0.4])
    simulated = np.array([0.2, 0.1, 0.5, 0.4])
    # differences +0.1, −0.1, +0.2, 0: MAE = 0.4/4 = 0.1, RMSE = sqrt(0.06/4) = sqrt(0.015)
    # Pearson: means 0.25, 0.3; dx = (−.15, −.05, .05, .15), dy = (−.1, −.2, .2, .1)
    #   Σdxdy = .015 + .01 + .01 + .015 = .05; Σdx² = .05; Σdy² = .1 → r = .05 / sqrt(.005) = 0.707107
    e = displacement_errors(measured, simulated)
    assert e["mae_m"] == pytest.approx(0.1)
    assert e["rmse_m"] == pytest.approx(math.sqrt(0.015))
    assert e["corr"] == pytest.approx(1 / math.sqrt(2))
    assert e["n"] == 4
    assert mae(measured, simulated) == pytest.approx(0.1)


def test_displacement_errors_degenerate():
    one = displacement_errors([0.3], [0.5])
    assert one["mae_m"] == pytest.approx(0.2) and math.isnan(one["corr"])
    flat = displacement_errors([0.3, 0.3, 0.3], [0.1, 0.2, 0.4])  # zero variance
    assert math.isnan(flat["corr"])
    empty = displacement_errors([], [])
    assert empty["n"] == 0 and all(math.isnan(empty[k]) for k in ("mae_m", "rmse_m", "corr"))
    assert math.isnan(mae([], []))
    with pytest.raises(PushRecoveryError, match="same shape"):
        mae([1.0, 2.0], [1.0])


def test_perfect_and_anti_correlation():
    x = np.linspace(0.0, 1.0, 7)
    assert displacement_errors(x, 2 * x + 1)["corr"] == pytest.approx(1.0)
    assert displacement_errors(x, -x)["corr"] == pytest.approx(-1.0)


def test_resample_curves():
    curves = [np.linspace(0.0, 1.0, 30), np.array([2.0, 5.0]), np.sin(np.linspace(0, 3, 250))]
    out = resample_curves(curves, n=101)
    assert out.shape == (3, 101)
    assert out[:, 0] == pytest.approx([0.0, 2.0, 0.0])
    assert out[:, -1] == pytest.approx([1.0, 5.0, math.sin(3.0)])
    assert out[0] == pytest.approx(np.linspace(0.0, 1.0, 101))  # a line stays a line
    assert out[1, 50] == pytest.approx(3.5)
    assert resample_curves([], n=11).shape == (0, 11)
    with pytest.raises(PushRecoveryError, match="at least 2 samples"):
        resample_curves([np.array([1.0])])


def _smooth_noise(rng, n, sigma=0.3, width=6):
    """(n, T) Gaussian noise smoothed by a Gaussian kernel of ``width`` nodes."""
    k = np.exp(-0.5 * (np.arange(-3 * width, 3 * width + 1) / width) ** 2)
    k /= np.sqrt(np.sum(k**2))  # unit variance after smoothing
    e = rng.standard_normal((n, T + k.size - 1))
    return sigma * np.array([np.convolve(row, k, mode="valid") for row in e])


def _groups(seed, bump):
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, 1.0, T)
    base = 0.5 * x  # a common CoM-like ramp
    a = base + _smooth_noise(rng, 12)
    b = base + _smooth_noise(rng, 12) + bump * np.exp(-0.5 * ((np.arange(T) - 60) / 6.0) ** 2)
    return a, b


def test_spm_finds_a_known_bump():
    measured, simulated = _groups(seed=3, bump=0.8)  # bump centred on node 60
    r = spm_ttest2(measured, simulated, alpha=0.05)
    assert r["h0_rejected"]
    assert r["equal_var"] is False and r["threshold"] > 2.0
    assert r["t"].shape == (T,)
    assert len(r["clusters"]) >= 1
    start, end, p = max(r["clusters"], key=lambda c: c[1] - c[0])
    assert start < 60 < end and p < 0.05
    assert all(c_start > 15 and c_end < 85 for c_start, c_end, _ in r["clusters"])  # not at the far ends
    assert r["cluster_signs"][r["clusters"].index((start, end, p))] == -1  # mean a < mean b there


def test_spm_same_process_no_cluster():
    a, b = _groups(seed=11, bump=0.0)
    r = spm_ttest2(a, b)
    assert not r["h0_rejected"]
    assert r["clusters"] == []
    assert np.all(np.abs(r["t"]) < r["threshold"])


def test_spm_equal_var_option_and_checks():
    a, b = _groups(seed=3, bump=0.8)
    r = spm_ttest2(a, b, equal_var=True)
    assert r["equal_var"] is True and r["h0_rejected"]
    with pytest.raises(PushRecoveryError, match="at least 2 curves"):
        spm_ttest2(a[:1], b)
    with pytest.raises(PushRecoveryError, match=r"\(n_a, T\)"):
        spm_ttest2(a, b[:, :50])
    with pytest.raises(PushRecoveryError, match="alpha"):
        spm_ttest2(a, b, alpha=1.5)


def _valid_png(path):
    assert path.exists()
    assert path.read_bytes()[:8] == PNG_MAGIC
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100


def test_plots_write_valid_pngs(tmp_path):
    cm = confusion([1, 1, 0, 0, 1], [1, 0, 0, 1, 1])
    _valid_png(plot_confusion(cm, tmp_path / "cm.png"))
    _valid_png(plot_confusion(confusion([], []), tmp_path / "cm_empty.png"))
    _valid_png(plot_scatter([0.1, 0.2, 0.4], [0.15, 0.18, 0.5], tmp_path / "scatter.png", title="final CoM"))
    _valid_png(
        plot_scatter(
            [0.1, 0.2, 0.4], [0.0, 0.18, 0.5], tmp_path / "apart.png", apart=[True, False, False], apart_label="x"
        )
    )
    with pytest.raises(PushRecoveryError, match="one flag per pair"):
        plot_scatter([0.1, 0.2], [0.1, 0.2], tmp_path / "bad.png", apart=[True])
    a, b = _groups(seed=3, bump=0.8)
    spm = spm_ttest2(a, b)
    _valid_png(plot_mean_sd(a, b, tmp_path / "mean_sd.png", labels=("measured", "simulated"), spm=spm))
    _valid_png(plot_mean_sd(a, b, tmp_path / "mean_sd_plain.png", labels=("A", "B")))


def test_spm_panel_draws_the_t_curve_and_its_threshold():
    """With an SPM result that holds its t curve the figure gets a second panel: the
    SPM{t} curve itself node for node, and the critical t* at + and -; without one, or
    with a t curve of the wrong length, no panel / a one-line error."""
    a, b = _groups(seed=3, bump=0.8)
    spm = spm_ttest2(a, b)
    assert spm["h0_rejected"] and spm["clusters"]
    fig, ax, ax_t = curves_and_spm_axes(spm)
    assert ax_t is not None and len(fig.axes) == 2
    x = np.linspace(0.0, 100.0, a.shape[1])
    plot_spm_t(ax_t, x, spm)
    t_line = next(line for line in ax_t.get_lines() if line.get_label() == "SPM{t}")
    np.testing.assert_allclose(t_line.get_ydata(), spm["t"])
    levels = sorted(line.get_ydata()[0] for line in ax_t.get_lines() if line.get_linestyle() == "--")
    assert levels == pytest.approx([-spm["threshold"], spm["threshold"]])
    assert len(ax_t.collections) >= 1  # the supra-threshold clusters are shaded
    assert curves_and_spm_axes(None)[2] is None
    assert curves_and_spm_axes({k: v for k, v in spm.items() if k != "t"})[2] is None
    with pytest.raises(PushRecoveryError, match="nodes"):
        plot_spm_t(ax_t, x[:-1], spm)


def test_spm_panel_ticks_stay_where_the_curve_goes():
    """A t curve far beyond t* on one side only: the panel is logarithmic beyond ±t*, with
    decade ticks on that side only (not widened to the other), and an infinite sample
    does not break it."""
    x = np.linspace(0.0, 1.0, 51)
    spm = {"t": -500.0 * np.sin(np.pi * x) ** 2, "threshold": 3.0}
    fig, ax, ax_t = curves_and_spm_axes(spm)
    plot_spm_t(ax_t, x, spm)
    assert ax_t.get_yscale() == "symlog"
    assert max(ax_t.get_yticks()) <= 3.0 + 1e-9 and min(ax_t.get_yticks()) <= -100.0
    spm["t"] = np.where(x == 0.5, np.inf, spm["t"])
    plot_spm_t(curves_and_spm_axes(spm)[2], x, spm)


def test_kappa_on_known_cases():
    """Cohen's kappa: 1 for identical labels, 0 where one labelling is constant, and a
    hand-computed case: 6 of 8 agree, both rates 1/2, p_e = 1/2, kappa = 0.5."""
    from pushrecovery.analysis.validate import _kappa

    a = [True, True, True, True, False, False, False, False]
    assert _kappa(a, a) == 1.0
    assert _kappa(a, [False] * 8) == 0.0
    assert _kappa([False] * 4, [False] * 4) == 0.0
    b = [True, True, True, False, True, False, False, False]
    assert _kappa(a, b) == pytest.approx(0.5)
    assert math.isnan(_kappa([], []))


def test_displacement_breakdown_adds_up_to_the_mae():
    # four people who stepped; the simulation stepped on the first three
    measured = [0.4, 0.6, 0.5, 0.3]
    simulated = [0.3, 0.8, 0.5, 0.05]
    stepped = [True, True, True, False]
    # errors -0.1, +0.2, 0 | -0.25: both MAE 0.1, bias +0.1/3; missed 0.25, bias -0.25
    # shares: 0.3/4 = 0.075 and 0.25/4 = 0.0625, sum 0.1375 = the MAE of all four
    b = displacement_breakdown(measured, simulated, stepped)
    assert b["both_stepped"]["n"] == 3 and b["missed_steps"]["n"] == 1
    assert b["both_stepped"]["mae_m"] == pytest.approx(0.1)
    assert b["both_stepped"]["bias_m"] == pytest.approx(0.1 / 3)
    assert b["missed_steps"]["mae_m"] == pytest.approx(0.25)
    assert b["missed_steps"]["bias_m"] == pytest.approx(-0.25)
    assert b["both_stepped"]["share_m"] == pytest.approx(0.075)
    assert b["missed_steps"]["share_m"] == pytest.approx(0.0625)
    total = displacement_errors(measured, simulated)["mae_m"]
    assert b["both_stepped"]["share_m"] + b["missed_steps"]["share_m"] == pytest.approx(total)
    # r over the three both-stepped pairs: dx = (-.1, .1, 0), dy = (-.7, .8, -.1) / 3;
    #   sum dx dy = .05, sum dx^2 = .02, sum dy^2 = 1.14 / 9 -> r = .05 / sqrt(.02 * .12667) = 0.99340
    assert b["both_stepped"]["corr"] == pytest.approx(0.99340, abs=1e-5)


def test_displacement_breakdown_empty_part_and_bad_pairing():
    b = displacement_breakdown([0.4, 0.6], [0.5, 0.5], [True, True])
    assert b["missed_steps"]["n"] == 0 and b["missed_steps"]["share_m"] == 0.0
    assert math.isnan(b["missed_steps"]["mae_m"]) and math.isnan(b["missed_steps"]["bias_m"])
    with pytest.raises(PushRecoveryError, match="simulated_step"):
        displacement_breakdown([0.4, 0.6], [0.5, 0.5], [True])
