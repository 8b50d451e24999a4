"""``biped-zmp robustness``: mu (robust stability and performance), disk margins and the
switching certificate of the outer-loop regulators (Caballero et al. 2004, secs. 7.2, 10).

Prints one table and writes ``OUT/robustness/robustness.json`` and its figures.
"""

from __future__ import annotations

from biped_zmp.cli.arguments import add_command, say
from biped_zmp.pipeline.robustness import cover_from, format_table, robustness_run

__all__ = ["EXAMPLE", "add_parser", "cmd_robustness"]

EXAMPLE = "biped-zmp robustness --out out   (--controller eq16 for one schedule; --synthesis)"


def add_parser(subparsers) -> None:
    """Add the ``robustness`` subcommand."""
    p = add_command(
        subparsers,
        "robustness",
        "robustness certificates: structured singular value (RS, RP), disk margins, "
        "stability under switching",
        cmd_robustness,
        EXAMPLE,
        description="Per regulator: mu against eq. 10's W_G, the SMART gain over its region "
        "and the sampled loop's delay (AB13MD upper bound, worst-case lower bound), robust "
        "performance with eq. 13's W_P and eq. 12's W_u, disk margins, and the switching "
        "certificate of its schedule (common Lyapunov function or dwell time), checked by "
        "forced-switching simulation.  Writes OUT/robustness/robustness.json and figures.",
    )
    p.add_argument(
        "--controller",
        default="all",
        metavar="eq15|eq16|ours|all|FILE|schedule.yaml",
        help="which regulators: a built-in schedule (each centre regulator with its end "
        "regulator; all adds a three-region eq. 16 schedule), a controller file "
        "(biped-zmp synthesize writes them) or a schedule.yaml (biped-zmp design)",
    )
    p.add_argument(
        "--cover",
        default=None,
        metavar="DIR",
        help="repeat RS and RP against the package's own cover: an identify output "
        "directory (biped-zmp identify --out OUT writes OUT/identify) or its metrics.json "
        "(default: eq. 10 only)",
    )
    p.add_argument(
        "--synthesis",
        action="store_true",
        help="also bisect the design chain for a controller that passes robust stability "
        "(about 2 minutes)",
    )


def cmd_robustness(args) -> int:
    out = args.out / "robustness"
    cover = cover_from(args.cover)  # checked before anything is computed
    section = robustness_run(
        out, args.controller, cover=cover, synthesis=args.synthesis, say=say(args)
    )
    print(format_table(section))
    say(args)(f"wrote {out / 'robustness.json'} and {len(section['figures'])} figure files")
    return 0
