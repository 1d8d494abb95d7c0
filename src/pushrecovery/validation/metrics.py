"""Measured-vs-simulated comparisons of paper §7.3 and their plots.

* Step triggering: a confusion matrix over paired pushes. 'Positive' is a step. The
  measured trial is the reference (did the person step?), the simulation the test (did
  the character step?): tp = both stepped, fp = only the simulation stepped, fn = only
  the person stepped, tn = neither. The paper reports sensitivity 0.88, precision 0.81,
  accuracy 0.74.
* CoM displacement: MAE, RMSE and Pearson r over paired values.
* CoM trajectories over time: :func:`spm_ttest2`, a two-sample SPM{t} test (Pataky 2011)
  with ``spm1d``, and :func:`plot_mean_sd`, library functions for two groups of curves;
  ``validate`` tests its simulated runs against the one measured curve with the
  one-sample test of :func:`pushrecovery.validation.trajectories.spm_one_sample`, on
  absolute time from the push onset.

Ratios whose denominator is 0 (no measured steps, no simulated steps, no trials) are
NaN, as is a correlation with fewer than 2 points or zero variance: undefined, not 0.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pushrecovery.errors import PushRecoveryError, check_range
from pushrecovery.io.run_folder import save_figure


def _ratio(num: int, den: int) -> float:
    return num / den if den else math.nan


def confusion(measured_step, simulated_step) -> dict:
    """Step-trigger confusion matrix of paired trials.

    Args:
        measured_step: (n,) bool, the person stepped in trial i.
        simulated_step: (n,) bool, the simulation of trial i stepped.

    Returns:
        ``tp``, ``fp``, ``tn``, ``fn``, ``n`` (int) and ``sensitivity`` = tp / (tp + fn),
        ``precision`` = tp / (tp + fp), ``specificity`` = tn / (tn + fp),
        ``accuracy`` = (tp + tn) / n (float, NaN where the denominator is 0).
    """
    m = np.asarray(measured_step)
    s = np.asarray(simulated_step)
    if m.ndim != 1 or m.shape != s.shape:
        raise PushRecoveryError(
            f"measured_step {m.shape} and simulated_step {s.shape} must be 1-D arrays of the same length"
        )
    if m.dtype != bool or s.dtype != bool:
        if not (np.isin(m, (0, 1)).all() and np.isin(s, (0, 1)).all()):
            raise PushRecoveryError("measured_step and simulated_step must hold booleans (or 0/1)")
        m, s = m.astype(bool), s.astype(bool)
    tp = int(np.sum(m & s))
    fp = int(np.sum(~m & s))
    tn = int(np.sum(~m & ~s))
    fn = int(np.sum(m & ~s))
    n = tp + fp + tn + fn
    return {
        "tp": tp,
        "fp": fp,
        "tn": tn,
        "fn": fn,
        "n": n,
        "sensitivity": _ratio(tp, tp + fn),
        "precision": _ratio(tp, tp + fp),
        "specificity": _ratio(tn, tn + fp),
        "accuracy": _ratio(tp + tn, n),
    }


def _paired(a, b) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(a, dtype=float)
    y = np.asarray(b, dtype=float)
    if x.shape != y.shape:
        raise PushRecoveryError(f"paired values must have the same shape, got {x.shape} and {y.shape}")
    return x.ravel(), y.ravel()


def mae(a, b) -> float:
    """Mean absolute difference of paired values (units of a); NaN when empty."""
    x, y = _paired(a, b)
    return float(np.mean(np.abs(x - y))) if x.size else math.nan


def _pearson(x: np.ndarray, y: np.ndarray) -> float:
    if x.size < 2:
        return math.nan
    dx, dy = x - x.mean(), y - y.mean()
    sxx, syy = float(dx @ dx), float(dy @ dy)
    if sxx == 0.0 or syy == 0.0:
        return math.nan
    return float(np.clip((dx @ dy) / math.sqrt(sxx * syy), -1.0, 1.0))


def displacement_errors(measured, simulated) -> dict:
    """Errors of simulated against measured displacements (paired, any shape) [m].

    Returns:
        ``mae_m`` = mean |s − m|, ``rmse_m`` = sqrt(mean (s − m)²) [m] (NaN when empty),
        ``corr`` = Pearson r [-] (NaN with fewer than 2 pairs or zero variance), ``n``.
    """
    x, y = _paired(measured, simulated)
    if x.size == 0:
        return {"mae_m": math.nan, "rmse_m": math.nan, "corr": math.nan, "n": 0}
    d = y - x
    return {
        "mae_m": float(np.mean(np.abs(d))),
        "rmse_m": float(np.sqrt(np.mean(d * d))),
        "corr": _pearson(x, y),
        "n": int(x.size),
    }


def displacement_breakdown(measured, simulated, simulated_step) -> dict:
    """Where the displacement error of the people who stepped comes from [m].

    The trials are split by the simulated outcome: ``both_stepped`` (the simulation
    stepped too) and ``missed_steps`` (it answered without a step). For each part: ``n``,
    ``mae_m`` (its own mean |s - m|), ``bias_m`` (mean s - m) and ``share_m`` =
    sum |s - m| over the part / n of all, so that the two shares add up to the MAE of
    :func:`displacement_errors`; ``both_stepped`` also has ``corr`` (Pearson r).
    Parts without trials have NaN figures and a share of 0.

    Args:
        measured, simulated: paired displacements (any shape) [m].
        simulated_step: whether the simulation stepped, paired with them.
    """
    x, y = _paired(measured, simulated)
    stepped = np.asarray(simulated_step, dtype=bool).ravel()
    if stepped.shape != x.shape:
        raise PushRecoveryError(f"simulated_step must pair with the displacements, got {stepped.shape} and {x.shape}")
    out = {}
    for key, sel in (("both_stepped", stepped), ("missed_steps", ~stepped)):
        d = y[sel] - x[sel]
        part = {
            "n": int(sel.sum()),
            "mae_m": float(np.mean(np.abs(d))) if d.size else math.nan,
            "bias_m": float(np.mean(d)) if d.size else math.nan,
            "share_m": float(np.sum(np.abs(d)) / x.size) if x.size else math.nan,
        }
        if key == "both_stepped":
            part["corr"] = _pearson(x[sel], y[sel])
        out[key] = part
    return out


def resample_curves(curves, n: int = 101) -> np.ndarray:
    """Curves of any lengths, each linearly resampled onto n points of normalised time.

    Each curve's first and last samples map to 0 % and 100 % (so both are kept exactly).

    Args:
        curves: sequence of k 1-D arrays, each with at least 2 samples.
        n: points per resampled curve, >= 2.

    Returns:
        (k, n) array.
    """
    if n < 2:
        raise PushRecoveryError(f"n = {n!r} is out of range: must be at least 2")
    out = np.empty((len(curves), n))
    grid = np.linspace(0.0, 1.0, n)
    for i, c in enumerate(curves):
        y = np.asarray(c, dtype=float)
        if y.ndim != 1 or y.size < 2:
            raise PushRecoveryError(f"curve {i} must be 1-D with at least 2 samples, got shape {y.shape}")
        out[i] = np.interp(grid, np.linspace(0.0, 1.0, y.size), y)
    return out


def spm_ttest2(group_a, group_b, alpha: float = 0.05, equal_var: bool = False) -> dict:
    """SPM{t} two-sample t test of two groups of curves, two-tailed (Pataky 2011).

    Wraps ``spm1d.stats.ttest2(group_a, group_b, equal_var=equal_var)
    .inference(alpha, two_tailed=True)``. spm1d 0.4's ``ttest2`` defaults to
    ``equal_var=False`` (unequal group variances, estimated as a non-sphericity
    correction by ReML); this wrapper passes ``equal_var`` explicitly, False by default
    too, since measured and simulated trajectories need not vary alike (the simulation
    varies much less, paper Fig. 12).

    Args:
        group_a: (n_a, T) curves, n_a >= 2 (e.g. measured).
        group_b: (n_b, T) curves, n_b >= 2 (e.g. simulated), same T.
        alpha: significance level (0 < alpha < 1).
        equal_var: assume equal variances (pooled t) instead.

    Returns:
        ``t``: (T,) SPM{t}, positive where mean a > mean b; ``threshold``: critical |t|
        (z*); ``clusters``: supra-threshold clusters as (start, end, p) with start/end
        the interpolated node positions [node index, float] where |t| crosses the
        threshold; ``cluster_signs``: +1 / −1 per cluster; ``h0_rejected``: any cluster;
        ``alpha``, ``equal_var``, ``df`` (the t test's degrees of freedom).
    """
    import spm1d

    a = np.asarray(group_a, dtype=float)
    b = np.asarray(group_b, dtype=float)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise PushRecoveryError(f"groups must be (n_a, T) and (n_b, T) arrays, got {a.shape} and {b.shape}")
    if a.shape[0] < 2 or b.shape[0] < 2:
        raise PushRecoveryError(f"each group needs at least 2 curves, got {a.shape[0]} and {b.shape[0]}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise PushRecoveryError("curves must be finite (resample them onto a common grid first)")
    check_range("alpha", alpha, 0.0, 1.0, lo_open=True)
    ti = spm1d.stats.ttest2(a, b, equal_var=bool(equal_var)).inference(alpha, two_tailed=True)
    return {**spm_result(ti, alpha), "equal_var": bool(equal_var)}


def spm_result(ti, alpha: float) -> dict:
    """The keys of :func:`spm_ttest2` (but ``equal_var``) from an spm1d SPM{t} inference."""
    return {
        "t": np.asarray(ti.z, dtype=float),
        "threshold": float(ti.zstar),
        "clusters": [(float(c.endpoints[0]), float(c.endpoints[1]), float(c.P)) for c in ti.clusters],
        "cluster_signs": [int(c.csign) for c in ti.clusters],
        "h0_rejected": bool(ti.h0reject),
        "alpha": float(alpha),
        "df": tuple(float(v) for v in np.atleast_1d(ti.df)),
    }


def new_figure(figsize=(6.0, 4.5)):
    """(Figure, Axes) with constrained layout, outside pyplot's global state."""
    from matplotlib.figure import Figure  # Figure.savefig renders with Agg, no pyplot state

    fig = Figure(figsize=figsize, constrained_layout=True)
    return fig, fig.subplots()


def curves_and_spm_axes(spm: dict | None, figsize=(7.0, 4.2)):
    """(Figure, curve Axes, SPM Axes or None): with an SPM result that holds its ``t``
    curve, a second panel below the curves, sharing their x axis, for
    :func:`plot_spm_t`; else one panel."""
    if spm is None or spm.get("t") is None:
        fig, ax = new_figure(figsize)
        return fig, ax, None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(figsize[0], figsize[1] + 2.0), constrained_layout=True)
    ax, ax_t = fig.subplots(2, 1, sharex=True, height_ratios=(3.0, 1.6))
    return fig, ax, ax_t


def plot_spm_t(ax, x, spm: dict, colours=None) -> None:
    """Draw an SPM{t} result on ``ax``: the t curve over ``x`` (one value per node), the
    critical ±t* as dashed lines, and the supra-threshold clusters shaded (``colours``:
    sign -> colour; grey where not given), as spm1d's own plots show it.

    ``spm``: a result of :func:`spm_ttest2` (or the one-sample test) with its ``t``.
    """
    t = np.asarray(spm["t"], dtype=float)
    x = np.asarray(x, dtype=float)
    if t.shape != x.shape:
        raise PushRecoveryError(f"the SPM t curve has {t.size} nodes but the x axis {x.size}")
    ax.plot(x, t, color="k", lw=1.5, label="SPM{t}")
    zstar = spm["threshold"]
    for sign in (1, -1):
        ax.axhline(sign * zstar, color="tab:red", ls="--", lw=1, label=f"±t* = {zstar:.2f}" if sign > 0 else None)
        hot = t > zstar if sign > 0 else t < -zstar
        ax.fill_between(
            x,
            sign * zstar,
            t,
            where=hot,
            interpolate=True,
            lw=0,
            alpha=0.5,
            color=(colours or {}).get(sign, "0.5"),
        )
    ax.axhline(0.0, color="0.6", lw=0.6)
    finite = t[np.isfinite(t)]
    top, bottom = float(finite.max(initial=0.0)), float(finite.min(initial=0.0))
    if max(top, -bottom) > 10.0 * zstar > 0.0:
        # a t of hundreds where the curves have almost no spread would flatten the rest:
        # linear within ±t*, logarithmic beyond; decade ticks only where the curve reaches
        ax.set_yscale("symlog", linthresh=zstar)
        big = max(top, -bottom)
        decades = [10.0**k for k in range(1, int(np.log10(big)) + 1) if 10.0**k > 2.0 * zstar]
        ticks = sorted({0.0, zstar, -zstar, *(d for d in decades if d <= top), *(-d for d in decades if d <= -bottom)})
        ax.set_yticks(ticks, [f"{v:.3g}" for v in ticks])
        ax.set_ylabel("SPM{t} (log beyond ±t*)")
    else:
        ax.set_ylabel("SPM{t}")
    ax.legend(loc="best", fontsize=7)
    ax.grid(alpha=0.3)


def _fmt(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.2f}"


def plot_confusion(cm: dict, png) -> Path:
    """2 × 2 step-trigger matrix (rows: measured, columns: simulated) as PNG.

    ``cm``: the dict of :func:`confusion`. Returns the PNG path.
    """
    grid = np.array([[cm["tp"], cm["fn"]], [cm["fp"], cm["tn"]]])  # (measured, simulated)
    fig, ax = new_figure((4.8, 4.2))
    ax.imshow(grid, cmap="Blues", vmin=0, vmax=max(1, int(grid.max())))
    labels = [["TP", "FN"], ["FP", "TN"]]
    for i in range(2):
        for j in range(2):
            dark = grid[i, j] > 0.6 * max(1, grid.max())
            ax.text(j, i, f"{labels[i][j]}\n{grid[i, j]}", ha="center", va="center", color="w" if dark else "k")
    ax.set_xticks([0, 1], ["step", "no step"])
    ax.set_yticks([0, 1], ["step", "no step"])
    ax.set_xlabel("simulation")
    ax.set_ylabel("measured")
    s, p, a = cm.get("sensitivity", math.nan), cm.get("precision", math.nan), cm.get("accuracy", math.nan)
    ax.set_title(f"sensitivity {_fmt(s)}, precision {_fmt(p)}, accuracy {_fmt(a)}", fontsize=9)
    path = Path(png)
    save_figure(fig, path)
    return path


def plot_scatter(
    measured,
    simulated,
    png,
    *,
    xlabel: str = "measured [m]",
    ylabel: str = "simulated [m]",
    title: str | None = None,
    unit: str = "m",
    apart=None,
    apart_label: str = "",
    label: str = "",
    marked=None,
    marked_label: str = "",
) -> Path:
    """Simulated against measured values with the identity line and MAE/RMSE/r (in
    ``unit``); PNG path. ``apart``: optional bool per pair, drawn as open markers with
    ``apart_label`` in the legend (still counted in the statistics); ``label``: the
    legend entry of the other (filled) markers; ``marked``: optional bool per pair drawn
    over them as black crosses with ``marked_label`` (counted too: a fall, say)."""
    x, y = _paired(measured, simulated)
    e = displacement_errors(x, y)
    fig, ax = new_figure((4.8, 4.8))
    sel = np.zeros(x.shape, bool) if apart is None else np.asarray(apart, bool)
    if sel.shape != x.shape:
        raise PushRecoveryError(f"apart must hold one flag per pair ({x.size}), got {sel.size}")
    ax.scatter(x[~sel], y[~sel], s=14, c="tab:red", alpha=0.8, label=label or None)
    if sel.any():
        ax.scatter(x[sel], y[sel], s=18, facecolors="none", edgecolors="tab:red", alpha=0.9, label=apart_label or None)
    if marked is not None:
        mk = np.asarray(marked, bool)
        if mk.shape != x.shape:
            raise PushRecoveryError(f"marked must hold one flag per pair ({x.size}), got {mk.size}")
        if mk.any():
            ax.scatter(x[mk], y[mk], s=40, marker="x", c="k", label=marked_label or None)
    both = np.concatenate([x, y])
    lo, hi = (float(both.min()), float(both.max())) if both.size else (0.0, 1.0)
    pad = 0.05 * (hi - lo) if hi > lo else 0.5
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="k", lw=1, ls="--", label="identity")
    ax.set_xlim(lo - pad, hi + pad)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_aspect("equal")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(loc="best", fontsize=8)
    u = f" {unit}" if unit else ""
    stats = f"MAE {_fmt(e['mae_m'])}{u}, RMSE {_fmt(e['rmse_m'])}{u}, r {_fmt(e['corr'])}, n {e['n']}"
    ax.set_title(f"{title}\n{stats}" if title else stats, fontsize=9)
    ax.grid(alpha=0.3)
    path = Path(png)
    save_figure(fig, path)
    return path


def plot_mean_sd(
    curves_a,
    curves_b,
    png,
    labels: tuple[str, str] = ("measured", "simulated"),
    spm: dict | None = None,
    *,
    ylabel: str = "CoM displacement [m]",
    title: str | None = None,
) -> Path:
    """Mean ± 1 s.d. bands of two groups of curves over normalised time (paper Fig. 12).

    Args:
        curves_a, curves_b: (k, T) arrays on a common grid (:func:`resample_curves`).
        png: output path.
        labels: names of the two groups (drawn blue and red, as in the paper).
        spm: optional result of :func:`spm_ttest2` on the same curves; its clusters are
            shaded, the verdict added to the title, and its SPM{t} curve with the
            critical ±t* drawn in a panel below (:func:`plot_spm_t`).

    Returns:
        The PNG path.
    """
    a = np.atleast_2d(np.asarray(curves_a, dtype=float))
    b = np.atleast_2d(np.asarray(curves_b, dtype=float))
    if a.shape[1] != b.shape[1]:
        raise PushRecoveryError(f"both groups need the same number of nodes, got {a.shape[1]} and {b.shape[1]}")
    nodes = a.shape[1]
    x = np.linspace(0.0, 100.0, nodes)  # [% of normalised time]
    to_pct = 100.0 / (nodes - 1) if nodes > 1 else 0.0
    fig, ax, ax_t = curves_and_spm_axes(spm)
    for g, colour, label in ((a, "tab:blue", labels[0]), (b, "tab:red", labels[1])):
        mean = g.mean(axis=0)
        sd = g.std(axis=0, ddof=1) if g.shape[0] > 1 else np.zeros(nodes)
        ax.fill_between(x, mean - sd, mean + sd, color=colour, alpha=0.25, lw=0)
        ax.plot(x, mean, color=colour, lw=2, label=f"{label} (n = {g.shape[0]})")
    heading = title or ""
    if spm is not None:
        for i, (start, end, _p) in enumerate(spm["clusters"]):
            ax.axvspan(
                start * to_pct, end * to_pct, color="0.5", alpha=0.25, lw=0, label="SPM cluster" if i == 0 else None
            )
        verdict = "H0 rejected" if spm["h0_rejected"] else "H0 not rejected"
        heading = f"{heading}\n" if heading else ""
        heading += f"SPM{{t}} α = {spm['alpha']:g}: {verdict}"
    if ax_t is not None:
        plot_spm_t(ax_t, x, spm)
    (ax if ax_t is None else ax_t).set_xlabel("normalised time [%]")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0.0, 100.0)
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    if heading:
        ax.set_title(heading, fontsize=9)
    path = Path(png)
    save_figure(fig, path)
    return path
