"""``biped-zmp design``: the paper's design chain on a user's measured frequency responses.

Example::

    biped-zmp design measured.csv --config design.yaml --out design

(the example files ship in ``biped_zmp/design/examples/``) reads the CSV of :mod:`biped_zmp.sysid.frd_csv`, designs one regulator per operating point
(:mod:`biped_zmp.pipeline.measured_design`) and writes ``design.json``, ``design.md``,
``schedule.yaml`` and ``figures/`` under ``--out``, or nothing at all when a step fails. A bad
file or option is one line on stderr and exit code 2; no stabilising controller, exit 1; a
design whose small-gain test fails, or whose cover is set by a point the fit left out, is
written with its findings under ``warnings`` and exits 3 (:data:`EXIT_CHECK_FAILED`).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from biped_zmp.cli.arguments import float_in, int_in, output_dir, positive_float, print_error
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.design.measured_config import (
    COVER_ORDER_AUTO,
    MARGINALS,
    NOMINAL_FORMS,
    DesignConfig,
    load_design_config,
)
from biped_zmp.pipeline.measured_outputs import run_measured_design

__all__ = [
    "EXAMPLE",
    "EXAMPLE_DIR",
    "EXIT_CHECK_FAILED",
    "add_design_parser",
    "config_from_args",
    "cmd_design",
]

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
    p.set_defaults(func=cmd_design)
    return p


#: Options that override a field of the configuration of the same name.
_OVERRIDES = (
    "nominal",
    "cover_order",
    "uncertainty_above_data",
    "reduced_order",
    "gamma_margin",
    "marginal",
    "sample_period_s",
)


def config_from_args(args) -> DesignConfig:
    """The :class:`DesignConfig` of ``--config`` (or the defaults) with the options applied."""
    config = load_design_config(args.config) if args.config else DesignConfig()
    changes = {
        name: getattr(args, name) for name in _OVERRIDES if getattr(args, name, None) is not None
    }
    if getattr(args, "band", None) is not None:
        changes["band_rad_s"] = tuple(args.band)
    return dataclasses.replace(config, **changes) if changes else config


def cmd_design(args) -> int:
    """``biped-zmp design CSV``: 0 on success, 2 for bad input, 1 when synthesis fails."""
    say = (lambda *_a: None) if args.quiet else print
    sources = [s for s in (args.csv, args.frd) if s is not None]
    if len(sources) != 1:
        print_error(
            f"CSV = {sources or None!r} is outside the allowed range: exactly one measured-data "
            "file, as the positional CSV or as --frd"
        )
        return 2
    try:
        config = config_from_args(args)
        designs = run_measured_design(
            sources[0],
            args.out,
            config,
            operating_points=args.operating_points,
            figures=not args.no_figures,
            include_left_out=args.include_left_out,
            progress=say,
        )
    except (ValueError, OSError) as error:
        print_error(str(error) or type(error).__name__)
        return 2
    except RuntimeError as error:
        print_error(str(error) or type(error).__name__)
        return 1
    for d in designs.values():
        sg = d.small_gain
        say(
            f"operating point {d.label}: cover bounds every point: {d.cover.covers()}, "
            f"small gain ||W_G T|| = {sg.peak:.3f} ({'passes' if sg.passes else 'fails'}), "
            f"regulator order {d.controller.nstates}"
        )
    say(
        f"wrote {args.out}/design.json, design.md, schedule.yaml"
        + ("" if args.no_figures else ", figures/")
    )
    failed = [(d.label, f) for d in designs.values() for f in d.failed_checks]
    for label, finding in failed:  # one line each, on stderr
        print(
            f"biped-zmp design: check failed: operating point {label}: {finding}",
            file=sys.stderr,
        )
    return EXIT_CHECK_FAILED if failed else 0
