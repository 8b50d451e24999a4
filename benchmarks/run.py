"""Run the benchmarks of issue 6 and write bench.json (biped_zmp/bench.py).

    python benchmarks/run.py                 # all of (a)-(e), about 5 minutes
    python benchmarks/run.py --quick         # smoke run (short, not the issue's figures)
    python benchmarks/run.py --parts ab      # some of them
    python benchmarks/run.py --profile       # cProfile of one E1 run on each path
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from biped_zmp.bench.benchmarks import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
