"""The package's single exception type.

Every error that a user can cause (a bad number, an unknown key, a malformed file, an
unwritable folder) is raised as :class:`PushRecoveryError` with a one-line message that
names the offending value and what is allowed. The CLI prints that line and exits with
status 2; library callers can catch the one type.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable


class PushRecoveryError(ValueError):
    """A user-facing error: bad input, bad file or bad configuration."""


def _cut(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters, the last three ``...`` when cut."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def short_repr(value, limit: int = 120) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters (for messages)."""
    return _cut(" ".join(repr(value).split()), limit)


_ABSENT = object()  # a key that one side of :func:`differences` lacks


def compact(value, limit: int = 60) -> str:
    """A JSON-like ``value`` (numbers, strings, lists, dicts) short, for a message: a whole
    float without its ``.0`` (``90``, not ``90.0``), a list of more than 4 items as its
    first two, ``...`` and its last, with its length (``[0, 10, ..., 200] (21 values)``),
    the whole cut to about ``limit`` characters."""
    if value is _ABSENT:
        return "absent"
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    if isinstance(value, list | tuple):
        items = [compact(v, limit) for v in value]
        if len(items) > 4:
            return f"[{', '.join(items[:2])}, ..., {items[-1]}] ({len(items)} values)"
        return _cut(f"[{', '.join(items)}]", limit)
    if isinstance(value, dict):
        return _cut("{" + ", ".join(f"{k}: {compact(v, limit)}" for k, v in value.items()) + "}", limit)
    return short_repr(value, limit)


def differences(old, new, limit: int = 2) -> str:
    """Where ``old`` and ``new`` (JSON-like, e.g. two run descriptions) differ, for a
    message: the first ``limit`` differing keys with both values (:func:`compact`),
    ``"angle 90 there, 0 now"``, joined by ``"; "`` and followed by ``"; and N more"``;
    ``""`` if they are equal. "There" is ``old`` (what a file holds), "now" is ``new``
    (what this run asks for); a key on one side only is ``absent`` on the other.

    Nested dicts are followed, their keys named with dots (``body.mass``). A long list
    (more than 4 items) of the same length on both sides is followed to its first
    differing item, with how many differ (``forces[5] 50 there, 55 now (2 of 21 items
    differ)``): shortened, the two lists could look alike. A short list is shown whole.
    """

    def walk(path: str, a, b) -> list[str]:
        if isinstance(a, dict) and isinstance(b, dict):
            found = []
            for k in [*b, *(k for k in a if k not in b)]:
                found += walk(f"{path}.{k}" if path else str(k), a.get(k, _ABSENT), b.get(k, _ABSENT))
            return found
        if isinstance(a, list) and isinstance(b, list) and len(a) == len(b) > 4:
            items = [d for i, (x, y) in enumerate(zip(a, b, strict=True)) if (d := walk(f"{path}[{i}]", x, y))]
            if len(items) > 1:
                return [f"{items[0][0]} ({len(items)} of {len(a)} items differ)"]
            return items[0][:1] if items else []
        return [f"{path or 'the whole'} {compact(a)} there, {compact(b)} now"] if a != b else []

    found = walk("", old, new)
    shown = "; ".join(found[:limit])
    return shown + (f"; and {len(found) - limit} more" if len(found) > limit else "")


def check_real(name: str, value: float) -> float:
    """Return ``value`` unchanged if it is a real number (an int, a float, a numpy number).

    Unlike :func:`check_finite`, which converts with ``float()``, this refuses strings
    (``"1.7"``) and bools, which ``float()`` would accept; use it before the range check
    of a configuration field so that a wrong type fails here, not deep in a run.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise PushRecoveryError(f"{name} must be a number, got {short_repr(value)}")
    return value


def check_int(what: str, value, lo: int, hi: int | None = None) -> int:
    """``value`` as an int if it is an integer >= ``lo`` (and <= ``hi``, if given; a numpy
    integer too, not a bool); else the one-line error "``what``: must be an integer >=
    ``lo``" (or "from ``lo`` to ``hi``"; ``what`` names the value, e.g. ``f"seed = {seed!r}"``)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lo:
        raise PushRecoveryError(f"{what}: must be an integer {'>= ' + str(lo) if hi is None else f'from {lo} to {hi}'}")
    if hi is not None and value > hi:
        raise PushRecoveryError(f"{what}: must be an integer from {lo} to {hi}")
    return int(value)


def plain_scalars(config) -> None:
    """Store each numpy scalar field of the frozen dataclass ``config`` as the Python
    scalar it holds (``np.float64(1.7)`` -> ``1.7``, ``np.bool_(True)`` -> ``True``), so
    that a configuration built from numpy values checks, prints, compares and is written
    as one built from plain numbers. Call it first in ``__post_init__``."""
    import dataclasses

    import numpy as np

    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if isinstance(value, np.generic) and value.ndim == 0:
            object.__setattr__(config, f.name, value.item())


def check_bool(name: str, value: bool) -> bool:
    """Return ``value`` if it is ``True`` or ``False`` (not a string, a number or None)."""
    if not isinstance(value, bool):
        raise PushRecoveryError(f"{name} must be True or False, got {short_repr(value)}")
    return value


def check_instance(name: str, value, cls: type, hint: str = "") -> None:
    """Raise unless ``value`` is a ``cls``; ``hint`` (what to do instead) ends the message.

    A dict where a configuration object is meant gets the hint to build one from it.
    """
    if not isinstance(value, cls):
        if not hint and isinstance(value, dict):
            hint = f"build one with {cls.__name__}(**mapping)"
        more = f": {hint}" if hint else ""
        raise PushRecoveryError(f"{name} must be a {cls.__name__}, got {short_repr(value)}{more}")


def check_finite(name: str, value: float, allowed: str = "") -> float:
    """Return ``value`` as float, or raise if it is NaN, infinite or not a number
    (``allowed``, e.g. "between 1.4 and 2.1 m", then says what is allowed)."""
    more = f" {allowed}" if allowed else ""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PushRecoveryError(f"{name} must be a number{more}, got {value!r}") from None
    if not math.isfinite(v):
        raise PushRecoveryError(f"{name} must be a finite number{more}, got {value!r}")
    return v


def allowed_range(lo: float | None, hi: float | None, unit: str = "", lo_open: bool = False) -> str:
    """What a range allows, for a message: "between 1.4 and 2.1 m", "greater than 0 N",
    "at most 5 s" ("" for no bounds; an infinite ``hi`` is no upper bound)."""
    if hi is not None and math.isinf(hi) and hi > 0:
        hi = None
    u = f" {unit}" if unit else ""
    if lo is not None and hi is not None:
        return f"greater than {lo:g} and at most {hi:g}{u}" if lo_open else f"between {lo:g} and {hi:g}{u}"
    if lo is not None:
        return f"{'greater than' if lo_open else 'at least'} {lo:g}{u}"
    return f"at most {hi:g}{u}" if hi is not None else ""


def check_range(
    name: str,
    value: float,
    lo: float | None = None,
    hi: float | None = None,
    *,
    unit: str = "",
    lo_open: bool = False,
) -> float:
    """Check ``lo <= value <= hi`` (``lo < value`` when ``lo_open``) and return it as a
    float. A NaN, an infinity or a non-number is refused with the same allowed range in
    its message; an infinite ``hi`` is no upper bound."""
    u = f" {unit}" if unit else ""
    allowed = allowed_range(lo, hi, unit, lo_open)
    v = check_finite(name, value, allowed)
    if (lo is not None and (v <= lo if lo_open else v < lo)) or (hi is not None and v > hi):
        raise PushRecoveryError(f"{name} = {value!r}{u} is out of range: must be {allowed}")
    return v


def check_choice(name: str, value: str, allowed: Iterable[str]) -> str:
    """Check that ``value`` is one of ``allowed``."""
    allowed = list(allowed)
    if value not in allowed:
        raise PushRecoveryError(f"unknown {name} {value!r}: allowed are {', '.join(allowed)}")
    return value
