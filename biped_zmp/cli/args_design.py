"""The options of ``biped-zmp design`` (light: the command runs in
:mod:`biped_zmp.cli.design_command`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from biped_zmp.cli.arguments import float_in, int_in, output_dir, positive_float
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.design.measured_choices import COVER_ORDER_AUTO, MARGINALS, NOMINAL_FORMS

__all__ = ["EXAMPLE", "EXAMPLE_DIR", "EXIT_CHECK_FAILED", "add_design_parser"]

#: Where the example's files ship (package data): ``measured.csv`` and ``design.yaml``.
EXAMPLE_DIR = Path(__file__).resolve().parents[1] / "design" / "examples"
EXAMPLE = COMMANDS["design"].example
#: Exit status of a design that was written but failed a check (small gain, or a cover set
#: by a point the fit left out); the findings are printed and listed under ``warnings``.
EXIT_CHECK_FAILED = 3


def _cover_order(text: str):
    """An integer >= 1 or ``auto``."""
    if text == COVER_ORDER_AUTO:
        return text
    return int_in(1, 12)(text)


_cover_order.__name__ = "an integer in [1, 12] or 'auto'"


def add_design_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``design`` to an ``add_subparsers()`` object; returns its parser."""
    p = subparsers.add_parser(
        "design",
        help="design the regulators from measured frequency responses (CSV)",
        description="Caballero et al. 2004, secs. 7.1-7.2 and 10 on your own measurements: "
        "weighted least-squares nominal fit, multiplicative uncertainty cover, "
        "mixed-sensitivity synthesis, balanced stochastic truncation, small-gain "
        "check and a sampled regulator per operating point "
        "(docs/measured_design.md). Exit status: 0 designed and every check passed; "
        "1 no stabilising controller; 2 bad input (nothing written); "
        f"{EXIT_CHECK_FAILED} designed and written, but the small-gain test failed or the "
        "cover is set by a point the fit left out (each printed in one line and listed "
        "under warnings in design.json).",
        epilog=f"example: {EXAMPLE}",
    )
    p.add_argument(
        "csv",
        nargs="?",
        default=None,
        help="measured families: operating_point,amplitude,frequency_rad_s,magnitude,"
        "phase_deg, optionally fundamental_fraction,left_out (as identify writes them)",
    )
    p.add_argument(
        "--frd",
        default=None,
        metavar="CSV",
        help="the same file as the positional CSV, given as an option (default: none)",
    )
    p.add_argument(
        "--config",
        default=None,
        metavar="YAML",
        help="design choices (DesignConfig fields); options below override it "
        "(default: the DesignConfig defaults)",
    )
    p.add_argument(
        "--operating-point",
        dest="operating_points",
        action="append",
        default=None,
        metavar="POINT",
        help="design only this operating point (repeatable; default all)",
    )
    p.add_argument(
        "--band",
        nargs=2,
        type=positive_float,
        default=None,
        metavar=("LOW", "HIGH"),
        help="fit band [rad/s] (default 0.1 30)",
    )
    p.add_argument(
        "--nominal",
        choices=NOMINAL_FORMS,
        default=None,
        help="rigid (eq. 9's four poles, default) or general (fitted denominator)",
    )
    p.add_argument(
        "--cover-order",
        type=_cover_order,
        default=None,
        help="order of W_G, or auto (default 4, as eq. 10)",
    )
    p.add_argument(
        "--uncertainty-above-data",
        type=positive_float,
        default=None,
        metavar="U",
        help="W_G must also reach U (1 = 100 %%) above the highest "
        "measured frequency (default: the data only)",
    )
    p.add_argument(
        "--order",
        dest="reduced_order",
        type=int_in(1, 30),
        default=None,
        help="order of the regulator that runs (default 6, as eq. 16)",
    )
    p.add_argument(
        "--gamma-margin",
        type=float_in(1.0, 10.0),
        default=None,
        help="synthesis at this factor over gamma_opt (default 1.01)",
    )
    p.add_argument(
        "--marginal",
        choices=MARGINALS,
        default=None,
        help="BST treatment of the kept slow poles (default auto)",
    )
    p.add_argument(
        "--period",
        dest="sample_period_s",
        type=float_in(0.0, 1.0, lo_open=True),
        default=None,
        help="sample period of the regulator [s] (default 0.0009)",
    )
    p.add_argument(
        "--include-left-out",
        action="store_true",
        help="fit every point, also those the CSV's left_out column flags (identify's own "
        "fit leaves them out, and so does design by default)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument(
        "--out",
        type=output_dir,
        default="design",
        help="output directory: an existing directory, or a new one inside an existing "
        "directory (default: design)",
    )
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    # As every command's parser: the handler is the registry's (biped_zmp.cli.main runs it).
    p.set_defaults(func=None)
    return p
