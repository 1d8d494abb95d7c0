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

# The public names are imported on first use (PEP 562), so that importing the package, or
# its command line, does not import MuJoCo yet: the CLI can then turn a bad MUJOCO_GL
# (which MuJoCo refuses at import) into a one-line error.
_LAZY = {
    "Result": "pushrecovery.api",
    "Scenario": "pushrecovery.api",
    "load_scenario": "pushrecovery.api",
    "simulate": "pushrecovery.api",
    "BodyConfig": "pushrecovery.body.model",
    "PhysicsConfig": "pushrecovery.body.model",
    "PushRecoveryError": "pushrecovery.errors",
    "OutputConfig": "pushrecovery.io.config_file",
    "PushConfig": "pushrecovery.push.push",
    "SimConfig": "pushrecovery.sim.config",
    "Variability": "pushrecovery.sim.variability",
}
_SUBPACKAGES = (
    "analysis", "api", "balance", "body", "calibration", "cli", "control", "data", "errors", "ik", "io",
    "params", "push", "sim", "stepping", "validation", "viz",
)  # fmt: skip


def __getattr__(name: str):
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in _SUBPACKAGES:
        return importlib.import_module(f"pushrecovery.{name}")
    raise AttributeError(f"module 'pushrecovery' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | set(_SUBPACKAGES))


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
