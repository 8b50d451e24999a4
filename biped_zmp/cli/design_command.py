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

import dataclasses
import sys

import numpy as np

from biped_zmp.cli.args_design import EXAMPLE, EXAMPLE_DIR, EXIT_CHECK_FAILED, add_design_parser
from biped_zmp.cli.arguments import print_error
from biped_zmp.design.measured_config import DesignConfig, load_design_config
from biped_zmp.pipeline.measured_outputs import run_measured_design

__all__ = [
    "EXAMPLE",
    "EXAMPLE_DIR",
    "EXIT_CHECK_FAILED",
    "add_design_parser",
    "config_from_args",
    "failed_checks",
    "cmd_design",
]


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


def failed_checks(design) -> list[str]:
    """The design's failed checks, one line each; the small-gain one names its cause when
    the reduced regulator does not stabilise the fitted G_P (its ||W_G T|| is then infinite
    at no frequency, which says nothing of why)."""
    sg, full = design.small_gain, design.small_gain_full
    if sg.nominal_stable:
        return list(design.failed_checks)
    held = (
        f"the full order-{design.full_controller.nstates} regulator does, with ||W_G T|| = "
        f"{full.peak:.4g}"
        if full.nominal_stable
        else f"nor does the full order-{design.full_controller.nstates} one"
    )
    cover = design.cover
    i, k = np.unravel_index(int(np.argmax(cover.deviations)), cover.deviations.shape)
    cause = (
        f"robust stability NOT shown: the order-{design.controller.nstates} reduced regulator "
        f"does not stabilise the fitted G_P ({held}): raise --order, or check the data for "
        f"an outlier (the largest deviation from the fit, {cover.deviations[i, k]:.3g}, is at "
        f"A = {design.amplitudes[i]:g} motor rad, {cover.omega[k]:.4g} rad/s)"
    )
    return [
        cause if f.startswith("robust stability NOT shown") else f for f in design.failed_checks
    ]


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
        gain = (
            f"small gain ||W_G T|| = {sg.peak:.3f} ({'passes' if sg.passes else 'fails'})"
            if sg.nominal_stable
            else "small gain fails (the reduced regulator does not stabilise G_P)"
        )
        say(
            f"operating point {d.label}: cover bounds every point: {d.cover.covers()}, "
            f"{gain}, regulator order {d.controller.nstates}"
        )
    say(
        f"wrote {args.out}/design.json, design.md, schedule.yaml"
        + ("" if args.no_figures else ", figures/")
    )
    failed = [(d.label, f) for d in designs.values() for f in failed_checks(d)]
    for label, finding in failed:  # one line each, on stderr
        print(
            f"biped-zmp design: check failed: operating point {label}: {finding}",
            file=sys.stderr,
        )
    return EXIT_CHECK_FAILED if failed else 0
