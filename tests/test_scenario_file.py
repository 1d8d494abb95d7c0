"""A run folder's scenario.toml loads back as the run's scenario and repeats the run."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, Variability, load_scenario, simulate
from pushrecovery.errors import PushRecoveryError
from pushrecovery.io.config_file import OutputConfig
from pushrecovery.io.scenario_file import comment_lines, scenario_toml, toml_value
from pushrecovery.params import default_params


def _roundtrip(tmp_path, scenario, output=None):
    path = tmp_path / "scenario.toml"
    path.write_text(scenario_toml(scenario, output, "a header\nof two lines"), encoding="utf-8")
    return load_scenario(path)


@pytest.mark.parametrize(
    "scenario",
    [
        Scenario(),
        Scenario(
            body=BodyConfig(1.83, 81.5, friction=0.6, leg_contact=False),
            push=PushConfig(impulse=25.0, duration=0.55, angle=37.5, profile="half-sine", point_height=1.2),
            sim=SimConfig(duration=3.0, stop_after_rest=1.0, tick_means=False),
        ),
        Scenario(
            push=PushConfig(force=90.0, duration=0.7, angle=0.0, profile="power-sine", exponent=2.7, body="pelvis"),
            variability=Variability(seed=7, velocity_noise=0.01, torque_noise=0.05),
            controller="recovery",
        ),
        Scenario(
            push=PushConfig(force=60.0), controller="standing", params=default_params().from_vector([0.7], ("T",))
        ),
    ],
)
def test_the_file_loads_back_as_the_scenario(tmp_path, scenario):
    output = OutputConfig(video=False, fps=24.0, width=320, height=240)
    loaded, out = _roundtrip(tmp_path, scenario, output)
    assert loaded == scenario and out == output


def test_a_force_file_is_written_as_an_absolute_path(tmp_path, monkeypatch):
    (tmp_path / "f.csv").write_text("0\n50\n100\n50\n0\n")
    monkeypatch.chdir(tmp_path)
    scenario = Scenario(push=PushConfig(profile="file", file="f.csv", sample_rate=10.0))
    sub = tmp_path / "run"
    sub.mkdir()
    loaded, _ = _roundtrip(sub, scenario)
    assert loaded.push.file == str(tmp_path / "f.csv")
    assert loaded.push.sample_rate == 10.0 and loaded.push.duration is None


def test_the_run_folder_repeats_the_run_to_the_last_bit(tmp_path, character):
    scenario = Scenario(push=PushConfig(force=np.float64(120.0), duration=0.4, angle=45), sim=SimConfig(duration=2.5))
    first = simulate(scenario, character=character)
    folder = first.save(tmp_path / "run", {"video": False, "plots": False})
    text = (folder / "scenario.toml").read_text(encoding="utf-8")
    assert text.startswith("# the scenario of this run, written by pushrecovery")
    again, output = load_scenario(folder / "scenario.toml")
    assert again == scenario and output == OutputConfig(video=False, plots=False)
    second = simulate(again, character=character)
    assert np.array_equal(first.recording.qpos, second.recording.qpos)
    assert first.summary == second.summary


def test_strings_and_numbers_are_written_as_toml_reads_them():
    for s in ["plain", 'a "quoted" \\ path', "tab\there", "line\nbreak\r", "del\x7f", "ünïcode ✓ 😀"]:
        assert tomllib.loads(f"v = {toml_value(s)}")["v"] == s
    for x in [0.1, 1e-05, 123456789.123, -2.5e300, 5e-324, 3, True, False]:
        assert tomllib.loads(f"v = {toml_value(x)}")["v"] == x
    with pytest.raises(PushRecoveryError, match="must be finite"):
        toml_value(float("nan"))
    with pytest.raises(PushRecoveryError, match="cannot write"):
        toml_value(None)
    # a header's control characters cannot stand in a TOML comment: spaces
    assert tomllib.loads("\n".join(comment_lines("a\x00b\x1bc\nd")) + "\n") == {}


def test_the_header_command_is_quoted_for_the_shell(tmp_path, character):
    import shlex

    r = simulate(Scenario(sim=SimConfig(duration=0.3)), character=character)
    folder = r.save(tmp_path / "my run", {"video": False, "plots": False})
    line = (folder / "scenario.toml").read_text(encoding="utf-8").splitlines()[1]
    words = shlex.split(line.lstrip("# "))
    assert words[:3] == ["pushrecovery", "simulate", "--config"] and words[3] == str(folder / "scenario.toml")


def test_a_force_file_name_that_is_not_utf8_is_refused_before_the_run():
    with pytest.raises(PushRecoveryError, match="its name is not valid UTF-8"):
        PushConfig(profile="file", file="bad\udcff.csv")
