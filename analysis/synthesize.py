"""Our H-infinity design (eq. 14) and the small-gain robust-stability table
(Caballero et al. 2004, sec. 7.2).

||W_G T||_inf < 1 with its peak frequency, pass or fail, for eqs. 15, 16 and ours (full and
BST-reduced), against eq. 10 on eq. 9 and, with identification results, against the fitted
cover; Bode of full against reduced (Fig. 18).

Usage::

    python analysis/synthesize.py [--out out/synthesize] [--identification out/identify]
        [--gamma-factor 1.01]
"""

from __future__ import annotations

import argparse

from biped_zmp.pipeline.frequency import synthesize_command


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/synthesize", help="output directory")
    p.add_argument(
        "--identification",
        default=None,
        help="identification.npz or the directory of analysis/identify.py",
    )
    p.add_argument(
        "--gamma-factor",
        type=float,
        default=1.01,
        help="central controller at this multiple of the optimal gamma",
    )
    p.add_argument("--reduced-order", type=int, default=6)
    args = p.parse_args(argv)
    m = synthesize_command(
        args.out,
        identification=args.identification,
        gamma_factor=args.gamma_factor,
        reduced_order=args.reduced_order,
    )
    for r in m["small_gain"]:
        print(
            f"{r['controller']:>13s}  {r['plant']:32s} ||W_G T|| = {r['peak']:.4g} at "
            f"{r['peak_frequency_rad_s']:.4g} rad/s: {'pass' if r['passes'] else 'FAIL'}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
