"""The claims of the paper's switched outer loop (Caballero et al. 2004, sec. 10, Fig. 27): the
centre/end schedule is reliable, and the transfer between the regulators is bumpless."""

from __future__ import annotations

import math

from biped_zmp.experiments.bumpless import (
    BumplessThresholds,
    evaluate_bumpless,
    scenario_case_config,
)
from biped_zmp.experiments.results import Claim, Evidence, Value, seconds, zmp_value
from biped_zmp.simulation.cascade import outer_loop_controller

__all__ = ["claims_e6", "bumpless_evidence", "no_switch_text"]

_E6_PAPER = (
    '"For the other areas located outside this region, another regulator, synthesized in '
    "similar way, can be employed (Figure 27). Such a configuration, where the outer loop "
    "regulator is commuting between C_red_C(s) and C_red_E(s) depending on the operation region, "
    'has been demonstrated to be very reliable in practice" (sec. 10)'
)

_NAMES = {0: "C_red_C", 1: "C_red_E"}


def _name(region) -> str:
    return _NAMES.get(region, f"region {region}")


def no_switch_text(case, calibration: str, trunk_set_point) -> str:
    """Why a run never switched: where the trunk set point went against the hand-over
    distances of the case's schedule under ``calibration``."""
    config = scenario_case_config(case, calibration)
    p = outer_loop_controller(config, config.initial_trunk_motor_rad).params
    c = p.trunk_centre_motor_rad
    lo, hi = trunk_set_point.min_motor_rad, trunk_set_point.max_motor_rad
    near = 0.0 if lo <= c <= hi else min(abs(lo - c), abs(hi - c))
    far = max(abs(lo - c), abs(hi - c))
    bands = ", ".join(
        f"inward below {d:.0f}, outward above {u:.0f}"
        for d, u in zip(p.region_switch_down_motor_rad, p.region_switch_up_motor_rad)
    )
    return (
        f"no switch on this run (the trunk set point stayed within {lo:.1f}-"
        f"{hi:.1f} motor rad, {near:.1f}-{far:.1f} from the centre; the regions hand over "
        f"{bands} motor rad from it): the scenario's loads never bring the trunk to a region "
        "boundary under this calibration"
    )


def claims_e6(sset, metrics, runs, ctx):
    case = sset.case("scheduled")
    c = metrics[case.name].closed
    sw = c.switching
    to_c = sum(1 for e in sw if e.to == 0)
    to_e = sum(1 for e in sw if e.to == 1)
    switched = to_c >= 1 and to_e >= 1
    # A claim about switching judged on a run that never switches is neither met nor missed;
    # E6.reliable's failure of what the run did show (an event not settled, the ZMP outside
    # the support) stays a failure (below).
    untested = no_switch_text(case, ctx.calibration, c.trunk_set_point) if not sw else ""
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
            verdict="untested" if untested and stable else switched and stable,
            figures=("fig27_switching",),
            notes=tuple(notes + ([f"switches at {switch_times} s"] if sw else [])),
            cases=(case.name,),
            # Failing with no switch: the failing rows, then why the run never switched.
            fail_text=untested
            or ("" if switched else "the scenario did not make the loop switch both ways"),
        )
    ]
    claims.append(_bumpless_claim(case, ctx, switched, untested))
    return claims


def bumpless_evidence(case_name: str, sw) -> Evidence:
    """One switch of :func:`~biped_zmp.experiments.bumpless.evaluate_bumpless` as a claim row:
    the largest speed increments before and after it and the counterfactual's, and the
    differences from the counterfactual against their bounds."""
    th_fail = []
    if not sw.increment_ok:
        th_fail.append(
            f"largest speed increment after {sw.increment_after:.3f} > 2 x "
            f"{max(1.0, sw.feedthrough_ratio):.2f} x "
            f"{max(sw.increment_before, sw.counterfactual_increment_after):.3f} motor rad/s"
        )
    if not sw.step_ok:
        th_fail.append(
            f"step of s - s_cf {sw.difference_step:.3f} > {sw.step_bound:.3f} motor rad/s"
        )
    if not sw.speed_ok:
        th_fail.append(
            f"|s - s_cf| {sw.speed_deviation:.2f} > tracking RMS {sw.speed_tracking_rms:.2f} "
            "motor rad/s"
        )
    if not sw.position_ok:
        th_fail.append(
            f"|gamma - gamma_cf| {sw.position_deviation:.3f} > tracking "
            f"{sw.position_tracking_max:.3f} motor rad"
        )
    if not sw.zmp_ok:
        th_fail.append(f"|zmp - zmp_cf| {sw.zmp_deviation:.4f} > 0.005")
    limit = " (speed set point at its limit)" if sw.at_speed_limit else ""
    if not sw.compared:
        # Every criterion holds with equality at zero: the switch tested nothing.
        th_fail = [
            "untested: every compared value is exactly 0 (both runs hold the speed set point "
            "at its limit through the window)"
        ]
    return Evidence(
        case_name,
        f"{_name(sw.from_region)} \u2192 {_name(sw.to_region)} at {sw.time_s:.2f} s{limit}",
        (
            # Resolutions coarser than a roundoff ensemble moves them (E6: increments by about
            # 0.01 motor rad/s, |s - s_cf| by 0.2, |gamma - gamma_cf| by 0.01 motor rad).
            Value("largest speed increment before", sw.increment_before, "motor rad/s", step=0.05),
            Value("after", sw.increment_after, "motor rad/s", step=0.05),
            Value(
                "counterfactual after", sw.counterfactual_increment_after, "motor rad/s", step=0.05
            ),
            Value("|s - s_cf|", sw.speed_deviation, "motor rad/s", step=0.5),
            Value("|gamma - gamma_cf|", sw.position_deviation, "motor rad", step=0.05),
            Value("|zmp - zmp_cf|", sw.zmp_deviation, step=0.0001),
        ),
        sw.passed if sw.compared else None,
        "; ".join(th_fail),
        "" if sw.compared else "untested",
    )


def _bumpless_claim(case, ctx, switched: bool, untested: str = "") -> Claim:
    """E6.bumpless on :func:`~biped_zmp.experiments.bumpless.evaluate_bumpless` (the compiled
    kernel) of the scheduled case under the claims' calibration: every switch against its
    counterfactual, none excluded; the tracking-mode transfer alone beside it, in the notes.
    ``untested``: why the run has no switch to judge (the verdict is then ``untested``)."""
    config = scenario_case_config(case, ctx.calibration)
    th = BumplessThresholds()
    ev = evaluate_bumpless(config, case.duration_s, transfer="observability", thresholds=th)
    before = evaluate_bumpless(config, case.duration_s, transfer="conditioning", thresholds=th)
    rows = tuple(bumpless_evidence(case.name, sw) for sw in ev.switches)
    notes = [
        "without the observability transfer (the standby regulator in tracking mode only): "
        + "; ".join(
            f"{_name(sw.from_region)} \u2192 {_name(sw.to_region)} at {sw.time_s:.2f} s: "
            f"largest speed increment after {sw.increment_after:.1f} motor rad/s against "
            f"{sw.increment_before:.1f} before and {sw.counterfactual_increment_after:.1f} in "
            f"the counterfactual, {'passes' if sw.passed else 'fails'}"
            for sw in before.switches
        )
    ]
    judged = ev.judged
    worst = max(judged, key=lambda sw: sw.increment_after, default=None)
    if untested and not ev.switches:
        verdict = "untested"
    elif not judged:
        verdict = "untested"
        untested = (
            f"every one of the {len(ev.switches)} switches has all its compared values "
            "exactly 0 (both runs at the speed limit): no switch was judged"
        )
    else:
        verdict = switched and ev.passed
    return Claim(
        id="E6.bumpless",
        claim="the switch between regulators is bumpless: against the run in which the "
        "outgoing regulator stays on, the speed and position set points and the ZMP show no "
        "step and no departure the loop would see, on every switch",
        paper_words=_E6_PAPER,
        paper_value="not printed (the paper switches; its transfer is this project's)",
        subject="project",
        reading=(
            f"Every switch, none excluded, against its counterfactual (the same run with the "
            f"region frozen from the switch on), in the {th.window_s:g} s after it at the "
            f"0.9 ms sample (the compiled kernel).  Thresholds: the largest speed increment "
            f"after the switch at most {th.increment_ratio_max:g} x |D_in / D_out| (>= 1) x "
            f"the larger of the largest before and the counterfactual's (floor "
            f"{th.increment_floor_motor_rad_per_s:g} motor rad/s); the step of s - s_cf at "
            "most the larger of the same two references plus |D_in - D_out| x the error's "
            "largest second difference in the window (the transfer continues the output and its first "
            "difference for an error that keeps its last increment, so the feedthroughs miss "
            "the next output by (D_in - D_out) x the error's departure from that ramp, its "
            "second difference); |s - s_cf| at most the inner loop's RMS speed-tracking error and "
            "|gamma - gamma_cf| at most its largest position-tracking error in the "
            f"counterfactual; |zmp - zmp_cf| at most {th.zmp_deviation_max:g}.  A switch "
            "whose compared values are all exactly 0 (both runs hold the speed set point at "
            "its limit through the window) meets every threshold without testing one: its row "
            "is untested and the verdict rests on the judged switches (untested if none)."
        ),
        values=(
            # The verdict rests on the judged switches; one whose compared values are all
            # exactly 0 (both runs at the speed limit through the window) is untested.
            Value("switches judged", len(judged), digits=2),
            Value("untested", len(ev.switches) - len(judged), digits=2),
            Value("passed", sum(sw.passed for sw in judged), digits=2),
            Value("of", len(judged), digits=2),
            # To 0.1 and 1 motor rad/s: a roundoff ensemble moves them by about 0.01 and 0.05.
            Value(
                "largest speed increment after a switch",
                worst.increment_after if worst else None,
                "motor rad/s",
                step=0.1,
            ),
            Value("before it", worst.increment_before if worst else None, "motor rad/s", step=0.1),
            Value(
                "tracking mode only",
                max((sw.increment_after for sw in before.switches), default=None),
                "motor rad/s",
                step=1.0,
            ),
        ),
        evidence=rows,
        verdict=verdict,
        figures=("fig27_switching", "bumpless_e6"),
        notes=tuple(notes),
        cases=(case.name,),
        fail_text=(untested if not judged else "")
        or ("" if switched else "the scenario did not make the loop switch both ways"),
    )
