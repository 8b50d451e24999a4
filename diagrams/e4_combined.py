"""E4: platform rotation plus 1 kg masses (paper Fig. 25).

Runs the shipped scenario ``e4_combined`` (biped_zmp/scenarios/e4_combined.yaml) closed and open loop,
caches the runs under OUT/runs, writes the figures and OUT/e4_combined_metrics.json, and prints
each claim's verdict.

    python diagrams/e4_combined.py --out out
"""

import argparse

from biped_zmp.experiments.runs import run_and_report


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out", help="output directory (default: out)")
    parser.add_argument("--jobs", type=int, default=1, help="parallel simulations (default 1)")
    args = parser.parse_args(argv)
    run_and_report("e4_combined", args.out, progress=print, jobs=args.jobs)


if __name__ == "__main__":
    main()
