"""A run's scenario written back as a scenario file (``scenario.toml`` in a run folder).

``pushrecovery simulate --config RUN/scenario.toml --out OTHER`` (or
:func:`pushrecovery.api.load_scenario`) then repeats the run to the last bit: every table
of the run's :class:`~pushrecovery.api.Scenario` is written whole, its numbers exactly
(``repr`` of each float), so that the file does not depend on the package's defaults
(which a later calibration may change). What TOML cannot hold or a scenario file refuses
is left out: ``None`` fields (the defaults they stand for), a force file's sample rate
with another profile, an exponent with a profile other than the power sine, and the
``[variability]`` table of a run without noise (its seed changes nothing). A force file
is written as an absolute path (a relative path in a scenario file is relative to the
file's own folder) and referenced, not copied: the run repeats while the file is unchanged.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

from pushrecovery.errors import PushRecoveryError

#: the tables in the order they are written
TABLES = ("body", "push", "sim", "physics", "variability", "params", "output")


def toml_value(v: Any) -> str:
    """One TOML value: a bool, an int, a finite float (exactly, by ``repr``) or a string."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise PushRecoveryError(f"cannot write {v!r} to a scenario file: TOML numbers here must be finite")
        return repr(v)
    if isinstance(v, str):
        # a TOML basic string: quote and backslash escaped, and the control characters
        # (U+0000-U+001F, U+007F) as \uXXXX; everything else as it is (the file is UTF-8)
        body = "".join(
            "\\" + c if c in '"\\' else (f"\\u{ord(c):04X}" if ord(c) < 32 or ord(c) == 127 else c) for c in v
        )
        return f'"{body}"'
    raise PushRecoveryError(f"cannot write {v!r} ({type(v).__name__}) to a scenario file")


def scenario_tables(scenario, output=None) -> dict[str, dict[str, Any]]:
    """The tables of ``scenario`` (a :class:`~pushrecovery.api.Scenario`) and ``output``
    (an :class:`~pushrecovery.io.config_file.OutputConfig` or None) as a scenario file
    holds them, plus ``"controller"``."""
    d = scenario.as_dict()
    tables: dict[str, Any] = {"controller": d["controller"]}
    for name in ("body", "sim", "physics", "params"):
        tables[name] = {k: v for k, v in d[name].items() if v is not None}
    push = d["push"]
    if push is not None:
        push = {k: v for k, v in push.items() if v is not None}
        if push.get("profile") != "file":
            push.pop("sample_rate", None)
        else:
            push["file"] = os.path.abspath(push["file"])
        if push.get("profile") != "power-sine":
            push.pop("exponent", None)
        tables["push"] = push
    if scenario.variability.active:
        tables["variability"] = dict(d["variability"])
    if output is not None:
        tables["output"] = dataclasses.asdict(output)
    return tables


def comment_lines(header: str) -> list[str]:
    """``header`` as TOML comment lines; control characters, which a TOML comment cannot
    hold, become spaces."""
    clean = "".join(c if c in "\n\t" or ord(c) >= 32 and ord(c) != 127 else " " for c in header)
    return [f"# {h}" for h in clean.splitlines()]


def scenario_toml(scenario, output=None, header: str = "") -> str:
    """The text of a scenario file for ``scenario`` and ``output`` (``header`` lines as
    comments)."""
    tables = scenario_tables(scenario, output)
    lines = comment_lines(header)
    lines.append(f"controller = {toml_value(tables['controller'])}")
    for name in TABLES:
        if name not in tables:
            continue
        lines += ["", f"[{name}]"]
        lines += [f"{k} = {toml_value(v)}" for k, v in tables[name].items()]
    return "\n".join(lines) + "\n"
