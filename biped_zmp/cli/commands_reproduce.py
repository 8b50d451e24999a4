"""``biped-zmp reproduce`` and ``biped-zmp bench``: the whole paper in one command, and how
fast the cascade simulates (their options: :mod:`biped_zmp.cli.args_reproduce`)."""

from __future__ import annotations

import sys
from pathlib import Path

from biped_zmp.bench.benchmarks import profile_e1
from biped_zmp.bench.suite import run_benchmarks
from biped_zmp.cli.arguments import say
from biped_zmp.pipeline.reproduce import report_line, reproduce
from biped_zmp.util.progress import Progress

__all__ = ["cmd_reproduce", "cmd_bench"]


def cmd_reproduce(args) -> int:
    """``biped-zmp reproduce``: everything, then the claim count."""
    metrics = reproduce(
        args.out,
        jobs=args.jobs,
        quiet=args.quiet,
        frequency=not args.no_frequency,
        animations=not args.no_animations,
        backend=args.backend,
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
