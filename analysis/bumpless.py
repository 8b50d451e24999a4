"""The bumpless transfer judged on every switch of E6, of a three-region run and of a
three-region run on regulators designed by the measured-design chain, against the
counterfactual (the outgoing regulator kept on), for each transfer technique; the
before/after figures (cf. paper Fig. 27).  Then the observability transfer of E6 and of the
three-region run again under load-cell noise seeds, beside the held-error law (the same law
without the error's slope, ``p = 0``), as ranges over the runs: the relay inner loop
amplifies roundoff, so one run's last digits are not a reading.

Usage::

    python analysis/bumpless.py [--out out/bumpless] [--backend kernel|drake]
        [--noise-std-N 0.5] [--seeds 3 7 11]

It also writes the readings' tables, from the same fields, to ``OUT/readings.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
from pathlib import Path

import numpy as np

import biped_zmp.controllers.outer_loop_law as law_module
from biped_zmp.experiments.bumpless import (
    BUMPLESS_BACKENDS,
    compare_transfers,
    evaluate_bumpless,
    three_region_e6_config,
)
from biped_zmp.experiments.scenarios import load_scenario, scenario_to_config
from biped_zmp.pipeline.designed_schedule_run import designed_three_region_run
from biped_zmp.report.bumpless_figures import bumpless_figure

_CRITERIA = ("increment", "step", "speed", "position", "zmp")
_TRANSFER_NAMES = {"observability": "observability (this law)", "conditioning": "tracking mode"}


def _fmt(x: float, digits: int = 3) -> str:
    return "0" if x == 0 else f"{x:.{digits}g}"


def _md_row(s, transfer: str) -> str:
    failed = [c for c in _CRITERIA if not getattr(s, f"{c}_ok")]
    limit = " (at the limit)" if s.at_speed_limit else ""
    return (
        f"| {s.from_region} -> {s.to_region} {s.time_s:.2f} s{limit} | {transfer} | "
        f"{s.increment_before:.3f} | {s.increment_after:.3f} | "
        f"{s.counterfactual_increment_after:.3f} | {_fmt(s.difference_step, 2)} / "
        f"{_fmt(s.step_bound, 3)} (+{s.difference_step_after_s * 1e3:.0f} ms) | "
        f"{_fmt(s.speed_deviation, 2)} / {s.speed_tracking_rms:.1f} | "
        f"{_fmt(s.position_deviation, 2)} / {s.position_tracking_max:.2f} | "
        f"{s.zmp_deviation:.1e} | {'fail: ' + ', '.join(failed) if failed else 'pass'} |"
    )


_MD_HEAD = (
    "| switch | transfer | largest increment before | after | cf after | step of s - s_cf "
    "/ bound (when) | max \\|s - s_cf\\| / bound | max \\|gamma - gamma_cf\\| / bound "
    "[motor rad] | max \\|zmp - zmp_cf\\| | verdict |\n|---|---|---|---|---|---|---|---|---|---|"
)
_MD_ENSEMBLE_HEAD = (
    "| switch | law | step of s - s_cf | bound | max \\|s - s_cf\\| | max \\|gamma - "
    "gamma_cf\\| | max \\|zmp - zmp_cf\\| | passed | held / slope step |\n"
    "|---|---|---|---|---|---|---|---|---|"
)


def _line(s) -> str:
    failed = [c for c in _CRITERIA if not getattr(s, f"{c}_ok")]
    return (
        f"    {s.from_region}->{s.to_region} at {s.time_s:.4f} s"
        f"{' (speed at its limit)' if s.at_speed_limit else ''}: largest speed "
        f"increment before {s.increment_before:.3f}, after {s.increment_after:.3f}, "
        f"counterfactual after {s.counterfactual_increment_after:.3f} motor rad/s; step of "
        f"s - s_cf {s.difference_step:.4f} at +{s.difference_step_after_s * 1e3:.1f} ms (bound "
        f"{s.step_bound - s.feedthrough_step:.3f} + "
        f"{s.feedthrough_step:.4f}; error's largest second difference "
        f"{s.error_second_difference:.2e}); |s - s_cf| {s.speed_deviation:.3f} (bound "
        f"{s.speed_tracking_rms:.2f}), |gamma - gamma_cf| {s.position_deviation:.4f} (bound "
        f"{s.position_tracking_max:.3f}) motor rad, |zmp - zmp_cf| {s.zmp_deviation:.1e}"
        + (f"; fails: {', '.join(failed)}" if failed else "")
    )


@contextlib.contextmanager
def _held_error_law():
    """The law with the slope column of every transfer map zeroed (``p = 0``): the
    held-error transfer the slope replaced, for comparison only (not a shipped option)."""
    maps = law_module.transfer_maps

    def held(*args, **kwargs):
        P, R, q, p = maps(*args, **kwargs)
        return P, R, q, np.zeros_like(p)

    law_module.transfer_maps = held
    try:
        yield
    finally:
        law_module.transfer_maps = maps


def _span(values, fmt: str) -> str:
    lo, hi = f"{min(values):{fmt}}", f"{max(values):{fmt}}"
    return lo if lo == hi else f"{lo}-{hi}"


def _ensemble(title, config, duration, backend, noise_std_N, seeds, md) -> None:
    """Per switch, ranges over the noise-free run and one run per seed, slope and held;
    markdown rows appended to ``md``."""
    variants = [config] + [
        dataclasses.replace(config, force_noise_std_N=noise_std_N, noise_seed=s) for s in seeds
    ]
    print(f"{title}, observability, over the noise-free run and {noise_std_N:g} N seeds {seeds}:")
    by_law = {}
    for name in ("slope", "held error"):
        with _held_error_law() if name == "held error" else contextlib.nullcontext():
            by_law[name] = [
                evaluate_bumpless(
                    c, duration, transfer="observability", backend=backend, reuse=False
                )
                for c in variants
            ]
    counts = {len(ev.switches) for evs in by_law.values() for ev in evs}
    md.append(f"\n**{title}**, over the noise-free run and {noise_std_N:g} N seeds {seeds}:\n")
    if len(counts) != 1:
        print(f"  the runs switch {sorted(counts)} times: no per-switch ranges")
        md.append(f"the runs switch {sorted(counts)} times: no per-switch ranges")
        return
    md.append(_MD_ENSEMBLE_HEAD)
    for i in range(counts.pop()):
        for name, evs in by_law.items():
            sws = [ev.switches[i] for ev in evs]
            first = sws[0]
            print(
                f"  {first.from_region}->{first.to_region} at "
                f"{_span([s.time_s for s in sws], '.3f')} s, {name}: step of s - s_cf "
                f"{_span([s.difference_step for s in sws], '.4f')} (bound "
                f"{_span([s.step_bound for s in sws], '.3f')}"
                f"), |s - s_cf| {_span([s.speed_deviation for s in sws], '.3f')}, "
                f"|gamma - gamma_cf| {_span([s.position_deviation for s in sws], '.4f')}, "
                f"|zmp - zmp_cf| {_span([s.zmp_deviation for s in sws], '.1e')}; passed "
                f"{sum(s.passed for s in sws)} of {len(sws)}"
            )
        slope = [ev.switches[i].difference_step for ev in by_law["slope"]]
        held = [ev.switches[i].difference_step for ev in by_law["held error"]]
        ratio = ""
        if min(slope) > 0:
            ratio = _span([h / s for h, s in zip(held, slope)], ".1f")
            print(f"    held / slope step of s - s_cf, run by run: {ratio}")
        for name, evs in by_law.items():
            sws = [ev.switches[i] for ev in evs]
            first = sws[0]
            lim = " (at the limit)" if all(s.at_speed_limit for s in sws) else ""
            md.append(
                f"| {first.from_region} -> {first.to_region} "
                f"{_span([s.time_s for s in sws], '.2f')} s{lim} | {name} | "
                f"{_span([s.difference_step for s in sws], '.2g')} | "
                f"{_span([s.step_bound for s in sws], '.2f')} | "
                f"{_span([s.speed_deviation for s in sws], '.2g')} | "
                f"{_span([s.position_deviation for s in sws], '.2g')} | "
                f"{_span([s.zmp_deviation for s in sws], '.1e')} | "
                f"{sum(s.passed for s in sws)} of {len(sws)} | "
                f"{ratio if name == 'held error' else ''} |"
            )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", default="out/bumpless", help="output directory")
    p.add_argument("--backend", default="kernel", choices=BUMPLESS_BACKENDS)
    p.add_argument(
        "--noise-std-N", type=float, default=0.5, help="load-cell noise of the ensemble [N]"
    )
    p.add_argument(
        "--seeds", type=int, nargs="*", default=[3, 7, 11], help="noise seeds (none: skip)"
    )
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
    ensemble = runs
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
    md = []
    for stem, title, config, duration in runs:
        evaluations = compare_transfers(config, duration, backend=args.backend)
        print(f"{title}:")
        md += [f"\n**{title}**:\n", _MD_HEAD]
        for ev in evaluations:
            print(f"  {ev.transfer}: {'pass' if ev.passed else 'FAIL'}")
            for s in ev.switches:
                print(_line(s))
                md.append(_md_row(s, _TRANSFER_NAMES.get(ev.transfer, ev.transfer)))
        for path in bumpless_figure(evaluations, args.out, f"bumpless_{stem}", title):
            print(f"  wrote {path}")
    if args.seeds:
        for _, title, config, duration in ensemble:
            _ensemble(title, config, duration, args.backend, args.noise_std_N, args.seeds, md)
    path = Path(args.out) / "readings.md"
    path.write_text("\n".join(md) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
