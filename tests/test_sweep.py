"""Balance-map sweep: parsing, parallel run, resume without recomputation, heatmap."""

from __future__ import annotations

import csv
import dataclasses
import re

import pytest

from pushrecovery.analysis.sweep import (
    SweepSpec,
    outcome_probabilities,
    parse_range,
    plot_balance_map,
    read_sweep,
    run_sweep,
)
from pushrecovery.cli import main
from pushrecovery.errors import PushRecoveryError
from pushrecovery.sim.variability import Variability


def test_parse_range():
    assert parse_range("0:300:20", "f") == [float(x) for x in range(0, 301, 20)]
    assert len(parse_range("0.2:2.0:0.2", "d")) == 10
    assert parse_range("10,20.5", "f") == [10.0, 20.5]
    for bad in ("1:0:1", "0:1:0", "a:b:c", "", "nan:1:1"):
        with pytest.raises(PushRecoveryError):
            parse_range(bad, "--forces")


SPEC = SweepSpec(forces=(0.0, 60.0), durations=(0.2, 0.3), angle=90.0)


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_sweep_runs_in_parallel_and_resumes(tmp_path):
    out = tmp_path / "map"
    run_sweep(SPEC, out, workers=2, progress=False)
    full = {(r["force_N"], r["duration_s"]): r for r in _rows(out / "sweep.csv")}
    assert len(full) == 4
    assert all(r["outcome"] == "stood" for r in full.values())  # small pushes
    # interrupt: keep the header and the first row, mark that row so a recomputation shows
    lines = (out / "sweep.csv").read_text().splitlines()
    first = lines[1].split(",")
    first[lines[0].split(",").index("peak_com_speed_m_s")] = "999"
    (out / "sweep.csv").write_text("\n".join([lines[0], ",".join(first)]) + "\n")
    run_sweep(SPEC, out, workers=1, progress=False)
    rows = _rows(out / "sweep.csv")
    assert len(rows) == 4
    assert rows[0]["peak_com_speed_m_s"] == "999"  # not recomputed
    for r in rows[1:]:  # recomputed: identical to the first run (deterministic)
        assert r == full[(r["force_N"], r["duration_s"])]
    plot_balance_map(out / "sweep.csv", out / "map.png")
    assert (out / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(read_sweep(out / "sweep.csv")) == 4


def test_resume_with_another_sweep_is_refused(tmp_path, capsys):
    """The refusal names the first keys that differ, with the folder's value and this
    sweep's (nested keys with dots, long lists shortened), and how to go on."""
    out = tmp_path / "map"
    run_sweep(SweepSpec(forces=(0.0,), durations=(0.2,)), out, workers=1, progress=False)
    before = sorted((p.name, p.read_bytes()) for p in out.iterdir())
    fix = "; remove the folder or give another --out"
    cases = {
        "forces [0] there, [10] now" + fix: SweepSpec(forces=(10.0,), durations=(0.2,)),
        "angle 90 there, 0 now" + fix: SweepSpec(forces=(0.0,), durations=(0.2,), angle=0.0),
        "body.mass 70 there, 80 now; params.step_delay": SweepSpec(
            forces=(0.0,),
            durations=(0.2,),
            body=dataclasses.replace(SweepSpec((0.0,), (0.2,)).body, mass=80.0),
            params=dataclasses.replace(SPEC.params, step_delay=0.1),
        ),
        "forces [0] there, [0, 10, ..., 200] (21 values) now; durations [0.2] there, [0.2, 0.3] now" + fix: SweepSpec(
            forces=tuple(10.0 * i for i in range(21)), durations=(0.2, 0.3)
        ),
    }
    for what, spec in cases.items():
        with pytest.raises(PushRecoveryError) as e:
            run_sweep(spec, out, workers=1, progress=False)
        assert str(e.value).startswith(f"{out} holds a different sweep ({out / 'sweep.json'}): {what}"), str(e.value)
    assert sorted((p.name, p.read_bytes()) for p in out.iterdir()) == before  # nothing written
    # the CLI (whose default parameters are SweepSpec's, the shipped set): the same one line, exit 2
    rc = main(
        [
            "sweep",
            "--forces",
            "0",
            "--durations",
            "0.2",
            "--angle",
            "45",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1, err
    assert (
        err
        == f"pushrecovery: error: {out} holds a different sweep ({out / 'sweep.json'}): angle 90 there, 45 now{fix}\n"
    )


def test_differences_name_the_keys_compactly():
    """The refusals' account of what differs: dotted keys, whole floats without .0, a long
    list shortened, or followed to its first differing item when only items differ."""
    from pushrecovery.errors import differences

    forces = [10.0 * i for i in range(21)]
    assert differences({"angle": 90.0, "body": {"mass": 70.0}}, {"angle": 0.0, "body": {"mass": 70.5}}) == (
        "angle 90 there, 0 now; body.mass 70 there, 70.5 now"
    )
    assert differences({"forces": forces}, {"forces": forces[:11]}) == (
        "forces [0, 10, ..., 200] (21 values) there, [0, 10, ..., 100] (11 values) now"
    )
    moved = forces[:5] + [55.0] + forces[6:]
    assert differences({"forces": forces}, {"forces": moved}) == "forces[5] 50 there, 55 now"
    assert differences({"forces": forces}, {"forces": [f + 1 for f in forces]}) == (
        "forces[0] 0 there, 1 now (21 of 21 items differ)"
    )
    assert differences({"a": 1, "b": 2, "c": 3}, {"a": 2, "b": 3, "c": 4, "d": "x"}) == (
        "a 1 there, 2 now; b 2 there, 3 now; and 2 more"
    )
    assert differences({"p": {}}, {"p": {"step_delay": 0.1}}) == "p.step_delay absent there, 0.1 now"
    assert differences({"a": [1.0]}, {"a": [1]}) == ""


def test_cli_sweep(tmp_path, capsys):
    out = tmp_path / "cli"
    rc = main(["sweep", "--forces", "0:40:40", "--durations", "0.2", "--workers", "2", "--out", str(out), "--quiet"])
    assert rc == 0
    assert (out / "balance_map.png").exists() and len(_rows(out / "sweep.csv")) == 2
    rc = main(["sweep", "--forces", "40:0:10", "--durations", "0.2", "--out", str(tmp_path / "x")])
    assert rc == 2
    assert "is not a range" in capsys.readouterr().err


def test_repeats_with_noise_give_outcome_probabilities_and_resume_per_seed(tmp_path):
    """The low-intensity median push (no step without noise) with perceived-velocity noise:
    each seed is a run of its own, reproducible, resumed without recomputation."""
    spec = SweepSpec(
        forces=(58.0,), durations=(0.58,), variability=Variability(seed=10, velocity_noise=0.03), repeats=4
    )
    out = tmp_path / "noisy"
    run_sweep(spec, out, workers=2, progress=False)
    rows = _rows(out / "sweep.csv")
    assert sorted(int(r["seed"]) for r in rows) == [10, 11, 12, 13]
    assert len({r["peak_com_speed_m_s"] for r in rows}) == 4  # each seed a run of its own
    p = outcome_probabilities(read_sweep(out / "sweep.csv"))[(58.0, 0.58)]
    assert p["n"] == 4 and sum(p[o] for o in ("stood", "stepped", "fell", "diverged")) == pytest.approx(1.0)
    lines = (out / "sweep.csv").read_text().splitlines()
    (out / "sweep.csv").write_text("\n".join(lines[:3]) + "\n")  # two runs lost
    run_sweep(spec, out, workers=1, progress=False)
    again = {r["seed"]: r for r in _rows(out / "sweep.csv")}
    assert len(again) == 4 and all(again[r["seed"]] == r for r in rows)
    plot_balance_map(out / "sweep.csv", out / "map.png")
    assert (out / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_repeats_without_noise_are_refused():
    with pytest.raises(PushRecoveryError, match="without noise would repeat identical runs"):
        SweepSpec(forces=(0.0,), durations=(0.2,), repeats=3)
    with pytest.raises(PushRecoveryError, match="repeats = 0"):
        SweepSpec(forces=(0.0,), durations=(0.2,), repeats=0)


def test_a_row_torn_by_an_interrupted_write_is_run_again(tmp_path):
    """A process killed (or a disk filled) in the middle of a row leaves it without its
    line end: the resumed sweep cuts it and runs that cell again."""
    out = tmp_path / "map"
    run_sweep(SPEC, out, workers=1, progress=False)
    full = (out / "sweep.csv").read_text()
    lines = full.splitlines()
    (out / "sweep.csv").write_text("\n".join(lines[:3]) + "\n" + lines[3][:25])  # row 3 torn
    run_sweep(SPEC, out, workers=1, progress=False)
    assert sorted((out / "sweep.csv").read_text().splitlines()) == sorted(lines)


def test_a_disk_that_fills_during_the_sweep_keeps_the_rows_written(tmp_path, monkeypatch):
    import errno

    import pushrecovery.analysis.sweep as sweep

    out = tmp_path / "map"
    real = sweep._map

    def map_then_full_disk(spec, cells, workers, scheduler=None):
        it = real(spec, cells, workers, scheduler)
        yield next(it)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(sweep, "_map", map_then_full_disk)
    with pytest.raises(PushRecoveryError, match="No space left on device; the rows written so far are kept"):
        run_sweep(SPEC, out, workers=1, progress=False)
    assert len(_rows(out / "sweep.csv")) == 1
    monkeypatch.setattr(sweep, "_map", real)
    run_sweep(SPEC, out, workers=1, progress=False)  # resumes
    assert len(_rows(out / "sweep.csv")) == 4


def test_rows_whose_sweep_description_is_gone_are_not_taken_for_another_sweep(tmp_path):
    """A sweep's rows without its sweep.json (removed by hand) say nothing of the angle or
    body they were run with: a new sweep into that folder refuses them, not reuses them."""
    out = tmp_path / "map"
    run_sweep(SweepSpec(forces=(0.0,), durations=(0.2,), angle=0.0), out, workers=1, progress=False)
    rows = (out / "sweep.csv").read_text()
    (out / "sweep.json").unlink()
    with pytest.raises(PushRecoveryError, match="sweep.csv has rows but sweep.json beside it is missing"):
        run_sweep(SweepSpec(forces=(0.0,), durations=(0.2,), angle=90.0), out, workers=1, progress=False)
    assert (out / "sweep.csv").read_text() == rows and not (out / "sweep.json").exists()


def test_a_damaged_sweep_description_is_named(tmp_path):
    out = tmp_path / "map"
    out.mkdir()
    (out / "sweep.json").write_text("")  # e.g. a write that failed before this version
    with pytest.raises(PushRecoveryError, match="sweep.json is not a sweep description"):
        run_sweep(SPEC, out, workers=1, progress=False)


@pytest.mark.parametrize("text", ["[1, 2]", '"x"'])
def test_a_sweep_description_that_is_not_an_object_is_named(tmp_path, text):
    out = tmp_path / "map"
    out.mkdir()
    (out / "sweep.json").write_text(text)
    with pytest.raises(PushRecoveryError, match="sweep.json is not a sweep description"):
        run_sweep(SPEC, out, workers=1, progress=False)


@pytest.mark.parametrize("header", ["a,b,c", "seed,force_N,duration_s"])
def test_a_sweep_csv_of_another_kind_is_refused_before_any_cell_runs(tmp_path, monkeypatch, header):
    """A sweep.csv with a foreign header, or the sweep's columns in another order, is not
    appended to (that mixed two tables)."""
    from pushrecovery.analysis import sweep

    out = tmp_path / "map"
    out.mkdir()
    (out / "sweep.csv").write_text(header + "\n")
    monkeypatch.setattr(sweep, "_map", lambda *a, **k: pytest.fail("a cell was simulated"))
    with pytest.raises(PushRecoveryError, match=rf"sweep.csv: its header \('{header}'\) is not a sweep's"):
        run_sweep(SPEC, out, workers=1, progress=False)
    assert (out / "sweep.csv").read_text() == header + "\n"


@pytest.mark.parametrize("kind", ["dangling", "loop", "long"])
def test_an_output_folder_that_cannot_be_made_is_a_one_line_error(tmp_path, kind):
    if kind == "dangling":
        out = tmp_path / "d"
        out.symlink_to(tmp_path / "nowhere")
    elif kind == "loop":
        out = tmp_path / "l1"
        out.symlink_to(tmp_path / "l2")
        (tmp_path / "l2").symlink_to(out)
    else:
        out = tmp_path / ("a" * 300)
    with pytest.raises(PushRecoveryError, match="output folder"):
        run_sweep(SPEC, out, workers=1, progress=False)


def test_a_value_listed_twice_is_refused():
    with pytest.raises(PushRecoveryError, match=r"--forces '10,20,10': 10 is given twice"):
        parse_range("10,20,10", "--forces")


@pytest.mark.parametrize("text", ["100,,200", "100,200,", ",100"])
def test_a_list_with_an_empty_item_is_refused(text):
    """An empty item is a typo (a value left out), not something to drop silently."""
    with pytest.raises(PushRecoveryError, match=r"has an empty item"):
        parse_range(text, "--forces")


def test_a_huge_range_is_refused_before_it_is_built():
    """0:1e9:1 would be a billion-value list before any check (memory, then a range
    error); it is refused from its count alone."""
    with pytest.raises(PushRecoveryError, match=r"--forces '0:1e9:1' has 1000000001 values: at most 10000"):
        parse_range("0:1e9:1", "--forces")
    assert len(parse_range("0:9999:1", "--forces")) == 10_000


@pytest.mark.parametrize("angle", ["inf", "nan"])
def test_a_non_finite_sweep_angle_writes_nothing(tmp_path, capsys, angle):
    out = tmp_path / "s"
    rc = main(["sweep", "--forces", "50", "--durations", "0.2", "--angle", angle, "--out", str(out), "--quiet"])
    assert rc == 2
    assert "sweep angle must be a finite number" in capsys.readouterr().err
    assert not out.exists()


def test_a_sweep_csv_that_is_a_folder_is_a_one_line_error(tmp_path):
    out = tmp_path / "map"
    (out / "sweep.csv").mkdir(parents=True)
    with pytest.raises(PushRecoveryError, match="sweep.csv is not a file"):
        run_sweep(SPEC, out, workers=1, progress=False)


@pytest.mark.parametrize(
    "column,value,message",
    [
        ("force_N", "75.0", r"row 2 \(force 75 N, duration 0.2 s, seed 0\) is not a cell of this sweep"),
        ("force_N", "nan", r"row 2 \(force_N='nan', duration_s='0.2', seed='0'\) is not a sweep cell"),
        ("seed", "x", r"row 2 \(force_N='60.0', duration_s='0.2', seed='x'\) is not a sweep cell"),
    ],
)
def test_resuming_with_a_row_off_the_grid_is_a_one_line_error(tmp_path, column, value, message):
    """A row that is not a cell of this sweep (edited, or from another sweep) would stay in
    the CSV and the plot beside the sweep's own: resuming names the file and the row, and
    leaves the file as it was."""
    out = tmp_path / "map"
    run_sweep(SPEC, out, workers=1, progress=False)
    lines = (out / "sweep.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[2].split(",")
    assert row[header.index("force_N")] == "60.0"  # row 2: the 60 N cell of the first duration
    row[header.index(column)] = value
    edited = "\n".join([*lines[:2], ",".join(row), *lines[3:]]) + "\n"
    (out / "sweep.csv").write_text(edited)
    with pytest.raises(PushRecoveryError, match=message) as exc:
        run_sweep(SPEC, out, workers=1, progress=False)
    assert "sweep.csv: row 2" in str(exc.value) and "does not belong to this sweep" in str(exc.value)
    assert len(str(exc.value).splitlines()) == 1
    assert (out / "sweep.csv").read_text() == edited


def test_a_row_off_the_grid_is_an_error_on_the_command_line_too(tmp_path, capsys):
    out = tmp_path / "cli"
    argv = ["sweep", "--forces", "0,40", "--durations", "0.2", "--workers", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    path = out / "sweep.csv"
    path.write_text(path.read_text().replace("\n40.0,", "\n75.0,"))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "row 2 (force 75 N, duration 0.2 s, seed 0) is not a cell of this sweep" in err


def test_a_sweep_row_with_an_unknown_outcome_is_named_when_plotted(tmp_path):
    out = tmp_path / "map"
    run_sweep(SPEC, out, workers=1, progress=False)
    path = out / "sweep.csv"
    path.write_text(path.read_text().replace(",stood,", ",wobbled,", 1))
    with pytest.raises(PushRecoveryError, match=r"sweep.csv: row 1 is not a sweep result"):
        plot_balance_map(path, out / "map.png")


def test_a_sweep_folder_of_a_version_without_a_new_parameter_resumes(tmp_path):
    """sweep.json of an older version lacks the parameters added since; where this sweep
    has them at their defaults (the older behaviour) it is the same sweep."""
    import json

    out = tmp_path / "map"
    run_sweep(SPEC, out, workers=1, progress=False)
    meta = json.loads((out / "sweep.json").read_text())
    del meta["params"]["step_delay"]
    (out / "sweep.json").write_text(json.dumps(meta))
    run_sweep(SPEC, out, workers=1, progress=False)  # resumes: nothing to run, no error
    changed = SweepSpec(SPEC.forces, SPEC.durations, params=dataclasses.replace(SPEC.params, step_delay=0.1))
    with pytest.raises(
        PushRecoveryError, match=r"holds a different sweep \(.*\): params.step_delay absent there, 0.1 now;"
    ):
        run_sweep(changed, out, workers=1, progress=False)


def test_a_step_too_small_to_count_is_a_one_line_error():
    # the count overflows: too many values (the step is > 0, so not "not a range")
    with pytest.raises(PushRecoveryError, match="has more than 10000 values: at most 10000"):
        parse_range("0:5000:1e-320", "--forces")
    with pytest.raises(PushRecoveryError, match=r"has 1e\+300 values"):
        parse_range("0:1:1e-300", "--forces")


@pytest.mark.parametrize(
    "kw,fragment",
    [
        (dict(forces=("100",), durations=(0.3,)), "sweep force must be a number, got '100'"),
        (dict(forces="60", durations=(0.3,)), "sweep forces must be a sequence of numbers"),
        (dict(forces=100, durations=(0.3,)), "sweep forces must be a sequence of numbers"),
        (dict(forces=(True,), durations=(0.3,)), "sweep force must be a number, got True"),
        (dict(forces=(100.0,), durations=(0.3,), angle="90"), "sweep angle must be a number"),
        (dict(forces=(100.0,), durations=(0.3,), profile="file"), "unknown sweep profile 'file'"),
        (dict(forces=(100.0,), durations=(0.3,), start=0.1), "sweep start 0.1 s is inside the settle phase"),
        (dict(forces=(100.0,), durations=(0.3,), settle_after=float("nan")), "sweep settle_after must be a finite"),
        (dict(forces=(100.0,), durations=(0.3,), settle_after=-10.0), "sweep settle_after = -10.0 s is out of range"),
        (dict(forces=(100.0, 100.0), durations=(0.3,)), "sweep force 100 is given twice"),
        (dict(forces=(100.0,), durations=(0.3,), body="x"), "sweep body must be a BodyConfig"),
        (dict(forces=(100.0,), durations=(0.3,), variability=None), "sweep variability must be a Variability"),
    ],
)
def test_a_sweep_spec_checks_its_fields(kw, fragment):
    with pytest.raises(PushRecoveryError, match=re.escape(fragment)):
        SweepSpec(**kw)


def test_a_sweep_spec_takes_any_sequence_and_run_sweep_a_str_folder(tmp_path):
    import numpy as np

    spec = SweepSpec(np.array([20.0]), [0.2], settle_after=0.5)
    assert spec.forces == (20.0,) and spec.durations == (0.2,)
    assert hash(spec) == hash(SweepSpec([20.0], (0.2,), settle_after=0.5))  # hashable, by value
    for workers in ("1", 1.5, 0, True):
        with pytest.raises(PushRecoveryError, match="workers = .*: must be an integer >= 1"):
            run_sweep(spec, str(tmp_path / "s"), workers=workers, progress=False)
    with pytest.raises(PushRecoveryError, match="output folder must be a path"):
        run_sweep(spec, 5, progress=False)
    assert run_sweep(spec, str(tmp_path / "s"), workers=1, progress=False) == tmp_path / "s" / "sweep.csv"
