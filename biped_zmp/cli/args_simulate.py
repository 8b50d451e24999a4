"""The options of ``biped-zmp simulate`` (light: the command runs in
:mod:`biped_zmp.cli.commands_simulate`, which reads a ``--controller`` file before any
simulation)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from biped_zmp.cli.arguments import add_command, float_in, int_in
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.experiments.catalog import BACKENDS, CONTROLLERS, SCENARIO_ALIASES

__all__ = ["MAX_DURATION_S", "ControllerPath", "controller_option", "add_parsers"]

#: Longest simulated time a command accepts [s] (the scenario files' limit).
MAX_DURATION_S = 600.0


@dataclasses.dataclass(frozen=True)
class ControllerPath:
    """``--controller FILE``: an existing file, read when the command runs."""

    path: Path


def controller_option(text: str):
    """``--controller``: one of the scenario controllers, or an existing controller file."""
    if text in CONTROLLERS:
        return text
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the allowed range: one of {', '.join(CONTROLLERS)}, or an "
            "existing controller file (JSON/YAML)"
        )
    return ControllerPath(path)


def add_parsers(subparsers) -> None:
    """Add ``simulate``."""
    aliases = ", ".join(f"{k} = {v}" for k, v in SCENARIO_ALIASES.items())
    p = add_command(
        subparsers,
        "simulate",
        COMMANDS["simulate"].help,
        None,
        COMMANDS["simulate"].example,
        description="Run a scenario file's cases, closed loop and (where the file asks for "
        "it) open loop, then write the figures and NAME_metrics.json under --out "
        "(finished runs are cached in OUT/runs).  Each disturbance event's "
        "settling time is printed with its band.  The paper's claims are judged "
        "on a whole shipped experiment as it stands; a selected case, --duration "
        "or --controller gives the metrics only.",
    )
    p.add_argument(
        "scenario",
        metavar="NAME[:CASE]",
        help="a shipped scenario (biped-zmp scenarios), a path to a YAML file, or "
        f"a campaign alias ({aliases}); ':CASE' selects one case",
    )
    p.add_argument(
        "--duration",
        type=float_in(0.0, MAX_DURATION_S, lo_open=True, unit="s"),
        default=None,
        help="simulated time of every case [s], at most "
        f"{MAX_DURATION_S:g} (default: the scenario's)",
    )
    p.add_argument(
        "--controller",
        type=controller_option,
        default=None,
        metavar="|".join(CONTROLLERS) + "|FILE",
        help="outer-loop controller of every case: eq16 / eq15 (the printed eqs. "
        "16 / 15), ours (our eq. 14 design, BST-reduced), '+end' scheduled "
        "with an end-region regulator, or a controller file (JSON/YAML with "
        "num/den or A/B/C/D, as biped-zmp synthesize writes) (default: the "
        "scenario's)",
    )
    p.add_argument("--jobs", type=int_in(1, 1024), default=1, help="worker processes, at most 1024")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="drake",
        help="where the runs are simulated: the Drake diagram (default, the reference) or "
        "the compiled kernel (the same float core in numba, about 100x faster; the figures "
        "are drawn from its logs)",
    )
