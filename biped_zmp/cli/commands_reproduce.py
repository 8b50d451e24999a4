"""``biped-zmp reproduce`` and ``biped-zmp bench``: the whole paper in one command, and how
fast the cascade simulates."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from biped_zmp.bench.benchmarks import profile_e1, run_benchmarks
from biped_zmp.cli.arguments import add_command, int_in, positive_int, say
from biped_zmp.pipeline.reproduce import report_line, reproduce
from biped_zmp.util.progress import Progress

__all__ = ["EXAMPLES", "add_parsers", "parts_option", "cmd_reproduce", "cmd_bench"]

EXAMPLES = {
    "reproduce": "biped-zmp reproduce --out out",
    "bench": "biped-zmp bench --out bench   (--quick for a smoke run)",
}


def parts_option(text: str) -> str:
    """``bench --parts``: some of the letters a-e."""
    if not text or set(text) - set("abcde"):
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the allowed range: letters from abcde (e.g. ab)"
        )
    return text


def add_parsers(subparsers) -> None:
    """Add ``reproduce`` and ``bench``."""
    p = add_command(
        subparsers,
        "reproduce",
        "the main job: identification, synthesis, "
        "reduction, all experiments, figures, metrics.json, report.md and "
        "report.html",
        cmd_reproduce,
        EXAMPLES["reproduce"],
        description="Everything on the built-in defaults, written under --out; "
        "finished simulations are cached there, so an interrupted "
        "run resumes.",
    )
    p.add_argument("--jobs", type=positive_int, default=2, help="worker processes")
    p.add_argument(
        "--no-frequency",
        action="store_true",
        help="skip the frequency-domain part (identification is the longest step)",
    )
    p.add_argument("--no-animations", action="store_true", help="skip the Meshcat animations")
    p = add_command(
        subparsers,
        "bench",
        "how fast the cascade simulates on each path (prints "
        "a table, writes OUT/bench.json; docs/speed.md)",
        cmd_bench,
        EXAMPLES["bench"],
    )
    p.add_argument("--quick", action="store_true", help="short smoke runs")
    p.add_argument(
        "--parts", type=parts_option, default="abcde", help="which measurements, letters a-e"
    )
    p.add_argument(
        "--repeats",
        type=int_in(1, 100),
        default=None,
        help="timing repeats (default: 3, 1 with --quick)",
    )
    p.add_argument(
        "--workers", type=int_in(1, 1024), default=2, help="processes for the sweep and the batch"
    )
    p.add_argument(
        "--profile",
        action="store_true",
        help="print a cProfile of a 2 s E1 run on each path instead",
    )


def cmd_reproduce(args) -> int:
    """``biped-zmp reproduce``: everything, then the claim count."""
    metrics = reproduce(
        args.out,
        jobs=args.jobs,
        quiet=args.quiet,
        frequency=not args.no_frequency,
        animations=not args.no_animations,
    )
    say(args)(report_line(args.out, metrics))
    return 0


def cmd_bench(args) -> int:
    """``biped-zmp bench``: the benchmark table and ``OUT/bench.json`` (or a profile)."""
    if args.profile:
        for which in ("drake_reference", "drake_cxx", "batch_scalar"):
            print(f"===== {which} =====")
            print(profile_e1(2.0, 20, which))
        return 0
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    n_parts = len(set(args.parts) - ({"e"} if args.quick else set()))  # --quick skips (e)
    # On stderr: stdout holds the table, as it always has.
    with Progress(n_parts, "bench", sys.stderr, args.quiet) as bar:
        run_benchmarks(
            out / "bench.json",
            quick=args.quick,
            repeats=args.repeats,
            workers=args.workers,
            print_table=not args.quiet,
            parts=args.parts,
            progress=bar,
        )
    say(args)(f"wrote {out / 'bench.json'}")
    return 0
