"""``biped-zmp``: the command line of the package.

Every subcommand writes under ``--out`` and prints progress unless ``--quiet``.  User errors
(bad values, unknown scenarios) print one line and exit with code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from biped_zmp import __version__
from biped_zmp.bench.benchmarks import profile_e1, run_benchmarks
from biped_zmp.cli import commands_campaign
from biped_zmp.cli.arguments import (PROG, UsageError, finite_float, one_line_errors,
                                     positive_float, positive_int, print_error)
from biped_zmp.experiments.metrics import settling_time, stability_margin
from biped_zmp.experiments.scenarios import list_scenarios, load_scenario
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.pipeline import frequency
from biped_zmp.pipeline.experiments import run_and_report
from biped_zmp.pipeline.reproduce import reproduce
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
from biped_zmp.util.jsonio import to_jsonable, write_json

__all__ = ["EXAMPLES", "build_parser", "main"]


def _say(args):
    return (lambda *_a, **_k: None) if args.quiet else print


def cmd_reproduce(args) -> int:
    """``biped-zmp reproduce``: everything, then the claim count."""
    metrics = reproduce(args.out, jobs=args.jobs, quiet=args.quiet,
                        frequency=not args.no_frequency, animations=not args.no_animations)
    if not args.quiet:
        claims = metrics.get("claims", [])
        passed = sum(1 for c in claims if str(c.get("verdict")) == "pass")
        print(f"{passed} of {len(claims)} claims reproduced; see {Path(args.out) / 'report.md'}")
    return 0


def cmd_simulate(args) -> int:
    """``biped-zmp simulate NAME``: one scenario, figures and metrics."""
    load_scenario(args.scenario)  # validates name or file first: a clear error, exit 2
    run_and_report(args.scenario, args.out, progress=_say(args), jobs=args.jobs)
    return 0


def cmd_scenarios(args) -> int:
    """``biped-zmp scenarios``: the shipped scenario names and their first description line."""
    for name in list_scenarios():
        description = getattr(load_scenario(name), "description", "") or ""
        print(f"{name:28s} {description.splitlines()[0] if description else ''}")
    return 0


def cmd_loadstep(args) -> int:
    """``biped-zmp loadstep``: one load step on the foot, open and closed loop."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    say = _say(args)
    result = {}
    for closed in (False, True):
        label = "closed_loop" if closed else "open_loop"
        t0 = time.perf_counter()
        config = CascadeConfig(foot_loads=[FootLoad(args.mass, args.position, 1.0)],
                               closed_loop=closed)
        log = build_cascade_diagram(config).simulate(args.duration)
        z = log["zmp"][0]
        result[label] = {"margin": float(stability_margin(log.t, z, 0.0, t_start=1.0)),
                         "settling_time_s": settling_time(log.t, z, 0.0, args.band,
                                                          t_start=1.0),
                         "final_zmp": float(z[-1]), "wall_s": time.perf_counter() - t0}
        say(f"{label}: {result[label]}")
    path = write_json(out / "metrics.json", result)
    say(f"wrote {path}")
    return 0


_ANALYSES = {"linearize": frequency.linearize_command, "identify": frequency.identify_command,
             "nyquist": frequency.nyquist_command, "synthesize": frequency.synthesize_command}


def cmd_analysis(args) -> int:
    """``biped-zmp linearize | identify | nyquist | synthesize``: into ``OUT/<command>``."""
    kwargs = {"quiet": args.quiet} if args.command == "identify" else {}
    result = _ANALYSES[args.command](Path(args.out) / args.command, **kwargs)
    if not args.quiet:
        print(json.dumps(to_jsonable(result), indent=1, default=str)[:4000])
    return 0


def cmd_bench(args) -> int:
    """``biped-zmp bench``: the benchmark table and ``OUT/bench.json`` (or a profile)."""
    if args.profile:
        for which in ("drake_reference", "drake_cxx", "batch_scalar"):
            print(f"===== {which} =====")
            print(profile_e1(2.0, 20, which))
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run_benchmarks(out / "bench.json", quick=args.quick, repeats=args.repeats,
                   workers=args.workers, print_table=not args.quiet, parts=args.parts)
    if not args.quiet:
        print(f"wrote {out / 'bench.json'}")
    return 0


EXAMPLES = {
    "reproduce": "biped-zmp reproduce --out out",
    "simulate": "biped-zmp simulate e1_load_steps --out out/e1   "
                "(or a YAML file: biped-zmp simulate my.yaml)",
    "scenarios": "biped-zmp scenarios",
    "loadstep": "biped-zmp loadstep --mass 2 --position -0.08 --out out/load",
    "linearize": "biped-zmp linearize --out out/freq",
    "identify": "biped-zmp identify --out out/freq",
    "nyquist": "biped-zmp nyquist --out out/freq   (after identify)",
    "synthesize": "biped-zmp synthesize --out out/freq",
    "bench": "biped-zmp bench --out out/bench   (--quick for a smoke run)",
    "campaign": commands_campaign.EXAMPLE,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``biped-zmp`` parser, every subcommand with its options."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, help_text, func):
        p = sub.add_parser(name, help=help_text, description=help_text,
                           epilog=f"example: {EXAMPLES[name]}")
        p.add_argument("--out", default="out", help="output directory (default: out)")
        p.add_argument("--quiet", action="store_true", help="print nothing but errors")
        p.set_defaults(func=func)
        return p

    p = add("reproduce", "the main job: identification, synthesis, reduction, all experiments, "
                         "figures, metrics.json, report.md and report.html", cmd_reproduce)
    p.add_argument("--jobs", type=positive_int, default=2, help="worker processes (default 2)")
    p.add_argument("--no-frequency", action="store_true",
                   help="skip the frequency-domain part (identification is the longest step)")
    p.add_argument("--no-animations", action="store_true", help="skip the Meshcat animations")
    p = add("simulate", "run one scenario (a shipped name or a YAML file), open and closed "
                        "loop; figures and metrics", cmd_simulate)
    p.add_argument("scenario", help="scenario name (see `biped-zmp scenarios`) or YAML path")
    p.add_argument("--jobs", type=positive_int, default=1, help="worker processes")
    add("scenarios", "list the shipped scenarios", cmd_scenarios)
    p = add("loadstep", "one load step on the foot, open and closed loop", cmd_loadstep)
    p.add_argument("--mass", type=float, default=1.0, help="load mass [kg] (default 1)")
    p.add_argument("--position", type=finite_float, default=0.09,
                   help="load position forward of the ankle [m] (default 0.09)")
    p.add_argument("--duration", type=positive_float, default=5.0,
                   help="simulated time [s] (default 5)")
    p.add_argument("--band", type=positive_float, default=0.02,
                   help="settling band [normalised ZMP] (default 0.02)")
    for name, text in (("linearize", "linearize the prototype along the travel; Bode against "
                                     "eq. 9"),
                       ("identify", "simulated identification (Figs. 13-15): families, nominal "
                                    "fit, uncertainty cover"),
                       ("nyquist", "Nyquist of the loop for every family (Fig. 19), full vs "
                                   "reduced Bode (Fig. 18)"),
                       ("synthesize", "our H-infinity design, reduction and small-gain table")):
        add(name, text, cmd_analysis)
    p = add("bench", "how fast the cascade simulates on each path (prints a table, writes "
                     "OUT/bench.json; docs/speed.md)", cmd_bench)
    p.add_argument("--quick", action="store_true", help="short smoke runs")
    p.add_argument("--parts", default="abcde", help="which measurements (default abcde)")
    p.add_argument("--repeats", type=positive_int, default=None,
                   help="timing repeats (default 3, 1 with --quick)")
    p.add_argument("--workers", type=positive_int, default=2,
                   help="processes for the sweep and the batch (default 2)")
    p.add_argument("--profile", action="store_true",
                   help="print a cProfile of a 2 s E1 run on each path instead")
    commands_campaign.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Run ``biped-zmp`` on ``argv`` (default ``sys.argv[1:]``); return the exit code.

    User errors (argparse errors, ``ValueError``, ``OSError``) print one line to stderr and
    return 2; Ctrl-C returns 130.
    """
    parser = one_line_errors(build_parser())
    try:
        args = parser.parse_args(argv)
    except UsageError as error:
        print_error(error.message, error.prog)
        return 2
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as error:  # user errors: one line, exit 2
        print_error(str(error) or type(error).__name__)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; finished runs are cached under --out", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
