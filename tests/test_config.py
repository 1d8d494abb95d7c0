"""Scenario TOML files: strict keys and types, one-line errors, overrides, same runs as flags."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import pytest

from conftest import run_cli
from pushrecovery import BodyConfig, PushConfig, PushRecoveryError, SimConfig, load_scenario, simulate

FAST = ["--sim-duration", "2", "--start", "1", "--duration", "0.3", "--force", "40"]

FAST_TOML = """\
[body]
height = 1.70
mass = 70.0

[push]
force = 40.0
duration = 0.3
start = 1.0

[sim]
duration = 2.0
"""


def listing(root: Path) -> set[str]:
    return {str(Path(d, n).relative_to(root)) for d, ds, fs in os.walk(root) for n in ds + fs}


def assert_user_error(root: Path, argv: list, *fragments: str) -> str:
    """``argv`` fails with status 2, one ``pushrecovery: error:`` line, no files written."""
    before = listing(root)
    rc, out, err = run_cli(argv)
    assert rc == 2, f"exit status {rc}, stderr {err!r}"
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, f"stderr is not one line: {err!r}"
    line = err.rstrip("\n")
    assert line.startswith("pushrecovery: error:"), line
    for frag in fragments:
        assert frag in line, f"{frag!r} not in {line!r}"
    assert out == ""
    assert listing(root) == before, "the failed command created files"
    return line


def write(tmp_path: Path, text: str, name: str = "scenario.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# --------------------------------------------------------------------------- bad files


def test_unknown_top_level_table(tmp_path):
    cfg = write(tmp_path, FAST_TOML + "\n[bogus]\nx = 1\n")
    assert_user_error(
        tmp_path,
        ["simulate", "--config", cfg, "--out", tmp_path / "out"],
        "unknown key 'bogus'",
        str(cfg),
        "known keys are body, push, sim, physics, output, params, variability, controller",
    )


def test_unknown_top_level_key(tmp_path):
    cfg = write(tmp_path, "hieght = 1.8\n" + FAST_TOML)
    assert_user_error(tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], "'hieght'", "body")


def test_unknown_key_in_push(tmp_path):
    cfg = write(tmp_path, FAST_TOML.replace("[push]\n", "[push]\nforse = 40.0\n"))
    line = assert_user_error(
        tmp_path,
        ["simulate", "--config", cfg, "--out", tmp_path / "out"],
        "unknown key 'forse'",
        "[push]",
        str(cfg),
        "known keys are",
    )
    for known in ("force", "impulse", "duration", "angle", "start", "profile"):
        assert known in line.split("known keys are", 1)[1]


@pytest.mark.parametrize("table", ["body", "sim", "physics", "output"])
def test_unknown_key_in_other_tables(tmp_path, table):
    if f"[{table}]" in FAST_TOML:
        text = FAST_TOML.replace(f"[{table}]\n", f"[{table}]\nbogus = 1\n")
    else:
        text = FAST_TOML + f"\n[{table}]\nbogus = 1\n"
    cfg = write(tmp_path, text)
    assert_user_error(
        tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], "'bogus'", f"[{table}]", "known keys"
    )


def test_table_that_is_not_a_table(tmp_path):
    cfg = write(tmp_path, "body = 3\n")
    assert_user_error(tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], "[body]", "table", "3")


@pytest.mark.parametrize(
    ("replace", "fragments"),
    [
        (("height = 1.70", 'height = "tall"'), ["height", "[body]", "must be a number", "'tall'"]),
        (("height = 1.70", "height = true"), ["height", "must be a number", "True"]),
        (("force = 40.0", 'force = "40"'), ["force", "[push]", "must be a number", "'40'"]),
        (("start = 1.0", "start = 1.0\nprofile = 3"), ["profile", "must be a string", "3"]),
        (("mass = 70.0", "mass = 70.0\nleg_contact = 1"), ["leg_contact", "true or false", "1"]),
    ],
    ids=["height-string", "height-bool", "force-string", "profile-number", "bool-as-int"],
)
def test_wrong_type(tmp_path, replace, fragments):
    cfg = write(tmp_path, FAST_TOML.replace(*replace))
    assert_user_error(tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], str(cfg), *fragments)


@pytest.mark.parametrize(
    "text",
    ["[body\nheight = 1.8\n", "[body]\nheight = \n", "[body]\nheight = 1.8\nheight = 1.9\n"],
    ids=["unclosed-table", "missing-value", "duplicate-key"],
)
def test_invalid_toml(tmp_path, text):
    cfg = write(tmp_path, text)
    assert_user_error(
        tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], str(cfg), "not valid TOML", "line"
    )


def test_missing_config_file(tmp_path):
    cfg = tmp_path / "nope.toml"
    assert_user_error(
        tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], "cannot read config file", str(cfg)
    )


def test_missing_parameter_file_is_called_one(tmp_path):
    par = tmp_path / "nope.toml"
    assert_user_error(
        tmp_path,
        ["simulate", "--params", par, "--out", tmp_path / "out"],
        "cannot read parameter file",
        str(par),
        "'uncalibrated'",
    )


def test_bad_value_in_file_names_it(tmp_path):
    cfg = write(tmp_path, FAST_TOML.replace("height = 1.70", "height = 2.5"))
    assert_user_error(tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], "height", "2.5", "2.1")


def test_nan_in_file(tmp_path):
    cfg = write(tmp_path, FAST_TOML.replace("force = 40.0", "force = nan"))
    assert_user_error(tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], "push force", "finite")


def test_load_scenario_raises_the_package_error(tmp_path):
    cfg = write(tmp_path, "[push]\nbogus = 1\n")
    with pytest.raises(PushRecoveryError, match="unknown key 'bogus'"):
        load_scenario(cfg)


# --------------------------------------------------------------------------- overrides


def test_overrides_win_over_the_file(tmp_path):
    cfg = write(tmp_path, FAST_TOML.replace("height = 1.70", "height = 1.80"))
    scenario, output = load_scenario(
        cfg,
        {
            "body": {"height": 1.75, "mass": None},
            "push": {"force": 55.0, "angle": 0.0, "start": None},
            "sim": {"duration": 3.0},
            "output": {"video": False},
        },
    )
    assert scenario.body == BodyConfig(height=1.75, mass=70.0)  # mass: None override keeps the file's
    assert scenario.push == PushConfig(force=55.0, duration=0.3, start=1.0, angle=0.0)
    assert scenario.sim == SimConfig(duration=3.0)
    assert output.video is False and output.plots is True


def test_file_values_are_used_without_overrides(tmp_path):
    cfg = write(tmp_path, FAST_TOML + "\n[output]\nvideo = false\nfps = 25.0\n")
    scenario, output = load_scenario(cfg)
    assert scenario.body == BodyConfig(1.70, 70.0)
    assert scenario.push == PushConfig(force=40.0, duration=0.3, start=1.0)
    assert scenario.sim.duration == 2.0
    assert (output.video, output.fps) == (False, 25.0)


def test_no_push_table_is_quiet_standing(tmp_path):
    cfg = write(tmp_path, "[sim]\nduration = 2.0\n")
    scenario, _ = load_scenario(cfg, {"push": {"force": None, "start": None}})
    assert scenario.push is None


def test_impulse_gives_the_requested_impulse(character):
    # what `--impulse 12 --duration 0.4 --profile triangle` passes to the library
    overrides = {
        "push": {"force": None, "impulse": 12.0, "duration": 0.4, "profile": "triangle"},
        "sim": {"duration": 2.0},
    }
    scenario, _ = load_scenario(None, overrides)
    assert scenario.push.impulse == 12.0 and scenario.push.force is None
    result = simulate(scenario, character=character)
    s = result.summary
    gain = scenario.params.a_PUSH  # the model's push gain (calibrated: 1.03) scales every push
    assert s["push_impulse_requested_Ns"] == pytest.approx(gain * 12.0, rel=1e-9)
    assert s["push_impulse_applied_Ns"] == pytest.approx(gain * 12.0, rel=1e-9)
    assert s["push_peak_force_N"] == pytest.approx(gain * 12.0 / (0.4 * 0.5), rel=1e-12)


def test_cli_impulse_replaces_a_file_force(tmp_path):
    cfg = write(tmp_path, FAST_TOML)
    target = tmp_path / "out"
    rc, _, err = run_cli(
        ["simulate", "--config", cfg, "--impulse", "6", "--no-video", "--no-plots", "--quiet", "--out", target]
    )
    assert rc == 0, err
    s = json.loads((target / "summary.json").read_text())
    gain = s["inputs"]["params"]["a_PUSH"]
    assert s["push_impulse_applied_Ns"] == pytest.approx(gain * 6.0, rel=1e-9)


# --------------------------------------------------------------------------- file == flags


def test_config_file_gives_the_same_run_as_flags(tmp_path):
    cfg = write(tmp_path, FAST_TOML)
    by_file, by_flags = tmp_path / "file", tmp_path / "flags"
    common = ["--no-video", "--no-plots", "--quiet"]
    rc, _, err = run_cli(["simulate", "--config", cfg, *common, "--out", by_file])
    assert rc == 0, err
    rc, _, err = run_cli(["simulate", "--height", "1.70", "--mass", "70", *FAST, *common, "--out", by_flags])
    assert rc == 0, err
    a = json.loads((by_file / "summary.json").read_text())
    b = json.loads((by_flags / "summary.json").read_text())
    assert a["inputs"] == b["inputs"]
    assert a == b
    assert (by_file / "trajectory.csv").read_bytes() == (by_flags / "trajectory.csv").read_bytes()


def test_a_config_without_params_uses_the_package_defaults(tmp_path):
    from pushrecovery.api import load_scenario
    from pushrecovery.params import default_params

    f = tmp_path / "s.toml"
    f.write_text("[params]\nT = 0.6\n")
    scenario, _ = load_scenario(f)
    assert scenario.params == dataclasses.replace(default_params(), T=0.6)
    assert load_scenario(None)[0].params == default_params()


# --------------------------------------------------------------------------- paths in a scenario file


def test_force_file_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch, character):
    from pushrecovery.push.push import resolve_push

    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "only_here.csv").write_text("0\n30\n60\n30\n0\n")
    write(sub, '[push]\nprofile = "file"\nfile = "only_here.csv"\n[sim]\nduration = 2.0\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    scenario, _ = load_scenario(sub / "scenario.toml")
    assert Path(scenario.push.file) == sub / "only_here.csv"
    assert resolve_push(scenario.push, character).peak == 60.0
    # the same from a relative config path
    monkeypatch.chdir(tmp_path)
    scenario, _ = load_scenario("sub/scenario.toml")
    assert Path(scenario.push.file) == Path("sub/only_here.csv")
    # a file given as an override (--force-file) stays relative to the current directory
    scenario, _ = load_scenario("sub/scenario.toml", {"push": {"file": "mine.csv"}})
    assert scenario.push.file == "mine.csv"
    # an absolute path is kept
    absolute = str(tmp_path / "abs.csv")
    write(sub, f'[push]\nprofile = "file"\nfile = "{absolute}"\n', "abs.toml")
    assert load_scenario(sub / "abs.toml")[0].push.file == absolute


def test_file_profile_in_a_scenario_file_lasts_the_file(tmp_path, character):
    from pushrecovery.push.push import resolve_push

    (tmp_path / "f.csv").write_text("\n".join(["0", *["50"] * 199]) + "\n")  # 200 samples: 0.995 s at 200 Hz
    cfg = write(tmp_path, '[push]\nprofile = "file"\nfile = "f.csv"\n')
    scenario, _ = load_scenario(cfg)
    assert scenario.push.duration is None
    assert resolve_push(scenario.push, character).duration == pytest.approx(199 / 200)


def test_config_file_that_is_not_text(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_bytes(b"\xff\xfe[push]\n")
    assert_user_error(tmp_path, ["simulate", "--config", cfg, "--out", tmp_path / "out"], str(cfg), "UTF-8")


def test_a_byte_order_mark_is_read_past(tmp_path):
    """Some editors start UTF-8 files with a byte-order mark; TOML itself has none."""
    from pushrecovery.io.config_file import read_toml

    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf[push]\nforce = 20.0\n")
    assert read_toml(p) == {"push": {"force": 20.0}}


@pytest.mark.parametrize(
    "kw,fragment",
    [
        ({"height": 1088}, "between 64 and 1072"),  # the offscreen framebuffer is 1920 x 1080
        ({"width": 1936}, "between 64 and 1920"),
        ({"width": 640.0}, "whole number of pixels"),
    ],
)
def test_video_sizes_beyond_the_framebuffer_are_refused(kw, fragment):
    from pushrecovery.errors import PushRecoveryError
    from pushrecovery.io.config_file import OutputConfig

    with pytest.raises(PushRecoveryError, match=fragment):
        OutputConfig(**kw)
    assert OutputConfig(width=1920, height=1072).height == 1072


@pytest.mark.parametrize(
    ("table", "flag", "fragments"),
    [
        ("[sim]\nduration = -3\n", ["--sim-duration", "1.5"], ("[sim] of", "duration = -3")),
        ('[output]\nvideo = "yes"\n', ["--no-video"], ("video in [output] of", "'yes'")),
    ],
)
def test_a_bad_value_in_the_file_is_an_error_even_when_a_flag_replaces_it(tmp_path, table, flag, fragments):
    """The file is checked as written: a flag over a bad value does not make the file good."""
    cfg = tmp_path / "bad.toml"
    cfg.write_text(table)
    argv = ["simulate", "--config", cfg, *flag, "--no-video", "--out", tmp_path / "out"]
    assert_user_error(tmp_path, argv, str(cfg), *fragments)


def test_a_file_value_valid_with_the_flags_beside_it_passes(tmp_path):
    """The file's check takes the flags for the keys the file leaves out: a mass that is
    valid at the --height given (BMI 45 at 2.0 m; 62 at the default 1.70 m) is accepted."""
    cfg = tmp_path / "heavy.toml"
    cfg.write_text("[body]\nmass = 180\n")
    scenario, _ = load_scenario(cfg, {"body": {"height": 2.0}})
    assert (scenario.body.height, scenario.body.mass) == (2.0, 180.0)
