"""``biped-zmp``: the command line of the package (one parser, every subcommand)."""

from __future__ import annotations

import argparse
import sys

from biped_zmp import __version__
from biped_zmp.cli import (
    commands_analysis,
    commands_campaign,
    commands_loadstep,
    commands_reproduce,
    commands_robustness,
    commands_simulate,
    design_command,
)
from biped_zmp.cli.arguments import (
    PROG,
    HelpFormatter,
    UsageError,
    one_line_errors,
    print_error,
    wrap_description,
)

__all__ = ["DESCRIPTION", "EXAMPLES", "build_parser", "main"]

DESCRIPTION = """\
Robust cascade ZMP control of a SMART-actuated biped prototype: a reproduction of
Caballero, Armada and Akinfiev, "Robust Cascade Controller for Nonlinearly Actuated Biped
Robots", IJRR 2004, as Drake systems with python-control analysis.

Every subcommand writes under --out (an existing directory, or a new one inside an
existing directory) and prints progress unless --quiet.  A user error (a value outside its
range, an unknown scenario, a bad YAML field) prints one line naming the option or field and
its allowed range, exits with code 2, and writes nothing.  biped-zmp SUBCOMMAND --help shows
the options, their defaults and an example."""

#: One example command line per subcommand (shown as the epilog of its --help).
EXAMPLES = {
    "reproduce": commands_reproduce.EXAMPLES["reproduce"],
    **commands_simulate.EXAMPLES,
    "loadstep": commands_loadstep.EXAMPLE,
    **commands_analysis.EXAMPLES,
    "bench": commands_reproduce.EXAMPLES["bench"],
    "campaign": commands_campaign.EXAMPLE,
    "design": design_command.EXAMPLE,
    "robustness": commands_robustness.EXAMPLE,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``biped-zmp`` parser, every subcommand with its options."""
    parser = argparse.ArgumentParser(
        prog=PROG, description=DESCRIPTION, formatter_class=HelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="SUBCOMMAND")
    commands_reproduce.add_parsers(sub)  # reproduce, bench
    commands_simulate.add_parsers(sub)  # simulate, scenarios
    commands_loadstep.add_parser(sub)
    commands_analysis.add_parsers(sub)  # linearize, identify, nyquist, synthesize
    commands_campaign.add_parser(sub)
    commands_robustness.add_parser(sub)
    design = design_command.add_design_parser(sub)
    # Every --help in the same layout, with its defaults.
    design.formatter_class = HelpFormatter
    design.description = wrap_description(design.description or "")
    return parser


def main(argv=None) -> int:
    """Run ``biped-zmp`` on ``argv`` (default ``sys.argv[1:]``); return the exit code.

    User errors (argparse errors, ``ValueError``, ``OSError``) print one line to stderr and
    return 2; Ctrl-C returns 130.
    """
    parser = one_line_errors(build_parser())
    try:
        args = parser.parse_args(argv)
    except UsageError as error:
        print_error(error.message, error.prog)
        return 2
    try:
        return int(args.func(args) or 0)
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
