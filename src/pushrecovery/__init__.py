"""pushrecovery: physical simulation of human balance recovery after a push.

Quick start::

    from pushrecovery import BodyConfig, PushConfig, Scenario, simulate
    result = simulate(Scenario(body=BodyConfig(height=1.70, mass=70.0),
                               push=PushConfig(force=120, duration=0.4, angle=90)))
    print(result.summary["outcome"])
    result.save("runs/example")
"""

from __future__ import annotations

import os as _os


def _pick_gl_backend() -> None:
    # MuJoCo chooses its offscreen GL backend from MUJOCO_GL when it is imported, so the
    # choice must be made before the first ``import mujoco``. EGL (Mesa's llvmpipe works
    # without a GPU) is preferred, OSMesa is the fallback.
    if "MUJOCO_GL" in _os.environ:
        return
    import ctypes.util

    if ctypes.util.find_library("EGL"):
        _os.environ["MUJOCO_GL"] = "egl"
    elif ctypes.util.find_library("OSMesa"):
        _os.environ["MUJOCO_GL"] = "osmesa"
        _os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


_pick_gl_backend()

__version__ = "0.1.0"

from pushrecovery.api import Result, Scenario, load_scenario, simulate  # noqa: E402
from pushrecovery.body.model import BodyConfig, PhysicsConfig  # noqa: E402
from pushrecovery.errors import PushRecoveryError  # noqa: E402
from pushrecovery.io.config_file import OutputConfig  # noqa: E402
from pushrecovery.push.push import PushConfig  # noqa: E402
from pushrecovery.sim.config import SimConfig  # noqa: E402
from pushrecovery.sim.variability import Variability  # noqa: E402

__all__ = [
    "BodyConfig",
    "OutputConfig",
    "PhysicsConfig",
    "PushConfig",
    "PushRecoveryError",
    "Result",
    "Scenario",
    "SimConfig",
    "Variability",
    "__version__",
    "load_scenario",
    "simulate",
]
