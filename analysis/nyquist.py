"""Nyquist of the ZMP loop for every identified family member (paper Figs. 18-19).

Full (eq. 15) and reduced (eq. 16) controllers, optionally ours too; needs the
identification results (``identification.npz`` from ``analysis/identify.py``), or runs the
identification into OUT first.

Usage::

    python analysis/nyquist.py [--out out/nyquist] [--identification out/identify] [--ours]
"""

from __future__ import annotations

import argparse
import json

from biped_zmp.pipeline.frequency import nyquist_command


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/nyquist", help="output directory")
    p.add_argument(
        "--identification",
        default=None,
        help="identification.npz or the directory of analysis/identify.py",
    )
    p.add_argument("--ours", action="store_true", help="also our synthesized controllers")
    args = p.parse_args(argv)
    m = nyquist_command(args.out, identification=args.identification, include_ours=args.ours)
    print(
        json.dumps(
            {"members": m["members"], "eq15_vs_eq16": m["eq15_vs_eq16_0p1_100"]},
            indent=2,
            default=str,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
