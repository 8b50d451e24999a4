"""The options of ``biped-zmp reproduce`` and ``biped-zmp bench`` (light: the commands run in
:mod:`biped_zmp.cli.commands_reproduce`)."""

from __future__ import annotations

import argparse

from biped_zmp.cli.arguments import add_command, int_in, positive_int
from biped_zmp.cli.registry import COMMANDS

__all__ = ["add_parsers", "parts_option"]


def parts_option(text: str) -> str:
    """``bench --parts``: some of the letters a-f."""
    if not text or set(text) - set("abcdef"):
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the allowed range: letters from abcdef (e.g. ab)"
        )
    return text


def add_parsers(subparsers) -> None:
    """Add ``reproduce`` and ``bench``."""
    p = add_command(
        subparsers,
        "reproduce",
        COMMANDS["reproduce"].help,
        None,
        COMMANDS["reproduce"].example,
        description="Everything on the built-in defaults, written under --out; "
        "finished simulations are cached there, so an interrupted "
        "run resumes.",
    )
    p.add_argument("--jobs", type=positive_int, default=2, help="worker processes")
    p.add_argument(
        "--no-frequency",
        action="store_true",
        help="skip the frequency-domain part (identification is the longest step)",
    )
    p.add_argument("--no-animations", action="store_true", help="skip the Meshcat animations")
    p.add_argument(
        "--backend",
        choices=("kernel", "drake"),
        default="kernel",
        help="where the experiments run: the compiled kernel (figures from its logs, one case "
        "per experiment also on the Drake diagram as a cross-check) or all on the Drake diagram",
    )
    p = add_command(
        subparsers,
        "bench",
        COMMANDS["bench"].help,
        None,
        COMMANDS["bench"].example,
    )
    p.add_argument("--quick", action="store_true", help="short smoke runs")
    p.add_argument(
        "--parts", type=parts_option, default="abcdef", help="which measurements, letters a-f"
    )
    p.add_argument(
        "--repeats",
        type=int_in(1, 100),
        default=None,
        help="timing repeats (default: 3, 1 with --quick)",
    )
    p.add_argument(
        "--workers", type=int_in(1, 1024), default=2, help="processes for the sweep and the batch"
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="print a cProfile of a 2 s E1 run on each path instead",
    )
