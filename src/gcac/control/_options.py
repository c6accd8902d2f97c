"""Checks of controller options at construction: a bad option is a ValueError naming the
option and what is accepted when the controller is built, never a per-frame fallback."""
from __future__ import annotations

import math
from numbers import Integral, Real

__all__ = ["check_number", "check_int", "check_bool", "check_choice", "check_instance"]


def check_number(name: str, value, *, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False, hi_open: bool = False, none_ok: bool = False):
    """``value`` as a float, or ValueError unless it is a finite real number in the range
    (``lo``/``hi``, open ends with ``lo_open``/``hi_open``; ``None`` passes with ``none_ok``)."""
    if value is None and none_ok:
        return None
    lo_s = "" if lo is None else f"{'>' if lo_open else '>='} {lo:g}"
    hi_s = "" if hi is None else f"{'<' if hi_open else '<='} {hi:g}"
    want = "a finite number" + (f" {lo_s}" if lo_s else "") + (
        f"{' and' if lo_s else ''} {hi_s}" if hi_s else "") + (" or None" if none_ok else "")
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    if hi is not None and (value >= hi if hi_open else value > hi):
        raise ValueError(f"{name} must be {want}, got {value!r}")
    return float(value)


def check_int(name: str, value, *, lo: int = 0) -> int:
    """``value`` as an int, or ValueError unless it is an integer >= ``lo`` (not a bool)."""
    if isinstance(value, bool) or not isinstance(value, Integral) or value < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


def check_bool(name: str, value) -> bool:
    """``value``, or ValueError unless it is True or False."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return value


def check_choice(name: str, value, choices) -> str:
    """``value``, or ValueError unless it is one of ``choices`` (listed in the message)."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def check_instance(name: str, value, cls, what: str, *, none_ok: bool = True):
    """``value``, or ValueError unless it is a ``cls`` (or None with ``none_ok``)."""
    if (value is None and none_ok) or isinstance(value, cls):
        return value
    raise ValueError(f"{name} must be {what}{' or None' if none_ok else ''}, "
                     f"got {type(value).__name__}")
