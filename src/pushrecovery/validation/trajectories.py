"""CoM trajectory of the one trial with a measured force series, measured vs simulated
(paper Figs. 11-12).

The data hold one trial with both its CoM (``trial_com.csv``) and its push force
(``trial_force.csv``) at 200 Hz; :mod:`pushrecovery.data.series` reads them and finds
the trial's table row (for the shared data: BAB0597A PH90_2).

The simulation pushes that subject's body with the *measured* force series (not a fitted
shape), from behind (90 deg). A single person gives a single curve; the simulation gives
a distribution, from ``n`` runs whose push varies the way a hand-held pole push does
between repetitions: direction ±5 deg, height of the point of application ±3 cm (kept
on the thorax),
force scale ±5 % (standard deviations; normal draws from a seeded generator). Those
spreads are our assumptions, stated, not measured.

Comparison, from the push onset (force above 5 % of its peak) for ``window`` seconds:

* mean ± s.d. of the simulated displacement along the push, with the measured curve;
* SPM{t} one-sample test (spm1d) of the simulated curves against the measured curve as
  the datum: H0 "the simulation's mean trajectory equals the measured one"; its
  supra-threshold clusters are the time intervals where they differ (α = 0.05, two-tailed);
  run on at least ``SPM_MIN_RUNS`` runs that did not fall, else not run (``spm`` None).
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from pushrecovery.data.series import (
    ONSET_FRACTION,
    MeasuredTrajectory,
    identify_trial,
    measured_trajectory,
    series_trial,
)
from pushrecovery.data.trials import CAPTURE_RATE, Trial
from pushrecovery.errors import PushRecoveryError, check_range
from pushrecovery.io.run_folder import save_figure
from pushrecovery.validation.metrics import curves_and_spm_axes, plot_spm_t, spm_result

SPREAD = {"angle_deg": 5.0, "height_m": 0.03, "force_scale": 0.05}  #: s.d. of the push variations
#: fewest runs (that did not fall) the SPM test is run on: with a handful the critical t is
#: huge (t* = 103 with 3 runs) and only the first samples, where every curve is near 0
#: with almost no spread, can pass it, so "differ" would mean nothing
SPM_MIN_RUNS = 10


def simulated_trajectories(
    trial: Trial,
    measured: MeasuredTrajectory,
    params=None,
    n: int = 20,
    seed: int = 0,
    window: float = 3.0,
    spread: dict | None = None,
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``n`` simulations of the trial with the measured force series (see module doc).

    Returns:
        (time (T,) [s] from the onset, on a 200 Hz grid up to ``window``; curves (n, T)
        displacement along the push [m]; outcomes (n,) "stood" / "stepped" / "fell").
    """
    from pushrecovery.api import Scenario, simulate
    from pushrecovery.body.character import make_character
    from pushrecovery.body.model import BodyConfig, default_push_height
    from pushrecovery.data.scenario import PUSH_START
    from pushrecovery.params import default_params
    from pushrecovery.push.push import PushConfig, body_vertical_extent, direction_vector
    from pushrecovery.sim.config import SimConfig

    if not isinstance(n, int) or n < 1:
        raise PushRecoveryError(f"trajectory runs n = {n!r}: must be an integer >= 1")
    check_range("trajectory window", window, 0.0, 60.0, unit="s", lo_open=True)
    sd = {**SPREAD, **(spread or {})}
    params = params or default_params()
    body = BodyConfig(trial.height, trial.mass)
    ch = make_character(body)
    rng = np.random.default_rng(seed)
    grid = np.arange(0.0, window + 1e-9, 1.0 / CAPTURE_RATE)
    # the pulse itself: from the onset to the last sample above 5 % of the peak, its
    # noise below zero clipped (a pole only pushes), written to a scratch file
    force = measured.force
    k0 = int(round(measured.onset * CAPTURE_RATE))
    k1 = len(force) - int(np.argmax(force[::-1] > ONSET_FRACTION * measured.peak_force))
    pulse = np.clip(force[k0:k1], 0.0, None)
    onset = PUSH_START
    duration = max(5.0, onset + window + 0.1)
    u = direction_vector(trial.angle)[:2]
    curves, outcomes = [], []
    with tempfile.TemporaryDirectory(prefix="pushrecovery-") as scratch:
        pulse_file = Path(scratch) / "pulse.csv"
        pulse_file.write_text("\n".join(f"{v:.6g}" for v in pulse) + "\n")
        base_push = PushConfig(angle=trial.angle, start=PUSH_START, profile="file", file=str(pulse_file), duration=None)
        # the pole's point stays on the thorax (1 cm inside its top and bottom)
        lo, hi = body_vertical_extent(ch, ch.body_id(base_push.body), ch.new_data())
        for _ in range(n):
            da, dh, ds = rng.normal(size=3)
            height = default_push_height(trial.height) + sd["height_m"] * dh
            push = replace(
                base_push,
                angle=trial.angle + sd["angle_deg"] * da,
                point_height=float(np.clip(height, lo + 0.01, hi - 0.01)),
                force=measured.peak_force * max(0.5, 1.0 + sd["force_scale"] * ds),
            )
            scen = Scenario(body=body, push=push, sim=SimConfig(duration=duration), params=params)
            r = simulate(scen, character=ch)
            rec = r.recording
            along = rec.com[:, :2] @ u  # along the nominal push direction [m]
            along = along - np.interp(onset, rec.time, along)
            curves.append(np.interp(onset + grid, rec.time, along))
            outcomes.append(r.summary["outcome"])
    return grid, np.array(curves), outcomes


def spm_one_sample(curves: np.ndarray, datum: np.ndarray, alpha: float = 0.05) -> dict:
    """SPM{t} one-sample test of ``curves`` (n, T) against the curve ``datum`` (T,).

    Wraps ``spm1d.stats.ttest(curves, datum).inference(alpha, two_tailed=True)``.
    Returns the keys of :func:`pushrecovery.validation.metrics.spm_ttest2` (``t``
    positive where the curves' mean exceeds the datum). Needs n >= 2 and curves that
    are not all identical.
    """
    import spm1d

    Y = np.asarray(curves, dtype=float)
    y0 = np.asarray(datum, dtype=float)
    if Y.ndim != 2 or y0.shape != (Y.shape[1],):
        raise PushRecoveryError(f"curves must be (n, T) and the datum (T,), got {Y.shape} and {y0.shape}")
    if Y.shape[0] < 2:
        raise PushRecoveryError(f"a one-sample SPM test needs at least 2 curves, got {Y.shape[0]}")
    if not (np.isfinite(Y).all() and np.isfinite(y0).all()):
        raise PushRecoveryError("curves and datum must be finite")
    check_range("alpha", alpha, 0.0, 1.0, lo_open=True)
    return spm_result(spm1d.stats.ttest(Y, y0).inference(alpha, two_tailed=True), alpha)


def plot_trajectories(time, curves, measured_curve, png, spm: dict | None = None, title: str = "", fell=None) -> Path:
    """Simulated mean ± s.d. band (red) of the runs that did not fall, those that fell as
    thin dashed lines (``fell``: one bool per run; None: none fell), the measured curve
    (blue), and the SPM clusters shaded by sign (paper Figs. 11-12 on one trial); with
    the SPM result's t curve, a panel below draws SPM{t} against the critical ±t*."""
    curves = np.atleast_2d(curves)
    fell = np.zeros(curves.shape[0], bool) if fell is None else np.asarray(fell, bool)
    kept = curves[~fell]
    fig, ax, ax_t = curves_and_spm_axes(spm)
    if kept.shape[0]:
        mean = kept.mean(axis=0)
        sd = kept.std(axis=0, ddof=1) if kept.shape[0] > 1 else np.zeros_like(mean)
        ax.fill_between(time, mean - sd, mean + sd, color="tab:red", alpha=0.25, lw=0)
        label = f"simulated mean ± s.d. (n = {kept.shape[0]}{' that did not fall' if fell.any() else ''})"
        ax.plot(time, mean, color="tab:red", lw=2, label=label)
    for i, c in enumerate(curves[fell]):
        ax.plot(
            time, c, color="tab:red", lw=0.8, ls="--", alpha=0.7, label=f"fell ({int(fell.sum())})" if i == 0 else None
        )
    ax.plot(time, measured_curve, color="tab:blue", lw=2, label="measured")
    heading = title
    if spm is not None:
        dt = time[1] - time[0] if len(time) > 1 else 0.0
        # (label, colour) by the cluster's sign; 0: an SPM result without signs
        style = {
            1: ("SPM cluster: simulated above measured", "tab:orange"),
            -1: ("SPM cluster: simulated below measured", "tab:purple"),
            0: ("SPM cluster", "0.5"),
        }
        signs = spm.get("cluster_signs", [0] * len(spm["clusters"]))
        shown = set()
        for (a, b, _p), sign in zip(spm["clusters"], signs, strict=True):
            label, colour = style[int(np.sign(sign))]
            ax.axvspan(a * dt, b * dt, color=colour, alpha=0.15, lw=0, label=None if label in shown else label)
            shown.add(label)
        verdict = "differ (H0 rejected)" if spm["h0_rejected"] else "no difference found (H0 not rejected)"
        heading = f"{heading}\nSPM{{t}} one-sample, α = {spm['alpha']:g}: {verdict}"
        if ax_t is not None:
            plot_spm_t(ax_t, time, spm, {1: style[1][1], -1: style[-1][1]})
    (ax if ax_t is None else ax_t).set_xlabel("time from push onset [s]")
    ax.set_ylabel("CoM displacement along the push [m]")
    ax.set_title(heading, fontsize=9)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    png = Path(png)
    save_figure(fig, png)
    return png


def compare_trajectory(data_dir, trials: list[Trial], params=None, n: int = 20, seed: int = 0, window: float = 3.0):
    """Everything above for ``data_dir``: (summary dict, time, curves of every run,
    measured curve on the same grid, SPM result). The summary holds the trial, the runs'
    outcomes (``run_fell``: one bool per run), the RMS and final differences of the mean
    from the measured curve [m] and the SPM result (without its t curve); the mean, s.d.
    and SPM test are over the runs that did not fall or diverge (a fall is not a recovery to
    compare with a person's; ``fell`` counts them). None where no trial of ``trials``
    matches the series (:func:`pushrecovery.data.series.series_trial`): a table without
    the series' trial has nothing to compare it with."""
    m = measured_trajectory(data_dir)
    if m.time[-1] < window:
        window = float(m.time[-1])
    trial = series_trial(trials, m)
    if trial is None:
        return None
    time, curves, outcomes = simulated_trajectories(trial, m, params, n=n, seed=seed, window=window)
    measured_curve = np.interp(time, m.time, m.displacement)
    fell = np.array([o in ("fell", "diverged") for o in outcomes], bool)  # no recovery to compare
    kept = curves[~fell]
    spm = None
    if kept.shape[0] >= SPM_MIN_RUNS and np.ptp(kept[:, 1:], axis=0).min() > 0:
        # from the second sample: at the onset every curve is 0 by construction (no variance)
        spm = spm_one_sample(kept[:, 1:], measured_curve[1:])
        spm["clusters"] = [(a + 1.0, b + 1.0, p) for a, b, p in spm["clusters"]]
        spm["t"] = np.concatenate([[0.0], spm["t"]])
    mean = kept.mean(axis=0) if kept.shape[0] else np.full(time.shape, np.nan)
    summary = {
        "trial": f"{trial.subject} {trial.push_name}",
        "body": {"height_m": trial.height, "mass_kg": trial.mass},
        "runs": n,
        "seed": seed,
        "spread_sd": dict(SPREAD),
        "window_s": window,
        "outcomes": {k: outcomes.count(k) for k in sorted(set(outcomes))},
        "run_fell": fell.tolist(),
        "statistics_over": "runs that did not fall or diverge",
        "spm_min_runs": SPM_MIN_RUNS,
        "measured_final_m": float(measured_curve[-1]),
        "simulated_final_mean_m": float(mean[-1]),
        "simulated_final_sd_m": float(kept[:, -1].std(ddof=1)) if kept.shape[0] > 1 else 0.0,
        "rms_difference_m": float(math.sqrt(np.mean((mean - measured_curve) ** 2))),
        "spm": None if spm is None else {k: v for k, v in spm.items() if k != "t"},
    }
    return summary, time, curves, measured_curve, spm


__all__ = [
    "MeasuredTrajectory",
    "compare_trajectory",
    "identify_trial",
    "measured_trajectory",
    "plot_trajectories",
    "simulated_trajectories",
    "spm_one_sample",
]
