"""The options of ``biped-zmp campaign`` (light: the command runs in
:mod:`biped_zmp.cli.commands_campaign`)."""

from __future__ import annotations

import argparse

from biped_zmp.cli.arguments import add_command, float_in, int_in
from biped_zmp.experiments.campaign_ranges import DEFAULT_SETTLING_BAND, ParameterRanges
from biped_zmp.experiments.catalog import CAMPAIGN_PATHS, SCENARIO_ALIASES

__all__ = ["EXAMPLE", "RANGE_FIELDS", "add_parser"]

EXAMPLE = "biped-zmp campaign --scenarios E1 E3 --samples 200 --out campaign"

#: (option, ParameterRanges field) of the relative half-ranges, each in [0, 1).
_RELATIVE_RANGES = (
    ("--mass-rel", "mass_rel"),
    ("--inertia-rel", "inertia_rel"),
    ("--friction-rel", "friction_rel"),
    ("--mode-frequency-rel", "mode_frequency_rel"),
    ("--mode-damping-rel", "mode_damping_rel"),
)
RANGE_FIELDS = tuple(f for _, f in _RELATIVE_RANGES) + (
    "backlash_max_rad",
    "force_noise_max_N",
    "smart_length_tol_m",
)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``campaign`` to an ``add_subparsers()`` object; returns its parser."""
    d = ParameterRanges()
    p = add_command(
        subparsers,
        "campaign",
        "Monte Carlo campaign over sampled true prototypes (resumable)",
        None,
        EXAMPLE,
        description="Sample true prototypes over documented ranges, run the scenarios, "
        "append each finished run to OUT/results.jsonl (rerun to resume) and write "
        "the summary (fraction stable, falls, settling time into --settling-band "
        "and margin distributions, small-gain prediction).  Scenario names are the "
        "same as biped-zmp simulate's.",
    )
    p.add_argument(
        "--scenarios",
        "--scenario",
        dest="scenarios",
        nargs="+",
        default=["E1", "E3"],
        metavar="NAME",
        help="scenario names: the aliases "
        + ", ".join(f"{k} = {v}" for k, v in SCENARIO_ALIASES.items())
        + ", NAME:CASE of a shipped file or a YAML file, or a file name alone "
        "(all its cases)",
    )
    p.add_argument(
        "--samples", type=int_in(1, 100000), default=200, help="number of sampled prototypes"
    )
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0, help="campaign seed")
    p.add_argument(
        "--chunk-size", type=int_in(1, 1000), default=25, help="samples per task / batch"
    )
    p.add_argument(
        "--path",
        choices=CAMPAIGN_PATHS,
        default="auto",
        help="simulation path: auto is the compiled kernel (noise, faults, tipping stops); "
        "batch the numpy path (no noise); drake the reference diagram",
    )
    p.add_argument(
        "--duration",
        type=float_in(0.0, 600.0, lo_open=True, unit="s"),
        default=None,
        help="simulated time per run [s], at most 600 (default: the scenario's)",
    )
    p.add_argument(
        "--settling-band",
        "--band",
        dest="settling_band",
        type=float_in(0.0, 1.0, lo_open=True, hi_open=True),
        default=DEFAULT_SETTLING_BAND,
        help="settling band: half-width around the ZMP "
        "reference, in normalised ZMP (+-1 = the foot edges), for every run",
    )
    for opt, field in _RELATIVE_RANGES:
        p.add_argument(
            opt,
            dest=field,
            type=float_in(0.0, 1.0, hi_open=True),
            default=getattr(d, field),
            help="relative half-range [fraction], in [0, 1)",
        )
    p.add_argument(
        "--backlash-max",
        dest="backlash_max_rad",
        type=float_in(0.0, 0.05),
        default=d.backlash_max_rad,
        help="joint free play U(0, max) [rad], at most 0.05",
    )
    p.add_argument(
        "--noise-max",
        dest="force_noise_max_N",
        type=float_in(0.0, 50.0),
        default=d.force_noise_max_N,
        help="load-cell noise std U(0, max) [N], at most 50 (not on --path batch)",
    )
    p.add_argument(
        "--smart-tol",
        dest="smart_length_tol_m",
        type=float_in(0.0, 5e-3),
        default=d.smart_length_tol_m,
        help="SMART length tolerance +- [m], at most 0.005",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        "--jobs",
        dest="workers",
        type=int_in(1, 1024),
        default=None,
        help="local worker processes (default: the machine's cores)",
    )
    where.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask scheduler at ADDRESS (tcp://host:port) (default: no Dask)",
    )
    where.add_argument(
        "--dask-local",
        type=int_in(1, 256),
        default=None,
        metavar="N",
        help="run on a local Dask cluster of N worker processes (default: no Dask)",
    )
    p.add_argument("--no-figure", action="store_true", help="skip the histogram figure")
    return p
