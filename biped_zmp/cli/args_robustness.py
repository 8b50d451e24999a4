"""The options of ``biped-zmp robustness`` (light: the command runs in
:mod:`biped_zmp.cli.commands_robustness`)."""

from __future__ import annotations

from biped_zmp.cli.arguments import add_command
from biped_zmp.cli.registry import COMMANDS

__all__ = ["add_parser"]


def add_parser(subparsers) -> None:
    """Add the ``robustness`` subcommand."""
    p = add_command(
        subparsers,
        "robustness",
        COMMANDS["robustness"].help,
        None,
        COMMANDS["robustness"].example,
        description="Per regulator: mu against eq. 10's W_G, the SMART gain over its region "
        "and the sampled loop's delay (AB13MD upper bound, worst-case lower bound), robust "
        "performance with eq. 13's W_P and eq. 12's W_u, disk margins, and the switching "
        "certificate of its schedule (common Lyapunov function or dwell time), checked by "
        "forced-switching simulation.  Prints one table; writes OUT/robustness/robustness.json "
        "and its figures.",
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
        "--no-runs",
        action="store_true",
        help="skip the two simulations whose shortest time between switches is set beside "
        "the dwell-time bounds (E6 on the kernel, an N-region E6 on the Drake diagram; about "
        "a minute)",
    )
    p.add_argument(
        "--synthesis",
        action="store_true",
        help="also bisect the design chain for a controller that passes robust stability "
        "(about 2 minutes)",
    )
