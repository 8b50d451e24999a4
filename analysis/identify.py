"""Simulated identification on the nonlinear prototype (paper section 7.1, Figs. 13-15).

Sinusoidal trunk set points of several amplitudes over 0.1-30 rad/s, estimated ZMP
measured, complex response at the excitation frequency; nominal fit (eq. 9's procedure) and
uncertainty cover (eq. 10).  Finished points are cached in ``OUT/points``: an interrupted
run resumes where it stopped.  The default sweep (3 amplitudes x 20 frequencies) takes about
5 minutes on 2 cores.

Usage::

    python analysis/identify.py [--out out/identify] [--amplitudes 20 50 100] [--n-frequencies 20]
        [--workers 2]
"""

from __future__ import annotations

import argparse
import json

from biped_zmp.pipeline.frequency import identify_command


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/identify", help="output directory")
    p.add_argument(
        "--amplitudes",
        type=float,
        nargs="+",
        default=None,
        help="trunk set-point amplitudes [motor rad] (default 20 50 100)",
    )
    p.add_argument(
        "--n-frequencies",
        type=int,
        default=20,
        help="log-spaced frequencies over 0.1-30 rad/s (default 20)",
    )
    p.add_argument("--settle", type=float, default=4.0, help="settling time [s]")
    p.add_argument("--measure", type=float, default=4.0, help="minimum analysis window [s]")
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    m = identify_command(
        args.out,
        amplitudes=args.amplitudes,
        n_frequencies=args.n_frequencies,
        settle_time_s=args.settle,
        min_measure_time_s=args.measure,
        max_workers=args.workers,
        quiet=args.quiet,
    )
    keys = (
        "rhp_zero_rad_s",
        "rhp_zero_relative_to_eq9",
        "families_bounded_by_eq10",
        "families_max_deviation_over_eq10",
        "wall_s_this_run",
    )
    print(json.dumps({k: m[k] for k in keys}, indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
