"""The claims of the paper's periodic-disturbance experiments (Caballero et al. 2004, secs.
8.3, 8.4 and 9, Figs. 24-26): E3's margin ratio under a one-sided platform sinusoid, E4's
bound under the combination, E5's feedforward factor under an ankle sinusoid."""

from __future__ import annotations

import math

from biped_zmp.experiments.claim_bounds import (
    ankle_authority,
    feasibility_bound,
    sensitivity_at,
)
from biped_zmp.experiments.results import Bound, Claim, Evidence, Value, zmp_value
from biped_zmp.model.calibrations import calibrated_prototype, printed_static_gain_ratio
from biped_zmp.model.statics import static_zmp_sensitivities

__all__ = [
    "E3_RATIO_MIN",
    "E3_RATIO_MAX",
    "TRACKING_INSIDE_MIN",
    "RULE_MISS_MAX",
    "E4_PAPER_BOUND",
    "E4_PAPER_OPEN_MARGIN",
    "claims_e3",
    "claims_e4",
    "claims_e5",
    "rule_text",
]

#: E3's printed margins, "before it was 0.2 and now it is 0.1" (Caballero et al. 2004, sec.
#: 8.3), each to one significant digit: the 0.1 stands for any closed-loop margin that prints
#: so, 0.05-0.15 (half a unit of its digit either side), against the open loop's 0.2.  The
#: ratio closed/open the paper's words support is therefore 0.25-0.75 (its 0.5 within the
#: printed precision), and a rescaled E3 keeps the same ratio.
E3_PAPER_OPEN_MARGIN = 0.2
E3_PAPER_CLOSED_MARGIN = 0.1
E3_PRINTED_HALF_UNIT = 0.05
E3_RATIO_MIN = (E3_PAPER_CLOSED_MARGIN - E3_PRINTED_HALF_UNIT) / E3_PAPER_OPEN_MARGIN
E3_RATIO_MAX = (E3_PAPER_CLOSED_MARGIN + E3_PRINTED_HALF_UNIT) / E3_PAPER_OPEN_MARGIN

#: E4's bound on the closed-loop margin, "kept below 0.1" (Caballero et al. 2004, sec. 8.4).
E4_PAPER_BOUND = 0.1
#: The open-loop margin that bound was set against: the paper prints none for Fig. 25, whose
#: platform motion is E3's, so the scenario sizes it at E3's printed open-loop margin "before it
#: was 0.2" (sec. 8.3, Fig. 24).  A rescaled E4 scales the bound with the disturbance:
#: closed <= (E4_PAPER_BOUND / E4_PAPER_OPEN_MARGIN) x open.
E4_PAPER_OPEN_MARGIN = 0.2

#: A rescaled claim is judged only where its amplitude rule's own run lands within this
#: fraction of the target: the rules scale linearly, and the ZMP is linear in the amplitude
#: while nothing saturates (E3's rules land within 0.5 %, tests/test_experiments.py); a larger
#: miss means the scaled run is not the situation the claim's threshold was set for.
RULE_MISS_MAX = 0.05

#: A disturbed joint tracks its reference when it is inside its sliding band on at least this
#: fraction of the samples: the relay's chatter alone keeps a joint that follows its reference
#: inside on 85-98 % of them (every E1 joint, the E5 ankle at the in-reach amplitude, whose
#: peak speed is 0.6 x the no-load speed), and an ankle asked for more than its no-load speed
#: falls to 40 % (docs/experiments.md).
TRACKING_INSIDE_MIN = 0.8


def rule_text(rule) -> str:
    """How a rule-scaled case got its amplitude, and how far its own run missed the target."""
    if rule is None:
        return ""
    text = (
        f"Amplitude by rule: open-loop {rule.measure.replace('_', ' ')} {rule.target:.4f} "
        f"(probe {rule.probe_value:.4f}, factor {rule.factor:.3f})"
    )
    if rule.clipped and rule.wanted_amplitude is not None:
        text += f", clipped: the rule wanted {rule.wanted_amplitude:.0f}"
    if rule.miss_fraction is not None and abs(rule.miss_fraction) >= 0.005:
        text += (
            f"; the run gives {rule.achieved:.4f}, {100 * rule.miss_fraction:+.0f} % off the target"
        )
    return text + "."


_E3_PAPER = (
    '"the controller is only able to stabilize the mean changes of the reference signal. '
    "However, this control action is very valuable, because it permits us to maximize the robot "
    'ZMP stability margin (before it was 0.2 and now it is 0.1 ...)" (sec. 8.3, Fig. 24)'
)


def _e3_claim(cid, sset, metrics, ctx, case_name, what, rescaled=""):
    case = sset.case(case_name)
    cm = metrics[case_name]
    c, o = cm.closed, cm.open
    ratio = c.margin / o.margin
    f = case.disturbances.platform_sinusoids[0].frequency_hz
    s_mag = sensitivity_at(f)
    ok = E3_RATIO_MIN <= ratio <= E3_RATIO_MAX
    # In reach the ratio's roundoff ensemble reaches 0.62495, at the two-decimal edge 0.625:
    # one decimal there (docs/experiments.md).
    values = (
        zmp_value("open margin", o.margin),
        zmp_value("closed margin", c.margin),
        Value("ratio", ratio, decimals=1 if rescaled else 2),
    )
    # With the oscillation kept (|S| about 1), the margin falls only by the static correction:
    # the band's loosest end needs a correction of (1 - E3_RATIO_MAX) x the open-loop margin.
    need = (1.0 - E3_RATIO_MAX) * o.margin
    bound = feasibility_bound(ctx.authority, -math.copysign(need, o.mean_deviation))
    if ok:
        why = ""
    elif ratio > E3_RATIO_MAX:
        why = f"ratio {values[2].number()} > {E3_RATIO_MAX:g}"
    else:
        why = f"ratio {values[2].number()} < {E3_RATIO_MIN:g}"
    row = Evidence(
        case_name,
        "",
        values
        + (
            zmp_value("mean open", o.mean_deviation, signed=True),
            zmp_value("mean closed", c.mean_deviation, signed=True),
            zmp_value("amplitude open", o.amplitude),
            zmp_value("amplitude closed", c.amplitude),
        ),
        ok,
        why,
    )
    notes = [f"|S| at {f:g} Hz is {s_mag:.2f}"]
    lim = c.limits.named()
    if lim:
        notes.append("limits hit (closed loop): " + ", ".join(lim))
    # Infeasible only where the margin stays above the band for want of authority; below it
    # the loop did more than the paper's 0.1, a miss the bound does not explain.
    short = ratio > E3_RATIO_MAX and bound.exceeded
    verdict = "pass" if ok else ("infeasible" if short else "fail")
    reading = (
        "The platform swings to one side of level (tilt step A plus A sin, mean about equal to "
        f"amplitude) at {f:g} Hz, where |S| = {s_mag:.2f}: the loop can only move the mean. "
        + what
        + f" The paper prints its margins to one significant digit, {E3_PAPER_OPEN_MARGIN:g} "
        f"open and {E3_PAPER_CLOSED_MARGIN:g} closed: any closed-loop margin from "
        f"{E3_PAPER_CLOSED_MARGIN - E3_PRINTED_HALF_UNIT:g} to "
        f"{E3_PAPER_CLOSED_MARGIN + E3_PRINTED_HALF_UNIT:g} prints 0.1, so the ratio the "
        f"paper supports is {E3_RATIO_MIN:g}-{E3_RATIO_MAX:g}."
    )
    reading += (" " + rule_text(cm.amplitude_rule)) if cm.amplitude_rule else ""
    return Claim(
        id=cid,
        claim=f"closed/open ZMP stability margin ratio in {E3_RATIO_MIN:g}-{E3_RATIO_MAX:g} "
        "(the paper's 0.2 -> 0.1 to its printed digit) under a one-sided platform sinusoid ("
        + what[:1].lower()
        + what[1:].rstrip(".")
        + ")",
        paper_words=_E3_PAPER,
        paper_value="0.2 \u2192 0.1 (ratio 0.5)",
        reading=reading,
        values=values,
        evidence=(row,),
        verdict=verdict,
        figures=("fig24_platform_sinusoid",),
        bound=bound,
        notes=tuple(notes),
        cases=(case_name,),
        rescaled=rescaled,
    )


def claims_e3(sset, metrics, runs, ctx):
    names = {c.name for c in sset.cases}
    claims = [
        _e3_claim(
            "E3.margin", sset, metrics, ctx, "one_sided", "At the paper's open-loop margin 0.2."
        )
    ]
    if "one_sided_in_reach" in names:
        claims.append(
            _e3_claim(
                "E3.margin_in_reach",
                sset,
                metrics,
                ctx,
                "one_sided_in_reach",
                "With the open-loop margin at the trunk's static reach.",
                rescaled="rescaled: the open-loop margin is the trunk's static reach, not the "
                "paper's 0.2",
            )
        )
    if "level_mean" in names:
        cm = metrics["level_mean"]
        f = sset.case("level_mean").disturbances.platform_sinusoids[0].frequency_hz
        text = (
            f"sensitivity case level_mean (zero-mean sinusoid at {f:g} Hz, |S| = "
            f"{sensitivity_at(f):.2f}): margin open {cm.open.margin:.3f} -> closed "
            f"{cm.closed.margin:.3f}"
        )
        claims[0].notes = claims[0].notes + (text,)
    return claims


_E4_PAPER = (
    '"This has been accomplished by rotating the platform and by placing/withdrawing masses on '
    'the foot surface (1 kg) ... the stability margin for the ZMP is kept below 0.1" (sec. 8.4); '
    '"a combination of sinusoidal platform movement and with the placement of masses" (Fig. 25)'
)


def _load_shifts(case, params) -> list[float]:
    """Each foot load's static ZMP shift m x / ((M + m) L/2): an amplitude rule scales the
    platform only, so these stay as they are."""
    out = []
    for ld in case.disturbances.foot_loads:
        lever_kg_m = (params.total_mass_kg + ld.mass_kg) * 0.5 * params.foot.length_m
        out.append(ld.mass_kg * ld.position_m / lever_kg_m)
    return out


def _e4_claim(cid, sset, metrics, ctx, case_name, rescaled=False):
    case = sset.case(case_name)
    cm = metrics[case_name]
    c, o = cm.closed, cm.open
    d = case.disturbances
    rule = cm.amplitude_rule
    scale = E4_PAPER_BOUND / E4_PAPER_OPEN_MARGIN
    # At the paper's disturbance the paper's 0.1; rescaled, the same fraction of the open loop.
    limit = scale * o.margin if (rescaled and o is not None) else E4_PAPER_BOUND
    # In reach the roundoff ensemble puts the closed-loop margin at 0.01845-0.01860, across
    # the two-digit boundary 0.0185, and the ratio at 0.679-0.684, 0.001 short of 0.685: one
    # digit and one decimal there; the ratio still carries the verdict (docs/experiments.md).
    values = [zmp_value("closed-loop margin", c.margin, digits=1 if rescaled else 2)]
    if o is not None:
        values.append(zmp_value("open-loop margin", o.margin))
        values.append(Value("closed/open", c.margin / o.margin, decimals=1 if rescaled else 2))
    travel = Value("trunk at its travel limit", c.limits.travel_fraction, "%", decimals=0)
    below_bound = c.margin <= limit
    below_open = o is None or c.margin < o.margin
    limit_text = f"{scale:g} x open" if rescaled and o is not None else f"{E4_PAPER_BOUND:g}"
    why = []
    if not below_bound:
        why.append(f"closed {values[0].number()} > {limit_text}")
    if not below_open:
        why.append(f"closed {values[0].number()} >= open {values[1].number()}")
    ok = below_bound and below_open
    verdict = "pass" if ok else "fail"
    bound = None
    if o is not None and not below_bound:
        bound = feasibility_bound(ctx.authority, -math.copysign(o.margin - limit, o.mean_deviation))
        if bound.exceeded:
            verdict = "infeasible"
    fail_text = ""
    params = calibrated_prototype(ctx.calibration)
    shifts = _load_shifts(case, params)
    if rescaled and rule is not None and rule.miss_fraction is not None:
        if abs(rule.miss_fraction) > RULE_MISS_MAX:
            verdict = "untested"
            largest = max(shifts, key=abs, default=0.0)
            fail_text = (
                f"the amplitude rule's run gives an open-loop margin of "
                f"{zmp_value('', rule.achieved).number()}, "
                f"{Value('', rule.miss_fraction, '%', step=5, signed=True).number()} off its "
                f"target {zmp_value('', rule.target).number()} (more than "
                f"{100 * RULE_MISS_MAX:g} %)"
            )
            if rule.scaled_foot_loads:
                fail_text += (
                    ": the rule scales the platform and the masses together, and the open loop "
                    "is not proportional to them over this range"
                )
            else:
                fail_text += (
                    ": the rule scales the platform only, and the masses' static shifts "
                    "m x / ((M + m) L/2) stay "
                    + " / ".join(zmp_value("", x, signed=True).number() for x in shifts)
                    + (
                        ", the largest alone beyond the target"
                        if abs(largest) > rule.target
                        else ""
                    )
                )
    notes = []
    lim = c.limits.named()
    if lim:
        notes.append("limits hit (closed loop): " + ", ".join(lim))
    parts = []
    for x in d.platform_sinusoids:
        parts.append(f"a {x.amplitude_rad:.4f} rad, {x.frequency_hz:g} Hz platform sinusoid")
    for x in d.platform_steps:
        parts.append(f"a {x.amplitude_rad:+.4f} rad platform step at {x.start_time_s:g} s")
    masses = ", ".join(
        f"{Value('', ld.mass_kg, 'kg', digits=2).number()} at {ld.position_m:+.2f} m "
        f"({ld.place_time_s:g}-{ld.remove_time_s:g} s)"
        for ld in d.foot_loads
    )
    # The claim's own masses (the paper's 1 kg, or scaled with the platform by the rule).
    mass_text = " / ".join(
        dict.fromkeys(Value("", ld.mass_kg, "kg", digits=2).number() for ld in d.foot_loads)
    )
    if rescaled:
        need = (
            f"the closed-loop margin at most {scale:g} x the open loop's (the paper's "
            f"{E4_PAPER_BOUND:g} against the open-loop {E4_PAPER_OPEN_MARGIN:g} of its "
            "disturbance, sec. 8.3-8.4, scaled with the disturbance)"
        )
    else:
        need = (
            f"the closed-loop margin at most {E4_PAPER_BOUND:g} and below the open loop's (the "
            "loop must be what keeps it there)"
        )
    reading = (
        f"{'; '.join(parts) or 'no platform motion'}; masses {masses or 'none'}. The claim needs "
        f"{need}; margin over the whole run from the first event. The trunk's time at its "
        "travel limit is in the row: there the trunk does not follow the loop."
    )
    reading += (" " + rule_text(rule)) if rule else ""
    rescaled_text = ""
    if rescaled and rule is not None:
        reach = ctx.authority.static_reach_zmp
        amp = max((abs(x.amplitude_rad) for x in d.platform_sinusoids), default=0.0)
        got = rule.achieved if rule.achieved is not None else math.nan
        scaled_masses = (
            f"masses {mass_text} (scaled with the platform), " if rule.scaled_foot_loads else ""
        )
        rescaled_text = (
            f"rescaled: platform amplitude {Value('', amp, 'rad', digits=2).number()}, "
            f"{scaled_masses}open-loop "
            f"margin {zmp_value('', got).number()} = "
            f"{Value('', got / reach, decimals=1).number()} x the trunk's static reach (rule "
            f"target {rule.target_setting:g} x), not the paper's {E4_PAPER_OPEN_MARGIN:g}"
        )
    claim_text = (
        f"ZMP stability margin at most {scale:g} x the open loop's (the paper's "
        f"{E4_PAPER_BOUND:g} against {E4_PAPER_OPEN_MARGIN:g}) under platform motion plus "
        f"{mass_text} masses placed and removed"
        if rescaled
        else f"ZMP stability margin at most {E4_PAPER_BOUND:g}, and below the open loop's, "
        f"under platform motion plus {mass_text} masses placed and removed"
    )
    return Claim(
        id=cid,
        claim=claim_text,
        paper_words=_E4_PAPER,
        paper_value="below 0.1",
        reading=reading,
        values=tuple(values),
        evidence=(Evidence(case_name, "", tuple(values) + (travel,), ok, ", ".join(why)),),
        verdict=verdict,
        figures=("fig25_combined",),
        bound=bound,
        notes=tuple(notes),
        cases=(case_name,),
        rescaled=rescaled_text,
        fail_text=fail_text,
    )


def claims_e4(sset, metrics, runs, ctx):
    names = [c.name for c in sset.cases]
    main = names[0]
    claims = [_e4_claim("E4.margin", sset, metrics, ctx, main)]
    reach = [n for n in names[1:] if n == f"{main}_in_reach"]
    if reach:
        claims.append(_e4_claim("E4.margin_in_reach", sset, metrics, ctx, reach[0], rescaled=True))
    return claims


_E5_PAPER = (
    '"the controller keeps the ZMP stability margin bounded by 0.1" and, with '
    '"the feedforward terms with K_FF^T = [1.25]", "the new controller structure has been able '
    "to substantially improve the stability margin up to a value of 0.04, i.e., the stability "
    'margin has been improved 2.5 times" (sec. 9, Fig. 26)'
)


#: The in-reach E5 margins print to one significant digit: across the roundoff ensemble the
#: ankle's relay moves its open-loop margin, and so the rule's amplitude and every margin at
#: it, by about 3 % (docs/experiments.md); the factors, ratios of margins at one amplitude,
#: move by under 1 % and print to 0.2.
E5_IN_REACH_MARGIN_DIGITS = 1


def _e5_claim(cid, sset, metrics, ctx, no_ff, ff, literal, what, rescaled="", digits=2):
    title = what[:1].lower() + what[1:].rstrip(".")
    params = calibrated_prototype(ctx.calibration)
    c0, cf = metrics[no_ff].closed, metrics[ff].closed
    m0, mf = c0.margin, cf.margin
    factor = m0 / mf
    kff = sset.case(ff).effective_k_ff
    case0 = sset.case(no_ff)
    a = case0.disturbances.ankle_sinusoid
    opened = metrics[no_ff].open
    # Factors to 0.2: their ensemble spread is under 0.03 (docs/experiments.md).
    factor_step = 0.2
    amplitude = Value("ankle amplitude", a.amplitude_motor_rad, "motor rad", step=5)
    # In reach the amplitude moves with the rule's probe (3 %): it is in the factor row only.
    values = [amplitude] if digits > 1 else []
    values += [
        zmp_value("margin without FF", m0, digits=digits),
        zmp_value(f"with K_FF = {kff:+g}", mf, digits=digits),
        # Ratios of two margins at one amplitude: about 1 % spread across the ensemble.
        Value("factor", factor, step=factor_step),
    ]
    if opened is not None:
        values += [
            zmp_value("open loop", opened.margin, digits=digits),
            Value("factor against the open loop", opened.margin / mf, step=factor_step),
            # |S| at the disturbance: the loop without feedforward amplifies the open loop's.
            Value("without FF against the open loop", m0 / opened.margin, step=0.1),
        ]
    if literal is not None:
        values.append(
            Value(
                f"factor with the literal K_FF = {sset.case(literal).effective_k_ff:+g}",
                m0 / metrics[literal].closed.margin,
                step=0.05,
            )
        )
    factor_value = next(v for v in values if v.name == "factor")
    rows = []
    tracking = True
    for name, cm in ((no_ff, c0), (ff, cf)):
        inside = 1.0 - cm.sliding.ankle.fraction_outside
        tracks = inside >= TRACKING_INSIDE_MIN
        tracking &= tracks
        rows.append(
            Evidence(
                name,
                "ankle",
                (
                    Value("ankle inside its sliding band", inside, "%", step=5),
                    Value(
                        "trunk speed set point at its limit",
                        cm.limits.speed_fraction,
                        "%",
                        step=5,
                    ),
                    zmp_value("margin", cm.margin, digits=digits),
                ),
                tracks,
                ""
                if tracks
                else (
                    f"the ankle is inside its sliding band on less than "
                    f"{100 * TRACKING_INSIDE_MIN:.0f} % of the samples: it does not "
                    "track its reference"
                ),
            )
        )
    ok = factor >= 2.0
    rows.append(
        Evidence(
            ff,
            "factor",
            (amplitude, factor_value),
            ok,
            "" if ok else f"factor {factor_value.number()} < 2",
        )
    )
    if literal is not None:
        mm = metrics[literal].closed.margin
        rows.append(
            Evidence(
                literal,
                "sign check",
                (
                    zmp_value(
                        f"margin with K_FF = {sset.case(literal).effective_k_ff:+g}",
                        mm,
                        digits=digits,
                    ),
                    Value("factor", m0 / mm, step=0.05),
                ),
                None,
            )
        )
    sens = static_zmp_sensitivities(params)
    notes = [
        f"static ZMP gains at the SMART centres: ankle {sens['ankle_per_motor_rad']:+.3e}, "
        f"trunk {sens['trunk_per_motor_rad']:+.3e} per motor rad (ratio "
        f"{sens['ankle_over_trunk']:.3f}; printed estimate {printed_static_gain_ratio():.3f}): "
        f"a static cancellation needs K_FF = {sens['compensating_k_ff']:+.2f}",
        f"|S| at {a.frequency_hz:g} Hz is {sensitivity_at(a.frequency_hz):.2f}",
        # Factor 2 needs the trunk to cancel at least half of the no-feedforward margin.
        "trunk: " + feasibility_bound(ctx.authority, 0.5 * m0, a.frequency_hz).text(),
    ]
    auth = ankle_authority(params, a.frequency_hz, case0.initial_ankle_offset_motor_rad)
    rule = metrics[no_ff].amplitude_rule
    bound = None
    if rule is not None and rule.wanted_amplitude is not None:
        bound = Bound(
            quantity=f"ankle amplitude at {a.frequency_hz:g} Hz for a "
            f"{rule.measure.replace('_', ' ')} of {rule.target:.2g} without feedforward",
            needed=abs(rule.wanted_amplitude),
            available=auth.amplitude_motor_rad,
            unit="motor rad",
            source=(
                f"the ankle's travel {auth.travel_motor_rad:.0f}, no-load speed "
                f"{auth.no_load_speed_motor_rad_per_s:.0f} motor rad/s / "
                f"(2 pi {a.frequency_hz:g} Hz) = {auth.speed_amplitude_motor_rad:.0f}, voltage "
                f"limit {params.ankle_motor.voltage_limit_V:g} V with the rotor's inertia "
                f"{auth.voltage_amplitude_motor_rad:.0f}; limited by its {auth.limited_by}"
            ),
        )
    speed = abs(kff) * abs(a.amplitude_motor_rad) * 2 * math.pi * a.frequency_hz
    limit = cf.limits.speed_limit_motor_rad_per_s
    if limit is not None and speed > limit:
        notes.append(
            f"|K_FF| x the ankle's peak speed is {speed:.0f} motor rad/s, above the trunk speed "
            f"set point's {limit:g} limit: the feedforward saturates"
        )
    if bound is not None and bound.exceeded:
        verdict = "infeasible"
    elif ok and tracking:
        verdict = "pass"
    else:
        verdict = "fail"
    reading = (
        "K_FF's sign is the compensating one of this model's conventions, taken from the "
        "printed estimate (both Delta_hat rows move the ZMP the same way, so the trunk must "
        "move against the ankle); the literal +1.25 is the sign check. The claim is judged only "
        f"where the ankle tracks its reference: inside its sliding band on >= "
        f"{100 * TRACKING_INSIDE_MIN:.0f} % of the samples. " + what
    )
    reading += (" " + rule_text(rule)) if rule else ""
    if rescaled and (rule is None or rule.achieved is None):
        rescaled = "rescaled: the amplitude is the in-reach rule's, not the paper's"
    elif rescaled:
        got = Value("", rule.achieved / ctx.authority.static_reach_zmp, step=0.05).number()
        title = f"at an amplitude whose open-loop ZMP margin is {got} x the trunk's static reach"
        rescaled = (
            f"rescaled: open-loop margin {got} x the "
            f"trunk's static reach (rule target {rule.target_setting:g} x), not the paper's "
            "0.1 without feedforward"
        )
    return Claim(
        id=cid,
        claim=f"feedforward |K_FF| = 1.25 in the compensating direction improves the ZMP margin "
        f"under an ankle sinusoid by a factor of at least 2 ({title})",
        paper_words=_E5_PAPER,
        paper_value="0.1 \u2192 0.04 (factor 2.5)",
        reading=reading,
        values=tuple(values),
        evidence=tuple(rows),
        verdict=verdict,
        figures=("fig26_ankle_feedforward",),
        bound=bound,
        notes=tuple(notes),
        cases=(no_ff, ff) + ((literal,) if literal else ()),
        rescaled=rescaled,
    )


def claims_e5(sset, metrics, runs, ctx):
    names = {c.name for c in sset.cases}
    literal = "ff_literal" if "ff_literal" in names else None
    claims = [
        _e5_claim(
            "E5.feedforward",
            sset,
            metrics,
            ctx,
            "no_ff",
            "ff",
            literal,
            "At the paper's amplitude: the one that gives a margin of 0.1 without feedforward.",
        )
    ]
    if {"no_ff_in_reach", "ff_in_reach"} <= names:
        literal_in_reach = "ff_literal_in_reach" if "ff_literal_in_reach" in names else None
        claims.append(
            _e5_claim(
                "E5.feedforward_in_reach",
                sset,
                metrics,
                ctx,
                "no_ff_in_reach",
                "ff_in_reach",
                literal_in_reach,
                "At an amplitude inside the trunk's static reach.",
                rescaled="rescaled",
                digits=E5_IN_REACH_MARGIN_DIGITS,
            )
        )
    return claims
