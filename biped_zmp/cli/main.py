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


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return value


def _say(args):
    return (lambda *_a, **_k: None) if args.quiet else print


def cmd_reproduce(args) -> int:
    from biped_zmp.pipeline.reproduce import reproduce

    metrics = reproduce(args.out, jobs=args.jobs, quiet=args.quiet,
                        frequency=not args.no_frequency, animations=not args.no_animations)
    if not args.quiet:
        claims = metrics.get("claims", [])
        passed = sum(1 for c in claims if str(c.get("verdict")) == "pass")
        print(f"{passed} of {len(claims)} claims reproduced; see {Path(args.out) / 'report.md'}")
    return 0


def cmd_simulate(args) -> int:
    from biped_zmp.experiments.runs import run_and_report
    from biped_zmp.experiments.scenarios import load_scenario

    load_scenario(args.scenario)  # validates name or file first: a clear error, exit 2
    run_and_report(args.scenario, args.out, progress=_say(args), jobs=args.jobs)
    return 0


def cmd_scenarios(args) -> int:
    from biped_zmp.experiments.scenarios import list_scenarios, load_scenario

    for name in list_scenarios():
        sset = load_scenario(name)
        description = getattr(sset, "description", "") or ""
        print(f"{name:28s} {description.splitlines()[0] if description else ''}")
    return 0


def cmd_loadstep(args) -> int:
    from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
    from biped_zmp.model.disturbances import FootLoad
    from biped_zmp.experiments.metrics import settling_time, stability_margin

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
    (out / "metrics.json").write_text(json.dumps(result, indent=2, default=str))
    say(f"wrote {out / 'metrics.json'}")
    return 0


def _analysis(name):
    def run(args) -> int:
        from biped_zmp.pipeline import frequency as ac

        fn = {"linearize": ac.linearize_command, "identify": ac.identify_command,
              "nyquist": ac.nyquist_command, "synthesize": ac.synthesize_command}[name]
        kwargs = {}
        if name == "identify":
            kwargs["quiet"] = args.quiet
        result = fn(Path(args.out) / name, **kwargs)
        if not args.quiet:
            print(json.dumps(result, indent=1, default=str)[:4000])
        return 0

    return run


def cmd_bench(args) -> int:
    from biped_zmp.bench.benchmarks import run_benchmarks

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run_benchmarks(out / "bench.json", quick=args.quick, print_table=not args.quiet,
                   parts=args.parts)
    return 0


def cmd_campaign(args) -> int:
    from biped_zmp.experiments.campaign import main as campaign_main

    return campaign_main(args)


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
    "campaign": "biped-zmp campaign --scenario e1_load_steps --samples 200 --out out/mc",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="biped-zmp", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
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
    p.add_argument("--jobs", type=_positive_int, default=2, help="worker processes (default 2)")
    p.add_argument("--no-frequency", action="store_true",
                   help="skip the frequency-domain part (identification is the longest step)")
    p.add_argument("--no-animations", action="store_true", help="skip the Meshcat animations")
    p = add("simulate", "run one scenario (a shipped name or a YAML file), open and closed "
                        "loop; figures and metrics", cmd_simulate)
    p.add_argument("scenario", help="scenario name (see `biped-zmp scenarios`) or YAML path")
    p.add_argument("--jobs", type=_positive_int, default=1, help="worker processes")
    add("scenarios", "list the shipped scenarios", cmd_scenarios)
    p = add("loadstep", "one load step on the foot, open and closed loop", cmd_loadstep)
    p.add_argument("--mass", type=float, default=1.0, help="load mass [kg] (default 1)")
    p.add_argument("--position", type=float, default=0.09,
                   help="load position forward of the ankle [m] (default 0.09)")
    p.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
    p.add_argument("--band", type=float, default=0.02, help="settling band [normalised ZMP]")
    for name, text in (("linearize", "linearize the prototype along the travel; Bode against "
                                     "eq. 9"),
                       ("identify", "simulated identification (Figs. 13-15): families, nominal "
                                    "fit, uncertainty cover"),
                       ("nyquist", "Nyquist of the loop for every family (Fig. 19), full vs "
                                   "reduced Bode (Fig. 18)"),
                       ("synthesize", "our H-infinity design, reduction and small-gain table")):
        add(name, text, _analysis(name))
    p = add("bench", "benchmarks of issue 6 (prints a table, writes bench.json)", cmd_bench)
    p.add_argument("--quick", action="store_true", help="short smoke runs")
    p.add_argument("--parts", default="abcde", help="which measurements (default abcde)")
    from biped_zmp.cli.arguments import add_campaign_parser

    add_campaign_parser(sub)  # issue 7: resumable Monte Carlo campaign (--scenario/--jobs too)
    return parser


def main(argv=None) -> int:
    from biped_zmp.cli.arguments import UsageError, one_line_errors

    # argparse errors (unknown option, bad value) as one line and exit code 2, no usage dump.
    parser = one_line_errors(build_parser())
    try:
        args = parser.parse_args(argv)
    except UsageError as error:
        print(f"{error.prog}: error: {error.message}", file=sys.stderr)
        return 2
    if getattr(args, "duration", None) is not None and not args.duration > 0:
        print(f"biped-zmp: error: --duration = {args.duration} is outside the allowed range: "
              "> 0 s", file=sys.stderr)
        return 2
    try:
        return args.func(args)
    except (ValueError, OSError) as error:  # user errors: one line, exit 2
        print("biped-zmp: error: " + " ".join(str(error).split()), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("biped-zmp: interrupted; finished runs are cached under --out", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
