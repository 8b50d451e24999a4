"""The whole cascade as one Drake diagram: plant, force-sensor ZMP estimator, sliding-mode
inner loop and H-infinity ZMP outer loop, under a 1 kg load step on the front of the foot
(experiment E1, Caballero et al. 2004, Fig. 21).

Builds the diagram, prints its systems and ports, writes ``OUT/cascade.dot`` (and
``OUT/cascade.svg`` when Graphviz is installed), simulates it and prints the ZMP's peak
deviation and settling time after the load.

    python diagrams/cascade.py --out out/diagrams [--duration 5]
"""

import argparse
import time

from biped_zmp.experiments.metrics import settling_time, stability_margin
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.report.diagram_svg import describe_systems, write_graphviz
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

LOAD_TIME_S = 1.0
SETTLING_BAND = 0.02  # normalised ZMP (+-1 = foot edge)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/diagrams", help="output folder")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
    parser.add_argument("--mass", type=float, default=1.0, help="load mass [kg]")
    args = parser.parse_args(argv)

    config = CascadeConfig(foot_loads=[FootLoad(args.mass, 0.09, LOAD_TIME_S)])
    cascade = build_cascade_diagram(config)
    print(f"diagram {cascade.diagram.get_name()!r}:")
    for line in describe_systems(cascade.diagram):
        print("  " + line)
    for path in write_graphviz(cascade.diagram, args.out, "cascade", hide="^log_"):
        print("wrote", path)

    t0 = time.perf_counter()
    log = cascade.simulate(args.duration)
    wall_s = time.perf_counter() - t0
    zmp = log["zmp"][0]
    peak = stability_margin(log.t, zmp, config.zmp_reference, t_start=LOAD_TIME_S)
    settle = settling_time(log.t, zmp, config.zmp_reference, SETTLING_BAND, t_start=LOAD_TIME_S)
    print(
        f"{args.mass:g} kg at +0.09 m, placed at {LOAD_TIME_S:g} s; {args.duration:g} s "
        f"simulated in {wall_s:.1f} s wall"
    )
    print(f"peak |ZMP - reference| after the load: {peak:.4f} (normalised)")
    print(
        "settling time into +-{:g}: {}".format(
            SETTLING_BAND, "not settled" if settle is None else f"{settle:.2f} s"
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
