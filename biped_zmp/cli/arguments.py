"""CLI validation and the ``campaign`` subcommand (issue 7, items 4 and 5).

What the ``biped-zmp`` entry point needs to turn every user error into **one line on stderr
and exit code 2, with no traceback**:

* :func:`one_line_errors` makes a parser (and its subparsers) report argparse errors (unknown
  option, missing value, a value its ``type`` rejects) as one line instead of usage + error;
* the ``type=`` validators below (:func:`positive_float`, :func:`finite_float`,
  :func:`float_in`, :func:`int_in`, ...) reject a bad value with a message that names the
  allowed range; argparse prefixes the option (``argument --samples: ...``);
* :func:`run_cli` parses, runs the subcommand and turns ``ValueError`` (every constructor of
  the package raises it naming the field) and ``OSError`` (unwritable output directory) into
  the same one line.

:func:`main` is the integrated entry point (``biped_zmp.cli.main.build_parser()`` plus the
``campaign`` subcommand, run through :func:`run_cli`); the lead wires it into
``biped_zmp.cli.main.main``.

``biped-zmp campaign``
    Run (or resume) a Monte Carlo campaign (:mod:`biped_zmp.experiments.campaign`) and write its
    summary.  Example::

        biped-zmp campaign --scenarios E1 E3 --samples 200 --seed 1 --out out/campaign

    writes ``out/campaign/results.jsonl`` (one line per finished run; rerunning the same
    command resumes), ``campaign_summary.json`` and ``campaign_summary.{png,svg}``.
    ``--dask tcp://host:8786`` runs on a Dask cluster, ``--dask-local N`` on a local Dask
    cluster of N worker processes, ``--workers N`` on a local process pool (default).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

__all__ = [
    "PROG",
    "UsageError",
    "one_line_errors",
    "positive_float",
    "non_negative_float",
    "finite_float",
    "float_in",
    "int_in",
    "positive_int",
    "add_campaign_parser",
    "campaign_defaults",
    "cmd_campaign",
    "run_cli",
    "build_parser",
    "main",
]

PROG = "biped-zmp"


class UsageError(Exception):
    """An argparse error, carried to :func:`run_cli` (which prints it as one line)."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog = prog
        self.message = message


def _raise_usage(self, message):  # replaces ArgumentParser.error
    raise UsageError(self.prog, message)


def one_line_errors(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` and all its subparsers raise :class:`UsageError` instead of printing
    usage and exiting (``run_cli`` prints the message as one line and returns 2)."""
    import types

    parser.error = types.MethodType(_raise_usage, parser)
    for action in parser._actions:  # noqa: SLF001 - argparse has no public accessor
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            for sub in action.choices.values():
                one_line_errors(sub)
    return parser


# ------------------------------------------------------------------------------------------
# argparse type validators (argparse prefixes the option name to the message).
# ------------------------------------------------------------------------------------------
def _float(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def finite_float(text: str) -> float:
    """A finite number."""
    v = _float(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: a finite "
                                         "number")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    v = _float(text)
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: a finite "
                                         "number > 0")
    return v


def non_negative_float(text: str) -> float:
    """A finite number >= 0."""
    v = _float(text)
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: a finite "
                                         "number >= 0")
    return v


def float_in(lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False):
    """A validator for a finite number in the given interval."""
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"

    def check(text: str) -> float:
        v = _float(text)
        ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and \
            (v < hi if hi_open else v <= hi)
        if not ok:
            raise argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: "
                                             f"{left}{lo}, {hi}{right}")
        return v

    check.__name__ = f"float in {left}{lo}, {hi}{right}"
    return check


def int_in(lo: int, hi: int):
    """A validator for an integer in ``[lo, hi]``."""

    def check(text: str) -> int:
        try:
            v = int(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is outside the allowed range: an "
                                             f"integer in [{lo}, {hi}]")
        return v

    check.__name__ = f"integer in [{lo}, {hi}]"
    return check


positive_int = int_in(1, 2 ** 31 - 1)


# ------------------------------------------------------------------------------------------
# The campaign subcommand.
# ------------------------------------------------------------------------------------------
def add_campaign_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``campaign`` to an ``add_subparsers()`` object; returns its parser."""
    from biped_zmp.experiments.campaign import SCENARIO_ALIASES, ParameterRanges

    d = ParameterRanges()
    p = subparsers.add_parser(
        "campaign", help="Monte Carlo campaign over sampled true prototypes (resumable)",
        description="Sample true prototypes over documented ranges, run the scenarios, "
                    "append each finished run to OUT/results.jsonl (rerun to resume) and write "
                    "the summary (fraction stable, falls, settling time and margin "
                    "distributions, small-gain prediction).",
        epilog="example: biped-zmp campaign --scenarios E1 E3 --samples 200 --out out/campaign")
    p.add_argument("--scenarios", "--scenario", dest="scenarios", nargs="+",
                   default=["E1", "E3"], metavar="NAME",
                   help=f"scenario names: {', '.join(SCENARIO_ALIASES)}, FILE:CASE, or a "
                        "scenario file (all its cases) (default: E1 E3)")
    p.add_argument("--samples", type=int_in(1, 100000), default=200,
                   help="number of sampled prototypes (default 200)")
    p.add_argument("--seed", type=int_in(0, 2 ** 63 - 1), default=0, help="campaign seed")
    p.add_argument("--chunk-size", type=int_in(1, 1000), default=25,
                   help="samples per task / batch (default 25)")
    p.add_argument("--path", choices=("auto", "batch", "drake"), default="auto",
                   help="simulation path (default auto: batched unless there is sensor noise)")
    p.add_argument("--duration", type=float_in(0.0, 600.0, lo_open=True), default=None,
                   help="simulated time per run [s] (default: the scenario's)")
    for opt, field, unit, hi in (("--mass-rel", "mass_rel", "fraction", 1.0),
                                 ("--inertia-rel", "inertia_rel", "fraction", 1.0),
                                 ("--friction-rel", "friction_rel", "fraction", 1.0),
                                 ("--mode-frequency-rel", "mode_frequency_rel", "fraction", 1.0),
                                 ("--mode-damping-rel", "mode_damping_rel", "fraction", 1.0)):
        p.add_argument(opt, dest=field, type=float_in(0.0, hi, hi_open=True),
                       default=getattr(d, field),
                       help=f"relative half-range [{unit}] (default {getattr(d, field)})")
    p.add_argument("--backlash-max", dest="backlash_max_rad", type=float_in(0.0, 0.05),
                   default=d.backlash_max_rad, help=f"joint free play U(0, max) [rad] "
                   f"(default {d.backlash_max_rad})")
    p.add_argument("--noise-max", dest="force_noise_max_N", type=float_in(0.0, 50.0),
                   default=d.force_noise_max_N, help="load-cell noise std U(0, max) [N] "
                   f"(default {d.force_noise_max_N}; > 0 uses the Drake path)")
    p.add_argument("--smart-tol", dest="smart_length_tol_m", type=float_in(0.0, 5e-3),
                   default=d.smart_length_tol_m, help="SMART length tolerance +- [m] "
                   f"(default {d.smart_length_tol_m})")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", "--jobs", dest="workers", type=int_in(1, 1024),
                       default=None,
                       help="local worker processes (default: the machine's cores)")
    where.add_argument("--dask", metavar="ADDRESS", default=None,
                       help="run on the Dask scheduler at ADDRESS (tcp://host:port)")
    where.add_argument("--dask-local", type=int_in(1, 256), default=None, metavar="N",
                       help="run on a local Dask cluster of N worker processes")
    p.add_argument("--out", default="out/campaign", help="output directory")
    p.add_argument("--no-figure", action="store_true", help="skip the histogram figure")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_campaign)
    return p


def _spec_from_args(args):
    from biped_zmp.experiments.campaign import CampaignSpec, ParameterRanges, expand_scenarios

    ranges = ParameterRanges(**{k: getattr(args, k) for k in (
        "mass_rel", "inertia_rel", "friction_rel", "mode_frequency_rel", "mode_damping_rel",
        "backlash_max_rad", "force_noise_max_N", "smart_length_tol_m")})
    return CampaignSpec(scenarios=expand_scenarios(args.scenarios), n_samples=args.samples,
                        seed=args.seed, ranges=ranges, chunk_size=args.chunk_size,
                        path=args.path, duration_s=args.duration)


def campaign_defaults() -> dict:
    """The ``campaign`` subcommand's option defaults (dest -> value)."""
    parser = argparse.ArgumentParser()
    add_campaign_parser(parser.add_subparsers())
    sub = _subparsers(parser).choices["campaign"]
    return {a.dest: a.default for a in sub._actions  # noqa: SLF001
            if a.dest not in ("help",)}


def cmd_campaign(args) -> int:
    """``biped-zmp campaign``: run or resume, then summarise."""
    from biped_zmp.experiments.campaign import resolve_scenario, run_campaign, summarize

    spec = _spec_from_args(args)
    for name in spec.scenarios:
        resolve_scenario(name)  # a bad name is a one-line error before anything starts
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.jsonl"
    t0 = time.perf_counter()

    def progress(done, total, records):
        if not args.quiet:
            print(f"{done}/{total} runs ({time.perf_counter() - t0:.0f} s)", flush=True)

    cluster = client = None
    executor = None
    try:
        if args.dask or args.dask_local:
            try:
                from distributed import Client, LocalCluster
            except ImportError:
                raise ValueError("--dask needs the 'distributed' package (pip install "
                                 "distributed); allowed range: --workers N") from None
            if args.dask_local:
                cluster = LocalCluster(n_workers=args.dask_local, threads_per_worker=1,
                                       processes=True, dashboard_address=None)
                client = Client(cluster)
            else:
                try:
                    client = Client(args.dask, timeout="10s")
                except OSError as error:
                    raise ValueError(f"--dask = {args.dask!r}: cannot reach the scheduler "
                                     f"({error})") from None
            executor = client.get_executor()
        info = run_campaign(spec, results, executor, max_workers=args.workers,
                            progress=progress)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    summary = summarize(results, out, figure=not args.no_figure)
    if not args.quiet:
        print(f"{info['n_run']} runs now, {info['n_before']} resumed, "
              f"{time.perf_counter() - t0:.1f} s; results {results}")
        for name, s in summary["scenarios"].items():
            st = s["settling_time_s"]
            mg = s["margin"]
            print(f"{name}: {s['n_runs']} runs, stable {s['fraction_stable']:.3f}, falls "
                  f"{s['falls']}, numerical failures {s['numerical_failures']}, settling median "
                  f"{st.get('median', float('nan')):.3f} s (settled "
                  f"{s['fraction_settled']:.3f}), margin median "
                  f"{mg.get('median', float('nan')):.4f} [p95 {mg.get('p95', float('nan')):.4f}]")
        sg = summary.get("small_gain")
        if sg:
            print(f"small gain (eq. 16 on eq. 9, eq. 10 W_G): ||W_G T|| = "
                  f"{sg['test']['peak']:.3f} ({'passes' if sg['test']['passes'] else 'fails'}); "
                  f"sample index < 1 for {100 * sg['fraction_index_below_1']:.1f} % of samples")
        for path in summary.get("figures", []):
            print("wrote", path)
    return 0


# ------------------------------------------------------------------------------------------
# Entry point.
# ------------------------------------------------------------------------------------------
def _subparsers(parser):
    for action in parser._actions:  # noqa: SLF001
        if isinstance(action, argparse._SubParsersAction):  # noqa: SLF001
            return action
    return None


def build_parser() -> argparse.ArgumentParser:
    """``biped_zmp.cli.main.build_parser()`` with the ``campaign`` subcommand (if it lacks it)."""
    from biped_zmp.cli import main as cli

    parser = cli.build_parser()
    sub = _subparsers(parser)
    if sub is not None:
        if "campaign" in sub.choices:  # replace a placeholder with the full subcommand
            sub._name_parser_map.pop("campaign")  # noqa: SLF001
            sub._choices_actions[:] = [a for a in sub._choices_actions  # noqa: SLF001
                                       if a.dest != "campaign"]
        add_campaign_parser(sub)
    return parser


def run_cli(parser: argparse.ArgumentParser, argv=None) -> int:
    """Parse ``argv`` with one-line errors, run ``args.func(args)``; return the exit code.

    User errors (argparse errors, ``ValueError``, ``OSError``) print ``"biped-zmp: error:
    <message>"`` (one line) to stderr and return 2; Ctrl-C returns 130.
    """
    one_line_errors(parser)
    try:
        args = parser.parse_args(argv)
        return int(args.func(args) or 0)
    except UsageError as error:
        _print_error(error.message, error.prog)
        return 2
    except (ValueError, OSError) as error:
        _print_error(str(error) or type(error).__name__)
        return 2
    except KeyboardInterrupt:
        _print_error("interrupted")
        return 130


def _print_error(message: str, prog: str = PROG) -> None:
    line = " ".join(str(message).split())  # one line, whatever the message held
    print(f"{prog}: error: {line}", file=sys.stderr)


def main(argv=None) -> int:
    """The integrated ``biped-zmp`` entry point (what ``biped_zmp.cli.main.main`` should be)."""
    return run_cli(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
