"""Write a run folder atomically: everything, or nothing.

Files: ``summary.json``, ``trajectory.csv`` (see :mod:`pushrecovery.io.trajectory`),
``model.xml`` (the generated MJCF, gains included), ``plot.png`` (CoM position, velocity
and push force over time) and ``video.mp4``. They are written into a hidden temporary
folder beside the target and moved into place only when all succeeded, so a failure
leaves no half-written output.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

from pushrecovery.errors import PushRecoveryError

RUN_FILES = ("summary.json", "trajectory.csv", "model.xml", "plot.png", "video.mp4")


def check_writable(out: Path) -> None:
    """Fail early, with one line, if ``out`` cannot be created or written."""
    if out.exists() and not out.is_dir():
        raise PushRecoveryError(f"output folder {str(out)!r} exists and is not a folder")
    parent = out if out.exists() else _first_existing_parent(out)
    if not parent.is_dir():
        raise PushRecoveryError(f"output folder {str(out)!r} cannot be created: {str(parent)!r} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PushRecoveryError(f"output folder {str(out)!r} is not writable (no write permission on {str(parent)!r})")


def _first_existing_parent(p: Path) -> Path:
    p = p.absolute()
    while not p.exists():
        p = p.parent
    return p


def write_run(result, out: Path, output, progress: bool = False) -> Path:
    """Write the run folder for ``result`` (an :class:`pushrecovery.api.Result`)."""
    from pushrecovery.body.model import model_xml
    from pushrecovery.control.pd import actuator_gains
    from pushrecovery.io.trajectory import write_trajectory

    check_writable(out)
    created = not out.exists()
    ok = False
    try:
        out.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".partial-", dir=out))
    except OSError as exc:
        raise PushRecoveryError(f"output folder {str(out)!r} cannot be written: {exc.strerror or exc}") from None
    try:
        (tmp / "summary.json").write_text(json.dumps(_jsonable(result.summary), indent=2) + "\n")
        write_trajectory(result.recording, tmp / "trajectory.csv")
        kp, kd = actuator_gains(result.character.model)
        (tmp / "model.xml").write_text(model_xml(result.character.body, result.character.physics, kp, kd))
        if output.plots:
            from pushrecovery.viz.plots import plot_run

            plot_run(result, tmp / "plot.png")
        if output.video:
            from pushrecovery.viz.video import balance_overlay, render_video

            decorate = balance_overlay(result.character, result.recording) if result.recording.extras else None
            render_video(
                result.character,
                result.recording,
                tmp / "video.mp4",
                push=result.push,
                fps=output.fps,
                width=output.width,
                height=output.height,
                progress=progress,
                decorate=decorate,
            )
        for name in os.listdir(tmp):
            os.replace(tmp / name, out / name)
        ok = True
    except OSError as exc:
        raise PushRecoveryError(f"output folder {str(out)!r} cannot be written: {exc.strerror or exc}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        if created and not ok:
            shutil.rmtree(out, ignore_errors=True)
    return out


def _jsonable(x):
    import numpy as np

    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return x
