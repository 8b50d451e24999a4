"""The claims of the paper's switched outer loop (Caballero et al. 2004, sec. 10, Fig. 27): the
centre/end schedule is reliable, and the transfer between the regulators is bumpless."""

from __future__ import annotations

import dataclasses
import math

from biped_zmp.experiments.bumpless import evaluate_bumpless
from biped_zmp.experiments.results import Claim, Evidence, Value, seconds, zmp_value
from biped_zmp.experiments.scenarios import scenario_to_config
from biped_zmp.model.calibrations import calibrated_prototype
from biped_zmp.simulation.cascade import default_outer_loop_params

__all__ = ["claims_e6"]

_E6_PAPER = (
    '"For the other areas located outside this region, another regulator, synthesized in '
    "similar way, can be employed (Figure 27). Such a configuration, where the outer loop "
    "regulator is commuting between C_red_C(s) and C_red_E(s) depending on the operation region, "
    'has been demonstrated to be very reliable in practice" (sec. 10)'
)

_NAMES = {0: "C_red_C", 1: "C_red_E"}


def _name(region) -> str:
    return _NAMES.get(region, f"region {region}")


def claims_e6(sset, metrics, runs, ctx):
    case = sset.case("scheduled")
    c = metrics[case.name].closed
    sw = c.switching
    to_c = sum(1 for e in sw if e.to == 0)
    to_e = sum(1 for e in sw if e.to == 1)
    switched = to_c >= 1 and to_e >= 1
    rows = []
    for ev in c.steps:
        ok = ev.settling_time_s is not None
        rows.append(
            Evidence(
                case.name,
                ev.label,
                (seconds(f"settling into \u00b1{ev.band:.2g}", ev.settling_time_s),),
                ok,
                "" if ok else f"not settled by {ev.window_s[1]:g} s",
            )
        )
    inside = c.time_outside_support_s == 0.0 and math.isfinite(c.margin)
    rows.append(
        Evidence(
            case.name,
            "support",
            (
                Value("ZMP outside the support", c.time_outside_support_s, "s", decimals=3),
                zmp_value("margin", c.margin),
            ),
            inside,
            "" if inside else f"ZMP outside the support for {c.time_outside_support_s:.3f} s",
        )
    )
    stable = all(r.ok for r in rows)
    notes = []
    if "centre_only" in {x.name for x in sset.cases}:
        cc = metrics["centre_only"].closed
        notes.append(
            "comparison, eq. 16 everywhere: "
            + ", ".join(
                f"settling {'not settled' if e.settling_time_s is None else f'{e.settling_time_s:.3g} s'}"
                for e in cc.steps
            )
            + f", margin {cc.margin:.4f}"
        )
    switch_times = ", ".join(f"{e.time_s:.2f}" for e in sw)
    claims = [
        Claim(
            id="E6.reliable",
            claim="switching between the centre and end regulators keeps the loop stable: it "
            "switches both ways, every event settles, the ZMP stays inside the support",
            paper_words=_E6_PAPER,
            paper_value="very reliable",
            reading="'Very reliable' read as: stable, every disturbance event settles, the ZMP "
            "never leaves the support, with at least one switch each way.",
            values=(
                Value("switches to C_red_C", to_c, digits=2),
                Value("to C_red_E", to_e, digits=2),
                Value("events settled", sum(bool(r.ok) for r in rows[:-1]), digits=2),
                Value("of", len(rows) - 1, digits=2),
                zmp_value("margin", c.margin),
            ),
            evidence=tuple(rows),
            verdict=switched and stable,
            figures=("fig27_switching",),
            notes=tuple(notes + ([f"switches at {switch_times} s"] if sw else [])),
            cases=(case.name,),
            fail_text="" if switched else "the scenario did not make the loop switch both ways",
        )
    ]
    claims.append(_bumpless_claim(case, ctx, switched))
    return claims


def _bumpless_claim(case, ctx, switched: bool) -> Claim:
    """E6.bumpless: every switch of the scheduled run judged against its counterfactual (the
    same run with the outgoing regulator kept on from the switch), none excluded
    (:func:`biped_zmp.experiments.bumpless.evaluate_bumpless`, on the kernel at the
    controller's 0.9 ms sample)."""
    config = scenario_to_config(
        case, closed_loop=True, params=calibrated_prototype(ctx.calibration)
    )
    outer = config.outer_loop or default_outer_loop_params(config.prototype)
    config = dataclasses.replace(config, outer_loop=outer, log_period_s=outer.sample_period_s)
    ev = evaluate_bumpless(config, case.duration_s, transfer=outer.bumpless_transfer)
    th = ev.thresholds
    rows = []
    for sw in ev.switches:
        failed = [
            name
            for name, ok in (
                ("speed increment", sw.increment_ok),
                ("step of the difference", sw.step_ok),
                ("speed deviation", sw.speed_ok),
                ("position deviation", sw.position_ok),
                ("ZMP deviation", sw.zmp_ok),
            )
            if not ok
        ]
        rows.append(
            Evidence(
                case.name,
                f"{_name(sw.from_region)} \u2192 {_name(sw.to_region)} at {sw.time_s:.2f} s",
                (
                    Value(
                        "largest speed increment before",
                        sw.increment_before,
                        "motor rad/s",
                        digits=1,
                    ),
                    Value("after", sw.increment_after, "motor rad/s", digits=1),
                    Value(
                        "counterfactual after",
                        sw.counterfactual_increment_after,
                        "motor rad/s",
                        digits=1,
                    ),
                    Value("speed deviation", sw.speed_deviation, "motor rad/s", digits=1),
                    Value("position deviation", sw.position_deviation, "motor rad", digits=1),
                    Value("ZMP deviation", sw.zmp_deviation, digits=1),
                ),
                sw.passed,
                "" if sw.passed else "fails " + ", ".join(failed),
            )
        )
    before = max((s.increment_before for s in ev.switches), default=None)
    after = max((s.increment_after for s in ev.switches), default=None)
    return Claim(
        id="E6.bumpless",
        claim="the transfer between the centre and end regulators is bumpless: at every switch "
        "the trunk set point and the ZMP continue as with the outgoing regulator kept on",
        paper_words="not printed: this project's criterion for a smooth transfer, against the "
        "counterfactual run",
        paper_value="not printed",
        reading=f"Every switch, none excluded, against the same run with the outgoing regulator "
        f"kept on from the switch ({outer.bumpless_transfer} transfer), over the "
        f"{th.window_s:g} s after it at the controller's 0.9 ms sample: the speed set point's "
        f"largest increment at most {th.increment_ratio_max:g} x the larger of its largest "
        "before the switch and the counterfactual's after it (scaled by the feedthrough "
        f"ratio, floor {th.increment_floor_motor_rad_per_s:g} motor rad/s); the difference to "
        "the counterfactual steps by no more than the increments before plus what the "
        "feedthroughs make of the error; the speed and position set points within the inner "
        "loop's own tracking error of the counterfactual; the ZMP within "
        f"{th.zmp_deviation_max:g} of it (docs/bumpless.md).",
        values=(
            Value("switches judged", len(ev.switches), digits=2),
            Value("passed", sum(s.passed for s in ev.switches), digits=2),
            Value("largest speed increment before a switch", before, "motor rad/s", digits=1),
            Value("after", after, "motor rad/s", digits=1),
        ),
        evidence=tuple(rows),
        verdict=switched and ev.completed and ev.passed,
        figures=("fig27_switching",),
        cases=(case.name,),
        fail_text=""
        if switched and ev.completed
        else "the scenario did not make the loop switch both ways or the run stopped",
    )
