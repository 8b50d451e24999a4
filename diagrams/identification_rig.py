"""The sine identification rig of Caballero et al. 2004, sec. 7.1, as one Drake diagram: the
prototype and its force-sensor ZMP estimator, held by the sliding-mode inner loop, with the
trunk motor set point ``centre + A sin(w t)`` and the outer loop open.

Builds the rig for one amplitude and frequency, prints its systems and ports, writes
``OUT/identification_rig.dot`` (and ``.svg`` when Graphviz is installed), simulates it, fits
the fundamental of the ZMP and of the set point over whole periods after the transient, and
prints the harmonic gain and phase against eq. 9 at that frequency.

    python diagrams/identification_rig.py --out out/diagrams [--amplitude 50] [--frequency 2]
"""

import argparse
import cmath
import math
import time

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

from biped_zmp.paper import equations as pm
from biped_zmp.report.diagram_svg import describe_systems, write_graphviz
from biped_zmp.sysid.identification import (
    SineExperimentConfig,
    build_sine_experiment,
    extract_harmonic,
    measurement_window,
)


def _db_deg(g: complex) -> str:
    return f"{20 * math.log10(abs(g)):7.2f} dB {math.degrees(cmath.phase(g)):8.2f} deg"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="out/diagrams", help="output folder")
    parser.add_argument(
        "--amplitude", type=float, default=50.0, help="trunk set-point amplitude A [motor rad]"
    )
    parser.add_argument("--frequency", type=float, default=2.0, help="w [rad/s]")
    parser.add_argument(
        "--settle",
        type=float,
        default=4.0,
        help="transient left out before the analysis window [s]",
    )
    parser.add_argument(
        "--measure", type=float, default=4.0, help="shortest analysis window (whole periods) [s]"
    )
    args = parser.parse_args(argv)

    w = args.frequency
    config = SineExperimentConfig(
        amplitudes_motor_rad=(args.amplitude,),
        frequencies_rad_s=(w,),
        settle_time_s=args.settle,
        min_measure_time_s=args.measure,
    )
    # Log a whole number of integration steps, at least samples_per_period per period.
    steps_per_log = max(
        1,
        int(
            min(config.max_log_period_s, 2 * math.pi / w / config.samples_per_period)
            / config.step_s
            + 1e-9
        ),
    )
    log_period_s = steps_per_log * config.step_s
    diagram, plant, x0, logs = build_sine_experiment(args.amplitude, w, config, log_period_s)
    print(f"diagram {diagram.get_name()!r}:")
    for line in describe_systems(diagram):
        print("  " + line)
    for path in write_graphviz(diagram, args.out, "identification_rig"):
        print("wrote", path)

    t_start, n_periods, t_end = measurement_window(w, config)
    simulator = Simulator(diagram)
    plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()).SetContinuousState(x0)
    ResetIntegratorFromFlags(simulator, config.integrator, config.step_s)
    simulator.get_mutable_integrator().set_fixed_step_mode(True)
    simulator.Initialize()
    t0 = time.perf_counter()
    simulator.AdvanceTo(t_end + 2 * log_period_s)  # two samples past the window's end
    wall_s = time.perf_counter() - t0

    context = simulator.get_context()
    zmp_log = logs["zmp"].FindLog(context)
    t = zmp_log.sample_times()
    fit = dict(t_start=t_start, n_periods=n_periods, n_harmonics=config.n_harmonics)
    zmp = extract_harmonic(t, zmp_log.data()[0], w, **fit)
    reference = extract_harmonic(t, logs["reference"].FindLog(context).data()[1], w, **fit)
    motor = extract_harmonic(t, logs["motor_state"].FindLog(context).data()[1], w, **fit)
    g_ref = zmp.phasor / reference.phasor
    g_motor = zmp.phasor / motor.phasor
    g_eq9 = complex(np.squeeze(pm.plant_gp()(1j * w)))

    print(
        f"A = {args.amplitude:g} motor rad, w = {w:g} rad/s: {t_end:.2f} s simulated in "
        f"{wall_s:.1f} s wall; window {t_start:g}-{t_end:.2f} s ({n_periods} periods)"
    )
    print(
        f"  ZMP / set point      {_db_deg(g_ref)}  (fundamental fraction "
        f"{zmp.fundamental_fraction:.4f})"
    )
    print(f"  ZMP / trunk motor    {_db_deg(g_motor)}")
    print(f"  eq. 9 G_P(jw)        {_db_deg(g_eq9)}")
    ratio = g_motor / g_eq9
    print(f"  measured / eq. 9     {_db_deg(ratio)}  (|G/G_P - 1| = {abs(ratio - 1):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
