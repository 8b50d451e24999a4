"""Linearize the true prototype and draw its Bode against eq. 9 (Caballero et al. 2004, sec. 7).

Drake's ``Linearize`` of plant + force-sensor estimator at the SMART centre and along the
trunk travel, inner loop as an ideal position servo; Bode against eq. 9 with the eq. 10
band; calibration numbers and the loop margins of eq. 16 (continuous and discrete) in
``metrics.json``.

Usage::

    python analysis/bode.py [--out out/bode] [--trunk 70 170 270 370 470] [--controller eq16]
"""

from __future__ import annotations

import argparse
import json

from biped_zmp.pipeline.frequency import linearize_command


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/bode", help="output directory")
    p.add_argument(
        "--trunk",
        type=float,
        nargs="+",
        default=[70.0, 170.0, 270.0, 370.0, 470.0],
        help="trunk motor angles [motor rad] of the operating points",
    )
    p.add_argument("--ankle", type=float, default=50.0, help="ankle motor angle [motor rad]")
    p.add_argument("--controller", choices=("eq15", "eq16"), default="eq16")
    args = p.parse_args(argv)
    m = linearize_command(
        args.out, trunk_motor_rad=args.trunk, ankle_motor_rad=args.ankle, controller=args.controller
    )
    print(json.dumps({k: m[k] for k in ("calibration", "loop")}, indent=2, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
