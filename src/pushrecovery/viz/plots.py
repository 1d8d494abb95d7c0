"""Plots of a run: CoM position and velocity and the push force over time."""

from __future__ import annotations

from pathlib import Path

import matplotlib

from pushrecovery.io.run_folder import save_figure

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402


def _shade_push(ax, push) -> None:
    if push is not None:
        ax.axvspan(push.start, push.end, color="tab:red", alpha=0.08, lw=0)


def plot_run(result, path: Path) -> None:
    """Stacked panels: horizontal CoM and XCoM displacement, CoM velocity, push force,
    and (with a stepping controller) TtBoS with its threshold and the steps."""
    rec, push = result.recording, result.push
    t = rec.time
    ttb = rec.extras.get("ttbos_s")
    n_panels = 4 if ttb is not None else 3
    fig, axes = plt.subplots(n_panels, 1, figsize=(8, 2.6 * n_panels), sharex=True, constrained_layout=True)
    # displacement from where the body stood at the push onset, as in the summary
    k0 = int(np.searchsorted(t, push.start - 1e-12)) if push is not None else 0
    x0 = rec.com[min(k0, rec.n - 1)]
    ax = axes[0]
    ax.plot(t, rec.com[:, 0] - x0[0], label="x (right)")
    ax.plot(t, rec.com[:, 1] - x0[1], label="y (forward)")
    ax.plot(t, rec.xcom[:, 0] - x0[0], ls="--", color="tab:blue", alpha=0.6, label="XCoM x")
    ax.plot(t, rec.xcom[:, 1] - x0[1], ls="--", color="tab:orange", alpha=0.6, label="XCoM y")
    ax.set_ylabel("CoM displacement\nfrom push onset [m]" if push is not None else "CoM displacement [m]")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    ax.plot(t, rec.com_vel[:, 0], label="x")
    ax.plot(t, rec.com_vel[:, 1], label="y")
    ax.plot(t, np.hypot(rec.com_vel[:, 0], rec.com_vel[:, 1]), color="k", lw=1, label="horizontal speed")
    ax.set_ylabel("CoM velocity [m/s]")
    ax.legend(loc="best", fontsize=8)
    ax = axes[2]
    ax.plot(t, np.linalg.norm(rec.push_force, axis=1), color="tab:red", drawstyle="steps-post")
    ax.set_ylabel("push force [N]")
    if ttb is not None:
        ax = axes[3]
        threshold = result.scenario.params.T
        ax.plot(
            t,
            np.clip(ttb, -1.0, 3.0),
            color="tab:purple",
            label="TtBoS (< 0: CoM outside the support; clipped to [-1, 3] s)",
        )
        ax.axhline(threshold, color="k", ls="--", lw=1, label=f"threshold T = {threshold:.2f} s")
        gate = rec.extras.get("step_ttbos_s")
        if gate is not None:
            # after a step, a step also needs the margin of stability below restep_mos:
            # where that holds a step back, TtBoS below T starts none
            held = (gate >= 99.0) & (ttb < threshold) & (rec.state == 0)
            if held.any():
                ax.fill_between(
                    t,
                    -1.05,
                    3.05,
                    where=held,
                    color="tab:green",
                    alpha=0.12,
                    lw=0,
                    label="no step: the margin of stability holds it (re-step gate)",
                )
        for i, st in enumerate(result.summary.get("steps", [])):
            ax.axvspan(
                st["liftoff_s"],
                st["touchdown_s"],
                color="tab:blue",
                alpha=0.15,
                lw=0,
                label="swing (lift-off to touch-down)" if i == 0 else None,
            )
            # the foot, and the kind where it is not the plain planned step
            kind = st.get("kind", "")
            text = st["foot"][0].upper() + ("" if kind in ("side", "") else f" {kind}")
            ax.text(st["liftoff_s"], 2.8, text, fontsize=7, va="top")
        handles, _ = ax.get_legend_handles_labels()
        if push is not None:
            # the push is shaded below, on every panel: a legend entry of its own here
            handles.append(Patch(facecolor="tab:red", alpha=0.08, lw=0, label="push"))
        ax.set_ylabel("time to BoS boundary [s]")
        ax.set_ylim(-1.05, 3.05)
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.28), ncol=2, fontsize=7, frameon=False)
    axes[-1].set_xlabel("time [s]")
    fall = result.summary.get("fall_time_s")
    for a in axes:
        _shade_push(a, push)
        if fall is not None:
            a.axvline(fall, color="k", lw=1.5, ls=":")
        a.grid(alpha=0.3)
    if fall is not None:
        axes[0].text(fall, 0.98, " fall", transform=axes[0].get_xaxis_transform(), fontsize=8, va="top")
    s = result.summary
    b = result.scenario.body
    from pushrecovery.push.push import direction_words

    title = f"H = {b.height:.2f} m, m = {b.mass:.0f} kg — outcome: {s['outcome']}"
    if push is not None:
        gain = result.scenario.params.a_PUSH
        title += (
            f"\npush {push.peak:.0f} N peak, {push.duration:.2f} s, {push.angle:.0f}° ({direction_words(push.angle)}),"
            f" J = {push.impulse:.1f} N·s"
        )
        if gain != 1.0:
            title += f" (a_PUSH = {gain:.3g} × the requested {push.peak / gain:.0f} N)"
    fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    plt.close(fig)
