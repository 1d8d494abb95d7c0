"""Swing-foot trajectory (paper Fig. 5).

On the ground plane the sole centre moves on the straight line from lift-off to target,
linearly in the phase phi = (t - t0) / StepTime. When that line crosses the stance foot's
line (a crossover, or uncrossing after one) too close to the stance foot, the path goes
around the stance ankle instead, in three overlapping legs: along the heading to a pass
point (phi 0-0.35), across the stance foot's line at that fore-aft position (0.25-0.8),
then along the heading to the target (0.7-1), each with smoothstep easing; the pass point
is where the straight line would cross, moved out to the clearance the shanks need. The
height follows a Catmull-Rom spline through (phi, h / h_peak) knots, scaled by

    h_peak = H_s · (0.15 · step length + 0.03 · H)

so it grows with the step distance (gain H_s); the last knot is below the floor, so the
foot is pressed down to a firm touch-down. After phi = 1 the target keeps sinking until
contact.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pushrecovery.stepping.foot_target import StepPlan, heading_frame

#: (phase, height / peak height) knots of the swing height.
HEIGHT_KNOTS = ((0.0, 0.0), (0.2, 0.9), (0.45, 1.0), (0.8, 0.45), (1.0, -0.08))


def catmull_rom(knots: tuple[tuple[float, float], ...], x: float) -> float:
    """Value at x of the centripetal-free (uniform) Catmull-Rom spline through ``knots``."""
    xs = [k[0] for k in knots]
    ys = [k[1] for k in knots]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    i = max(j for j in range(len(xs) - 1) if xs[j] <= x)
    x0, x1 = xs[i], xs[i + 1]
    p0 = ys[i - 1] if i > 0 else 2 * ys[i] - ys[i + 1]
    p1, p2 = ys[i], ys[i + 1]
    p3 = ys[i + 2] if i + 2 < len(ys) else 2 * ys[i + 1] - ys[i]
    u = (x - x0) / (x1 - x0)
    return 0.5 * (
        2 * p1 + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * u**3
    )


def _ease(x: float) -> float:
    """Smoothstep 3x^2 - 2x^3 of x clipped to [0, 1]."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def pass_point(start_f: float, target_f: float, start_r: float, target_r: float, clearance: float) -> float | None:
    """Fore-aft position [m] where a swing path crosses the stance foot's line, or None.

    Coordinates are relative to the stance sole's centre: f along the heading, r across
    it. A path that stays on one side (start_r, target_r of one sign) is straight (None).
    Otherwise the straight line's fore-aft position at r = 0 is moved out, on its own
    side (front when it passes level with the stance foot), to at least ``clearance``
    from the stance foot, so that the shanks pass each other.
    """
    if start_r * target_r > 0.0:
        return None
    lam = start_r / (start_r - target_r) if start_r != target_r else 0.5
    f_line = start_f + lam * (target_f - start_f)
    return max(f_line, clearance) if f_line >= 0.0 else min(f_line, -clearance)


class SwingTrajectory:
    """Sole-centre path of one step.

    Args:
        plan: the step.
        t0: lift-off time [s].
        height: body height H [m].
        H_s: swing height gain.
        yaw: heading [rad]: the along / across frame of a path around the stance ankle.
        around: fore-aft offset [m] along the heading, from the start, of the point where
            the path crosses the stance foot's line (None: the straight path).
    """

    def __init__(self, plan: StepPlan, t0: float, height: float, H_s: float, yaw: float, around: float | None = None):
        self.plan = plan
        self.t0 = t0
        self._peak_gain, self._height = H_s, height
        self.peak = H_s * (0.15 * plan.length + 0.03 * height)
        self.fwd, _ = heading_frame(yaw)
        self.around = around

    def retarget(self, target: np.ndarray) -> None:
        """Move the landing point (the path keeps its start and timing)."""
        p = self.plan
        self.plan = dataclasses.replace(p, target=np.asarray(target, float))
        self.peak = self._peak_gain * (0.15 * self.plan.length + 0.03 * self._height)

    def phase(self, t: float) -> float:
        return (t - self.t0) / self.plan.duration

    def position(self, t: float) -> np.ndarray:
        """(3,) desired sole centre at time t [m] (z: height above the floor)."""
        phi = self.phase(t)
        u = min(max(phi, 0.0), 1.0)
        if self.around is not None:
            # around the stance ankle: to the pass point, across, then to the target
            d = self.plan.target - self.plan.start
            along = float(d @ self.fwd)
            across = d - along * self.fwd
            f = self.around * _ease(u / 0.35) + (along - self.around) * _ease((u - 0.7) / 0.3)
            xy = self.plan.start + f * self.fwd + _ease((u - 0.25) / 0.55) * across
        else:
            xy = (1 - u) * self.plan.start + u * self.plan.target
        z = self.peak * catmull_rom(HEIGHT_KNOTS, u)
        if phi > 1.0:
            z -= 0.2 * (phi - 1.0) * self.plan.duration  # keep lowering until contact
        return np.array([xy[0], xy[1], z])
