"""Outcome and summary of a run, computed from the recording alone.

Definitions (all documented in the README's summary table):

* a *step* is a foot leaving the floor for at least ``min_air`` seconds and landing at
  least ``min_length`` metres (horizontally) from where it lifted off, lifted off before
  any fall (a foot moving on the floor after a fall is not a step);
* ``outcome``: ``diverged`` (NaN or a MuJoCo warning), else ``fell`` (a body other than a
  foot touched the floor, or the CoM dropped below the fall height), else ``stepped``
  (at least one step), else ``stood``;
* ``peak_com_speed_m_s``: maximum horizontal CoM speed from the push onset on;
* ``peak_com_speed_before_step_m_s``: the same up to the first step's lift-off (the
  whole run without a step): what the trial table's ``MaxSpeed`` measures;
* ``min_ttbos_before_step_s``: the least time to the BoS boundary the controller recorded
  over the same span (``null`` if it records none), like the table's ``MinTtb``;
* ``final_com_displacement_m``: horizontal CoM displacement from push onset to the end;
* ``time_to_rest_s``: time from push onset until the horizontal CoM speed falls below
  the rest speed for good (``null`` if never, or after a fall).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pushrecovery.control.base import STEP_LEFT, STEP_RIGHT
from pushrecovery.sim.recording import Recording


@dataclass(frozen=True)
class StepEvent:
    """One step: foot (0 right, 1 left), lift-off and touch-down times [s], length [m]."""

    foot: int
    liftoff: float
    touchdown: float
    length: float


def detect_steps(rec: Recording, min_air: float = 0.03, min_length: float = 0.03) -> list[StepEvent]:
    """Steps found in the foot contact flags and sole positions, in time order."""
    out: list[StepEvent] = []
    for f in range(2):
        c = rec.foot_contact[:, f]
        k, n = 0, rec.n
        while k < n:
            if c[k]:
                k += 1
                continue
            start = k
            while k < n and not c[k]:
                k += 1
            if k >= n or start == 0:
                continue  # still in the air at the end, or never grounded before
            air = rec.time[k] - rec.time[start]
            dx = rec.foot_pos[k, f, :2] - rec.foot_pos[start - 1, f, :2]
            length = float(np.hypot(*dx))
            if air >= min_air and length >= min_length:
                out.append(StepEvent(f, float(rec.time[start]), float(rec.time[k]), length))
    return sorted(out, key=lambda s: s.liftoff)


_KINDS = {1.0: "side", 2.0: "crossover", 3.0: "closing"}


def _step_kind(rec: Recording, step: StepEvent) -> str:
    """Kind of ``step`` as the controller recorded it (side / crossover / closing), or
    "passive" for a foot lift no controller planned: the first kind recorded from 0.05 s
    before its lift-off to its touch-down at ticks where that foot was the swing foot (a
    foot that lifts just after the other one's planned step is not that step; one the
    controller starts to swing once it is in the air is)."""
    kind = rec.extras.get("step_kind")
    if kind is None:
        return "passive"
    k0 = int(np.searchsorted(rec.time, step.liftoff - 0.05))
    k1 = int(np.searchsorted(rec.time, step.touchdown))
    swinging = rec.state[k0:k1] == (STEP_RIGHT if step.foot == 0 else STEP_LEFT)
    window = kind[k0:k1][swinging]
    planned = window[window > 0]
    return _KINDS.get(float(planned[0]), "passive") if planned.size else "passive"


def time_to_rest(rec: Recording, t0: float, rest_speed: float) -> float | None:
    """Seconds from ``t0`` until the horizontal CoM speed stays below ``rest_speed``."""
    speed = np.hypot(rec.com_vel[:, 0], rec.com_vel[:, 1])
    moving = np.flatnonzero((speed >= rest_speed) & (rec.time >= t0))
    if moving.size == 0:
        return 0.0
    last = moving[-1]
    if last >= rec.n - 1:
        return None
    return float(rec.time[last + 1] - t0)


def summarize(rec: Recording, events, push, rest_speed: float) -> dict:
    """The summary dictionary (``summary.json`` minus the inputs)."""
    t0 = push.start if push is not None else 0.0
    k0 = int(np.searchsorted(rec.time, t0 - 1e-12))
    k0 = min(k0, rec.n - 1)
    after = slice(k0, rec.n)
    speed = np.hypot(rec.com_vel[after, 0], rec.com_vel[after, 1])
    disp = rec.com[-1, :2] - rec.com[k0, :2]
    steps = detect_steps(rec)
    if events.fall_time is not None:  # a foot moving on the floor after a fall is not a step
        steps = [s_ for s_ in steps if s_.liftoff <= events.fall_time]
    kinds = [_step_kind(rec, s_) for s_ in steps]
    if events.diverged_time is not None:
        outcome = "diverged"
    elif events.fall_time is not None:
        outcome = "fell"
    elif steps:
        outcome = "stepped"
    else:
        outcome = "stood"
    # up to the first lift-off (at least the push-onset tick), the span of MaxSpeed / MinTtb
    k_step = int(np.searchsorted(rec.time, steps[0].liftoff)) if steps else rec.n
    before_step = slice(k0, max(k_step, k0 + 1))
    before = speed[: before_step.stop - k0]
    ttb = rec.extras.get("ttbos_s")
    ttb = ttb[before_step] if ttb is not None else None
    rest = None if outcome in ("fell", "diverged") else time_to_rest(rec, t0, rest_speed)
    along = float(disp @ push.direction[:2]) if push is not None else 0.0
    return {
        "outcome": outcome,
        "n_steps": len(steps),
        "peak_com_speed_m_s": float(speed.max()) if speed.size else 0.0,
        "peak_com_speed_before_step_m_s": float(before.max()) if before.size else 0.0,
        "min_ttbos_before_step_s": float(np.min(ttb)) if ttb is not None and ttb.size else None,
        "final_com_displacement_m": float(np.hypot(*disp)),
        "final_com_displacement_x_m": float(disp[0]),
        "final_com_displacement_y_m": float(disp[1]),
        "final_com_displacement_along_push_m": along,
        "time_to_rest_s": rest,
        "first_step_onset_s": (steps[0].liftoff - t0) if steps else None,
        "steps": [
            {
                "foot": ("right", "left")[s.foot],
                "liftoff_s": s.liftoff,
                "touchdown_s": s.touchdown,
                "length_m": s.length,
                "kind": k,
            }
            for s, k in zip(steps, kinds, strict=True)
        ],
        "step_kinds": kinds,
        "crossover": any(k == "crossover" for k in kinds),
        "fall_time_s": events.fall_time,
        "fall_reason": events.fall_reason,
        "diverged_time_s": events.diverged_time,
        "diverged_reason": events.diverged_reason,
        "mujoco_warnings": events.warnings or {},
        "push_impulse_requested_Ns": push.impulse if push is not None else 0.0,
        "push_impulse_applied_Ns": events.applied_impulse,
        "push_peak_force_N": push.peak if push is not None else 0.0,
        "push_duration_s": push.duration if push is not None else 0.0,
        "simulated_time_s": float(rec.time[-1]) if rec.n else 0.0,
    }
