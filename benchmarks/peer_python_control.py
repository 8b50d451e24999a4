"""Time the python-control peer of the E1 closed loop (biped_zmp.bench.peer_python_control).

python benchmarks/peer_python_control.py [DURATION_S]     # default 2 s simulated
"""

import sys

from biped_zmp.bench.benchmarks import bench_peer


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    duration_s = float(argv[0]) if argv else 2.0
    r = bench_peer(duration_s, repeats=1)
    print(
        f"python-control peer: {duration_s:g} s simulated in {r['best_wall_s']:.2f} s wall "
        f"({r['best_cpu_s']:.2f} s CPU): {r['real_time_factor']:.2f} x real time; "
        f"final ZMP {r['final_zmp']:.5f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
