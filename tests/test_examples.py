"""The example files the README's commands name exist, are the README's, and load."""

from __future__ import annotations

import re
from pathlib import Path

from pushrecovery import load_scenario
from pushrecovery.analysis.batch import batch_spec

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _without_comment_header(text: str) -> str:
    lines = text.splitlines(keepends=True)
    while lines and lines[0].startswith("#"):
        lines.pop(0)
    return "".join(lines)


def test_the_example_scenario_is_the_readmes_toml_block():
    blocks = re.findall(r"```toml\n(.*?)```", README, re.S)
    assert len(blocks) == 1
    assert _without_comment_header((ROOT / "examples" / "scenario.toml").read_text(encoding="utf-8")) == blocks[0]


def test_the_example_scenario_loads_as_the_readme_describes_it():
    scenario, output = load_scenario(ROOT / "examples" / "scenario.toml")
    assert (scenario.body.height, scenario.body.mass) == (1.80, 82.0)
    p = scenario.push
    assert (p.impulse, p.force, p.duration, p.angle, p.profile) == (30.0, None, 0.6, 45.0, "half-sine")
    assert (output.video, output.plots, output.fps, output.width, output.height) == (True, True, 30, 640, 480)


def test_the_example_pushes_table_reads():
    spec = batch_spec(ROOT / "examples" / "pushes.csv")
    assert [r.cells["id"] for r in spec.rows] == [
        "low-from-behind",
        "high-from-behind",
        "high-from-the-side",
        "tall-oblique",
        "standing",
    ]
    assert spec.rows[-1].push is None  # no force, no impulse: the body stands
    assert spec.rows[3].push.impulse == 35.0 and spec.rows[3].body.height == 1.90


def test_the_readme_runs_the_example_files():
    for path in ("examples/scenario.toml", "examples/pushes.csv"):
        assert path in README
    assert "--config scenario.toml" not in README and "--pushes pushes.csv" not in README
