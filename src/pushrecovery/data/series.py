"""The measured CoM and force series of a trial, and the calibration targets they give.

The data hold one trial with both its whole-body CoM (``trial_com.csv``, 3 rows x, y, z
[m], lab frame, y the push direction of a 90 deg push) and its push force
(``trial_force.csv``) at 200 Hz, on one capture clock. Its subject is not named in the
files; :func:`identify_trial` finds its table row by the push's peak force and impulse
and the CoM's final travel (for the shared data: BAB0597A PH90_2, a 1.74 m / 68.2 kg
subject, peak 148.4 vs 148.7 N, impulse 40.3 vs 40.5 N·s).

The push onset is where the force first exceeds ``ONSET_FRACTION`` (5 %) of its peak.
From it the series give what the trial table cannot:

* the CoM velocity over time, v(t) = d/dt of the horizontal CoM (Savitzky-Golay
  derivative, 41 samples = 0.2 s, cubic), the v_CoM,desired of the paper's eq. 17;
* the step onset *from the push onset*: ``StepFrame`` / 200 minus the onset time (the
  table's ``StepFrame`` counts from a capture start that varies by about ±1 s between
  trials, so without a force series the step onset cannot be compared).

:func:`attach_series` puts these (a :class:`SeriesTarget`) on the identified trial, and
:func:`series_errors` compares a simulation with them: the root-mean-square of
|v_sim(t) - v_meas(t)| over the window, eq. 16's integral of eq. 17 as a mean over its
duration and in m/s (so that its weight reads like the peak-speed terms'), and the error
of the step onset.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from pushrecovery.data.trials import CAPTURE_RATE, Trial, load_series
from pushrecovery.errors import PushRecoveryError

COM_FILE, FORCE_FILE = "trial_com.csv", "trial_force.csv"
ONSET_FRACTION = 0.05  #: the push starts where the force first exceeds this fraction of its peak
#: Savitzky-Golay window [samples] and polynomial order of the measured CoM velocity
VELOCITY_WINDOW, VELOCITY_ORDER = 41, 3
#: largest relative error of peak force and of impulse at which a table row is taken as
#: the series' trial (the shared data: 0.2 % and 0.5 %)
MATCH_TOLERANCE = 0.05
TARGET_WINDOW = 3.0  #: longest span of the velocity target after the push onset [s]


@dataclass(frozen=True)
class MeasuredTrajectory:
    """The measured series, from the push onset.

    Attributes:
        time: (N,) [s] from the onset.
        displacement: (N,) CoM displacement along the push (+y) from its onset value [m].
        onset: onset time in the series [s].
        peak_force, impulse: of the force series [N], [N·s].
        final_displacement: horizontal CoM travel, last sample minus onset [m].
        force: (M,) the whole measured force series [N] at 200 Hz.
        velocity: (N, 2) horizontal CoM velocity (x, y) [m/s] from the onset (see the
            module doc).
    """

    time: np.ndarray
    displacement: np.ndarray
    onset: float
    peak_force: float
    impulse: float
    final_displacement: float
    force: np.ndarray
    velocity: np.ndarray


def has_series(data_dir: str | Path) -> bool:
    """True when ``data_dir`` holds both the CoM and the force series, False when neither
    (one without the other, or a folder or other non-file by one of their names, is an
    error, not a folder without series)."""
    root = Path(data_dir)
    for name in (COM_FILE, FORCE_FILE):
        p = root / name
        if p.exists() and not p.is_file():
            raise PushRecoveryError(f"{p}: is not a file (the measured series are CSV files)")
    com, force = (root / COM_FILE).is_file(), (root / FORCE_FILE).is_file()
    if com != force:  # one without the other: a file lost in a copy, not a folder without series
        there, missing = (COM_FILE, FORCE_FILE) if com else (FORCE_FILE, COM_FILE)
        raise PushRecoveryError(
            f"{root / there} has no partner {missing} in {root}: the measured series come as a pair; add it, or "
            f"remove {there}"
        )
    return com and force


def measured_trajectory(data_dir: str | Path) -> MeasuredTrajectory:
    """Read ``trial_com.csv`` and ``trial_force.csv`` of ``data_dir`` (see module doc)."""
    from scipy.signal import savgol_filter

    root = Path(data_dir)
    com = load_series(root / COM_FILE, rows=3)  # (3, N)
    force = load_series(root / FORCE_FILE)[0]
    if force.size != com.shape[1]:
        raise PushRecoveryError(
            f"{root / FORCE_FILE}: {force.size} samples, {root / COM_FILE} {com.shape[1]}: "
            "the two series must share one 200 Hz clock"
        )
    if com.shape[1] < VELOCITY_WINDOW:
        raise PushRecoveryError(f"{root / COM_FILE}: {com.shape[1]} samples: need at least {VELOCITY_WINDOW}")
    peak = float(force.max())
    if not peak > 0:
        raise PushRecoveryError(
            f"{root / FORCE_FILE}: the force series has no positive value (its largest is {peak:g} N): "
            "a push's measured force must rise above 0 N"
        )
    k0 = int(np.argmax(force > ONSET_FRACTION * peak))
    t = np.arange(com.shape[1]) / CAPTURE_RATE
    onset = k0 / CAPTURE_RATE
    impulse = float(np.trapezoid(np.clip(force, 0.0, None), dx=1.0 / CAPTURE_RATE))
    xy = com[:2, k0:] - com[:2, k0 : k0 + 1]
    vel = savgol_filter(com[:2], VELOCITY_WINDOW, VELOCITY_ORDER, deriv=1, delta=1.0 / CAPTURE_RATE, axis=1)
    return MeasuredTrajectory(
        time=t[k0:] - onset,
        displacement=xy[1].copy(),
        onset=onset,
        peak_force=peak,
        impulse=impulse,
        final_displacement=float(np.hypot(*xy[:, -1])),
        force=force,
        velocity=vel[:, k0:].T.copy(),
    )


def _match_error(t: Trial, measured: MeasuredTrajectory) -> float:
    return (
        ((t.peak_force - measured.peak_force) / measured.peak_force) ** 2
        + ((t.impulse - measured.impulse) / measured.impulse) ** 2
        + ((t.final_displacement - measured.final_displacement) / max(measured.final_displacement, 1e-6)) ** 2
    )


def identify_trial(trials: list[Trial], measured: MeasuredTrajectory) -> Trial:
    """The table row of the series: least relative error over peak force, impulse and
    final CoM displacement (each normalised by the measured value)."""
    if not trials:
        raise PushRecoveryError("no trials to match the CoM series against")
    return min(trials, key=lambda t: _match_error(t, measured))


@dataclass(frozen=True, repr=False)
class SeriesTarget:
    """What a trial's measured series give the calibration cost (see the module doc).

    Attributes:
        velocity: (N, 2) horizontal CoM velocity (x, y) [m/s], lab frame (the
            simulation's: :func:`pushrecovery.push.push.direction_vector`), at 200 Hz
            from the push onset, at most :data:`TARGET_WINDOW` long.
        step_onset: first step onset [s] after the push onset; ``None`` without a step.
    """

    velocity: np.ndarray = field(repr=False)
    step_onset: float | None

    def __repr__(self) -> str:
        # short, and exact enough for a checkpoint's fingerprint (which hashes reprs)
        digest = hashlib.sha256(np.ascontiguousarray(self.velocity, float).tobytes()).hexdigest()[:16]
        return f"SeriesTarget(samples={len(self.velocity)}, step_onset={self.step_onset!r}, velocity_sha256={digest})"

    @property
    def window(self) -> float:
        """Span of the velocity target [s]."""
        return (len(self.velocity) - 1) / CAPTURE_RATE


def series_target(trial: Trial, measured: MeasuredTrajectory) -> SeriesTarget:
    """The target of ``trial`` from its series (its ``step_onset`` is ``StepFrame`` / 200
    on the series' clock)."""
    n = min(len(measured.velocity), int(round(TARGET_WINDOW * CAPTURE_RATE)) + 1)
    onset = None
    if trial.stepped and trial.step_onset is not None:
        onset = trial.step_onset - measured.onset
        if not 0.0 <= onset <= measured.time[-1]:
            raise PushRecoveryError(
                f"trial {trial.subject} {trial.push_name}: StepFrame gives a step {onset:+.3f} s from the push "
                "onset of the force series: outside the series"
            )
    return SeriesTarget(velocity=measured.velocity[:n].copy(), step_onset=onset)


def series_trial(trials: list[Trial], measured: MeasuredTrajectory) -> Trial | None:
    """The trial of ``trials`` the series ``measured`` belongs to (:func:`identify_trial`),
    or None where even the closest one differs from the series by more than
    :data:`MATCH_TOLERANCE` in peak force or impulse (the series is another trial's)."""
    if not trials:
        return None
    best = identify_trial(trials, measured)
    if (
        abs(best.peak_force - measured.peak_force) > MATCH_TOLERANCE * measured.peak_force
        or abs(best.impulse - measured.impulse) > MATCH_TOLERANCE * measured.impulse
    ):
        return None
    return best


def attach_series(trials: list[Trial], data_dir: str | Path | None) -> list[Trial]:
    """``trials`` with the :class:`SeriesTarget` of the series in ``data_dir`` on the trial
    it belongs to (``Trial.series``); unchanged where the folder has no series or no trial
    matches them within :data:`MATCH_TOLERANCE` in peak force and impulse."""
    if data_dir is None or not trials:
        return list(trials)
    root = Path(data_dir)
    if root.is_file():
        root = root.parent
    if not has_series(root):
        return list(trials)
    m = measured_trajectory(root)
    best = series_trial(trials, m)
    if best is None:
        return list(trials)
    target = series_target(best, m)
    return [replace(t, series=target) if t is best else t for t in trials]


def onset_offset(profile, duration: float) -> float:
    """Time [s] from a pulse's start to its first sample above ``ONSET_FRACTION`` of its
    peak: where the measured onset is taken (``profile`` a unit-peak
    :class:`~pushrecovery.push.profile.Profile`)."""
    u = np.linspace(0.0, 1.0, 2001)
    k = int(np.argmax(profile.value(u) > ONSET_FRACTION))
    return float(u[k] * duration)


def series_errors(
    target: SeriesTarget, time: np.ndarray, com_vel: np.ndarray, onset: float, step_onset: float | None
) -> dict:
    """A simulation against a trial's series.

    Args:
        target: the trial's :class:`SeriesTarget`.
        time: (n,) simulation time [s]; com_vel: (n, >=2) CoM velocity [m/s].
        onset: simulation time of the push onset, on the measured definition [s].
        step_onset: the simulation's first lift-off [s] after ``onset``, or ``None``.

    Returns:
        ``velocity_rms`` sqrt(mean_t |v_sim - v_meas|^2) [m/s] over the target's window
        (after the end of a run that stopped early, at rest, its last velocity holds),
        and ``step_onset_error`` |sim - measured| [s] where both stepped, else ``None``.
    """
    grid = onset + np.arange(len(target.velocity)) / CAPTURE_RATE
    sim = np.stack([np.interp(grid, time, com_vel[:, i]) for i in range(2)], axis=1)
    rms = float(math.sqrt(np.mean(np.sum((sim - target.velocity) ** 2, axis=1))))
    err = None
    if target.step_onset is not None and step_onset is not None:
        err = abs(step_onset - target.step_onset)
    return {"velocity_rms": rms, "step_onset_error": err}


__all__ = [
    "MeasuredTrajectory",
    "SeriesTarget",
    "attach_series",
    "has_series",
    "identify_trial",
    "measured_trajectory",
    "onset_offset",
    "series_errors",
    "series_target",
]
