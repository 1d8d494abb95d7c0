"""Many pushes from a table: one simulation per row of a CSV, in parallel.

``pushrecovery batch --pushes FILE --out DIR`` reads a comma-separated table with a
header row, one push per row, in any of the columns of :data:`INPUT_COLUMNS` (a column
left out, or an empty cell, takes ``pushrecovery simulate``'s default):

======================  =====================================================
``id``                  a label of the row, copied to the results
``height``, ``mass``    the body [m], [kg] (1.70, 70)
``friction``            foot-floor friction coefficient (0.8)
``force`` / ``impulse`` peak force [N] or impulse [N·s] of the push (one per row; neither, with no
                        other push column either: no push)
``duration``            push duration [s] (0.4)
``angle``               push direction [deg], 90 from behind (90)
``start``               push onset [s] (1.0)
``profile``             rectangle, triangle, half-sine or power-sine (triangle)
``exponent``            p of the power-sine profile (2)
``push_body``           the pushed body (thorax)
``push_height``         height of the point of application [m] (thorax centre + 0.05 H)
``seed``                seed of the noise of this row (with noise; default the run's seed)
======================  =====================================================

Each row runs as a sweep's cell does: until 3 s after the push ends (at least 5 s), and it
stops once the body has been at rest for 1 s or 0.5 s after a fall (neither changes its
outcome, steps or final displacement). ``batch.csv`` gets the input row number ``row``,
the row's own columns as given and :data:`RESULT_COLUMNS`; rows are appended as they
finish, so an interrupted batch resumes where it stopped (``batch.json`` records what it
ran: the table's content hash, the parameters and the noise; another definition in the
same folder is an error that names what differs). Once all rows are done the file is
rewritten in the table's order. Rows of one body share their quiet standing before the
push (:func:`pushrecovery.api.simulate_many`; the same to the last bit as one run each).
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import io
import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from pushrecovery.body.model import BodyConfig
from pushrecovery.errors import PushRecoveryError, check_choice, check_instance, check_int, check_real, short_repr
from pushrecovery.params import ModelParams, default_params
from pushrecovery.push.push import DEFAULT_DURATION, PushConfig
from pushrecovery.sim.pool import worker_characters
from pushrecovery.sim.variability import Variability

#: the columns a pushes table may have, and how each is read
INPUT_COLUMNS = (
    "id",
    "height",
    "mass",
    "friction",
    "force",
    "impulse",
    "duration",
    "angle",
    "start",
    "profile",
    "exponent",
    "push_body",
    "push_height",
    "seed",
)
_TEXT = {"id", "profile", "push_body"}
#: the push's columns and the PushConfig fields they set
_PUSH_FIELDS = {c: {"push_body": "body", "push_height": "point_height"}.get(c, c) for c in INPUT_COLUMNS[4:13]}
#: what batch.csv adds to a row's inputs
RESULT_COLUMNS = (
    "outcome",
    "n_steps",
    "impulse_Ns",
    "final_displacement_m",
    "final_displacement_x_m",
    "final_displacement_y_m",
    "peak_com_speed_m_s",
    "peak_com_speed_before_step_m_s",
    "time_to_rest_s",
    "first_step_onset_s",
    "last_step_onset_s",
    "step_kinds",
)
#: most rows a pushes table may have (a larger one is a mistake, not a study)
MAX_ROWS = 1_000_000
#: most rows in one worker task (rows of one body, run length and seed share their quiet
#: standing; more would leave a worker idle at the end)
GROUP_ROWS = 8
#: simulated time after the push ends [s] (as a sweep's)
SETTLE_AFTER = 3.0


@dataclass(frozen=True)
class BatchRow:
    """One row of a pushes table: its 1-based data row, its cells as given, and what
    they make."""

    row: int
    cells: dict
    body: BodyConfig
    push: PushConfig | None  # None: no push (no force or impulse given)
    seed: int | None
    line: int = 0  # its line in the file (blank lines count), for messages; 0: not known


def _value(path: Path, row: str, col: str, text: str):
    if col in _TEXT:
        return text
    try:
        x = int(text) if col == "seed" else float(text)
    except ValueError:
        kind = "an integer" if col == "seed" else "a number"
        raise PushRecoveryError(f"{path}: {row}, column {col}: {text!r} is not {kind}") from None
    if col != "seed" and not math.isfinite(x):
        raise PushRecoveryError(f"{path}: {row}, column {col}: {text!r} must be a finite number")
    if col == "seed" and not 0 <= x < 2**32:
        raise PushRecoveryError(f"{path}: {row}, column seed: {x} must be an integer from 0 to 4294967295")
    return x


def read_pushes(path: str | Path) -> tuple[list[BatchRow], list[str], bytes]:
    """The rows of a pushes table, its header, and its bytes (for the batch's description).

    Raises:
        PushRecoveryError: one line naming the file, and the row (1-based data row) and
            column where a value is wrong: an unknown column, another delimiter than ``,``,
            a value that is not a number, a body or push out of its range.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise PushRecoveryError(f"cannot read pushes table {str(path)!r}: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise PushRecoveryError(f"{path}: not a UTF-8 text table") from None
    numbered = [(n, ln) for n, ln in enumerate(text.splitlines(), start=1) if ln.strip()]
    lines = [ln for _, ln in numbered]
    if not lines:
        raise PushRecoveryError(f"{path}: the file is empty (expected a header row, e.g. height,mass,force,duration)")
    if "," not in lines[0]:
        for sep, name in ((";", "';'"), ("\t", "tabs")):
            if sep in lines[0]:
                raise PushRecoveryError(f"{path}: header: the columns are separated by {name}; use ','")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = [h.strip() for h in next(reader)]
    unknown = [h for h in header if h not in INPUT_COLUMNS]
    if unknown:
        raise PushRecoveryError(
            f"{path}: header: unknown column {unknown[0]!r}; the columns are {', '.join(INPUT_COLUMNS)}"
        )
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise PushRecoveryError(f"{path}: header: column {dup[0]!r} appears twice")
    rows = []
    for i, cells in enumerate(reader, start=1):
        if i > MAX_ROWS:
            raise PushRecoveryError(f"{path}: more than {MAX_ROWS} rows")
        # one CSV row per non-blank line (no cell of this table holds a line break)
        line = numbered[i][0] if i < len(numbered) else 0
        where = _row_label(i, line)
        if len(cells) != len(header):
            raise PushRecoveryError(f"{path}: {where}: {len(cells)} cells under a header of {len(header)} columns")
        given = {h: c.strip() for h, c in zip(header, cells, strict=True)}
        v = {h: _value(path, where, h, c) for h, c in given.items() if c != ""}
        rows.append(_batch_row(path, i, given, v, line))
    if not rows:
        raise PushRecoveryError(f"{path}: the table has a header but no rows")
    return rows, header, data


def _row_label(row: int, line: int) -> str:
    """'row 3 (line 5)': the data row (batch.csv's ``row``) and its line in the file."""
    return f"row {row} (line {line})" if line else f"row {row}"


def _batch_row(path: Path, i: int, given: dict, v: dict, line: int = 0) -> BatchRow:
    try:
        if "profile" in v:
            check_choice("profile", v["profile"], ("rectangle", "triangle", "half-sine", "power-sine"))
        if "force" in v and "impulse" in v:
            raise PushRecoveryError("give force or impulse, not both")
        body = BodyConfig(
            **{k: v[k] for k in ("height", "mass", "friction") if k in v},
        )
        given_push = {_PUSH_FIELDS[k]: v[k] for k in _PUSH_FIELDS if k in v}
        if "force" in v or "impulse" in v:
            push = PushConfig(**given_push)
        elif given_push:
            # as simulate: no force or impulse is no push, so its other columns would be ignored
            col = next(k for k in _PUSH_FIELDS if k in v)
            raise PushRecoveryError(
                f"column {col!r} given without a force or impulse; give one (0 for no push) or leave the row's push empty"
            )
        else:
            push = None  # simulate's default: no push
    except PushRecoveryError as exc:
        raise PushRecoveryError(f"{path}: {_row_label(i, line)}: {exc}") from None
    return BatchRow(i, given, body, push, v.get("seed"), line)


@dataclass(frozen=True)
class BatchSpec:
    """A batch: its rows, and everything fixed across them."""

    rows: tuple[BatchRow, ...]
    header: tuple[str, ...]
    digest: str  # sha256 of the table's bytes
    source: str  # the table's path, as given
    params: ModelParams = field(default_factory=default_params)  # the shipped set, as a Scenario's
    variability: Variability = field(default_factory=Variability)
    sim_duration: float | None = None  # [s]; None: until SETTLE_AFTER after the push

    def as_dict(self) -> dict:
        return {
            "pushes": self.source,
            "pushes_sha256": self.digest,
            "rows": len(self.rows),
            "params": dataclasses.asdict(self.params),
            "variability": dataclasses.asdict(self.variability),
            "sim_duration": self.sim_duration,
        }

    @property
    def columns(self) -> tuple[str, ...]:
        return ("row", *self.header, *RESULT_COLUMNS)


def batch_spec(path, params=None, variability=None, sim_duration=None) -> BatchSpec:
    """:class:`BatchSpec` of the table at ``path``."""
    if not isinstance(path, str | os.PathLike):
        raise PushRecoveryError(f"batch_spec needs the path of a pushes table, got {short_repr(path)}")
    if params is not None:
        check_instance("batch params", params, ModelParams)
    if variability is not None:
        check_instance("batch variability", variability, Variability)
    if sim_duration is not None:
        check_real("sim duration", sim_duration)
    rows, header, data = read_pushes(path)
    if sim_duration is not None and not (math.isfinite(sim_duration) and sim_duration > 0):
        raise PushRecoveryError(f"sim duration = {sim_duration}: must be a positive number of seconds")
    variability = variability if variability is not None else Variability()
    seeded = [r for r in rows if r.seed is not None]
    if seeded and not variability.active:
        raise PushRecoveryError(
            f"{path}: {_row_label(seeded[0].row, seeded[0].line)}, column seed: a seed without noise changes "
            "nothing; give --velocity-noise, "
            "--position-noise or --torque-noise"
        )
    spec = BatchSpec(
        tuple(rows),
        tuple(header),
        hashlib.sha256(data).hexdigest(),
        str(path),
        params if params is not None else default_params(),
        variability,
        sim_duration,
    )
    _check_pushes(spec)
    return spec


def _check_pushes(spec: BatchSpec) -> None:
    """What only the run would find wrong with a row's push, found before anything runs
    and named by file and row: a push outside the run or inside its settle phase, a point
    of application off the pushed body (its geometry: one model per body that has such a
    row). (An unknown pushed body is PushConfig's own error, found as the row is read.)"""
    from pushrecovery.body.character import make_character
    from pushrecovery.push.push import resolve_push
    from pushrecovery.sim.simulation import check_push_window

    characters: dict = {}
    for r in spec.rows:
        p = r.push
        if p is None:
            continue
        try:
            dur = p.duration if p.duration is not None else DEFAULT_DURATION
            check_push_window(p.start, p.start + dur, _sim_of(spec, p))
            if p.point_height is not None:
                ch = characters.get(r.body) or characters.setdefault(r.body, make_character(r.body))
                resolve_push(p, ch, gain=spec.params.a_PUSH)
        except PushRecoveryError as exc:
            raise PushRecoveryError(f"{spec.source}: {_row_label(r.row, r.line)}: {exc}") from None


def _sim_of(spec: BatchSpec, push: PushConfig):
    from pushrecovery.sim.config import SimConfig

    if push is None:
        length = spec.sim_duration if spec.sim_duration is not None else 5.0
    else:
        dur = push.duration if push.duration is not None else DEFAULT_DURATION
        length = spec.sim_duration if spec.sim_duration is not None else max(5.0, push.start + dur + SETTLE_AFTER)
    return SimConfig(duration=length, stop_after_rest=1.0, after_fall=0.5, tick_means=False)


def _seed(spec: BatchSpec, r: BatchRow) -> int:
    return r.seed if r.seed is not None else spec.variability.seed


def _run_rows(spec: BatchSpec, rows: list[BatchRow]) -> list[dict]:
    """The batch.csv rows of ``rows``, in order."""
    from pushrecovery.api import Scenario, simulate_many

    scens = [
        Scenario(
            body=r.body,
            push=r.push,
            sim=_sim_of(spec, r.push),
            params=spec.params,
            variability=dataclasses.replace(spec.variability, seed=_seed(spec, r)),
        )
        for r in rows
    ]
    out = []
    for r, res in zip(rows, simulate_many(scens, characters=worker_characters()), strict=True):
        s = res.summary
        rest, onset = s["time_to_rest_s"], s["first_step_onset_s"]
        # the last step's lift-off on the same clock as the first's (from the push onset)
        last = "" if onset is None else onset + s["steps"][-1]["liftoff_s"] - s["steps"][0]["liftoff_s"]
        out.append(
            {
                "row": r.row,
                **r.cells,
                "outcome": s["outcome"],
                "n_steps": s["n_steps"],
                "impulse_Ns": s["push_impulse_applied_Ns"],
                "final_displacement_m": s["final_com_displacement_m"],
                "final_displacement_x_m": s["final_com_displacement_x_m"],
                "final_displacement_y_m": s["final_com_displacement_y_m"],
                "peak_com_speed_m_s": s["peak_com_speed_m_s"],
                "peak_com_speed_before_step_m_s": s["peak_com_speed_before_step_m_s"],
                "time_to_rest_s": "" if rest is None else rest,
                "first_step_onset_s": "" if onset is None else onset,
                "last_step_onset_s": last,
                "step_kinds": " ".join(s.get("step_kinds", [])),
            }
        )
    return out


def _groups(spec: BatchSpec, rows: list[BatchRow]) -> list[list[BatchRow]]:
    by_key: dict[tuple, list] = {}
    for r in rows:
        by_key.setdefault((r.body, _sim_of(spec, r.push).duration, _seed(spec, r)), []).append(r)
    return [g[j : j + GROUP_ROWS] for g in by_key.values() for j in range(0, len(g), GROUP_ROWS)]


def _map(spec: BatchSpec, rows: list[BatchRow], workers: int, scheduler=None) -> Iterable[dict]:
    from pushrecovery.sim.pool import map_groups

    return map_groups(functools.partial(_run_rows, spec), _groups(spec, rows), workers, scheduler)


def read_batch(csv_path: str | Path) -> list[dict]:
    """The rows of a ``batch.csv`` (strings, as written), in the table's order."""
    with Path(csv_path).open(newline="") as fh:
        return sorted(csv.DictReader(fh), key=lambda r: int(r["row"]))


def _read_done(csv_path: Path, spec: BatchSpec) -> dict[int, dict]:
    """The rows of an earlier run of this batch in ``csv_path``, by input row."""
    done: dict[int, dict] = {}
    if not csv_path.exists():
        return done
    with csv_path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is not None and list(reader.fieldnames) != list(spec.columns):
            raise PushRecoveryError(
                f"{csv_path}: its header is not this batch's ({','.join(spec.columns[:4])},...): remove it to start "
                "over, or use another --out folder"
            )
        for i, row in enumerate(reader, start=1):
            try:
                k = int(row["row"])
                if not 1 <= k <= len(spec.rows):
                    raise ValueError
            except (KeyError, TypeError, ValueError):
                raise PushRecoveryError(
                    f"{csv_path}: row {i} (row={row.get('row')!r}) is not a row of this batch: remove it, or the "
                    "file to start over"
                ) from None
            done[k] = row
    return done


def run_batch(spec: BatchSpec, out: str | os.PathLike, workers: int = 1, progress: bool = True, scheduler=None) -> Path:
    """Run (or resume) the batch into folder ``out``; return the path of batch.csv. The
    rows run in ``workers`` local processes, or on the dask cluster ``scheduler`` (an
    address such as ``"tcp://host:8786"`` or a :class:`distributed.Client`)."""
    from pushrecovery.io.run_folder import folder_path

    check_instance("run_batch's spec", spec, BatchSpec, "build one with batch_spec(path)")
    workers = check_int(f"workers = {workers!r}", workers, 1)
    out = folder_path(out, "run_batch")
    from pushrecovery.io.resumable import append_rows, open_table
    from pushrecovery.io.run_folder import write_file_atomic

    def same(x: dict) -> dict:
        # the table by its content (its path may be given another way); the outcomes are
        # what a finished run added
        return {k: v for k, v in x.items() if k not in ("pushes", "outcomes")}

    meta_path, csv_path = out / "batch.json", out / "batch.csv"
    for p in (meta_path, csv_path):
        if os.path.realpath(p) == os.path.realpath(spec.source):
            raise PushRecoveryError(
                f"the pushes table {spec.source!r} is the batch's own {p.name}: give --out another folder"
            )
    meta = json.loads(json.dumps(spec.as_dict()))
    created = open_table(out, meta_path, csv_path, meta, "batch", lambda old, now: (same(old), same(now)))
    done = _read_done(csv_path, spec)
    todo = [r for r in spec.rows if r.row not in done]
    append_rows(
        out,
        created,
        csv_path,
        spec.columns,
        _map(spec, todo, workers, scheduler),
        len(spec.rows),
        len(todo),
        "batch",
        progress,
    )
    # all done: the table's order, and the outcome counts in the description
    rows = read_batch(csv_path)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=spec.columns, lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    write_file_atomic(csv_path, buf.getvalue().encode(), "batch results")
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
    described = {**meta, "outcomes": dict(sorted(counts.items()))}
    write_file_atomic(meta_path, (json.dumps(described, indent=2) + "\n").encode(), "batch description")
    return csv_path
