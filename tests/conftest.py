"""Shared fixtures: one compiled default character per session, and a run helper."""

from __future__ import annotations

import os
from contextlib import redirect_stderr, redirect_stdout
from io import StringIO
from pathlib import Path

import pytest

from pushrecovery import BodyConfig, PushConfig, Scenario, SimConfig, simulate
from pushrecovery.body.character import make_character

#: the shared push-trial data (``$PUSHRECOVERY_DATA`` or ``../shared/data/push-trials``)
DATA = Path(os.environ.get("PUSHRECOVERY_DATA", Path(__file__).resolve().parents[1].parent / "shared/data/push-trials"))


def need_series() -> Path:
    """The data folder with its table and CoM / force series; skips the test without them."""
    if not all((DATA / f).is_file() for f in ("trials.csv", "trial_com.csv", "trial_force.csv")):
        pytest.skip(f"the push-trial data with its CoM and force series ({DATA}) is absent: set PUSHRECOVERY_DATA")
    return DATA


@pytest.fixture(scope="session")
def character():
    """The default 1.70 m / 70 kg character (do not modify its model)."""
    return make_character(BodyConfig(1.70, 70.0))


def run(height=1.70, mass=70.0, sim_duration=5.0, character=None, **push):
    """Simulate a scenario; ``push`` keywords go to PushConfig (none: quiet standing)."""
    scen = Scenario(
        body=BodyConfig(height, mass),
        push=PushConfig(**push) if push else None,
        sim=SimConfig(duration=sim_duration),
    )
    return simulate(scen, character=character)


def run_cli(argv: list) -> tuple[int, str, str]:
    """Run the CLI's ``main(argv)`` in-process; return (status, stdout, stderr).

    argparse's own errors leave through ``SystemExit``; its code is the status.
    """
    from pushrecovery.cli import main

    out, err = StringIO(), StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code if isinstance(exc.code, int) else 1
    return rc, out.getvalue(), err.getvalue()
