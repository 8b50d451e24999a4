"""The options of ``biped-zmp loadstep`` (light: the command runs in
:mod:`biped_zmp.cli.commands_loadstep`)."""

from __future__ import annotations

from biped_zmp.cli.arguments import add_command, float_in
from biped_zmp.model.foot import FootParams

__all__ = [
    "EXAMPLE",
    "PLACE_TIME_S",
    "MAX_DURATION_S",
    "MAX_MASS_KG",
    "ZMP_REFERENCE",
    "add_parser",
]

EXAMPLE = "biped-zmp loadstep --mass 2 --position -0.08 --band 0.01 --out load"

#: When the mass is placed [s]: after the start-up of the inner loop.
PLACE_TIME_S = 1.0
#: Longest simulated time [s] (the scenario files' limit; about 1 s of wall time each).
MAX_DURATION_S = 600.0
#: Heaviest load [kg] (FootLoad's range).
MAX_MASS_KG = 20.0
#: The ZMP reference of the run (normalised; the cascade's default).
ZMP_REFERENCE = 0.0


def add_parser(subparsers):
    """Add ``loadstep``; returns its parser."""
    foot = FootParams()
    rear, front = foot.rear_edge_position_m, foot.front_edge_position_m
    p = add_command(
        subparsers,
        "loadstep",
        "one mass placed on the foot, open and closed loop: ZMP peak, "
        "settling time into --band, figure",
        None,
        EXAMPLE,
        description=f"Place --mass at --position on the foot at t = {PLACE_TIME_S:g} s and "
        "simulate the cascade with the ZMP loop off (open loop) and on (closed "
        "loop, eq. 16).  Prints, for each loop, the peak |ZMP - reference| after "
        "the load and the settling time: the time after placing the load from "
        "which |ZMP - reference| <= --band holds to the end of the run "
        "(biped_zmp.experiments.metrics.settling_time).  The experiments use a "
        "band per event instead (printed by biped-zmp simulate).",
    )
    p.add_argument(
        "--mass",
        type=float_in(0.0, MAX_MASS_KG, lo_open=True, unit="kg"),
        default=1.0,
        help=f"load mass [kg], at most {MAX_MASS_KG:g}",
    )
    p.add_argument(
        "--position",
        type=float_in(rear, front, unit="m (on the foot: heel edge to toe edge)"),
        default=0.09,
        help=f"load position forward of the ankle [m], from the heel "
        f"edge {rear:g} to the toe edge {front:g}",
    )
    p.add_argument(
        "--duration",
        type=float_in(PLACE_TIME_S + 0.1, MAX_DURATION_S, unit="s"),
        default=5.0,
        help=f"simulated time [s], {PLACE_TIME_S + 0.1:g} to "
        f"{MAX_DURATION_S:g} (about 1 s of wall time per simulated second and loop)",
    )
    p.add_argument(
        "--band",
        type=float_in(0.0, 1.0, lo_open=True, hi_open=True),
        default=0.02,
        help="settling band: half-width around the ZMP reference, in "
        "normalised ZMP (+-1 = the foot edges)",
    )
    return p
