"""The claims of the paper's experiments E1-E6 (Caballero et al. 2004, secs. 8-10, Figs. 21-27)
judged against the model's metrics.

Each claim is ``{"id", "claim", "paper", "model", "verdict", "note"}``: the paper's value, the
model's value (numbers), ``"pass"`` or ``"fail"`` as it comes out, and a note with the physical
reason where the model does not reproduce the claim.  All claim logic is here (:data:`CLAIMS`,
applied by :func:`biped_zmp.experiments.runs.run_experiment`); the scenario files hold only the
situations and the documented metric bands.
"""

from __future__ import annotations

import math
from functools import lru_cache

import control as ct
import numpy as np

from biped_zmp.design import hinf
from biped_zmp.design.chain import paper_regulator
from biped_zmp.experiments.authority import correction_side
from biped_zmp.model.calibrations import calibrated_prototype, printed_static_gain_ratio
from biped_zmp.model.statics import static_zmp_sensitivities
from biped_zmp.paper import equations as paper_models

__all__ = ["CLAIMS", "loop_numbers", "uncertainty_bound_at"]


def _claim(cid, claim, paper, reading, model, verdict, note="", **extra):
    """One claim entry.  ``verdict``: ``"pass"``/``"fail"`` (a bool gives one of them) or
    ``"infeasible"`` (no plant consistent with eq. 9 and eq. 10 could meet the paper's
    number: the bound is in the note)."""
    if isinstance(verdict, (bool, np.bool_)):
        verdict = "pass" if verdict else "fail"
    return {
        "id": cid,
        "claim": claim,
        "paper": paper,
        "reading": reading,
        "model": model,
        "verdict": verdict,
        "note": note,
        **extra,
    }


def _secs(x):
    """A settling time for the claim text: '1.41 s' or 'never'."""
    return "never" if x is None else f"{x:.3g} s"


def _rhp_zero_rad_per_s() -> float:
    """The right-half-plane zero of eq. 9 [rad/s] (Caballero et al. 2004, sec. 7)."""
    zeros = np.atleast_1d(paper_models.plant_gp().zeros())
    return float(max(z.real for z in zeros))


@lru_cache(maxsize=1)
def _eq16_loop():
    """(S, T) of eq. 9 with the printed eq. 16 (unscaled reading)."""
    S, T, _ = hinf.closed_loop_maps(paper_models.plant_gp(), paper_regulator("eq16"))
    return S, T


@lru_cache(maxsize=1)
def loop_numbers() -> dict:
    """The linear loop of eq. 9 with the printed eq. 16: the crossover frequency of L, the
    band where |S| > 1 (disturbances amplified), |S|'s peak, and T's inverse response (the
    most negative value of its unit step response, from eq. 9's right-half-plane zero)."""
    S, T = _eq16_loop()
    w = np.logspace(-3, 3, 6000)
    s_mag = np.abs(S(1j * w))
    l_mag = np.abs(1.0 / S(1j * w) - 1.0)
    cross = w[np.nonzero(np.diff(np.sign(l_mag - 1.0)))[0]]
    above = w[s_mag > 1.0]
    t = np.linspace(0.0, 10.0, 5001)
    y = np.squeeze(ct.step_response(ct.ss(T), t).outputs)
    return {
        "crossover_rad_per_s": float(cross[0]) if cross.size else math.nan,
        "s_above_one_from_rad_per_s": float(above.min()) if above.size else math.nan,
        "s_peak": float(s_mag.max()),
        "s_peak_rad_per_s": float(w[np.argmax(s_mag)]),
        "t_step_undershoot": float(y.min()),
        "t_step_undershoot_time_s": float(t[np.argmin(y)]),
        "rhp_zero_rad_per_s": _rhp_zero_rad_per_s(),
    }


def _loop_text() -> str:
    n = loop_numbers()
    return (
        f"the loop (eq. 9 with eq. 16) crosses over at {n['crossover_rad_per_s']:.2f} rad/s, "
        f"|S| > 1 above {n['s_above_one_from_rad_per_s']:.2f} rad/s (peak "
        f"{n['s_peak']:.2f} at {n['s_peak_rad_per_s']:.2f} rad/s), and T's step response first "
        f"goes the wrong way, to {n['t_step_undershoot']:+.3f} at "
        f"{n['t_step_undershoot_time_s']:.2f} s (the right-half-plane zero at "
        f"{n['rhp_zero_rad_per_s']:.2f} rad/s)"
    )


def _sensitivity_at(freq_hz: float) -> float:
    """|S(j w)| of eq. 9 with the printed eq. 16 (unscaled reading): the linear loop's
    disturbance attenuation at frequency ``freq_hz``."""
    S, _ = _eq16_loop()
    return float(abs(S(2j * math.pi * freq_hz)))


def uncertainty_bound_at(authority, correction: float, freq_hz: float = 0.0) -> float:
    """Largest ZMP correction of this sign, at ``freq_hz``, that any plant inside eq. 10's set
    could make with the trunk's whole travel: eq. 9's bound on the exact SMART map scaled by
    ``|G_P(j w)| / |G_P(0)|`` and by ``1 + |W_G(j w)|``."""
    w = 2 * math.pi * freq_hz
    g = paper_models.plant_gp()
    wg = paper_models.uncertainty_weight_wg()
    nominal = authority.eq9_bound_by_side[correction_side(correction)]
    return float(nominal * abs(g(1j * w)) / abs(g(0j)) * (1.0 + abs(wg(1j * w))))


def _reach_text(authority) -> str:
    r = authority.static_reach_by_side
    u = authority.uncertainty_bound_by_side
    return (
        f"the trunk's static reach on the exact SMART map is {r['toward_heel']:.4f} toward the "
        f"heel and {r['toward_toes']:.4f} toward the toes ({authority.calibration} "
        f"calibration); any plant inside eq. 10's set could reach at most "
        f"{u['toward_heel']:.4f} / {u['toward_toes']:.4f}"
    )


def _feasibility(authority, needed: float, freq_hz: float = 0.0):
    """``(infeasible, text)``: whether a ZMP correction ``needed`` (signed) exceeds what any
    plant inside eq. 10's set could make."""
    bound = uncertainty_bound_at(authority, needed, freq_hz)
    where = "static" if freq_hz == 0 else f"at {freq_hz:g} Hz"
    text = (
        f"the paper's number needs a ZMP correction of {abs(needed):.4f} ({where}); any plant "
        f"inside eq. 10's uncertainty set could make at most {bound:.4f} with the trunk's whole "
        f"travel on the exact SMART map (eq. 9's {authority.eq9_bound_by_side[correction_side(needed)]:.4f} "
        f"x (1 + |W_G|))"
    )
    return abs(needed) > bound, text


def _load_shift(case, params) -> tuple[float, float]:
    """Static shift of the normalised ZMP by a case's foot loads, m x / ((M + m) L/2), and
    its denominator (M + m) L/2 [kg m]: the unprinted mass on the cells times the half-foot."""
    loads = case.disturbances.foot_loads
    m = sum(ld.mass_kg for ld in loads)
    moment = sum(ld.mass_kg * ld.position_m for ld in loads)
    lever_kg_m = (params.total_mass_kg + m) * 0.5 * params.foot.length_m
    return moment / lever_kg_m, lever_kg_m


def _ev_name(ev):
    return {"load_placed": "placed", "load_removed": "removed"}.get(ev["kind"], ev["kind"])


_E1_PAPER = (
    '"To enter a step disturbance to the ZMP it suffices to place or withdraw single masses on '
    'the foot front/rear" (sec. 8.1), from "a number of calibrated weights (0.5, 1, and 2 kg)" '
    '(sec. 8); "In both cases it can be seen that the controller has the capability to restore '
    'the reference ZMP value in approximately 2 s": about 2 s'
)


def _claims_e1(sset, metrics, runs, ctx):
    params = calibrated_prototype(ctx.calibration)
    auth = ctx.authority
    settle_parts, settle_ok, settle_notes, findings = [], True, [], []
    peak_parts, peak_ok, peak_notes = [], True, []
    sl_parts, sl_ok = [], True
    in_reach_cases = []
    for case in sset.cases:
        cm = metrics[case.name]["loops"]
        closed, opened = cm["closed"], cm.get("open")
        shift, have = _load_shift(case, params)
        reach = auth.reach(-shift)
        ratio = abs(shift) / reach
        inside = ratio < 1.0
        if inside:
            in_reach_cases.append(case.name)
        else:
            needed = ratio * have  # the (M + m) L/2 that would bring the shift inside
            findings.append(
                f"{case.name}: static shift {shift:+.4f} is {ratio:.2f} x the reach "
                f"{reach:.4f} on its side; the ratio scales as 1 / ((M + m) L/2), the unprinted "
                f"mass on the cells times the half-foot, {have:.2f} kg m here: it would be inside "
                f"the reach from {needed:.2f} kg m ({needed / have:.2f} x)"
            )
        for k, ev in enumerate(closed["events"]):
            name = f"{case.name} {_ev_name(ev)}"
            ts = ev["settling_time_s"]
            ok = ts is not None and 1.0 <= ts <= 3.0
            if inside:
                settle_ok &= ok
                settle_parts.append(f"{name}: {_secs(ts)} (band {ev['band']:.4f})")
                if not ok:
                    if ts is None:
                        settle_notes.append(
                            f"{name}: still {ev['final_deviation']:+.4f} from the reference "
                            f"at the end of its window (shift/reach {ratio:.2f})"
                        )
                    elif ts < 1.0:
                        settle_notes.append(f"{name}: faster than the claim's 1-3 s range")
                    else:
                        settle_notes.append(f"{name}: slower than 3 s (shift/reach {ratio:.2f})")
            if opened is not None:
                po = opened["events"][k]["peak_excursion"]
                pc = ev["peak_excursion"]
                ok = pc < po
                peak_ok &= ok
                peak_parts.append(f"{name}: closed {pc:.4f} / open {po:.4f}")
                if not ok:
                    peak_notes.append(
                        f"{name}: closed-loop peak {100 * (pc / po - 1):.1f} % above the open "
                        f"loop at t = {ev['peak_time_s']:.3f} s"
                    )
        sl = closed["sliding"]
        ms = case.metrics
        for joint in ("ankle", "trunk"):
            st = sl[joint]
            ok = (
                1.0 - st["fraction_outside"] >= ms.sliding_inside_fraction_min
                and st["longest_exit_s"] <= ms.sliding_exit_max_s
            )
            sl_ok &= ok
            sl_parts.append(
                f"{case.name} {joint}: {100 * (1 - st['fraction_outside']):.1f} % "
                f"inside, {st['exits']} exits, longest {1e3 * st['longest_exit_s']:.1f}"
                f" ms, max |phi| {st['max_abs_phi']:.1f}"
            )
    note = "; ".join(settle_notes)
    if findings:
        note = "; ".join(
            filter(
                None, [note, "Authority findings (not part of the claim): " + "; ".join(findings)]
            )
        )
    claims = [
        _claim(
            "E1.settling",
            "closed loop restores the reference ZMP after each mass inside the trunk's static "
            "reach is placed or removed, settling time within 1-3 s",
            _E1_PAPER,
            "The paper does not say every mass was corrected; the claim is read on the cases "
            "whose static shift m x / ((M + m) L/2) lies inside the trunk's static reach ("
            + _reach_text(auth)
            + f"): {', '.join(in_reach_cases) or 'none'}. Placement cases set the mass down "
            "along a half cosine over 0.3 s or 1.5 s, settling timed from its start.",
            "; ".join(settle_parts) or "no case inside the reach",
            settle_ok and bool(settle_parts),
            note,
            cases=in_reach_cases,
        )
    ]
    peak_note = "; ".join(peak_notes)
    if not peak_ok:
        peak_note += (
            f". Why: {_loop_text()}; a load step's ZMP excursion peaks within about 0.1 s, "
            "where the closed loop's first trunk motion adds to it"
        )
    claims.append(
        _claim(
            "E1.peak",
            "closed-loop peak ZMP excursion below the open-loop one for every mass and side",
            '"in closed loop, the ZMP maximum error is always a lower amount of the value it '
            'reaches in open loop" (sec. 8.1): always below',
            "Read literally, on every case, inside the reach or not.",
            "; ".join(peak_parts),
            peak_ok,
            peak_note,
        )
    )
    ms = sset.cases[0].metrics
    s_a = sorted(
        {float(v) for c in sset.cases for v in metrics[c.name]["loops"]["closed"]["sliding"]["s_a"]}
    )
    voltage = params.ankle_motor.voltage_limit_V
    claims.append(
        _claim(
            "E1.sliding",
            f"the sliding surfaces phi_i = 0 attract the joint errors: |phi_i| <= s_a "
            f"on >= {100 * ms.sliding_inside_fraction_min:.0f} % of the samples after "
            f"{ms.sliding_start_s} s, and excursions outside the band return within "
            f"{1e3 * ms.sliding_exit_max_s:.0f} ms (Fig. 22)",
            '"the attraction effect exerted by the quasi-sliding planes ... on the system states '
            "is noticeable ... in the presence of a large disturbance, one of the states escapes "
            'from the quasi-sliding region, but it returns very quickly" (sec. 8.1, Fig. 22): '
            "errors attracted, quick return",
            "Attraction: the fraction of samples inside the quasi-sliding band s_a; 'returns "
            "very quickly': the longest excursion outside it.",
            "; ".join(sl_parts),
            sl_ok,
            ""
            if sl_ok
            else f"the {voltage:g} V amplifier limit makes "
            "the loop chatter in a band whose edge is near s_a = "
            f"{'/'.join(f'{v:g}' for v in s_a)} (docs/inner_loop.md); excursions above are the "
            "chatter peaks, not disturbance-driven exits",
        )
    )
    return claims


def _claims_e2(sset, metrics, runs, ctx):
    case = sset.cases[0]
    closed = metrics[case.name]["loops"]["closed"]
    opened = metrics[case.name]["loops"].get("open")
    ev = closed["events"][0]
    ts = ev["settling_time_s"]
    ok = ts is not None and 2.0 <= ts <= 6.0
    ms = case.metrics
    step = ev["open_loop_step"]
    if step is not None and ev["band"] > ms.settling_band_min:
        band_why = f"{100 * ms.settling_band_fraction:.0f} % of the open-loop step {step:+.4f}"
    elif step is not None:
        band_why = f"the band floor settling_band_min; the open-loop step is {step:+.4f}"
    else:
        band_why = "the band floor settling_band_min; no open-loop counterpart"
    model = (
        f"closed-loop settling {_secs(ts)} into +-{ev['band']:.4f} ({band_why}); "
        f"closed-loop peak {ev['peak_excursion']:.3f}"
    )
    if opened is not None:
        model += f", open-loop peak {opened['events'][0]['peak_excursion']:.3f}"
    notes = []
    verdict = "pass" if ok else "fail"
    if step is not None:
        infeasible, text = _feasibility(ctx.authority, -step)
        notes.append(f"static shift {step:+.4f}: {text}")
        if infeasible and not ok:
            verdict = "infeasible"
    if "fixed_tilt" in {c.name for c in sset.cases}:
        fx = metrics["fixed_tilt"]["loops"]["closed"]["events"][0]
        amp = sset.case("fixed_tilt").disturbances.platform_steps[0].amplitude_rad
        notes.append(
            f"sensitivity case fixed_tilt ({amp:g} rad under every calibration): settling "
            f"{_secs(fx['settling_time_s'])} into +-{fx['band']:.4f}"
        )
    if not ok:
        lim = closed["trunk_set_point"]["time_at_limit_s"]
        window = ev["window_s"]
        notes.append(
            f"trunk set point at its travel limit for {lim:.2f} s"
            if lim > 0
            else (
                f"settles in {ts:.3g} s, faster than the claim's range"
                if ts is not None and ts < 2
                else f"does not settle within the 2-6 s range (still {ev['final_deviation']:+.4f} "
                f"from the reference at {window[1]:g} s, band {ev['band']:.4f})"
            )
        )
    return [
        _claim(
            "E2.settling",
            "closed loop stabilises the ZMP after a platform step within 2-6 s",
            '"It can be noticed that the controller is able to stabilize the robot in about 4 s" '
            "(sec. 8.2, Fig. 23): about 4 s",
            f"A {case.disturbances.platform_steps[0].amplitude_rad:.4f} rad tilt step with a "
            "0.2 s cosine ramp: the paper prints no size, so the tilt is the one whose static "
            "ZMP shift is the 1 kg rear mass's (0.026); settled when the ZMP stays within 10 % "
            "of the open-loop step.",
            model,
            verdict,
            "; ".join(notes),
            cases=[case.name],
        )
    ]


_E3_PAPER = (
    '"the controller is only able to stabilize the mean changes of the reference signal. '
    "However, this control action is very valuable, because it permits us to maximize the robot "
    'ZMP stability margin (before it was 0.2 and now it is 0.1 ...)" (sec. 8.3, Fig. 24): '
    "0.2 -> 0.1 (ratio 0.5)"
)


def _e3_claim(cid, sset, metrics, ctx, case_name, what):
    case = sset.case(case_name)
    cm = metrics[case_name]["loops"]
    c, o = cm["closed"], cm["open"]
    mc, mo = c["margin"], o["margin"]
    ratio = mc / mo
    f = case.disturbances.platform_sinusoids[0].frequency_hz
    s_mag = _sensitivity_at(f)
    ok = 0.35 <= ratio <= 0.65
    model = (
        f"open margin {mo:.3f} (mean {o['mean_deviation']:+.4f}, amplitude {o['amplitude']:.4f})"
        f" -> closed {mc:.3f} (mean {c['mean_deviation']:+.4f}, amplitude "
        f"{c['amplitude']:.4f}): ratio {ratio:.2f}"
    )
    # With the oscillation kept (|S| about 1), the margin falls only by the static correction:
    # the band's loosest end (0.65) needs a correction of 0.35 x the open-loop margin.
    needed = -math.copysign(0.35 * mo, o["mean_deviation"])
    infeasible, text = _feasibility(ctx.authority, needed)
    notes = [f"|S| at {f:g} Hz is {s_mag:.2f}", text]
    lim = c["trunk_set_point"]["time_at_limit_s"]
    if lim > 0:
        notes.append(f"the trunk set point sits at its travel limit for {lim:.2f} s")
    verdict = "pass" if ok else ("infeasible" if infeasible else "fail")
    rule = metrics[case_name].get("amplitude_rule")
    reading = (
        "The platform swings to one side of level (tilt step A plus A sin, mean about equal to "
        f"amplitude) at {f:g} Hz, where |S| = {s_mag:.2f}: the loop can only move the mean. " + what
    )
    if rule:
        reading += (
            f" Amplitude by rule: open-loop {rule['measure'].replace('_', ' ')} "
            f"{rule['target']:.4f} (probe {rule['probe_value']:.4f}, factor "
            f"{rule['factor']:.3f})."
        )
    return _claim(
        cid,
        "closed/open ZMP stability margin ratio in 0.35-0.65 under a one-sided platform "
        "sinusoid (" + what[:1].lower() + what[1:].rstrip(".") + ")",
        _E3_PAPER,
        reading,
        model,
        verdict,
        "; ".join(notes),
        cases=[case_name],
    )


def _claims_e3(sset, metrics, runs, ctx):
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
            )
        )
    if "level_mean" in names:
        cm = metrics["level_mean"]["loops"]
        f = sset.case("level_mean").disturbances.platform_sinusoids[0].frequency_hz
        text = (
            f"sensitivity case level_mean (zero-mean sinusoid at {f:g} Hz, |S| = "
            f"{_sensitivity_at(f):.2f}): margin open {cm['open']['margin']:.3f} -> closed "
            f"{cm['closed']['margin']:.3f}"
        )
        claims[0]["note"] = "; ".join(filter(None, [claims[0]["note"], text]))
    return claims


def _claims_e4(sset, metrics, runs, ctx):
    case = sset.cases[0]
    cm = metrics[case.name]["loops"]
    mc = cm["closed"]["margin"]
    model = f"closed-loop margin {mc:.4f}"
    notes = []
    verdict = "pass" if mc <= 0.1 else "fail"
    if "open" in cm:
        mo = cm["open"]["margin"]
        model += f" (open loop {mo:.4f})"
        if mo <= 0.1:
            notes.append(
                f"the open loop also stays within 0.1 with these disturbances (margin "
                f"{mo:.4f}), so the bound alone does not show the closed loop's effect"
            )
        elif mc > 0.1:
            infeasible, text = _feasibility(
                ctx.authority, -math.copysign(mo - 0.1, cm["open"]["mean_deviation"])
            )
            notes.append(text)
            if infeasible:
                verdict = "infeasible"
    if mc > 0.1:
        lim = cm["closed"]["trunk_set_point"]["time_at_limit_s"]
        notes.append(
            f"closed-loop margin {mc:.4f} above 0.1"
            + (f"; the trunk set point sits at its travel limit for {lim:.2f} s" if lim > 0 else "")
        )
    return [
        _claim(
            "E4.margin",
            "ZMP stability margin at most 0.1 under platform rotation plus 1 kg masses",
            '"This has been accomplished by rotating the platform and by placing/withdrawing '
            "masses on the foot surface (1 kg) ... the stability margin for the ZMP is kept "
            'below 0.1" (sec. 8.4, Fig. 25): below 0.1',
            f"Platform rotation by {case.disturbances.platform_steps[0].amplitude_rad:+.4f} rad "
            "and back (E2's rule: a static ZMP shift of 0.026), 1 kg front and 1 kg rear placed "
            "and removed; margin over the whole run from the first event.",
            model,
            verdict,
            "; ".join(notes),
        )
    ]


_E5_PAPER = (
    '"the controller keeps the ZMP stability margin bounded by 0.1" and, with '
    '"the feedforward terms with K_FF^T = [1.25]", "the new controller structure has been able '
    "to substantially improve the stability margin up to a value of 0.04, i.e., the stability "
    'margin has been improved 2.5 times" (sec. 9, Fig. 26): 0.1 -> 0.04 (factor 2.5)'
)


def _e5_claim(cid, sset, metrics, ctx, no_ff, ff, literal, what):
    title = what[:1].lower() + what[1:].rstrip(".")
    m0 = metrics[no_ff]["loops"]["closed"]["margin"]
    mf = metrics[ff]["loops"]["closed"]["margin"]
    factor = m0 / mf
    ok = factor >= 2.0
    kff = sset.case(ff).effective_k_ff
    a = sset.case(no_ff).disturbances.ankle_sinusoid
    model = (
        f"ankle amplitude {a.amplitude_motor_rad:.1f} motor rad at {a.frequency_hz:g} Hz; margin "
        f"without FF {m0:.4f}, with K_FF = {kff:+g} {mf:.4f}: factor {factor:.2f}"
    )
    if "open" in metrics[no_ff]["loops"]:
        model += f" (open loop {metrics[no_ff]['loops']['open']['margin']:.4f})"
    if literal is not None:
        mm = metrics[literal]["loops"]["closed"]["margin"]
        model += (
            f"; sign check K_FF = {sset.case(literal).effective_k_ff:+g}: {mm:.4f} "
            f"(factor {m0 / mm:.2f})"
        )
    sens = static_zmp_sensitivities(calibrated_prototype(ctx.calibration))
    speed = abs(kff) * abs(a.amplitude_motor_rad) * 2 * math.pi * a.frequency_hz
    notes = [
        f"static ZMP gains at the SMART centres: ankle {sens['ankle_per_motor_rad']:+.3e}, "
        f"trunk {sens['trunk_per_motor_rad']:+.3e} per motor rad (ratio "
        f"{sens['ankle_over_trunk']:.3f}; printed estimate {printed_static_gain_ratio():.3f}): "
        f"a static cancellation needs K_FF = {sens['compensating_k_ff']:+.2f}",
        f"|S| at {a.frequency_hz:g} Hz is {_sensitivity_at(a.frequency_hz):.2f}",
    ]
    # Factor 2 needs the trunk to cancel at least half of the no-feedforward margin.
    infeasible, text = _feasibility(ctx.authority, 0.5 * m0, a.frequency_hz)
    notes.append(text)
    rule = metrics[no_ff].get("amplitude_rule")
    if rule and rule.get("clipped"):
        what += (
            f" The rule's amplitude ({rule['factor'] * rule['probe_amplitude']:.0f} motor rad "
            f"for a {rule['measure'].replace('_', ' ')} of {rule['target']:.4f}) lies beyond "
            f"the ankle's end stops, so the case runs at the largest amplitude the ankle can "
            f"make, {a.amplitude_motor_rad:.0f} motor rad, where the margin without feedforward "
            f"is {m0:.4f}, not the paper's {rule['target']:.4f}."
        )
    limit = 250.0
    if speed > limit:
        notes.append(
            f"|K_FF| x the ankle's peak speed is {speed:.0f} motor rad/s, above the trunk speed "
            f"set point's {limit:g} limit: the feedforward saturates"
        )
    verdict = "pass" if ok else ("infeasible" if infeasible else "fail")
    return _claim(
        cid,
        f"feedforward |K_FF| = 1.25 in the compensating direction improves the ZMP margin "
        f"under an ankle sinusoid by a factor of at least 2 ({title})",
        _E5_PAPER,
        "K_FF's sign is the compensating one of this model's conventions, taken from the "
        "printed estimate (both Delta_hat rows move the ZMP the same way, so the trunk must "
        "move against the ankle); the literal +1.25 is the sign check. " + what,
        model,
        verdict,
        "; ".join(notes),
        cases=[no_ff, ff] + ([literal] if literal else []),
    )


def _claims_e5(sset, metrics, runs, ctx):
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
        claims.append(
            _e5_claim(
                "E5.feedforward_in_reach",
                sset,
                metrics,
                ctx,
                "no_ff_in_reach",
                "ff_in_reach",
                None,
                "At an amplitude whose open-loop ZMP margin is 0.8 x the trunk's static reach.",
            )
        )
    return claims


_E6_PAPER = (
    '"For the other areas located outside this region, another regulator, synthesized in '
    "similar way, can be employed (Figure 27). Such a configuration, where the outer loop "
    "regulator is commuting between C_red_C(s) and C_red_E(s) depending on the operation region, "
    'has been demonstrated to be very reliable in practice" (sec. 10)'
)


def _claims_e6(sset, metrics, runs, ctx):
    case = sset.case("scheduled")
    c = metrics[case.name]["loops"]["closed"]
    ms = case.metrics
    sw = c["switching"]
    to_c = sum(1 for e in sw if e["to"] == 0)
    to_e = sum(1 for e in sw if e["to"] == 1)
    jp = c["set_point_jumps"]
    settle = [e["settling_time_s"] for e in c["events"]]
    switched = to_c >= 1 and to_e >= 1
    stable = bool(
        all(x is not None for x in settle)
        and c["time_outside_support_s"] == 0.0
        and np.isfinite(c["margin"])
    )
    model = (
        f"{len(sw)} switches ({to_c} to C_red_C, {to_e} to C_red_E) at "
        f"{[round(e['time_s'], 3) for e in sw]} s; settling after each event "
        f"{', '.join(_secs(x) for x in settle)} (bands "
        f"{[round(e['band'], 4) for e in c['events']]}); time outside the support "
        f"{c['time_outside_support_s']:.3f} s; margin {c['margin']:.4f}"
    )
    notes = []
    if not switched:
        notes.append("the scenario did not make the loop switch both ways")
    if not stable:
        notes.append("an event did not settle within its window or the ZMP left the support")
    if "centre_only" in {x.name for x in sset.cases}:
        cc = metrics["centre_only"]["loops"]["closed"]
        notes.append(
            "comparison, eq. 16 everywhere: settling "
            f"{', '.join(_secs(e['settling_time_s']) for e in cc['events'])}, margin "
            f"{cc['margin']:.4f}"
        )
    claims = [
        _claim(
            "E6.reliable",
            "switching between the centre and end regulators keeps the loop stable: it "
            "switches both ways, every event settles, the ZMP stays inside the support",
            _E6_PAPER + ": very reliable",
            "'Very reliable' read as: stable, every disturbance event settles, the ZMP never "
            "leaves the support, with at least one switch each way.",
            model,
            switched and stable,
            "; ".join(notes),
            cases=[case.name],
        )
    ]
    # Bumpless: the set point's increment across a switch against its increments nearby, at
    # the controller's own 0.9 ms; switches where the speed set point rides its limit are
    # excluded (the limit, not the transfer, shapes those increments).
    excluded = [j.get("at_speed_limit", False) for j in jp["speed"]]
    pos = [j["ratio"] for j, ex in zip(jp["position"], excluded) if not ex]
    spd = [j["ratio"] for j, ex in zip(jp["speed"], excluded) if not ex]
    worst_pos, worst_speed = max(pos, default=0.0), max(spd, default=0.0)
    bump_ok = switched and worst_pos <= ms.jump_ratio_max and worst_speed <= ms.jump_ratio_max
    bump_model = (
        f"set-point increment at a switch / largest within +-{ms.jump_window_s:g} s: position "
        f"{worst_pos:.2f}, speed {worst_speed:.2f} (a jump above {ms.jump_ratio_max:g}); "
        f"{sum(excluded)} of {len(excluded)} switches excluded (speed set point at its limit)"
    )
    bump_notes = []
    if not bump_ok and switched:
        for e, jpos, jspd, ex in zip(sw, jp["position"], jp["speed"], excluded):
            if ex or max(jpos["ratio"], jspd["ratio"]) <= ms.jump_ratio_max:
                continue
            names = {0: "C_red_C", 1: "C_red_E"}
            bump_notes.append(
                f"switch {names.get(e['from'], e['from'])} -> {names.get(e['to'], e['to'])} at "
                f"{e['time_s']:.4f} s: speed increment {jspd['step']:.2f} against "
                f"{jspd['typical']:.2f} nearby, position ratio {jpos['ratio']:.2f}"
            )
    claims.append(
        _claim(
            "E6.bumpless",
            "no jump in the trunk set point (position and speed) at a switch",
            "not printed: this project's criterion for a smooth transfer",
            "Measured at the controller's 0.9 ms sample; switches where the speed set point is "
            "at its limit are excluded.",
            bump_model,
            bump_ok,
            "; ".join(bump_notes),
            cases=[case.name],
        )
    )
    return claims


#: Claim functions by ScenarioSet.experiment.
CLAIMS = {
    "E1": _claims_e1,
    "E2": _claims_e2,
    "E3": _claims_e3,
    "E4": _claims_e4,
    "E5": _claims_e5,
    "E6": _claims_e6,
}
