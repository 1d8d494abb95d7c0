"""A measured trial as a simulation scenario: the subject's body and the trial's push.

The push
--------
The table gives, per trial, the peak force F, the duration T and the impulse J. They fix
the pulse's area ratio S(1) = J / (F T), measured 0.30-0.65 (median 0.45): a rectangle
(S = 1), a triangle (1/2) or a half-sine (2/pi = 0.64) with the trial's F and T would get
the impulse wrong for most trials. The shape used is the one-parameter **power sine**

    s(u) = sin(pi u)^p,   u = (t - t_start) / T in [0, 1],   max s = s(1/2) = 1,

symmetric, zero at both ends, with the exponent p solved (Brent's method) so that the
area equals the trial's S(1): p = 1 is the half-sine, p = 2 has the triangle's area 1/2,
the table's median 0.45 needs p = 2.6 and its minimum 0.295 p = 6.8; the area decreases
monotonically in p, so every S in (0, 1) has one p (accepted:
:data:`~pushrecovery.data.trials.AREA_RATIO_RANGE`, 0.15-0.95). It is the profile kind
``power-sine`` of :mod:`pushrecovery.push.profile` (``PushConfig(profile="power-sine",
exponent=p)``); p is solved on that profile's own area, so the push's impulse
F T S(1) equals the trial's to rounding, and F and T are the trial's.

Why this shape (measured)
-------------------------
The only measured force series, ``trial_force.csv``, is the trial BAB0597A ``PH90_2`` of
the table (peak 148.4 N vs 148.7 N in the table, impulse 40.3 vs 40.5 N·s, final CoM
travel 1.07 m in both). :func:`shape_comparison` compares, by the RMS difference to the
measured curve, the power sine, a triangle and a half-sine of the same peak and
duration, in two framings:

* **table** (what a simulated trial uses): the table's F = 148.7 N, T = 0.63 s,
  S(1) = 0.432; each shape's onset is placed where it fits best (1 ms grid).
  RMS over the pulse +-0.2 s: power sine (p = 2.87) **9.4 N**, triangle 15.8 N, half-sine
  29.3 N; impulse 40.5 / 46.8 / 59.6 N·s (measured 40.3).
* **curve** (the series' own pulse, between the zero crossings around the peak):
  F = 148.4 N, T = 0.537 s, S(1) = 0.506: power sine (p = 1.94) 30.5 N, triangle 28.5 N,
  half-sine 33.2 N over the pulse; impulse 40.3 / 39.8 / 50.7 N·s. Here S is close to
  the triangle's 1/2 and all symmetric shapes are limited by the pulse's asymmetry (its
  peak is at 66% of the pulse, after a plateau at ~115 N).

So with the table's duration (for this trial 0.63 s, 0.09 s longer than the pulse between
its zero crossings; one trial cannot tell whether that holds for all) the power sine fits the measured curve best and is the only one of the three with the
right impulse. An asymmetric shape would need a second parameter, which one series
cannot calibrate. (``com_L/M/H.csv`` hold no force and cannot judge force shapes.)
The numbers come from::

    .venv/bin/python -c "from pushrecovery.data.scenario import print_shape_comparison as f; f()"
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from pushrecovery.body.model import BodyConfig
from pushrecovery.data.trials import AREA_RATIO_RANGE, CAPTURE_RATE, Trial
from pushrecovery.errors import check_range
from pushrecovery.push.profile import Profile
from pushrecovery.push.push import PushConfig

PUSH_START = 1.0  #: push onset of a trial scenario [s]
_P_BRACKET = (0.06, 90.0)  # within PushConfig's exponent range


def power_sine_exponent(ratio: float) -> float:
    """Exponent p of the power sine whose area S(1) is ``ratio``."""
    lo, hi = AREA_RATIO_RANGE
    return _power_sine_exponent(check_range("push area ratio S(1) = impulse / (peak force · duration)", ratio, lo, hi))


@functools.lru_cache(maxsize=4096)  # a calibration asks for each trial's on every particle
def _power_sine_exponent(ratio: float) -> float:
    def err(logp: float) -> float:
        return Profile("power-sine", exponent=math.exp(logp)).area - ratio

    return math.exp(brentq(err, *np.log(_P_BRACKET), xtol=1e-14, rtol=1e-14))


def power_sine_profile(ratio: float) -> Profile:
    """The unit-peak power-sine profile of area ``ratio``."""
    return Profile("power-sine", exponent=power_sine_exponent(ratio))


def trial_push(trial: Trial) -> PushConfig:
    """The trial's push: power sine with its peak, duration and impulse, from t = 1 s."""
    return PushConfig(
        force=trial.peak_force,
        duration=trial.duration,
        angle=trial.angle,
        start=PUSH_START,
        profile="power-sine",
        exponent=power_sine_exponent(trial.area_ratio),
    )


def trial_sim_config(duration: float = 5.0):
    """The simulation settings of validation and calibration runs (the same for both).

    ``duration`` [s] as the trials (5 s); a run stops 1 s after the body has come to rest
    (see :class:`~pushrecovery.sim.config.SimConfig`), and 0.5 s after a fall, which is
    enough to see it: the time after either changes no outcome the comparison uses.
    """
    from pushrecovery.sim.config import SimConfig

    return SimConfig(duration=duration, stop_after_rest=1.0, after_fall=0.5)


def trial_scenario(trial: Trial, sim=None, params=None):
    """A :class:`~pushrecovery.api.Scenario` of the trial: its subject's body and its push.

    ``sim`` (:class:`~pushrecovery.sim.config.SimConfig`) and ``params``
    (:class:`~pushrecovery.params.ModelParams`) default to the package defaults.
    """
    from pushrecovery.api import Scenario
    from pushrecovery.params import default_params
    from pushrecovery.sim.config import SimConfig

    return Scenario(
        body=BodyConfig(trial.height, trial.mass),
        push=trial_push(trial),
        sim=sim if sim is not None else SimConfig(),
        params=params if params is not None else default_params(),
    )


def run_series_errors(trial: Trial, recording, summary: dict) -> dict | None:
    """A trial run against the trial's measured series (``trial.series``), or ``None``
    where it has none: :func:`pushrecovery.data.series.series_errors` with the push
    onset taken as on the measured force (its first sample above 5 % of the peak) and
    the step onset from it; ``measured_step_onset`` [s] is the measured one on the
    simulation's clock (from the start of the simulated pulse, as the summary's
    ``first_step_onset_s``), ``None`` where the person did not step."""
    from pushrecovery.data.series import onset_offset, series_errors

    if trial.series is None:
        return None
    lag = onset_offset(power_sine_profile(trial.area_ratio), trial.duration)
    step = summary.get("first_step_onset_s")
    out = series_errors(
        trial.series,
        recording.time,
        recording.com_vel,
        PUSH_START + lag,
        None if step is None else step - lag,
    )
    measured = trial.series.step_onset
    out["measured_step_onset"] = None if measured is None else measured + lag
    return out


def _family(ratio: float) -> dict[str, Profile]:
    return {
        "power-sine": power_sine_profile(ratio),
        "triangle": Profile("triangle"),
        "half-sine": Profile("half-sine"),
    }


def shape_comparison(data_dir: str | Path | None = None) -> dict[str, dict]:
    """RMS error [N] of power sine, triangle and half-sine against ``trial_force.csv``.

    Returns, per framing (``table``: the matching table row's peak, duration and
    impulse, each shape at its best onset; ``curve``: the series' own peak, zero-crossing
    duration and impulse), the pulse parameters and per shape ``rms`` [N] and ``impulse``
    [N·s]. The table row is the one whose MaxForce is closest to the series' peak.
    """
    from pushrecovery.data.trials import default_data_dir, load_series, load_trials

    root = Path(data_dir) if data_dir is not None else default_data_dir()
    f = load_series(root / "trial_force.csv")[0]
    t = np.arange(len(f)) / CAPTURE_RATE
    k = int(np.argmax(f))
    peak = float(f[k])
    i0 = k - int(np.argmax(f[k::-1] <= 0.0))  # last sample <= 0 before the peak
    i1 = k + int(np.argmax(f[k:] <= 0.0))  # first sample <= 0 after it
    t0 = t[i0] + (0.0 - f[i0]) / (f[i0 + 1] - f[i0]) / CAPTURE_RATE
    t1 = t[i1 - 1] + (0.0 - f[i1 - 1]) / (f[i1] - f[i1 - 1]) / CAPTURE_RATE
    impulse = float(np.trapezoid(np.clip(f[i0 : i1 + 1], 0.0, None), t[i0 : i1 + 1]))

    def rms(prof: Profile, onset: float, peak: float, duration: float, lo: float, hi: float) -> float:
        m = (t >= lo) & (t <= hi)
        return float(np.sqrt(np.mean((f[m] - peak * prof.value((t[m] - onset) / duration)) ** 2)))

    out: dict[str, dict] = {}
    ratio = impulse / (peak * (t1 - t0))
    out["curve"] = {"peak": peak, "duration": t1 - t0, "impulse": impulse, "ratio": ratio, "shapes": {}}
    for name, prof in _family(ratio).items():
        out["curve"]["shapes"][name] = {
            "rms": rms(prof, t0, peak, t1 - t0, t0, t1),
            "impulse": peak * (t1 - t0) * prof.area,
        }
    trials = load_trials(root, strict=False)[0]
    row = min(trials, key=lambda tr: abs(tr.peak_force - peak))
    lo, hi = t0 - 0.2, t1 + 0.2
    out["table"] = {
        "trial": f"{row.subject} {row.push_name}",
        "peak": row.peak_force,
        "duration": row.duration,
        "impulse": row.impulse,
        "ratio": row.area_ratio,
        "shapes": {},
    }
    for name, prof in _family(row.area_ratio).items():
        onsets = np.arange(t0 - 0.3, t0 + 0.1, 0.001)
        errs = [rms(prof, s, row.peak_force, row.duration, lo, hi) for s in onsets]
        j = int(np.argmin(errs))
        out["table"]["shapes"][name] = {
            "rms": errs[j],
            "impulse": row.peak_force * row.duration * prof.area,
            "onset_shift": float(onsets[j] - t0),
        }
    out["table"]["p"] = power_sine_exponent(row.area_ratio)
    out["curve"]["p"] = power_sine_exponent(ratio)
    return out


def print_shape_comparison(data_dir: str | Path | None = None) -> None:
    """Print :func:`shape_comparison` (the numbers of the module docstring)."""
    res = shape_comparison(data_dir)
    for framing, r in res.items():
        head = f"{framing}: peak {r['peak']:.1f} N, duration {r['duration']:.3f} s, impulse {r['impulse']:.2f} N·s"
        print(f"{head}, S(1) {r['ratio']:.3f}, p {r['p']:.2f}" + (f" ({r['trial']})" if "trial" in r else ""))
        for name, s in r["shapes"].items():
            print(f"  {name:10s} RMS {s['rms']:6.2f} N   impulse {s['impulse']:6.2f} N·s")
