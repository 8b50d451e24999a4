"""The re-planning outer loop's impulse thresholds on one foot (Caballero et al. 2004, sec. 4),
every variant at every push duration, printed and written as JSON after each row (an
interrupted study keeps the rows it finished).  The variants were compared on the impulse
study's durations (0.1, 0.3, 1, 4 s); the claim's held-out durations (2 and 3 s; no variant
was chosen on them) run with the inner loop alone's threshold beside them.  About 1 CPU-s per 1 s run, 2.5 per 4 s run (load 2).

Usage::

    python analysis/push_replan_study.py [--variant floor_lead ...] [--duration 1 2 4]
        [--out out/push_replan.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from biped_zmp.experiments.impulse_study import PUSH_DURATIONS_S, largest_survived_impulse
from biped_zmp.experiments.push_replan_study import (
    HELD_OUT_DURATIONS_S,
    REPLAN_VARIANTS,
    replan_threshold,
)
from biped_zmp.simulation.single_support import SingleSupportConfig, TrunkPush
from biped_zmp.simulation.single_support_fast import prepare_fast

_PEAK_FORCES_N = (20.0, 35.0, 50.0, 65.0, 80.0)  # the impulse study's grid, as 2 F T / pi
_SETTLE_S = 2.0


def _inner_loop_alone(duration_s: float) -> dict:
    """The inner loop alone's threshold at ``duration_s`` by the impulse study's rule."""
    cfg = SingleSupportConfig(closed_loop=False, push=TrunkPush(duration_s=duration_s))
    grid = tuple(2.0 / np.pi * f * duration_s for f in _PEAK_FORCES_N)
    run_s = cfg.push.start_time_s + duration_s + _SETTLE_S
    t = largest_survived_impulse(False, grid, base=cfg, duration_s=run_s)
    return {
        "variant": "inner_loop_alone",
        "push_duration_s": duration_s,
        "largest_survived_N_s": t.largest_survived_N_s,
        "first_failing_N_s": t.first_failing_N_s,
    }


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
        default=sorted(PUSH_DURATIONS_S + HELD_OUT_DURATIONS_S),
        help="push durations [s]",
    )
    p.add_argument("--out", default="out/push_replan.json", help="JSON output")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fast = prepare_fast(SingleSupportConfig(closed_loop=False))
    rows = []

    def keep(row: dict) -> None:
        row["held_out"] = row["push_duration_s"] not in PUSH_DURATIONS_S
        rows.append(row)
        out.write_text(json.dumps(rows, indent=1))  # after every row

    for d in args.duration:
        if d not in PUSH_DURATIONS_S:  # the impulse study's table has the others
            r = _inner_loop_alone(d)
            print(
                f"{'inner alone':14s} {d:4.1f} s  survived {r['largest_survived_N_s']:8.3f}"
                f"  fails {r['first_failing_N_s']:8.3f} N s  (held out)",
                flush=True,
            )
            keep(r)
    for v in args.variant:
        for d in args.duration:
            r = replan_threshold(v, d, fast=fast)
            print(
                f"{r.variant:14s} {r.push_duration_s:4.1f} s  survived "
                f"{r.largest_survived_N_s:8.3f}  fails {r.first_failing_N_s:8.3f} N s"
                f"  ({r.runs} runs{', held out' if d not in PUSH_DURATIONS_S else ''})",
                flush=True,
            )
            keep(dataclasses.asdict(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
