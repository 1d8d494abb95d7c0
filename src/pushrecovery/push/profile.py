"""Force-time profiles of a push, normalised to unit peak over unit duration.

A profile is a shape s(u) on u = (t - t_start) / duration in [0, 1] with max s = 1, and
its cumulative integral S(u) = int_0^u s. The push force is F(t) = F_peak s(u), so the
impulse is J = F_peak · duration · S(1). The simulation applies, over each control
interval [t0, t1], the mean force F_peak · duration · (S(u1) - S(u0)) / (t1 - t0): the
applied impulse equals the requested one to rounding, whatever the alignment.

Shapes: ``rectangle`` (S(1) = 1), ``triangle`` (peak at mid-push, S(1) = 1/2),
``half-sine`` (S(1) = 2/pi), ``power-sine`` sin(pi u)^p (symmetric, S(1) falls from 1
at p -> 0 through 2/pi at p = 1 and about 1/2 at p = 2; any area in (0, 1) has one p, the
shape that fits the human trials, see :mod:`pushrecovery.data.scenario`), and ``file``: a
measured series, one force value per sample at a given sample rate, linearly
interpolated and scaled to unit peak.
"""

from __future__ import annotations

import csv
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pushrecovery.errors import PushRecoveryError

PROFILES = ("rectangle", "triangle", "half-sine", "power-sine", "file")


@dataclass(frozen=True)
class Profile:
    """A unit-peak shape; evaluate with :meth:`value` and :meth:`cumulative`."""

    kind: str
    samples: np.ndarray | None = field(default=None, repr=False)  # file: (n,) unit-peak
    exponent: float = 2.0  # power-sine: p

    def value(self, u: np.ndarray | float) -> np.ndarray:
        """s(u) [-], zero outside [0, 1]."""
        u = np.asarray(u, float)
        inside = (u >= 0.0) & (u <= 1.0)
        if self.kind == "rectangle":
            s = np.ones_like(u)
        elif self.kind == "triangle":
            s = 1.0 - np.abs(2.0 * u - 1.0)
        elif self.kind == "half-sine":
            s = np.sin(np.pi * np.clip(u, 0, 1))
        elif self.kind == "power-sine":
            s = np.sin(np.pi * np.clip(u, 0, 1)) ** self.exponent
        else:
            x = np.linspace(0.0, 1.0, len(self.samples))
            s = np.interp(u, x, self.samples)
        return np.where(inside, s, 0.0)

    def cumulative(self, u: np.ndarray | float) -> np.ndarray:
        """S(u) = int_0^u s [-], constant outside [0, 1]."""
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        if self.kind == "rectangle":
            return u
        if self.kind == "triangle":
            return np.where(u <= 0.5, u**2, 0.5 - (1.0 - u) ** 2)
        if self.kind == "half-sine":
            return (1.0 - np.cos(np.pi * u)) / np.pi
        if self.kind == "power-sine":
            x, c = _power_sine_table(self.exponent)
            return np.interp(u, x, c)
        x = np.linspace(0.0, 1.0, len(self.samples))
        seg = np.concatenate([[0.0], np.cumsum(0.5 * (self.samples[1:] + self.samples[:-1]) * np.diff(x))])
        i = np.clip(np.searchsorted(x, u, side="right") - 1, 0, len(x) - 2)
        du = u - x[i]
        slope = (self.samples[i + 1] - self.samples[i]) / (x[i + 1] - x[i])
        return seg[i] + self.samples[i] * du + 0.5 * slope * du**2

    @property
    def area(self) -> float:
        """S(1): impulse per unit peak force and unit duration [-]."""
        return float(self.cumulative(1.0))


@functools.lru_cache(maxsize=256)
def _power_sine_table(p: float) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative integral of sin(pi u)^p on a fine grid (trapezoid, 4001 points)."""
    x = np.linspace(0.0, 1.0, 4001)
    v = np.sin(np.pi * x) ** p
    c = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(x))])
    return x, c


def standard_profile(kind: str, exponent: float = 2.0) -> Profile:
    """One of the analytic shapes (``exponent``: p of the power sine)."""
    if kind not in PROFILES[:4]:
        raise PushRecoveryError(f"unknown profile {kind!r}: allowed are {', '.join(PROFILES)}")
    return Profile(kind, exponent=float(exponent))


@dataclass(frozen=True)
class ForceSeries:
    """A measured force series: values [N] sampled at ``rate`` [Hz].

    ``lines`` holds the file line of each sample (1-based; empty when the series was not
    read from a file), so that errors about a sample can name where it is.
    """

    values: np.ndarray
    rate: float
    path: str = ""
    lines: tuple[int, ...] = field(default=(), repr=False)

    @property
    def duration(self) -> float:
        """Length of the series at its sample rate, (n - 1) / rate [s]."""
        return (len(self.values) - 1) / self.rate

    @property
    def peak(self) -> float:
        """Peak force [N]."""
        return float(np.max(self.values))

    def where(self, i: int) -> str:
        """``"PATH: line L"`` of sample ``i``, for error messages."""
        line = f"line {self.lines[i]}" if i < len(self.lines) else f"sample {i + 1}"
        return f"{self.path}: {line}" if self.path else line

    def profile(self) -> Profile:
        """Unit-peak shape of the series."""
        return Profile("file", self.values / self.peak)


#: negative force samples down to this fraction of a force file's peak are sensor noise
#: about zero (clipped to 0); below it a sample is refused as a pull
NEGATIVE_NOISE = 0.02


def read_force_series(path: str | Path, rate: float) -> ForceSeries:
    """Read a CSV of force values [N], one per sample: one value per line, or one row.

    The series lasts (n - 1) / ``rate`` [s] for n samples. Blank lines are skipped; an
    optional first line that is not a number is taken as a header. A file of several
    rows with more than one value in a row (a time column, say) is refused: give the
    forces alone and their rate. Raises :class:`PushRecoveryError` naming the file, line
    and value on any malformed content (also a file that is not UTF-8 text), and when the
    series has fewer than 2 samples, a NaN or infinite value, no positive value, or a value
    below -:data:`NEGATIVE_NOISE` times its peak (a pull). Negative values above that are a
    measured series' baseline noise and are taken as 0.
    """
    from pushrecovery.errors import check_range

    check_range("force sample rate", rate, 0.0, 1e6, unit="Hz", lo_open=True)
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise PushRecoveryError(f"cannot read force file {str(p)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise PushRecoveryError(f"{p}: is not a text file (cannot decode the force file as UTF-8)") from None
    data: list[tuple[int, list[str]]] = []
    for ln, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row if c.strip() != ""]
        if not cells:
            continue
        if ln == 1 and not data and not _is_number(cells[0]):
            if ";" in cells[0] and all(_is_number(x) for x in cells[0].split(";") if x.strip()):
                raise PushRecoveryError(
                    f"{p}: line 1: values separated by ';': a force file separates them by commas or line ends"
                )
            continue  # header line
        data.append((ln, cells))
    if len(data) > 1:
        for ln, cells in data:
            if len(cells) > 1:
                raise PushRecoveryError(
                    f"{p}: line {ln}: {len(cells)} values in one row ({', '.join(cells)}): a force file holds one "
                    "force value in N per line, or all in a single row, with no time column (give the sample rate)"
                )
    vals: list[float] = []
    lines: list[int] = []
    for ln, cells in data:
        for cell in cells:
            try:
                v = float(cell)
            except ValueError:
                raise PushRecoveryError(
                    f"{p}: line {ln}: {cell!r} is not a number (expected one force value in N per sample)"
                ) from None
            if not math.isfinite(v):
                raise PushRecoveryError(f"{p}: line {ln}: force {cell!r} must be a finite value >= 0 N")
            vals.append(v)
            lines.append(ln)
    if len(vals) < 2:
        raise PushRecoveryError(f"{p}: holds {len(vals)} force sample(s): need at least 2")
    arr = np.array(vals)
    if arr.max() <= 0:
        raise PushRecoveryError(f"{p}: every force sample is 0 or less: need a positive peak")
    # a push cannot pull: a measured series' baseline noise below zero (the shared trial's
    # force dips to -0.98 N after its 148 N peak) is clipped to 0, a real pull refused
    floor = -NEGATIVE_NOISE * float(arr.max())
    bad = int(np.argmax(arr < floor)) if (arr < floor).any() else None
    if bad is not None:
        raise PushRecoveryError(
            f"{p}: line {lines[bad]}: force {vals[bad]:g} N is a pull: a push is >= 0 N (samples down to "
            f"-{NEGATIVE_NOISE:.0%} of the series' peak, {floor:.3g} N here, count as sensor noise and are taken as 0)"
        )
    return ForceSeries(np.clip(arr, 0.0, None), float(rate), str(p), tuple(lines))


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True
