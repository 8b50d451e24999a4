"""Argument checks shared by every dataclass, YAML loader and command.

Every failure is one ``ValueError`` line that names the field, the value and the allowed
range, e.g. ``FootLoad.mass_kg = -1 is outside the allowed range: a finite number in
[0, 50] kg``.
"""

import math
import numbers

__all__ = [
    "fail",
    "require",
    "is_number",
    "is_int",
    "check_number",
    "check_int",
    "check_positive",
    "check_non_negative",
    "check_fields_positive",
    "check_fields_non_negative",
    "check_choice",
    "range_text",
]


def fail(name: str, allowed: str, value) -> None:
    """Raise the one-line error for ``name = value``."""
    raise ValueError(f"{name} = {value!r} is outside the allowed range: {allowed}")


def require(condition: bool, name: str, allowed: str, value) -> None:
    """:func:`fail` unless ``condition``."""
    if not condition:
        fail(name, allowed, value)


def is_number(value) -> bool:
    """A real number (Python or numpy), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def is_int(value) -> bool:
    """An integer (Python or numpy), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def range_text(
    lo=-math.inf, hi=math.inf, *, lo_open=False, hi_open=False, unit="", integer=False
) -> str:
    """``'a finite number in [lo, hi] unit'`` (or ``'an integer in ...'``)."""
    kind = "an integer" if integer else "a finite number"
    if lo == -math.inf and hi == math.inf:
        text = kind
    elif hi == math.inf:
        text = f"{kind} {'>' if lo_open else '>='} {lo:g}"
    elif lo == -math.inf:
        text = f"{kind} {'<' if hi_open else '<='} {hi:g}"
    else:
        text = f"{kind} in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    return f"{text} {unit}" if unit else text


def _inside(value, lo, hi, lo_open, hi_open) -> bool:
    return (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)


def check_number(
    name: str,
    value,
    lo=-math.inf,
    hi=math.inf,
    *,
    lo_open=False,
    hi_open=False,
    unit="",
    allowed=None,
) -> float:
    """A finite real number inside the interval; returns it as a float."""
    ok = is_number(value) and math.isfinite(value) and _inside(value, lo, hi, lo_open, hi_open)
    if not ok:
        fail(
            name, allowed or range_text(lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit), value
        )
    return float(value)


def check_int(name: str, value, lo=-math.inf, hi=math.inf, *, allowed=None) -> int:
    """An integer inside the closed interval; returns it as an int."""
    if not (is_int(value) and lo <= value <= hi):
        fail(name, allowed or range_text(lo, hi, integer=True), value)
    return int(value)


def check_positive(name: str, value, *, unit="") -> float:
    """A finite number > 0."""
    return check_number(name, value, 0.0, lo_open=True, unit=unit)


def check_non_negative(name: str, value, *, unit="") -> float:
    """A finite number >= 0."""
    return check_number(name, value, 0.0, unit=unit)


def check_fields_positive(obj, *names: str) -> None:
    """Each named field of the dataclass ``obj`` a finite number > 0 (named ``Type.field``)."""
    for name in names:
        check_positive(f"{type(obj).__name__}.{name}", getattr(obj, name))


def check_fields_non_negative(obj, *names: str) -> None:
    """Each named field of the dataclass ``obj`` a finite number >= 0."""
    for name in names:
        check_non_negative(f"{type(obj).__name__}.{name}", getattr(obj, name))


def check_choice(name: str, value, choices) -> None:
    """One of ``choices``."""
    if value not in tuple(choices):
        fail(name, "one of " + ", ".join(repr(c) for c in choices), value)
