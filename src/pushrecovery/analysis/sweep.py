"""Balance map (paper Fig. 9): one simulation per (push force, push duration) cell.

The grid runs in parallel worker processes; each worker compiles the character once and
reuses the model for all its cells. Rows are appended to ``sweep.csv`` as they finish,
so an interrupted sweep resumes where it stopped: cells already in the file are not
recomputed. A cell's run stops as a validation trial's does: once the body has been at
rest for 1 s (its CoM settled within 1 cm), or 0.5 s after a fall. ``sweep.json`` records the sweep's definition; resuming with another
definition is an error that names what differs (``angle 90 there, 0 now``).

(We measured the alternative, MuJoCo 4's ``mujoco.batch``: it steps the physics of all
cells on a C thread pool, but this controller is Python code per simulation, run
serially under the GIL, so processes scale better here; see BENCHMARKS.md.)
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import functools
import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pushrecovery.body.model import BodyConfig
from pushrecovery.errors import (
    PushRecoveryError,
    check_choice,
    check_finite,
    check_instance,
    check_int,
    check_range,
    check_real,
    short_repr,
)
from pushrecovery.io.run_folder import folder_path
from pushrecovery.params import ModelParams, default_params
from pushrecovery.sim.config import SimConfig
from pushrecovery.sim.pool import worker_characters
from pushrecovery.sim.variability import Variability, check_repeats

COLUMNS = (
    "force_N",
    "duration_s",
    "seed",
    "angle_deg",
    "impulse_Ns",
    "outcome",
    "n_steps",
    "final_displacement_m",
    "peak_com_speed_m_s",
    "time_to_rest_s",
    "first_step_onset_s",
    "step_kinds",
)


#: most values one axis of a sweep may have (a larger grid is a typo, not a study)
MAX_RANGE_VALUES = 10_000
#: most runs a sweep may have: forces x durations x repeats (the most rows of a batch table)
MAX_RUNS = 1_000_000


def _each_once(vals, what: str) -> None:
    """The one-line error ``what`` V is given twice, for the least value V that is."""
    twice = sorted(v for v, k in collections.Counter(vals).items() if k > 1)
    if twice:
        raise PushRecoveryError(f"{what} {twice[0]:g} is given twice; give each value once")


def parse_range(text: str, name: str) -> list[float]:
    """'start:stop:step' (inclusive of stop) or 'a,b,c' -> values (at most MAX_RANGE_VALUES)."""
    try:
        if ":" in text:
            a, b, c = (float(x) for x in text.split(":"))
            if not all(math.isfinite(v) for v in (a, b, c)) or c <= 0 or b < a:
                raise ValueError
            n = int(math.floor((b - a) / c + 1e-9)) + 1
            if n > MAX_RANGE_VALUES:
                raise PushRecoveryError(
                    f"{name} {text!r} has {n if n < 10**12 else f'{float(n):.3g}'} values: at most {MAX_RANGE_VALUES} "
                    "(a larger step, or a shorter range)"
                )
            return [round(a + i * c, 10) for i in range(n)]
        items = text.split(",")
        if len(items) > 1 and not all(x.strip() for x in items):
            raise PushRecoveryError(f"{name} {text!r} has an empty item: give comma-separated numbers, each once")
        vals = [float(x) for x in items if x.strip()]
        if not vals or not all(math.isfinite(v) for v in vals):
            raise ValueError
        if len(vals) > MAX_RANGE_VALUES:
            raise PushRecoveryError(f"{name} has {len(vals)} values: at most {MAX_RANGE_VALUES}")
        _each_once(vals, f"{name} {text!r}:")
        return vals
    except PushRecoveryError:
        raise
    except OverflowError:  # a step so small the count is infinite
        raise PushRecoveryError(
            f"{name} {text!r} has more than {MAX_RANGE_VALUES} values: at most {MAX_RANGE_VALUES} "
            "(a larger step, or a shorter range)"
        ) from None
    except ValueError:
        raise PushRecoveryError(
            f"{name} {text!r} is not a range: give start:stop:step with step > 0 and stop >= start, "
            "or a comma-separated list of numbers"
        ) from None


@dataclass(frozen=True)
class SweepSpec:
    """The grid and everything fixed across it."""

    forces: tuple[float, ...]  # peak forces [N]
    durations: tuple[float, ...]  # push durations [s]
    angle: float = 90.0  # [deg]
    profile: str = "triangle"
    body: BodyConfig = field(default_factory=BodyConfig)
    params: ModelParams = field(default_factory=default_params)  # the shipped set, as a Scenario's
    start: float = 1.0  # push onset [s]
    settle_after: float = 3.0  # simulated time after the push ends [s]
    variability: Variability = field(default_factory=Variability)  # noise; repeat r uses seed + r
    repeats: int = 1  # runs per cell (with noise: the outcome's probabilities)

    def __post_init__(self) -> None:
        check_instance("sweep body", self.body, BodyConfig)
        check_instance("sweep params", self.params, ModelParams)
        check_instance("sweep variability", self.variability, Variability)
        for name in ("forces", "durations"):
            v = getattr(self, name)
            if isinstance(v, str | bytes) or not hasattr(v, "__iter__"):
                raise PushRecoveryError(f"sweep {name} must be a sequence of numbers, got {short_repr(v)}")
            # any sequence (a list, a numpy array) is kept as a tuple of floats: hashable, frozen
            object.__setattr__(self, name, tuple(float(check_real(f"sweep {name[:-1]}", x)) for x in v))
        check_repeats(self.repeats, self.variability)
        check_finite("sweep angle", check_real("sweep angle", self.angle))
        check_choice("sweep profile", self.profile, ("rectangle", "triangle", "half-sine", "power-sine"))
        check_range("sweep settle_after", check_real("sweep settle_after", self.settle_after), 0.0, 600.0, unit="s")
        check_range("sweep start", check_real("sweep start", self.start), None, 600.0, unit="s")
        settle = SimConfig().settle
        if self.start < settle:
            raise PushRecoveryError(
                f"sweep start {self.start:g} s is inside the settle phase: must be at least {settle:g} s"
            )
        for f in self.forces:
            check_range("sweep force", f, 0.0, 5000.0, unit="N")
        for d in self.durations:
            check_range("sweep duration", d, 0.0, 60.0, unit="s", lo_open=True)
        if not self.forces or not self.durations:
            raise PushRecoveryError("a sweep needs at least one force and one duration")
        _each_once(self.forces, "sweep force")
        _each_once(self.durations, "sweep duration")
        n = len(self.forces) * len(self.durations) * self.repeats
        if n > MAX_RUNS:
            raise PushRecoveryError(
                f"the sweep has {len(self.forces)} forces x {len(self.durations)} durations x {self.repeats} "
                f"repeat(s) = {n} runs: at most {MAX_RUNS} (a coarser grid, or fewer repeats)"
            )

    def cells(self) -> list[tuple[float, float, int]]:
        """(force, duration, seed) of every run."""
        s0 = self.variability.seed
        return [(f, d, s0 + r) for d in self.durations for f in self.forces for r in range(self.repeats)]

    def as_dict(self) -> dict:
        return {
            "forces": list(self.forces),
            "durations": list(self.durations),
            "angle": self.angle,
            "profile": self.profile,
            "body": dataclasses.asdict(self.body),
            "params": dataclasses.asdict(self.params),
            "start": self.start,
            "settle_after": self.settle_after,
            "variability": dataclasses.asdict(self.variability),
            "repeats": self.repeats,
        }


#: most cells in one worker task: a task's cells with the same run length and seed
#: share their quiet standing before the push; more would leave a worker idle at the end
GROUP_CELLS = 8


def _sim_of(spec: SweepSpec, duration: float):
    """The loop settings of a cell whose push lasts ``duration`` [s]: the validation's
    stopping rules (1 s at rest, settled within 1 cm, or 0.5 s after a fall ends the
    run; neither changes its outcome, steps or final displacement), and no per-step
    means of the torques and ground forces (a row reads neither; the same simulation)."""
    from pushrecovery.sim.config import SimConfig

    return SimConfig(
        duration=max(5.0, spec.start + duration + spec.settle_after),
        stop_after_rest=1.0,
        after_fall=0.5,
        tick_means=False,
    )


def _run_cell(spec: SweepSpec, force: float, duration: float, seed: int) -> dict:
    """Simulate one run of a cell (in a worker; the character is built once per worker)."""
    return _run_cells(spec, [(force, duration, seed)])[0]


def _run_cells(spec: SweepSpec, cells: list[tuple[float, float, int]]) -> list[dict]:
    """The rows of ``cells`` (force, duration, seed), in order: the same to the last bit
    as :func:`_run_cell` of each, sharing the quiet standing before the push
    (:func:`pushrecovery.api.simulate_many`)."""
    from pushrecovery.api import Scenario, simulate_many
    from pushrecovery.push.push import PushConfig

    scens = [
        Scenario(
            body=spec.body,
            push=PushConfig(force=force, duration=duration, angle=spec.angle, profile=spec.profile, start=spec.start),
            sim=_sim_of(spec, duration),
            params=spec.params,
            variability=dataclasses.replace(spec.variability, seed=seed),
        )
        for force, duration, seed in cells
    ]
    rows = []
    for (force, duration, seed), r in zip(cells, simulate_many(scens, characters=worker_characters()), strict=True):
        s = r.summary
        rows.append(
            {
                "force_N": force,
                "duration_s": duration,
                "seed": seed,
                "angle_deg": spec.angle,
                "impulse_Ns": s["push_impulse_applied_Ns"],
                "outcome": s["outcome"],
                "n_steps": s["n_steps"],
                "final_displacement_m": s["final_com_displacement_m"],
                "peak_com_speed_m_s": s["peak_com_speed_m_s"],
                "time_to_rest_s": "" if s["time_to_rest_s"] is None else s["time_to_rest_s"],
                "first_step_onset_s": "" if s["first_step_onset_s"] is None else s["first_step_onset_s"],
                "step_kinds": " ".join(s.get("step_kinds", [])),
            }
        )
    return rows


def _groups(spec: SweepSpec, cells: list[tuple[float, float, int]]) -> list[list[tuple[float, float, int]]]:
    """``cells`` in tasks of at most GROUP_CELLS with one run length and seed each."""
    by_key: dict[tuple, list] = {}
    for c in cells:
        by_key.setdefault((_sim_of(spec, c[1]).duration, c[2]), []).append(c)
    return [g[j : j + GROUP_CELLS] for g in by_key.values() for j in range(0, len(g), GROUP_CELLS)]


def _read_done(
    csv_path: Path, cells: Iterable[tuple[float, float, int]] | None = None
) -> dict[tuple[float, float, int], tuple[int, dict]]:
    """The rows of ``csv_path`` (1-based data row, cells) by their (force, duration, seed).

    A row whose cell cannot be read (a missing, non-numeric or non-finite force or
    duration, a seed that is not an integer) or, with ``cells`` (the sweep's grid), is not
    one of ``cells`` is an error naming the file and the row (1-based data row): the CSV
    does not belong to this sweep, and resuming would keep its rows beside the sweep's.
    """
    done: dict[tuple[float, float, int], tuple[int, dict]] = {}
    if not csv_path.exists():
        return done
    grid = None if cells is None else set(cells)
    with csv_path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        # rows are appended under the file's header with this version's columns: any
        # other header (another table, or columns in another order) would mix them
        if reader.fieldnames is not None and list(reader.fieldnames) != list(COLUMNS):
            shown = ",".join(reader.fieldnames)
            raise PushRecoveryError(
                f"{csv_path}: its header ({shown[:80]!r}) is not a sweep's ({','.join(COLUMNS[:4])},...): the file does "
                "not belong to this sweep; remove it to start over, or use another --out folder"
            )
        for i, row in enumerate(reader, start=1):
            try:
                key = (float(row["force_N"]), float(row["duration_s"]), int(row["seed"]))
                if not (math.isfinite(key[0]) and math.isfinite(key[1])):
                    raise ValueError
            except (KeyError, TypeError, ValueError):
                cell = ", ".join(f"{k}={row.get(k)!r}" for k in COLUMNS[:3])
                raise PushRecoveryError(
                    f"{csv_path}: row {i} ({cell}) is not a sweep cell (force_N and duration_s finite numbers, "
                    "seed an integer): the file does not belong to this sweep; remove the row, or the file to "
                    "start over"
                ) from None
            if grid is not None and key not in grid:
                raise PushRecoveryError(
                    f"{csv_path}: row {i} (force {key[0]:g} N, duration {key[1]:g} s, seed {key[2]}) is not a cell "
                    "of this sweep: the file does not belong to this sweep; remove the row, or use another --out "
                    "folder"
                )
            done[key] = (i, row)
    return done


def run_sweep(spec: SweepSpec, out: str | os.PathLike, workers: int = 1, progress: bool = True, scheduler=None) -> Path:
    """Run (or resume) the sweep into folder ``out``; return the CSV path. The cells run
    in ``workers`` local processes, or on the dask cluster ``scheduler`` (an address such
    as ``"tcp://host:8786"`` or a :class:`distributed.Client`)."""
    check_instance("run_sweep's spec", spec, SweepSpec)
    workers = check_int(f"workers = {workers!r}", workers, 1)
    out = folder_path(out, "run_sweep")
    from pushrecovery.io.resumable import append_rows, open_table

    meta_path, csv_path = out / "sweep.json", out / "sweep.csv"
    created = open_table(
        out, meta_path, csv_path, spec.as_dict(), "sweep", lambda old, now: (_older_fields_filled(old, now), now)
    )
    done = _read_done(csv_path, spec.cells())
    todo = [c for c in spec.cells() if c not in done]
    append_rows(
        out,
        created,
        csv_path,
        COLUMNS,
        _map(spec, todo, workers, scheduler),
        len(spec.cells()),
        len(todo),
        "sweep",
        progress,
    )
    return csv_path


def _older_fields_filled(old: dict, meta: dict) -> dict:
    """``old`` (a sweep.json) with the fields that a later version added to ``body``,
    ``params`` and ``variability`` filled in, where this sweep has them at their defaults
    (which reproduce the older behaviour): such a sweep resumes its older folder."""
    defaults = {"body": BodyConfig(), "params": ModelParams(), "variability": Variability()}
    old = json.loads(json.dumps(old))
    for part, default in defaults.items():
        if not isinstance(old.get(part), dict) or not isinstance(meta.get(part), dict):
            continue
        for k, v in meta[part].items():
            if k not in old[part] and v == getattr(default, k, object()):
                old[part][k] = v
    return old


def _map(spec: SweepSpec, cells: list[tuple[float, float, int]], workers: int, scheduler=None) -> Iterable[dict]:
    from pushrecovery.sim.pool import map_groups

    return map_groups(functools.partial(_run_cells, spec), _groups(spec, cells), workers, scheduler)


def read_sweep(csv_path: Path) -> list[dict]:
    """Rows of a sweep CSV as dicts (numbers parsed); a row that cannot be read is an
    error naming the file and the row."""
    rows = []
    for i, row in _read_done(csv_path).values():
        try:
            parsed = {k: (float(v) if k not in ("outcome", "step_kinds") and v != "" else v) for k, v in row.items()}
            if parsed["outcome"] not in OUTCOME_COLORS:
                raise ValueError
        except (KeyError, TypeError, ValueError):
            raise PushRecoveryError(
                f"{csv_path}: row {i} is not a sweep result (numbers, and an outcome of "
                f"{', '.join(OUTCOME_COLORS)}): {short_repr(row)}; remove the row, or the file to start over"
            ) from None
        rows.append(parsed)
    return rows


#: cell colours by outcome, from the Okabe-Ito palette: told apart with any colour vision
OUTCOME_COLORS = {"stood": "#56b4e9", "stepped": "#f0e442", "fell": "#d55e00", "diverged": "#000000"}


def outcome_probabilities(rows: list[dict]) -> dict[tuple[float, float], dict[str, float]]:
    """Per (force, duration) cell: the fraction of its runs with each outcome, and ``n``."""
    cells: dict[tuple[float, float], list[str]] = {}
    for r in rows:
        cells.setdefault((r["force_N"], r["duration_s"]), []).append(r["outcome"])
    return {
        k: {**{o: v.count(o) / len(v) for o in OUTCOME_COLORS}, "n": float(len(v))} for k, v in sorted(cells.items())
    }


def plot_balance_map(csv_path: Path, png: Path, title: str = "") -> None:
    """Heatmap of outcomes over force x duration, cells labelled with the step count.

    With several runs per cell (noise, ``repeats``): the probability of a step or a fall
    as the colour, and in each cell the percentages of runs that stepped / fell.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    rows = read_sweep(csv_path)
    forces = sorted({r["force_N"] for r in rows})
    durs = sorted({r["duration_s"] for r in rows})
    probs = outcome_probabilities(rows)
    if any(p["n"] > 1 for p in probs.values()):
        _plot_probability_map(probs, forces, durs, png, title)
        return
    order = list(OUTCOME_COLORS)
    grid = np.full((len(durs), len(forces)), np.nan)
    steps = np.zeros_like(grid)
    moving = np.zeros(grid.shape, bool)  # stepped but not at rest by the end of the run
    for r in rows:
        i, j = durs.index(r["duration_s"]), forces.index(r["force_N"])
        grid[i, j] = order.index(r["outcome"])
        # the steps the controller planned (a foot lift it did not plan, "passive", is not one)
        kinds = str(r.get("step_kinds", "")).split()
        steps[i, j] = sum(k != "passive" for k in kinds) if kinds else r["n_steps"]
        # (a sweep.csv of an older version has no time_to_rest_s: unknown, not moving)
        moving[i, j] = r["outcome"] == "stepped" and r.get("time_to_rest_s", 0.0) == ""
    # at least room for the title, the legend and the axis labels, however small the grid
    size = (max(6.0, 1.0 + 0.55 * len(forces)), max(3.2, 1.2 + 0.45 * len(durs)))
    fig, ax = plt.subplots(figsize=size, constrained_layout=True)
    ax.imshow(
        grid,
        origin="lower",
        cmap=ListedColormap(list(OUTCOME_COLORS.values())),
        vmin=-0.5,
        vmax=len(order) - 0.5,
        aspect="auto",
    )
    for i in range(len(durs)):
        for j in range(len(forces)):
            if not np.isnan(grid[i, j]) and order[int(grid[i, j])] == "stepped":
                label = f"{int(steps[i, j])}{'*' if moving[i, j] else ''}"
                ax.text(j, i, label, ha="center", va="center", fontsize=7)
    _grid_axes(ax, forces, durs)
    if moving.any():
        title = f"{title}\n* still moving at the end of the run" if title else "* still moving at the end of the run"
    ax.legend(
        handles=[Patch(color=c, label=k) for k, c in OUTCOME_COLORS.items()],
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=8,
        title="outcome (planned steps)",
    )
    ax.set_title(title, fontsize=9)
    _save_figure(fig, png)


def _grid_axes(ax, forces: list, durs: list) -> None:
    """Ticks and labels of a force × duration map (the force as requested)."""
    ax.set_xticks(range(len(forces)), [f"{f:g}" for f in forces], rotation=90 if len(forces) > 8 else 0, fontsize=8)
    ax.set_yticks(range(len(durs)), [f"{d:g}" for d in durs], fontsize=8)
    ax.set_xlabel("requested peak push force [N] (applied: × a_PUSH)")
    ax.set_ylabel("push duration [s]")


def _save_figure(fig, png: Path) -> None:
    """Save and close ``fig``: the PNG appears whole or not at all."""
    import matplotlib.pyplot as plt

    from pushrecovery.io.run_folder import save_figure

    try:
        save_figure(fig, png, dpi=120)
    finally:
        plt.close(fig)


def _plot_probability_map(probs: dict, forces: list, durs: list, png: Path, title: str) -> None:
    """Colour: the probability that a push is not stood (a step or a fall); text: the
    percentages of runs that stepped and recovered / fell; hatching: cells where runs
    fell (a fall and a step share the colour scale, so the falls are marked apart)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    moved = np.full((len(durs), len(forces)), np.nan)
    any_fall = False
    size = (max(6.5, 1.6 + 0.6 * len(forces)), max(3.4, 1.2 + 0.45 * len(durs)))
    fig, ax = plt.subplots(figsize=size, constrained_layout=True)
    for (f, d), p in probs.items():
        i, j = durs.index(d), forces.index(f)
        fell = p["fell"] + p["diverged"]
        moved[i, j] = p["stepped"] + fell
        colour = "white" if moved[i, j] > 0.6 else "black"
        ax.text(j, i, f"{100 * p['stepped']:.0f}/{100 * fell:.0f}", ha="center", va="center", fontsize=7, color=colour)
        if fell > 0:  # a cell where some run fell: hatched in a colour off the red scale
            hatch = "xxx" if fell >= 0.5 else "///"
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1.0, 1.0, fill=False, ec="tab:cyan", lw=1.5, hatch=hatch))
            any_fall = True
    im = ax.imshow(moved, origin="lower", cmap="YlOrRd", vmin=0.0, vmax=1.0, aspect="auto")
    fig.colorbar(im, ax=ax, label="probability of a step or a fall")
    _grid_axes(ax, forces, durs)
    n = int(max(p["n"] for p in probs.values()))
    outlined = "\nhatched: some runs fell (/// under half of them, xxx half or more)" if any_fall else ""
    ax.set_title(f"{title}\n% of {n} runs per cell that stepped and recovered / fell{outlined}", fontsize=9)
    _save_figure(fig, png)
