"""The options of ``biped-zmp linearize``, ``identify``, ``nyquist`` and ``synthesize``
(light: the commands run in :mod:`biped_zmp.cli.commands_analysis`)."""

from __future__ import annotations

from biped_zmp.cli.arguments import add_command, int_in, number_list, output_file

__all__ = ["EXAMPLES", "add_parsers"]


def _numbers(values: tuple) -> tuple:
    # The offsets' range comes from the prototype's SMART toggles and end stops: the command
    # checks it (biped_zmp.pipeline.frequency.check_operating_points) before it runs, so that
    # --help stays light.
    return values


_operating_points = number_list(_numbers, "comma-separated trunk offsets [motor rad]")


EXAMPLES = {
    "linearize": "biped-zmp linearize --out freq",
    "identify": "biped-zmp identify --out freq   (--frequencies 5 for a quick look; "
    "--operating-points 0,100,200 --export-csv families.csv for biped-zmp design)",
    "nyquist": "biped-zmp nyquist --out freq   (reuses freq/identify from identify)",
    "synthesize": "biped-zmp synthesize --out freq",
}


def add_parsers(subparsers) -> None:
    """Add the four frequency-domain subcommands."""
    add_command(
        subparsers,
        "linearize",
        "linearize the prototype along the trunk travel; Bode and a table against eq. 9",
        None,
        EXAMPLES["linearize"],
    )
    p = add_command(
        subparsers,
        "identify",
        "simulated identification (Figs. 13-15): "
        "families, nominal fit, uncertainty cover; resumable",
        None,
        EXAMPLES["identify"],
        description="Sine sweeps on the nonlinear prototype at several "
        "amplitudes (sec. 7.1), written to OUT/identify; finished "
        "points are cached in OUT/identify/points, so a rerun "
        "resumes.  nyquist and synthesize reuse the result.",
    )
    p.add_argument(
        "--frequencies",
        type=int_in(5, 200),
        default=20,
        help="number of frequencies, log-spaced over 0.1-30 rad/s; at least 5 "
        "(the order-4 uncertainty cover is fitted through them)",
    )
    p.add_argument(
        "--workers",
        type=int_in(1, 1024),
        default=None,
        help="worker processes (default: the machine's cores)",
    )
    p.add_argument(
        "--operating-points",
        type=_operating_points,
        default=None,
        metavar="P1,P2,...",
        help="run the sweeps at each trunk offset from the SMART centre [motor rad], inside "
        "the trunk's end stops less the sweep amplitude (a value outside is refused with "
        "the range), and write "
        "every family into one CSV (--export-csv, default OUT/identify/families.csv) with "
        "the trunk motor angle in its operating_point column (default: the centre only)",
    )
    p.add_argument(
        "--export-csv",
        type=output_file,
        default=None,
        metavar="FILE",
        help="also write the families as the CSV that biped-zmp design reads "
        "(operating_point,amplitude,frequency_rad_s,magnitude,phase_deg) (default: none)",
    )
    add_command(
        subparsers,
        "nyquist",
        "Nyquist of the loop for every identified family "
        "member (Fig. 19), full against reduced controller (Fig. 18)",
        None,
        EXAMPLES["nyquist"],
        description="Uses the identification in OUT/identify (biped-zmp identify "
        "--out OUT); without one it runs the sweep first, into "
        "OUT/identify, and says so.",
    )
    add_command(
        subparsers,
        "synthesize",
        "our H-infinity design (eq. 14 weights), its BST "
        "reduction and the small-gain table; writes controller files",
        None,
        EXAMPLES["synthesize"],
        description="Writes OUT/synthesize/controller_ours_{full,reduced}.json, "
        "which biped-zmp simulate --controller FILE runs.  With an "
        "identification in OUT/identify the small-gain table also covers "
        "the identified families.",
    )
