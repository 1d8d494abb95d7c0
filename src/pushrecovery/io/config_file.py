"""Load frozen configuration dataclasses from TOML, failing loudly on unknown keys.

A scenario file has up to seven tables: ``[body]``, ``[push]``, ``[sim]``, ``[physics]``,
``[params]``, ``[variability]`` and ``[output]``, whose keys are the fields of
:class:`~pushrecovery.body.model.BodyConfig`, :class:`~pushrecovery.push.push.PushConfig`,
:class:`~pushrecovery.sim.config.SimConfig`, :class:`~pushrecovery.body.model.PhysicsConfig`,
:class:`~pushrecovery.params.ModelParams`, :class:`~pushrecovery.sim.variability.Variability`
and :class:`OutputConfig`, and a top-level ``controller`` key (read by
:func:`pushrecovery.api.load_scenario`). Any other table or key is an error that names it
and lists the known ones. A relative path in a
scenario file (the keys of :data:`PATH_KEYS`, such as ``[push] file``) is relative to the
file's own folder, not to the current directory.
"""

from __future__ import annotations

import dataclasses
import numbers
import tomllib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pushrecovery.body.model import OFFSCREEN_SIZE
from pushrecovery.errors import PushRecoveryError, check_bool, check_range, check_real, plain_scalars


@dataclass(frozen=True)
class OutputConfig:
    """What a run writes besides the summary and trajectory.

    Attributes:
        video: render the MP4.
        plots: draw the PNG plots.
        fps: video frame rate [1/s].
        width, height: video size [pixels] (multiples of 16).
    """

    video: bool = True
    plots: bool = True
    fps: float = 30.0
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        plain_scalars(self)
        check_bool("video", self.video)
        check_bool("plots", self.plots)
        check_range("video fps", check_real("video fps", self.fps), 1.0, 240.0, unit="frames/s")
        for name, size in zip(("width", "height"), OFFSCREEN_SIZE, strict=True):
            top = size - size % 16  # within the model's offscreen framebuffer
            v = getattr(self, name)
            if not isinstance(v, numbers.Integral) or isinstance(v, bool):  # numpy scalars: plain_scalars
                raise PushRecoveryError(f"video {name} = {v!r}: must be a whole number of pixels (e.g. 640)")
            if v < 64 or v > top or v % 16:
                raise PushRecoveryError(f"video {name} = {v!r} pixels: must be a multiple of 16 between 64 and {top}")
            object.__setattr__(self, name, int(v))  # any other Integral: the renderer takes an int


#: the keys of a scenario file's tables that hold file paths
PATH_KEYS: dict[str, tuple[str, ...]] = {"push": ("file",)}


def read_toml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """Parse a TOML file; errors name the file and the problem.

    Relative paths under :data:`PATH_KEYS` are resolved against the file's folder (an
    absolute path is kept as it is).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
        if raw.startswith(b"\xef\xbb\xbf"):  # a UTF-8 byte-order mark, as some editors write
            raw = raw[3:]
        data = tomllib.loads(raw.decode("utf-8"))
    except OSError as exc:
        raise PushRecoveryError(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise PushRecoveryError(f"{p}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise PushRecoveryError(f"{p}: is not a text file (cannot decode the {what} as UTF-8)") from None
    for table, keys in PATH_KEYS.items():
        section = data.get(table)
        if not isinstance(section, dict):
            continue
        for key in keys:
            value = section.get(key)
            if isinstance(value, str) and value and not Path(value).is_absolute():
                section[key] = str(p.parent / value)
    return data


def check_keys(mapping: dict[str, Any], known: typing.Iterable[str], where: str) -> None:
    """Raise on the first key of ``mapping`` not in ``known``."""
    known = list(known)
    for key in mapping:
        if key not in known:
            raise PushRecoveryError(f"unknown key {key!r} in {where}: known keys are {', '.join(known)}")


def dataclass_from_mapping(cls, mapping: dict[str, Any], where: str):
    """Instantiate the frozen dataclass ``cls`` from ``mapping`` with strict keys and types."""
    if not isinstance(mapping, dict):
        raise PushRecoveryError(f"{where} must be a table of keys, got {mapping!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    check_keys(mapping, fields, where)
    hints = typing.get_type_hints(cls)
    for key, value in mapping.items():
        _check_type(key, value, hints[key], where)
    return cls(**mapping)


def _check_type(key: str, value: Any, hint, where: str) -> None:
    args = typing.get_args(hint)
    allowed = set(args) if args else {hint}
    if value is None and type(None) in allowed:
        return
    if bool in allowed:
        if not isinstance(value, bool | np.bool_):
            raise PushRecoveryError(f"{key} in {where} must be true or false, got {value!r}")
        return
    if str in allowed:
        if not isinstance(value, str):
            raise PushRecoveryError(f"{key} in {where} must be a string, got {value!r}")
        return
    if float in allowed or int in allowed:
        # numpy numbers too (an np.int64 is neither an int nor a float)
        if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
            raise PushRecoveryError(f"{key} in {where} must be a number, got {value!r}")
