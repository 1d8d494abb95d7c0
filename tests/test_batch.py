"""``pushrecovery batch``: a table of pushes in, one simulated outcome per row out."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import run_cli
from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, simulate
from pushrecovery.analysis.batch import INPUT_COLUMNS, RESULT_COLUMNS, batch_spec, read_pushes, run_batch
from pushrecovery.errors import PushRecoveryError

# two bodies, short pushes (quick runs); row 2 gives its push as an impulse
BIG_IMPULSE = 28.0
TABLE = f"id,height,mass,force,duration,angle,impulse\nsmall,1.70,70,40,0.3,90,\nbig,1.60,55,,0.5,0,{BIG_IMPULSE:g}\n"


def _table(tmp_path, text=TABLE, name="pushes.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _batch_table(tmp_path):
    return _table(tmp_path)


def test_each_row_is_the_simulation_of_its_push(tmp_path):
    table = _batch_table(tmp_path)
    rc, out, err = run_cli(["batch", "--pushes", table, "--workers", "1", "--out", tmp_path / "b"])
    assert rc == 0, err
    assert "2 pushes:" in out
    rows = _rows(tmp_path / "b" / "batch.csv")
    assert [r["row"] for r in rows] == ["1", "2"] and [r["id"] for r in rows] == ["small", "big"]
    assert list(rows[0]) == ["row", "id", "height", "mass", "force", "duration", "angle", "impulse", *RESULT_COLUMNS]
    pushes = [
        PushConfig(force=40.0, duration=0.3, angle=90.0),
        PushConfig(impulse=BIG_IMPULSE, duration=0.5, angle=0.0),
    ]
    bodies = [BodyConfig(1.70, 70.0), BodyConfig(1.60, 55.0)]
    for row, body, push in zip(rows, bodies, pushes, strict=True):
        sim = SimConfig(duration=5.0, stop_after_rest=1.0, after_fall=0.5, tick_means=False)
        s = simulate(Scenario(body=body, push=push, sim=sim)).summary
        assert row["outcome"] == s["outcome"] and int(row["n_steps"]) == s["n_steps"]
        assert float(row["final_displacement_m"]) == s["final_com_displacement_m"]  # the same run, to the bit
        assert float(row["impulse_Ns"]) == pytest.approx(s["push_impulse_applied_Ns"])
    meta = json.loads((tmp_path / "b" / "batch.json").read_text())
    assert meta["rows"] == 2 and sum(meta["outcomes"].values()) == 2


def test_an_interrupted_batch_resumes_to_the_same_file(tmp_path):
    table = _batch_table(tmp_path)
    assert run_cli(["batch", "--pushes", table, "--workers", "1", "--out", tmp_path / "a", "--quiet"])[0] == 0
    whole = (tmp_path / "a" / "batch.csv").read_text()
    # as if stopped after the first row, with the second half-written
    lines = whole.splitlines(keepends=True)
    (tmp_path / "a" / "batch.csv").write_text("".join(lines[:2]) + lines[2][:15])
    assert run_cli(["batch", "--pushes", table, "--workers", "1", "--out", tmp_path / "a", "--quiet"])[0] == 0
    assert (tmp_path / "a" / "batch.csv").read_text() == whole


def test_another_table_in_the_same_folder_is_an_error(tmp_path):
    table = _batch_table(tmp_path)
    assert run_cli(["batch", "--pushes", table, "--workers", "1", "--out", tmp_path / "a", "--quiet"])[0] == 0
    other = _table(tmp_path, TABLE.replace("40,0.3", "45,0.3"), "other.csv")
    rc, _, err = run_cli(["batch", "--pushes", other, "--out", tmp_path / "a", "--quiet"])
    assert rc == 2 and err.count("\n") == 1 and "holds a different batch" in err and "pushes_sha256" in err, err


@pytest.mark.parametrize(
    "text,fragment",
    [
        ("", "the file is empty"),
        ("height;mass\n1.7;70\n", "separated by ';'"),
        ("height,weight\n1.7,70\n", "unknown column 'weight'; the columns are id, height"),
        ("height,height\n1.7,1.8\n", "column 'height' appears twice"),
        ("height,mass\n", "a header but no rows"),
        ("height,mass\n1.7\n", "row 1 (line 2): 1 cells under a header of 2 columns"),
        ("height,force\n1.7,lots\n", "row 1 (line 2), column force: 'lots' is not a number"),
        ("height,force\n1.7,nan\n", "row 1 (line 2), column force: 'nan' must be a finite number"),
        ("height,force\n1.7,80\n3.0,80\n", "row 2 (line 3): height = 3.0 m is out of range"),
        ("force,impulse\n80,20\n", "row 1 (line 2): give force or impulse, not both"),
        ("force,profile\n80,square\n", "row 1 (line 2): unknown profile 'square'"),
        ("force,duration\n80,-0.2\n", "row 1 (line 2): push duration = -0.2 s is out of range"),
        ("force,seed\n80,1.5\n", "row 1 (line 2), column seed: '1.5' is not an integer"),
        ("force,seed\n80,\n80,3\n", "row 2 (line 3), column seed: a seed without noise changes nothing"),
        ("force,angle\n80,90\n,45\n", "row 2 (line 3): column 'angle' given without a force or impulse"),
        ("height,duration\n1.7,0.5\n", "row 1 (line 2): column 'duration' given without a force or impulse"),
        # found before the run too, though only a model or the run's clock can tell
        ("force,push_body\n80,thorax\n80,nose\n", "row 2 (line 3): unknown body 'nose': allowed are pelvis"),
        ("force,start\n80,1\n80,0.2\n", "row 2 (line 3): push start 0.2 s is inside the settle phase"),
        ("force,push_height\n80,1.3\n80,5\n", "row 2 (line 3): push point height 5 m is outside the thorax"),
        # blank lines are skipped: the data row counts rows, the line counts lines
        ("force\n80\n\n\n80\nlots\n", "row 3 (line 6), column force: 'lots' is not a number"),
    ],
)
def test_malformed_tables_are_one_line_errors_and_write_nothing(tmp_path, text, fragment):
    table = _table(tmp_path, text)
    rc, out, err = run_cli(["batch", "--pushes", table, "--out", tmp_path / "o", "--quiet"])
    assert rc == 2 and out == "" and err.count("\n") == 1 and fragment in err, err
    assert str(table) in err
    assert not (tmp_path / "o").exists()


def test_a_missing_table_is_a_one_line_error(tmp_path):
    rc, _, err = run_cli(["batch", "--pushes", tmp_path / "none.csv", "--out", tmp_path / "o", "--quiet"])
    assert rc == 2 and err.count("\n") == 1 and "cannot read pushes table" in err, err


def test_columns_left_out_take_simulates_defaults(tmp_path):
    rows, header, _ = read_pushes(_table(tmp_path, "force\n80\n"))
    assert header == ["force"] and rows[0].body == BodyConfig() and rows[0].push == PushConfig(force=80.0)
    assert set(header) <= set(INPUT_COLUMNS)
    with pytest.raises(PushRecoveryError, match="sim duration = -1"):
        batch_spec(_table(tmp_path, "force\n80\n"), sim_duration=-1.0)
    # a --sim-duration that ends the runs before a row's push is that row's error
    with pytest.raises(
        PushRecoveryError, match=r"row 2 \(line 3\): push start 1\.5 s is at or after the end of the run \(1\.2 s\)"
    ):
        batch_spec(_table(tmp_path, "force,start\n80,0.6\n80,1.5\n"), sim_duration=1.2)


def test_a_row_without_a_push_is_the_body_standing(tmp_path):
    """No force or impulse (and no other push cell) is ``simulate``'s default, no push:
    the body stands and takes no push impulse; a pushed row beside it is unaffected."""
    rows, _, _ = read_pushes(_table(tmp_path, "height,force\n1.6,\n1.7,60\n"))
    assert rows[0].push is None and rows[1].push == PushConfig(force=60.0)
    table = _table(tmp_path, "height,force,angle\n1.6,,\n1.7,60,90\n")
    rc, _, err = run_cli(["batch", "--pushes", table, "--workers", "1", "--out", tmp_path / "s", "--quiet"])
    assert rc == 0, err
    still, pushed = _rows(tmp_path / "s" / "batch.csv")
    assert still["outcome"] == "stood" and float(still["impulse_Ns"]) == 0.0
    assert float(still["peak_com_speed_m_s"]) < 0.05  # quiet standing
    assert float(pushed["impulse_Ns"]) > 10.0


def test_a_seed_per_row_gives_that_rows_noise(tmp_path):
    """With noise, a row's seed is its own: the same push with two seeds differs, and a
    row seeded as the run's seed is the run without a seed column."""
    table = _table(tmp_path, "force,duration,seed\n60,0.6,7\n60,0.6,8\n60,0.6,\n")
    noise = ["--velocity-noise", "0.02", "--seed", "7"]
    assert run_cli(["batch", "--pushes", table, *noise, "--workers", "1", "--out", tmp_path / "n", "--quiet"])[0] == 0
    a, b, c = _rows(tmp_path / "n" / "batch.csv")
    assert a["peak_com_speed_m_s"] != b["peak_com_speed_m_s"]
    assert {k: a[k] for k in RESULT_COLUMNS} == {k: c[k] for k in RESULT_COLUMNS}


def test_a_table_named_as_the_batchs_own_output_is_refused(tmp_path):
    (tmp_path / "o").mkdir()
    table = _table(tmp_path / "o", "force\n80\n", "batch.csv")
    rc, _, err = run_cli(["batch", "--pushes", table, "--out", tmp_path / "o", "--quiet"])
    assert rc == 2 and err.count("\n") == 1 and "is the batch's own batch.csv" in err, err
    assert table.read_text() == "force\n80\n"


def test_the_api_defaults_to_the_shipped_parameters(tmp_path):
    """batch_spec and SweepSpec without parameters run the shipped set, as a Scenario
    and the CLI do (not the calibration's starting values)."""
    from pushrecovery.analysis.sweep import SweepSpec
    from pushrecovery.params import default_params, uncalibrated_params

    assert default_params() != uncalibrated_params()
    assert batch_spec(_table(tmp_path, "force\n80\n")).params == default_params()
    assert SweepSpec(forces=(0.0,), durations=(0.2,)).params == default_params()


def test_batch_spec_and_run_batch_check_their_arguments(tmp_path):
    table = _table(tmp_path, "force,duration\n20,0.2\n")
    for kw, fragment in (
        (dict(sim_duration="5"), "sim duration must be a number"),
        (dict(params="x"), "batch params must be a ModelParams"),
        (dict(variability={"velocity_noise": 0.1}), "batch variability must be a Variability"),
    ):
        with pytest.raises(PushRecoveryError, match=fragment):
            batch_spec(table, **kw)
    with pytest.raises(PushRecoveryError, match="needs the path of a pushes table"):
        batch_spec(None)
    spec = batch_spec(table)
    with pytest.raises(PushRecoveryError, match=r"workers = '1': must be an integer >= 1"):
        run_batch(spec, str(tmp_path / "b"), workers="1", progress=False)
    with pytest.raises(PushRecoveryError, match="run_batch's spec must be a BatchSpec"):
        run_batch("pushes.csv", str(tmp_path / "b"), progress=False)
    assert run_batch(spec, str(tmp_path / "b"), workers=1, progress=False) == tmp_path / "b" / "batch.csv"
