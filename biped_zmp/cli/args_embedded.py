"""The options of ``biped-zmp export-c`` (light: the command runs in
:mod:`biped_zmp.cli.commands_embedded`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from biped_zmp.cli.arguments import add_command, float_in
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.experiments.catalog import CONTROLLERS

__all__ = ["SENSOR_FILTERS", "HIL_FAULTS", "export_controller_option", "add_parsers"]

#: ``--sensor-filter``: the load-cell filter in the amplifier (the package's model of the
#: prototype) or in the generated module.
SENSOR_FILTERS = ("hardware", "software")
#: ``hil --fault``: one frame dropped, or sent one period late.
HIL_FAULTS = ("dropped", "late")


def export_controller_option(text: str):
    """``--controller``: a named controller, a schedule.yaml, or a controller file."""
    if text in CONTROLLERS:
        return text
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the allowed range: one of {', '.join(CONTROLLERS)}, an "
            "existing schedule.yaml (biped-zmp design) or controller file (JSON/YAML)"
        )
    return path


def add_parsers(subparsers) -> None:
    """Add ``export-c`` and ``hil``."""
    p = add_command(
        subparsers,
        "export-c",
        COMMANDS["export-c"].help,
        None,
        COMMANDS["export-c"].example,
        description="Write a self-contained C99 module of the discrete cascade into --out: "
        "biped_zmp_controller.h/.c (the ZMP estimate of the load cells, the sliding-mode "
        "inner loop of eqs. 4-8, the outer loop of eq. 17 at 0.9 ms with feedforward, "
        "regions and bumpless conditioning; bzc_init, bzc_reset, bzc_step), README.md with "
        "the API and the numbers, numbers.json.  The law is printed from the package's own "
        "functions; when cc / g++ are on PATH the module is compiled with -Werror as C99 "
        "and as C++.  docs/embedded.md",
    )
    p.add_argument(
        "--controller",
        type=export_controller_option,
        default="eq16",
        metavar="|".join(CONTROLLERS) + "|FILE|schedule.yaml",
        help="the outer loop: eq16 / eq15 (the printed eqs. 16 / 15), ours (our eq. 14 "
        "design, BST-reduced), '+end' with the end-region regulator at +250 motor rad, a "
        "controller file (as biped-zmp synthesize writes) or a schedule.yaml of N regions "
        "(as biped-zmp design writes)",
    )
    p.add_argument(
        "--float32", action="store_true", help="single precision (typedef float bzc_real)"
    )
    p.add_argument(
        "--sensor-filter",
        choices=SENSOR_FILTERS,
        default="hardware",
        help="hardware: the inputs are the amplifier filter's outputs (the prototype's "
        "chain, Fig. 12); software: the inputs are the raw cells and the module runs the "
        "filter, discretised with a zero-order hold",
    )
    h = add_command(
        subparsers,
        "hil",
        COMMANDS["hil"].help,
        None,
        COMMANDS["hil"].example,
        description="Simulated hardware in the loop: the compiled kernel's plant in this "
        "process, the generated controller behind a UDP socket in another, one sensor and one "
        "command frame per 0.9 ms sample.  Prints the round trip, the missed deadlines and "
        "the E1 claim values in process and over UDP; writes OUT/hil.json.  Lock step (the "
        "default) waits for every command; --realtime paces the plant by the wall clock and "
        "holds the voltages when a command misses its sample.  docs/embedded.md",
    )
    h.add_argument(
        "--case",
        default="e1_load_steps:m1_front",
        help="SET:CASE of the shipped scenarios (biped-zmp scenarios), or an alias "
        "E1-E6 (as simulate takes them)",
    )
    h.add_argument(
        "--duration",
        type=float_in(0.0, 600.0, lo_open=True, unit="s"),
        default=20.0,
        help="simulated time [s]",
    )
    h.add_argument(
        "--plant",
        choices=("kernel", "drake"),
        default="kernel",
        help="the plant side: the compiled kernel's plant, or the Drake diagram (lock step; "
        "compared with the cascade diagram's own run)",
    )
    h.add_argument("--realtime", action="store_true", help="pace the plant by the wall clock")
    h.add_argument("--fault", choices=HIL_FAULTS, default=None, help="one frame dropped or late")
    h.add_argument(
        "--fault-time",
        type=float_in(0.0, 600.0, lo_open=True, unit="s"),
        default=2.0,
        help="when the faulty frame is sent [s]",
    )
