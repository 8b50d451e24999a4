"""``biped-zmp``: the command line of the package (one parser, every subcommand).

The subcommands are listed in :mod:`biped_zmp.cli.registry`; only the named command's parser
module and, once parsed, its handler are imported (:func:`load_registered`), so ``--help``
and ``--version`` answer without Drake, numba, matplotlib or python-control.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from biped_zmp import __version__
from biped_zmp.cli.arguments import (
    PROG,
    HelpFormatter,
    UsageError,
    one_line_errors,
    print_error,
    wrap_description,
)
from biped_zmp.cli.registry import COMMANDS, EXAMPLES

__all__ = ["DESCRIPTION", "EXAMPLES", "load_registered", "build_parser", "main"]

DESCRIPTION = """\
Robust cascade ZMP control of a SMART-actuated biped prototype: a reproduction of
Caballero, Armada and Akinfiev, "Robust Cascade Controller for Nonlinearly Actuated Biped
Robots", IJRR 2004, as Drake systems with python-control analysis.

Every subcommand writes under --out (an existing directory, or a new one inside an
existing directory) and prints progress unless --quiet.  A user error (a value outside its
range, an unknown scenario, a bad YAML field) prints one line naming the option or field and
its allowed range, exits with code 2, and writes nothing.  biped-zmp SUBCOMMAND --help shows
the options, their defaults and an example."""


def load_registered(dotted: str):
    """The module (``"package.module"``) or function (``"package.module:function"``) a
    :data:`~biped_zmp.cli.registry.COMMANDS` entry names, imported now: the one place the
    command line imports a module by name (its modules import Drake, numba, matplotlib and
    python-control, which only the command being run needs)."""
    registered = {c.parser for c in COMMANDS.values()} | {c.handler for c in COMMANDS.values()}
    if dotted not in registered:
        raise KeyError(f"{dotted!r} is not in biped_zmp.cli.registry.COMMANDS")
    module, _, function = dotted.partition(":")
    loaded = importlib.import_module(module)
    return getattr(loaded, function) if function else loaded


def _finish(design: argparse.ArgumentParser) -> None:
    # Every --help in the same layout, with its defaults (design's parser is built plainly).
    design.formatter_class = HelpFormatter
    design.description = wrap_description(design.description or "")


def build_parser(command: str | None = None, *, every: bool = True) -> argparse.ArgumentParser:
    """The ``biped-zmp`` parser.  With ``every`` (the default) each subcommand's options are
    built (every parser module imported); else only ``command``'s, the others standing as
    their one-line help (``biped-zmp --help`` lists them, importing none)."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=HelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    wanted = [name for name in COMMANDS if every or name == command]
    for add in dict.fromkeys(COMMANDS[name].parser for name in wanted):
        load_registered(add)(sub)
    if "design" in sub.choices:
        _finish(sub.choices["design"])
    for name, entry in COMMANDS.items():
        if name not in sub.choices:
            sub.add_parser(name, help=entry.help, add_help=False)
    return parser


def _command_name(argv) -> str | None:
    """The subcommand ``argv`` names: its first word that is not an option (the top level
    has only ``--help`` and ``--version``, which take no value)."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def main(argv=None) -> int:
    """Run ``biped-zmp`` on ``argv`` (default ``sys.argv[1:]``); return the exit code.

    User errors (argparse errors, ``ValueError``, ``OSError``) print one line to stderr and
    return 2; Ctrl-C returns 130.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    # One BLAS thread unless the caller chose: on the package's matrices of a few dozen rows
    # OpenBLAS's pool only adds synchronisation (slycot's sb10ad 5-10x slower with two
    # threads, docs/speed.md). Read when numpy loads, which no command has done yet.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = one_line_errors(build_parser(_command_name(argv), every=False))
    try:
        args = parser.parse_args(argv)
    except UsageError as error:
        print_error(error.message, error.prog)
        return 2
    try:
        handler = load_registered(COMMANDS[args.command].handler)
        return int(handler(args) or 0)
    except BrokenPipeError:  # the reader went away (| head): nothing more to say
        sys.stdout = None
        return 0
    except (ValueError, OSError) as error:  # user errors: one line, exit 2
        print_error(str(error) or type(error).__name__, f"{PROG} {args.command}")
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; finished runs are cached under --out", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
