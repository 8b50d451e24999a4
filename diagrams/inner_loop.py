"""The sliding-mode inner loop alone: the estimated motor-space plant (Caballero et al. 2004,
eq. 3) driven by the sliding-mode controller, as one Drake diagram.

The reference is held at the SMART centres and the trunk motor starts ``--step`` motor rad
away from it: the response to a step of the trunk motor reference.  Builds the diagram,
prints its systems and ports, writes ``OUT/inner_loop.dot`` (and ``.svg`` when Graphviz is
installed), simulates it and prints how the trunk motor error and the sliding variable decay.

    python diagrams/inner_loop.py --out out/diagrams [--duration 0.5] [--step 20]
"""

import argparse
import time

import numpy as np

from biped_zmp.controllers.inner_loop import build_inner_loop_study
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.report.diagram_svg import describe_systems, write_graphviz


def _entry_time(t, inside) -> str:
    """When ``inside`` becomes true for good: the sample after its last false one."""
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return "0 ms"
    if outside[-1] + 1 >= t.size:
        return "not reached"
    return f"{t[outside[-1] + 1] * 1e3:.1f} ms"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/diagrams", help="output folder")
    parser.add_argument("--duration", type=float, default=0.5, help="simulated time [s]")
    parser.add_argument(
        "--step", type=float, default=20.0, help="trunk motor reference step [motor rad]"
    )
    args = parser.parse_args(argv)

    centre = tuple(EstimatedMotorModel().motor_centre_rad)
    study = build_inner_loop_study(
        amplitude_rad=(0.0, 0.0),
        centre_rad=centre,
        initial_state=(centre[0], centre[1] - args.step, 0.0, 0.0),
    )
    print(f"diagram {study.diagram.get_name()!r}:")
    for line in describe_systems(study.diagram):
        print("  " + line)
    for path in write_graphviz(study.diagram, args.out, "inner_loop"):
        print("wrote", path)

    t0 = time.perf_counter()
    logs = study.logs(study.simulate(args.duration))
    wall_s = time.perf_counter() - t0
    t, e = logs["t"], logs["x"][1] - logs["r"][1]
    phi = logs["phi"][1]
    s_a = study.controller.gains.s_a[1]
    print(
        f"trunk motor step of {args.step:g} motor rad; {args.duration:g} s simulated in "
        f"{wall_s:.2f} s wall"
    )
    for frac in (0.1, 0.02):
        print(
            f"  |e| within {frac:.0%} of the step from: "
            f"{_entry_time(t, np.abs(e) <= frac * abs(args.step))}"
        )
    print(
        f"  final error {e[-1]:+.4f} motor rad; |phi| <= s_a = {s_a:g} on "
        f"{np.mean(np.abs(phi[t > 0.5 * args.duration]) <= s_a):.0%} of the second half"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
