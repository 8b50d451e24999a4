"""The bumpless transfer judged on every switch of E6, of a three-region run and of a
three-region run on regulators designed by the measured-design chain, against the
counterfactual (the outgoing regulator kept on), for each transfer technique; the
before/after figures (cf. paper Fig. 27).

Usage::

    python analysis/bumpless.py [--out out/bumpless] [--backend kernel|drake]
"""

from __future__ import annotations

import argparse

from biped_zmp.experiments.bumpless import (
    BUMPLESS_BACKENDS,
    compare_transfers,
    three_region_e6_config,
)
from biped_zmp.experiments.scenarios import load_scenario, scenario_to_config
from biped_zmp.pipeline.designed_schedule_run import designed_three_region_run
from biped_zmp.report.bumpless_figures import bumpless_figure


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/bumpless", help="output directory")
    p.add_argument("--backend", default="kernel", choices=BUMPLESS_BACKENDS)
    args = p.parse_args(argv)
    case = load_scenario("e6_switching").case("scheduled")
    runs = (
        (
            "e6",
            "E6 scheduled (eq. 16 / C_red_E = eq. 16 / 0.507)",
            scenario_to_config(case),
            case.duration_s,
        ),
        (
            "three_regions",
            "three regions (eq. 16 / SMART gain ratio at 0, 125, 250 motor rad)",
            three_region_e6_config(),
            9.0,
        ),
    )
    # Logged at the controller's sample, as the other two (a switch is judged sample by sample).
    designed = designed_three_region_run(args.out, log_period_s=runs[1][2].log_period_s)
    runs += (
        (
            "designed_three_regions",
            "three designed regions (schedule.yaml, 0 / 125 / 250 motor rad)",
            designed.config,
            designed.duration_s,
        ),
    )
    for stem, title, config, duration in runs:
        evaluations = compare_transfers(config, duration, backend=args.backend)
        print(f"{title}:")
        for ev in evaluations:
            print(f"  {ev.transfer}: {'pass' if ev.passed else 'FAIL'}")
            for s in ev.switches:
                print(
                    f"    {s.from_region}->{s.to_region} at {s.time_s:.4f} s"
                    f"{' (speed at its limit)' if s.at_speed_limit else ''}: largest speed "
                    f"increment before {s.increment_before:.3f}, after {s.increment_after:.3f}, "
                    f"counterfactual after {s.counterfactual_increment_after:.3f} motor rad/s; "
                    f"|s - s_cf| {s.speed_deviation:.3f} (bound {s.speed_tracking_rms:.2f}), "
                    f"|gamma - gamma_cf| {s.position_deviation:.4f} (bound "
                    f"{s.position_tracking_max:.3f}) motor rad, |zmp - zmp_cf| "
                    f"{s.zmp_deviation:.1e}"
                )
        for path in bumpless_figure(evaluations, args.out, f"bumpless_{stem}", title):
            print(f"  wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
