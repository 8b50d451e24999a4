"""Run the benchmarks and write OUT/bench.json: ``biped-zmp bench`` from a source tree.

    python benchmarks/run.py                 # all of (a)-(e), about 5 minutes
    python benchmarks/run.py --quick         # smoke run (short runs, not the figures)
    python benchmarks/run.py --parts ab      # some of them
    python benchmarks/run.py --profile       # cProfile of one E1 run on each path

What each part measures and where the time goes: docs/speed.md.
"""

import sys

from biped_zmp.cli.main import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
