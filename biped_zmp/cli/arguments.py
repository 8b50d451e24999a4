"""Argument types and one-line errors for the ``biped-zmp`` command line.

Every user error of the command line is one line on stderr, ``biped-zmp: error: MESSAGE``
(or ``biped-zmp SUBCOMMAND: error: ...`` for argparse errors), and exit code 2, with no
traceback:

* :func:`one_line_errors` makes a parser and its subparsers raise :class:`UsageError` instead
  of printing the usage and exiting;
* the ``type=`` validators below reject a bad value with a message that names the allowed
  range (argparse prefixes the option: ``argument --samples: ...``);
* :func:`print_error` prints any message as that one line.
"""

from __future__ import annotations

import argparse
import math
import sys
import types

from biped_zmp.util.validation import range_text

__all__ = [
    "PROG",
    "UsageError",
    "one_line_errors",
    "print_error",
    "positive_float",
    "non_negative_float",
    "finite_float",
    "float_in",
    "int_in",
    "positive_int",
]

PROG = "biped-zmp"


class UsageError(Exception):
    """An argparse error, carried to the entry point (which prints it as one line)."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog = prog
        self.message = message


def _raise_usage(self, message):  # replaces ArgumentParser.error
    raise UsageError(self.prog, message)


def one_line_errors(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` and all its subparsers raise :class:`UsageError` instead of printing
    usage and exiting; returns ``parser``."""
    parser.error = types.MethodType(_raise_usage, parser)
    for action in parser._actions:  # noqa: SLF001 - argparse has no public accessor
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for sub in action.choices.values():
                one_line_errors(sub)
    return parser


def print_error(message, prog: str = PROG) -> None:
    """Print ``prog: error: message`` to stderr as one line, whatever ``message`` holds."""
    line = " ".join(str(message).split())
    print(f"{prog}: error: {line}", file=sys.stderr)


# ------------------------------------------------------------------------------------------
# argparse type validators (argparse prefixes the option name to the message).
# ------------------------------------------------------------------------------------------
def _float(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _outside(text: str, allowed: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: {allowed}")


def finite_float(text: str) -> float:
    """A finite number."""
    v = _float(text)
    if not math.isfinite(v):
        raise _outside(text, range_text())
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    v = _float(text)
    if not (math.isfinite(v) and v > 0):
        raise _outside(text, range_text(0.0, lo_open=True))
    return v


def non_negative_float(text: str) -> float:
    """A finite number >= 0."""
    v = _float(text)
    if not (math.isfinite(v) and v >= 0):
        raise _outside(text, range_text(0.0))
    return v


def float_in(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False):
    """A validator for a finite number in the given interval."""
    allowed = range_text(lo, hi, lo_open=lo_open, hi_open=hi_open)

    def check(text: str) -> float:
        v = _float(text)
        ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and \
            (v < hi if hi_open else v <= hi)
        if not ok:
            raise _outside(text, allowed)
        return v

    check.__name__ = allowed
    return check


def int_in(lo: int, hi: int):
    """A validator for an integer in ``[lo, hi]``."""
    allowed = f"an integer in [{lo}, {hi}]"  # exact bounds: range_text rounds large ones

    def check(text: str) -> int:
        try:
            v = int(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise _outside(text, allowed)
        return v

    check.__name__ = allowed
    return check


#: An integer >= 1 (worker counts, sample counts).
positive_int = int_in(1, 2 ** 31 - 1)
