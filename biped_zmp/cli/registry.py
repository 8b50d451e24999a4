"""The subcommands of ``biped-zmp``: each one's one-line help, its example, the module that
adds its parser and the function that runs it.

The command line imports a command's modules only when that command is named: ``biped-zmp
--help`` and ``--version`` import none, and every parser module (:data:`LIGHT_PARSERS`:
argparse and the package's light modules only) answers ``biped-zmp COMMAND --help`` without
Drake, numba, matplotlib, python-control or scipy.  A new command is one entry here, a
function that adds its parser and one that runs it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["Command", "COMMANDS", "LIGHT_PARSERS", "EXAMPLES"]


@dataclass(frozen=True)
class Command:
    """One subcommand: ``help`` (the line of ``biped-zmp --help``), ``example`` (the epilog
    of its ``--help``), ``parser`` (``"module:function"`` that adds it, and any sibling
    commands of its module, to an ``add_subparsers()`` object) and ``handler``
    (``"module:function"`` that runs it); both are imported only when it is named."""

    help: str
    example: str
    parser: str
    handler: str


_CLI = "biped_zmp.cli."
#: The files of ``biped-zmp design``'s example (package data), so it runs as printed.
_DESIGN_EXAMPLES = Path(__file__).resolve().parents[1] / "design" / "examples"

COMMANDS = {
    "reproduce": Command(
        "the main job: identification, synthesis, reduction, all experiments, figures, "
        "metrics.json, report.md and report.html",
        "biped-zmp reproduce --out out",
        _CLI + "args_reproduce:add_parsers",
        _CLI + "commands_reproduce:cmd_reproduce",
    ),
    "bench": Command(
        "how fast the cascade simulates on each path (prints a table, writes OUT/bench.json; "
        "docs/speed.md)",
        "biped-zmp bench --out bench   (--quick for a smoke run)",
        _CLI + "args_reproduce:add_parsers",
        _CLI + "commands_reproduce:cmd_bench",
    ),
    "simulate": Command(
        "run one scenario (a shipped name, an alias, a YAML file, or one case of it), open and "
        "closed loop; figures and metrics",
        "biped-zmp simulate e1_load_steps:m1_front --duration 4 --out e1   "
        "(or E1, e2_platform_step, my.yaml, my.yaml:CASE)",
        _CLI + "args_simulate:add_parsers",
        _CLI + "commands_simulate:cmd_simulate",
    ),
    "scenarios": Command(
        "list the shipped scenario files: names, aliases, cases and the path to copy",
        "biped-zmp scenarios",
        _CLI + "commands_scenarios:add_parsers",
        _CLI + "commands_scenarios:cmd_scenarios",
    ),
    "loadstep": Command(
        "one mass placed on the foot, open and closed loop: ZMP peak, settling time into "
        "--band, figure",
        "biped-zmp loadstep --mass 2 --position -0.08 --band 0.01 --out load",
        _CLI + "args_loadstep:add_parser",
        _CLI + "commands_loadstep:cmd_loadstep",
    ),
    "linearize": Command(
        "linearize the prototype along the trunk travel; Bode and a table against eq. 9",
        "biped-zmp linearize --out freq",
        _CLI + "args_analysis:add_parsers",
        _CLI + "commands_analysis:cmd_linearize",
    ),
    "identify": Command(
        "simulated identification (Figs. 13-15): families, nominal fit, uncertainty cover; "
        "resumable",
        "biped-zmp identify --out freq   (--frequencies 5 for a quick look; --operating-points "
        "0,100,200 --export-csv families.csv for biped-zmp design)",
        _CLI + "args_analysis:add_parsers",
        _CLI + "commands_analysis:cmd_identify",
    ),
    "nyquist": Command(
        "Nyquist of the loop for every identified family member (Fig. 19), full against "
        "reduced controller (Fig. 18)",
        "biped-zmp nyquist --out freq   (reuses freq/identify from identify)",
        _CLI + "args_analysis:add_parsers",
        _CLI + "commands_analysis:cmd_nyquist",
    ),
    "synthesize": Command(
        "our H-infinity design (eq. 14 weights), its BST reduction and the small-gain table; "
        "writes controller files",
        "biped-zmp synthesize --out freq",
        _CLI + "args_analysis:add_parsers",
        _CLI + "commands_analysis:cmd_synthesize",
    ),
    "campaign": Command(
        "Monte Carlo campaign over sampled true prototypes (resumable)",
        "biped-zmp campaign --scenarios E1 E3 --samples 200 --out campaign",
        _CLI + "args_campaign:add_parser",
        _CLI + "commands_campaign:run",
    ),
    "design": Command(
        "design the regulators from measured frequency responses (CSV)",
        f"biped-zmp design {_DESIGN_EXAMPLES / 'measured.csv'} --config "
        f"{_DESIGN_EXAMPLES / 'design.yaml'} --out design",
        _CLI + "args_design:add_design_parser",
        _CLI + "design_command:cmd_design",
    ),
    "export-c": Command(
        "write the discrete cascade as a self-contained C99 module (header, source, README "
        "with the numbers); docs/embedded.md",
        "biped-zmp export-c --out bzc   (--controller eq16+end, --float32)",
        _CLI + "args_embedded:add_parsers",
        _CLI + "commands_embedded:cmd_export_c",
    ),
    "robustness": Command(
        "robustness certificates: structured singular value (RS, RP), disk margins, "
        "stability under switching; docs/robustness.md",
        "biped-zmp robustness --out out   (--controller eq16 for one schedule; --synthesis)",
        _CLI + "args_robustness:add_parser",
        _CLI + "commands_robustness:cmd_robustness",
    ),
    "hil": Command(
        "simulated hardware in the loop: the plant here, the generated controller over UDP at "
        "0.9 ms; round trip, missed deadlines, claim values (writes OUT/hil.json)",
        "biped-zmp hil --out hil   (--realtime, --fault dropped)",
        _CLI + "args_embedded:add_parsers",
        _CLI + "commands_embedded:cmd_hil",
    ),
}

#: The parser functions whose modules import nothing heavy (a test holds each to it): every
#: command's ``--help`` answers without Drake, numba, matplotlib, python-control or scipy.
LIGHT_PARSERS = tuple(dict.fromkeys(c.parser for c in COMMANDS.values()))

#: One example command line per subcommand (shown as the epilog of its --help).
EXAMPLES = {name: c.example for name, c in COMMANDS.items()}
