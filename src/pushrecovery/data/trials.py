"""Read the human push trials: the trial table and the 200 Hz time series.

The data format is described in the data folder's ``README.md``. ``trials.csv`` has one
row per push trial, ``;``-separated, with a header row; the series files
(``trial_com.csv``, ``trial_force.csv``, ``com_L.csv``, ``com_M.csv``, ``com_H.csv``) are
``,``-separated, one signal per line, one column per 200 Hz sample.

Every malformed input raises :class:`~pushrecovery.errors.PushRecoveryError` with one
line naming the file, the row (1-based data row, or ``header``) and the column.

Rows that cannot be simulated are never dropped silently. :func:`load_trials` is strict by
default (``strict=True``): the first bad row raises, and the return value is the plain
list of trials. With ``strict=False`` it returns ``(trials, rejected)``, ``rejected``
being the ``(row_number, reason)`` of each row left out; the CLI uses this form and
prints the rejected rows. Problems of the file as a whole (unreadable, empty, wrong
delimiter, missing columns) raise in both modes.

A row is rejected when a required value is missing, not a number, NaN or infinite, or
out of range: angle not one of 0/45/90/135/180 deg, StepIndex not 0 or 2, CrossoverIndex
not -1/0/1 or inconsistent with StepIndex, SCIndex not 0 or 1, PushName not ``P[LMH]...``
or naming another angle, impulse/peak force/duration not positive (or above what a
:class:`~pushrecovery.push.push.PushConfig` accepts), height/mass/BMI outside
:class:`~pushrecovery.body.model.BodyConfig`'s limits, and an impulse ratio
``Impulse / (MaxForce · PerturbationDuration)`` outside :data:`AREA_RATIO_RANGE` (no
unit-peak pulse of :mod:`pushrecovery.data.scenario`'s family has it; above 1 none at all).
"""

from __future__ import annotations

import csv
import math
import numbers
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pushrecovery.body import anthropometry as A
from pushrecovery.errors import PushRecoveryError, allowed_range, check_int, short_repr

if TYPE_CHECKING:
    from pushrecovery.data.series import SeriesTarget

TRIALS_FILE = "trials.csv"
CAPTURE_RATE = 200.0  #: motion-capture rate of StepFrame and the series [Hz]
ANGLES = (0.0, 45.0, 90.0, 135.0, 180.0)  #: push directions of the experiment [deg]
INTENSITIES = ("L", "M", "H")
#: Impulse / (MaxForce · PerturbationDuration) that a trial's push may have [-] (the
#: measured table spans 0.30-0.65; the power-sine family is well sampled on this range).
AREA_RATIO_RANGE = (0.15, 0.95)
MAX_FORCE_N = 5000.0  #: PushConfig's limits
MAX_DURATION_S = 60.0

#: Columns that :func:`load_trials` needs, in the order of the README.
REQUIRED_COLUMNS = (
    "Pseudo",
    "SCIndex",
    "PushName",
    "angle",
    "mass",
    "height",
    "StepIndex",
    "Impulse",
    "MaxForce",
    "PerturbationDuration",
    "StepFrame",
    "MinTtb",
    "MaxSpeed",
    "CrossoverIndex",
    "Final_CoM_x",
    "Final_CoM_y",
)

#: Rows of the known series files (signals x samples).
SERIES_ROWS = {"trial_com.csv": 3, "trial_force.csv": 1, "com_L.csv": 6, "com_M.csv": 6, "com_H.csv": 6}

_PUSH_NAME = re.compile(r"P([LMH])(\d+)(?:_\w+)?")


@dataclass(frozen=True)
class Trial:
    """One measured push trial (a row of ``trials.csv``).

    Attributes:
        subject: subject id (``Pseudo``).
        sc_index: experimental condition index (``SCIndex``, 0 or 1).
        push_name: e.g. ``PH90_1`` (``PushName``).
        intensity: ``L``, ``M`` or ``H``, from the push name.
        angle: push direction [deg] (90 = from behind), see :mod:`pushrecovery.push.push`.
        mass: subject mass [kg].
        height: subject height [m].
        stepped: at least one step was taken (``StepIndex == 2``).
        impulse: push impulse [N·s] (``Impulse``).
        peak_force: peak push force [N] (``MaxForce``).
        duration: push duration [s] (``PerturbationDuration``).
        step_onset: step onset [s] from the start of the capture, ``StepFrame / 200``;
            ``None`` without a step.
        min_ttb: minimum time to the base-of-support boundary [s] (``MinTtb``).
        max_speed: peak horizontal CoM speed [m/s] (``MaxSpeed``). In a stepped trial
            it is the peak *before the step onset*: in the one trial with a CoM series
            (``trial_com.csv``, BAB0597A PH90_2) the speed up to ``StepFrame`` peaks at
            0.846 m/s, the table's value, and goes on to 1.45 m/s after the step. Over
            the table, ``MaxSpeed`` equals ``MaxLinMom_xf / mass`` in the trials without a
            step (median ratio 1.005) and is below it in the stepped ones (median 0.67).
        peak_speed: peak horizontal CoM speed over the whole trial [m/s],
            ``MaxLinMom_xf / mass`` (1.44 m/s in that trial); ``None`` when the table
            has no ``MaxLinMom_xf`` column.
        final_x, final_y: final horizontal CoM displacement [m], lab frame
            (``Final_CoM_x``, ``Final_CoM_y``).
        crossover: ``CrossoverIndex``: 1 crossover step, -1 side step, 0 no step.
        row: 1-based data row of the table (0: not from a table).
        series: what the trial's measured CoM and force series give (velocity over
            time, step onset from the push onset), where the data hold them
            (:func:`pushrecovery.data.series.attach_series`); ``None`` otherwise.
    """

    subject: str
    sc_index: int
    push_name: str
    intensity: str
    angle: float
    mass: float
    height: float
    stepped: bool
    impulse: float
    peak_force: float
    duration: float
    step_onset: float | None
    min_ttb: float
    max_speed: float
    final_x: float
    final_y: float
    crossover: int
    row: int = 0
    peak_speed: float | None = None
    series: SeriesTarget | None = field(default=None, compare=False)

    @property
    def final_displacement(self) -> float:
        """Norm of the final horizontal CoM displacement [m]."""
        return math.hypot(self.final_x, self.final_y)

    @property
    def area_ratio(self) -> float:
        """S(1) = impulse / (peak force · duration) [-] of the measured push."""
        return self.impulse / (self.peak_force * self.duration)


def default_data_dir() -> Path:
    """The folder of the push-trial data.

    ``$PUSHRECOVERY_DATA`` when set; else ``<repository root>/../shared/data/push-trials``,
    the repository root being the first folder above this file that holds
    ``pyproject.toml``; else ``../shared/data/push-trials`` from the current directory.
    The folder is not checked to exist.
    """
    env = os.environ.get("PUSHRECOVERY_DATA")
    if env:
        return Path(env).expanduser()
    rel = Path("..", "shared", "data", "push-trials")
    for folder in Path(__file__).resolve().parents:
        if (folder / "pyproject.toml").is_file():
            return (folder / rel).resolve()
    return (Path.cwd() / rel).resolve()


def _read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise PushRecoveryError(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise PushRecoveryError(f"{path}: is not a text file (cannot decode it as UTF-8)") from None


class _RowError(Exception):
    """A bad value of one row (becomes a rejected row or a :class:`BadRowError`)."""


class BadRowError(PushRecoveryError):
    """A row of a trial table that cannot be simulated (:func:`load_trials` in strict
    mode): the table itself is readable, and ``strict=False`` would leave the row out."""


def _number(cells: dict[str, str], col: str) -> float:
    raw = cells[col]
    s = raw.strip()
    if s == "":
        raise _RowError(f"column {col!r}: empty value (expected a number)")
    try:
        v = float(s)
    except ValueError:
        hint = " (the decimal separator must be '.')" if "," in s else ""
        raise _RowError(f"column {col!r}: {raw!r} is not a number{hint}") from None
    if not math.isfinite(v):
        raise _RowError(f"column {col!r}: {raw!r} is not a finite number")
    return v


def _choice(cells: dict[str, str], col: str, allowed: tuple[float, ...]) -> float:
    v = _number(cells, col)
    if v not in allowed:
        raise _RowError(f"column {col!r}: {v:g} is not one of {', '.join(f'{a:g}' for a in allowed)}")
    return v


def _in_range(cells: dict[str, str], col: str, lo: float, hi: float, unit: str, lo_open: bool = False) -> float:
    v = _number(cells, col)
    if (v <= lo if lo_open else v < lo) or v > hi:
        raise _RowError(f"column {col!r}: {v:g} {unit} is out of range: must be {allowed_range(lo, hi, unit, lo_open)}")
    return v


def _parse_row(cells: dict[str, str], row: int) -> Trial:
    """A :class:`Trial` from one row's cells, or :class:`_RowError`."""
    subject = cells["Pseudo"].strip()
    if not subject:
        raise _RowError("column 'Pseudo': empty subject id")
    sc_index = int(_choice(cells, "SCIndex", (0.0, 1.0)))
    angle = _choice(cells, "angle", ANGLES)
    push_name = cells["PushName"].strip()
    m = _PUSH_NAME.fullmatch(push_name)
    if m is None:
        raise _RowError(
            f"column 'PushName': {push_name!r} is not of the form P<L|M|H><angle>_<repetition>, e.g. PH90_1"
        )
    if float(m.group(2)) != angle:
        raise _RowError(f"column 'PushName': {push_name!r} names angle {m.group(2)} but column 'angle' is {angle:g}")
    height = _in_range(cells, "height", *A.HEIGHT_RANGE_M, "m")
    mass = _in_range(cells, "mass", *A.MASS_RANGE_KG, "kg")
    bmi = mass / height**2
    if not A.BMI_RANGE[0] <= bmi <= A.BMI_RANGE[1]:
        raise _RowError(
            f"columns 'mass', 'height': {mass:g} kg at {height:g} m gives a body-mass index of {bmi:.1f} kg/m^2: "
            f"must be between {A.BMI_RANGE[0]:g} and {A.BMI_RANGE[1]:g} kg/m^2"
        )
    stepped = _choice(cells, "StepIndex", (0.0, 2.0)) == 2.0
    peak = _in_range(cells, "MaxForce", 0.0, MAX_FORCE_N, "N", lo_open=True)
    duration = _in_range(cells, "PerturbationDuration", 0.0, MAX_DURATION_S, "s", lo_open=True)
    impulse = _in_range(cells, "Impulse", 0.0, math.inf, "N·s", lo_open=True)
    ratio = impulse / (peak * duration)
    lo, hi = AREA_RATIO_RANGE
    if not lo <= ratio <= hi:
        why = "no pulse of this peak and duration has it" if ratio > 1 else "outside the push-shape family's range"
        raise _RowError(
            f"column 'Impulse': {impulse:g} N·s is {ratio:.3f} x MaxForce x PerturbationDuration, "
            f"must be {lo:g}-{hi:g} x ({why})"
        )
    step_onset = None
    if stepped:
        step_onset = _in_range(cells, "StepFrame", 0.0, math.inf, "frames") / CAPTURE_RATE
    crossover = int(_choice(cells, "CrossoverIndex", (-1.0, 0.0, 1.0)))
    if (crossover != 0) != stepped:
        raise _RowError(
            f"column 'CrossoverIndex': {crossover} contradicts StepIndex {2 if stepped else 0} "
            "(0 without a step, -1 or 1 with one)"
        )
    return Trial(
        subject=subject,
        sc_index=sc_index,
        push_name=push_name,
        intensity=m.group(1),
        angle=angle,
        mass=mass,
        height=height,
        stepped=stepped,
        impulse=impulse,
        peak_force=peak,
        duration=duration,
        step_onset=step_onset,
        min_ttb=_number(cells, "MinTtb"),
        max_speed=_in_range(cells, "MaxSpeed", 0.0, math.inf, "m/s"),
        final_x=_number(cells, "Final_CoM_x"),
        final_y=_number(cells, "Final_CoM_y"),
        crossover=crossover,
        row=row,
        peak_speed=(
            _in_range(cells, "MaxLinMom_xf", 0.0, math.inf, "kg·m/s") / mass if "MaxLinMom_xf" in cells else None
        ),
    )


def load_trials(path: str | Path | None = None, strict: bool = True):
    """Read ``trials.csv`` (``;``-separated, header row) into :class:`Trial` objects.

    Args:
        path: the table, or the folder holding ``trials.csv``; default
            :func:`default_data_dir`.
        strict: ``True`` (default): raise on the first row that cannot be simulated and
            return ``list[Trial]``. ``False``: return ``(trials, rejected)``, with
            ``rejected`` the ``(row_number, reason)`` of every row left out.

    Raises:
        PushRecoveryError: one line naming the file, the row (1-based data row, or
            ``header``) and the column.
    """
    if path is not None and not isinstance(path, str | os.PathLike):
        raise PushRecoveryError(f"load_trials needs a trial table or its folder, got {path!r}")
    p = Path(path) if path is not None else default_data_dir()
    if not p.exists() and (path is None or p == default_data_dir()):
        where = "$PUSHRECOVERY_DATA" if os.environ.get("PUSHRECOVERY_DATA") else "the default folder"
        raise PushRecoveryError(
            f"no push-trial data at {str(p)!r} ({where}): set $PUSHRECOVERY_DATA to the folder holding "
            f"{TRIALS_FILE}, or give its path with --trials"
        )
    if p.is_dir():
        p = p / TRIALS_FILE
    text = _read_text(p, "trial table")
    lines = [(ln, line) for ln, line in enumerate(text.splitlines(), start=1) if line.strip()]
    if not lines:
        raise PushRecoveryError(f"{p}: header: the file is empty (expected a ';'-separated header row)")
    header_line = lines[0][1]
    if ";" not in header_line:
        for sep, name in ((",", "','"), ("\t", "tabs")):
            if sep in header_line:
                first = header_line if len(header_line) <= 40 else header_line[:37] + "..."
                raise PushRecoveryError(
                    f"{p}: header: the file must be ';'-separated, but its header row reads as the single "
                    f"column {first!r} split by {name}"
                )
    header = [h.strip() for h in next(csv.reader([header_line], delimiter=";"))]
    seen: set[str] = set()
    for h in header:
        if h in seen:
            raise PushRecoveryError(f"{p}: header: column {h!r} appears twice")
        seen.add(h)
    missing = [c for c in REQUIRED_COLUMNS if c not in seen]
    if missing:
        names = ", ".join(repr(c) for c in missing)
        raise PushRecoveryError(f"{p}: header: missing column{'s' if len(missing) > 1 else ''} {names}")
    trials: list[Trial] = []
    rejected: list[tuple[int, str]] = []
    for row, (ln, line) in enumerate(lines[1:], start=1):
        values = next(csv.reader([line], delimiter=";"))
        try:
            if len(values) != len(header):
                raise _RowError(f"has {len(values)} values, the header has {len(header)} columns")
            trials.append(_parse_row(dict(zip(header, values, strict=True)), row))
        except _RowError as exc:
            if strict:
                raise BadRowError(f"{p}: row {row} (line {ln}): {exc}") from None
            rejected.append((row, str(exc)))
    if not trials and not rejected:
        raise PushRecoveryError(f"{p}: row 1: the table has a header but no data rows")
    return trials if strict else (trials, rejected)


def load_series(path: str | Path, rows: int | None = None) -> np.ndarray:
    """Read a 200 Hz series CSV as a (signals, samples) float array.

    The files are ``,``-separated, one signal per line (``trial_com.csv``: 3 rows x N;
    ``com_L/M/H.csv``: 6 rows x N; ``trial_force.csv``: 1 row x N). A file with one
    value per line is read as a single signal, (1, N). ``rows`` is the number of
    signals expected; by default that of :data:`SERIES_ROWS` for the known file names,
    any otherwise.

    Raises:
        PushRecoveryError: unreadable file, wrong delimiter, a value that is not a
            finite number (naming row and column, 1-based: row = signal, column =
            sample), rows of different lengths, the wrong number of rows, or fewer than
            2 samples.
    """
    p = Path(path)
    text = _read_text(p, "series file")
    lines = [(ln, line) for ln, line in enumerate(text.splitlines(), start=1) if line.strip()]
    if not lines:
        raise PushRecoveryError(f"{p}: row 1: the file is empty (expected ','-separated samples)")
    if any(";" in line for _, line in lines):
        ln = next(ln for ln, line in lines if ";" in line)
        raise PushRecoveryError(f"{p}: row {ln}: the file must be ','-separated, but it contains ';'")
    table = [line.split(",") for _, line in lines]
    column_file = len(table) > 1 and all(len(cells) == 1 for cells in table)
    if column_file:
        table = [[cells[0] for cells in table]]

    def where(i: int, j: int) -> str:
        return f"row {lines[j][0]}, column 1" if column_file else f"row {lines[i][0]}, column {j + 1}"

    out = []
    for i, cells in enumerate(table):
        vals = np.empty(len(cells))
        for j, cell in enumerate(cells):
            s = cell.strip()
            try:
                v = float(s)
            except ValueError:
                what = "an empty value" if s == "" else f"{cell!r} is not a number"
                raise PushRecoveryError(f"{p}: {where(i, j)}: {what}") from None
            if not math.isfinite(v):
                raise PushRecoveryError(f"{p}: {where(i, j)}: {cell!r} is not a finite number")
            vals[j] = v
        out.append(vals)
    n = len(out[0])
    for i, vals in enumerate(out):
        if len(vals) != n:
            raise PushRecoveryError(f"{p}: row {lines[i][0]}: {len(vals)} samples, but row {lines[0][0]} has {n}")
    expected = rows if rows is not None else SERIES_ROWS.get(p.name)
    if expected is not None and len(out) != expected:
        raise PushRecoveryError(f"{p}: holds {len(out)} row(s) of samples: expected {expected}")
    if n < 2:
        raise PushRecoveryError(f"{p}: row {lines[0][0]}: {n} sample(s): need at least 2")
    return np.vstack(out)


def trial_id(trial: Trial) -> str:
    """The trial's name as :func:`find_trial` reads it: ``SUBJECT/SC/PUSHNAME``."""
    return f"{trial.subject}/{trial.sc_index}/{trial.push_name}"


def find_trial(trials: list[Trial], ident: str, where: str = "the table") -> Trial:
    """The trial named ``SUBJECT/SC/PUSHNAME`` (e.g. ``CRR1297A/0/PH0_2``), or
    ``SUBJECT/PUSHNAME`` where the subject has that push in one condition only.

    Raises:
        PushRecoveryError: one line naming the id and what ``where`` holds instead.
    """
    parts = [x.strip() for x in str(ident).split("/")]
    if len(parts) not in (2, 3) or not all(parts):
        raise PushRecoveryError(f"trial {ident!r}: give SUBJECT/SC/PUSHNAME, e.g. CRR1297A/0/PH0_2")
    subject, name = parts[0], parts[-1]
    sc = parts[1] if len(parts) == 3 else None
    if sc is not None and sc not in ("0", "1"):
        raise PushRecoveryError(f"trial {ident!r}: the condition SC must be 0 or 1, got {sc!r}")
    of_subject = [t for t in trials if t.subject == subject]
    if not of_subject:
        shown = ", ".join(sorted({t.subject for t in trials})[:30])
        raise PushRecoveryError(f"trial {ident!r}: no subject {subject!r} in {where}; its subjects are {shown}")
    hits = [t for t in of_subject if t.push_name == name and (sc is None or str(t.sc_index) == sc)]
    if not hits:
        names = sorted({trial_id(t) for t in of_subject})
        shown = ", ".join(names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "")
        raise PushRecoveryError(f"trial {ident!r}: not in {where}; {subject}'s trials are {shown}")
    if len(hits) > 1:
        raise PushRecoveryError(
            f"trial {ident!r}: {len(hits)} trials match ({', '.join(trial_id(t) for t in hits)}): give the condition SC"
        )
    return hits[0]


def indices_by_body(trials: list[Trial]) -> list[list[int]]:
    """Indices of ``trials`` grouped by body (height, mass), groups in order of first
    appearance: the trials whose runs can share their quiet standing before the push."""
    groups: dict[tuple[float, float], list[int]] = {}
    for i, t in enumerate(trials):
        groups.setdefault((t.height, t.mass), []).append(i)
    return list(groups.values())


def check_trials(where: str, trials) -> list[Trial]:
    """``trials`` as a list, each a :class:`Trial`; else a one-line error that names the
    caller ``where`` and the first value that is not one."""
    trials = list(trials)
    bad = next((t for t in trials if not isinstance(t, Trial)), None)
    if bad is not None:
        raise PushRecoveryError(f"{where}: the trials must be Trials (from load_trials), got {short_repr(bad)}")
    return trials


def subject_split(trials: list[Trial], fraction: float, seed: int) -> tuple[list[Trial], list[Trial]]:
    """Split trials subject-wise into (calibration, validation).

    No subject has trials on both sides. The validation side holds
    ``round(fraction · n_subjects)`` subjects (at least 1 and at most n - 1), drawn with
    ``numpy.random.default_rng(seed)`` from the sorted subject ids: the split depends on
    the seed and the set of subjects only. Both lists keep the input order.
    """
    if isinstance(fraction, bool) or not isinstance(fraction, numbers.Real) or not 0.0 < float(fraction) < 1.0:
        raise PushRecoveryError(f"validation fraction = {fraction!r}: must be a number between 0 and 1 (exclusive)")
    seed = check_int(f"seed = {seed!r}", seed, 0)
    trials = check_trials("subject_split", trials)
    subjects = sorted({t.subject for t in trials})
    if len(subjects) < 2:
        raise PushRecoveryError(f"a subject-wise split needs at least 2 subjects, the trials have {len(subjects)}")
    n_val = min(max(round(fraction * len(subjects)), 1), len(subjects) - 1)
    rng = np.random.default_rng(seed)
    val = {subjects[i] for i in rng.permutation(len(subjects))[:n_val]}
    return [t for t in trials if t.subject not in val], [t for t in trials if t.subject in val]


def stratified_sample(trials: list[Trial], n: int, seed: int) -> list[Trial]:
    """Draw ``n`` trials spread evenly over push directions, then intensities.

    Each round takes one trial from every direction (in a seeded random order); a
    direction gives its intensities in turn (PL, PM, PH from a seeded offset), and each
    (direction, intensity) cell its trials in a seeded random order; the picks alternate
    between measured steppers and non-steppers where the cell has both. So 10 trials
    from the five directions hold two of each direction, at two intensities, about half
    of them steppers, where a plain random draw can miss a direction. Deterministic in ``seed``
    and the input.
    """
    n = check_int(f"sample size {n!r}", n, 1)
    seed = check_int(f"seed = {seed!r}", seed, 0)
    trials = check_trials("stratified_sample", trials)
    rng = np.random.default_rng(seed)
    cells: dict[float, dict[str, list[Trial]]] = {}
    for t in trials:
        cells.setdefault(t.angle, {}).setdefault(t.intensity, []).append(t)
    queues: dict[float, list[list[Trial]]] = {}
    for angle in sorted(cells):
        qs = [[cells[angle][i][j] for j in rng.permutation(len(cells[angle][i]))] for i in sorted(cells[angle])]
        shift = int(rng.integers(len(qs)))
        queues[angle] = qs[shift:] + qs[:shift]
    angles = [sorted(cells)[i] for i in rng.permutation(len(cells))]
    out: list[Trial] = []
    turn = dict.fromkeys(angles, 0)
    want = bool(rng.random() < 0.5)  # the outcome the next pick prefers; alternates
    n = min(n, len(trials))
    while len(out) < n:
        for a in angles:
            qs = [q for q in queues[a] if q]
            if not qs or len(out) >= n:
                continue
            q = qs[turn[a] % len(qs)]
            k = next((i for i, t in enumerate(q) if t.stepped == want), 0)
            out.append(q.pop(k))
            turn[a] += 1
            want = not want
    return out


def calibration_sample(trials: list[Trial], n: int, seed: int) -> list[Trial]:
    """``n`` calibration trials: those with a measured series (``Trial.series``) first,
    since they alone inform the cost's velocity-trajectory and step-onset terms, then
    :func:`stratified_sample` of the others for the rest."""
    if n < 1:
        raise PushRecoveryError(f"sample size {n!r}: must be at least 1")
    first = [t for t in trials if t.series is not None][:n]
    rest = [t for t in trials if t.series is None]
    if len(first) == n or not rest:
        return first
    return first + stratified_sample(rest, n - len(first), seed)
