"""Argument types, help layout and one-line errors of the ``biped-zmp`` command line.

Every user error is one line on stderr, ``biped-zmp SUBCOMMAND: error: argument --flag: VALUE
is outside the allowed range: ALLOWED`` (or ``biped-zmp: error: --flag = VALUE is outside ...``
when the check needs more than one option), and exit code 2, with no traceback and nothing
written.  The ``type=`` validators below check a value when the command line is parsed, so a
bad value is refused before any work starts; :func:`output_dir` does the same for ``--out``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import textwrap
import types
from pathlib import Path

from biped_zmp.util.validation import range_text

__all__ = [
    "PROG",
    "HELP_WIDTH",
    "UsageError",
    "HelpFormatter",
    "add_command",
    "wrap_description",
    "one_line_errors",
    "print_error",
    "output_dir",
    "output_file",
    "number_list",
    "positive_float",
    "non_negative_float",
    "finite_float",
    "float_in",
    "int_in",
    "positive_int",
    "say",
]

PROG = "biped-zmp"
#: Width the subcommand descriptions are wrapped to.
HELP_WIDTH = 88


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


def say(args):
    """``print`` unless ``args.quiet`` (then a function that prints nothing)."""
    return (lambda *_a, **_k: None) if getattr(args, "quiet", False) else print


# ------------------------------------------------------------------------------------------
# Help: descriptions as written, every option with its default.
# ------------------------------------------------------------------------------------------
class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions keep their line breaks; every option's help ends with its default.

    ``(default: X)`` is appended unless the help text already states a default, or the
    option is a flag (``store_true``, ``--help``) or a positional; no default reads
    ``(default: none)``.
    """

    def _get_help_string(self, action):
        text = action.help or ""
        if (
            "default" in text
            or action.default is argparse.SUPPRESS
            or action.nargs == 0
            or isinstance(action.default, bool)
            or not action.option_strings
        ):
            return text
        if action.default is None:
            return f"{text} (default: none)"
        default = action.default
        if isinstance(default, (list, tuple)):
            default = " ".join(str(d) for d in default)
        return f"{text} (default: {str(default).replace('%', '%%')})"


def wrap_description(text: str) -> str:
    """``text`` wrapped to :data:`HELP_WIDTH`, paragraph by paragraph (blank-line separated)."""
    return "\n\n".join(
        textwrap.fill(" ".join(par.split()), HELP_WIDTH) for par in text.split("\n\n")
    )


def add_command(
    subparsers,
    name: str,
    help_text: str,
    func,
    example: str,
    *,
    description: str | None = None,
    out_default: str = "out",
    out_help: str = "output directory: an existing directory, or a new one "
    "inside an existing directory",
):
    """Add subcommand ``name`` with ``--out`` (checked by :func:`output_dir`), ``--quiet``,
    the example as epilog and :class:`HelpFormatter`; returns its parser."""
    p = subparsers.add_parser(
        name,
        help=help_text,
        description=wrap_description(description or help_text),
        epilog=f"example: {example}",
        formatter_class=HelpFormatter,
    )
    p.add_argument("--out", type=output_dir, default=out_default, help=out_help)
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=func)
    return p


# ------------------------------------------------------------------------------------------
# argparse type validators (argparse prefixes the option name to the message).
# ------------------------------------------------------------------------------------------
def _outside(text: str, allowed: str) -> argparse.ArgumentTypeError:
    return argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: {allowed}")


def output_dir(text: str) -> Path:
    """An output directory: an existing directory, or a new one whose parent directory exists.

    Refuses a file, a path whose parent is missing (nothing is created on the way) and a
    directory that cannot be written, so a command fails before it computes anything.
    """
    if not text:
        raise _outside(text, "a directory path")
    path = Path(text).expanduser()
    if path.exists():
        if not path.is_dir():
            raise _outside(text, "a directory (this is a file)")
        target = path
    else:
        parent = path.parent if str(path.parent) else Path(".")
        if not parent.is_dir():
            what = "a file" if parent.exists() else "missing"
            raise _outside(
                text,
                f"a directory inside an existing directory ({str(parent)!r} "
                f"is {what}; create it first)",
            )
        target = parent
    if not os.access(target, os.W_OK | os.X_OK) or not _can_create_in(target):
        raise _outside(text, f"a directory you can write to ({str(target)!r} is not writable)")
    return path


def _can_create_in(directory: Path) -> bool:
    """Whether a directory can really be made in ``directory`` (made and removed at once):
    ``os.access`` says yes to root on a read-only or virtual file system such as /proc."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".biped-zmp-probe-", dir=directory))
    except OSError:
        return False
    return True


def output_file(text: str) -> Path:
    """A file to write: not a directory, in an existing directory you can write to (nothing
    is created on the way)."""
    if not text:
        raise _outside(text, "a file path")
    path = Path(text).expanduser()
    if path.is_dir():
        raise _outside(text, "a file path (this is a directory)")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        what = "a file" if parent.exists() else "missing"
        raise _outside(text, f"a file in an existing directory ({str(parent)!r} is {what})")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _outside(text, f"a file in a directory you can write to ({str(parent)!r} is not)")
    return path


def number_list(check, allowed: str):
    """A validator for comma-separated numbers, each passed to ``check(values)`` (which raises
    ValueError for a bad list); ``allowed`` names the range in the message."""

    def parse(text: str) -> tuple:
        cells = [c.strip() for c in text.split(",")]
        try:
            values = tuple(float(c) for c in cells)
        except ValueError:
            raise _outside(text, allowed) from None
        try:
            return check(values)
        except ValueError:
            raise _outside(text, allowed) from None

    parse.__name__ = allowed
    return parse


def _float(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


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


def float_in(
    lo: float,
    hi: float,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    allowed: str | None = None,
):
    """A validator for a finite number in the given interval (``allowed``: the text of the
    range in the error message, default :func:`range_text`'s)."""
    allowed = allowed or range_text(lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit)

    def check(text: str) -> float:
        v = _float(text)
        ok = (
            math.isfinite(v)
            and (v > lo if lo_open else v >= lo)
            and (v < hi if hi_open else v <= hi)
        )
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
positive_int = int_in(1, 2**31 - 1)
