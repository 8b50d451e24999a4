"""The re-planning outer loop's impulse thresholds on one foot (Caballero et al. 2004, sec. 4),
every variant at every push duration, printed and written as JSON.  A few CPU minutes
(each re-plan is a linear program): not part of ``reproduce``.

Usage::

    python analysis/push_replan_study.py [--variant held_terminal ...] [--duration 1 4]
        [--out out/push_replan.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from biped_zmp.experiments.impulse_study import PUSH_DURATIONS_S
from biped_zmp.experiments.push_replan_study import REPLAN_VARIANTS, replan_table


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--variant", nargs="+", choices=sorted(REPLAN_VARIANTS), default=list(REPLAN_VARIANTS)
    )
    p.add_argument(
        "--duration",
        type=float,
        nargs="+",
        default=list(PUSH_DURATIONS_S),
        help="push durations [s]",
    )
    p.add_argument("--out", default="out/push_replan.json", help="JSON output")
    args = p.parse_args(argv)
    rows = replan_table(tuple(args.variant), tuple(args.duration))
    for r in rows:
        print(
            f"{r.variant:14s} {r.push_duration_s:4.1f} s  survived {r.largest_survived_N_s:8.3f}"
            f"  fails {r.first_failing_N_s:8.3f} N s  ({r.runs} runs)",
            flush=True,
        )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps([dataclasses.asdict(r) for r in rows], indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
