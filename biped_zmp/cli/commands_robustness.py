"""``biped-zmp robustness``: mu (robust stability and performance), disk margins and the
switching certificate of the outer-loop regulators (Caballero et al. 2004, secs. 7.2, 10).

Prints one table and writes ``OUT/robustness/robustness.json`` and its figures; the options
are in :mod:`biped_zmp.cli.args_robustness`.
"""

from __future__ import annotations

from biped_zmp.cli.arguments import say
from biped_zmp.experiments.switching_check import e6_switch_times, n_region_switch_times
from biped_zmp.pipeline.robustness import cover_from, format_table, robustness_run, schedules_for

__all__ = ["cmd_robustness"]

#: The --controller names that need no file (each is a built-in schedule).
BUILT_IN_SCHEDULES = ("all", "eq15", "eq16", "ours")


def cmd_robustness(args) -> int:
    """Run ``biped-zmp robustness``."""
    out = args.out / "robustness"
    # Both checked before anything is computed or written (a file is read again below: cheap).
    if args.controller not in BUILT_IN_SCHEDULES:
        schedules_for(args.controller)
    cover = cover_from(args.cover)
    times = None
    if not args.no_runs:
        times = {**e6_switch_times(), **n_region_switch_times()}
        say(args)("E6 and N-region runs: " + ", ".join(f"{k} {v:.3f} s" for k, v in times.items()))
    section = robustness_run(
        out,
        args.controller,
        cover=cover,
        synthesis=args.synthesis,
        switch_times=times,
        say=say(args),
    )
    print(format_table(section))
    say(args)(f"wrote {out / 'robustness.json'} and {len(section['figures'])} figure files")
    return 0
