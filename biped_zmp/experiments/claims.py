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

import numpy as np

from biped_zmp.design import hinf
from biped_zmp.design.chain import paper_regulator
from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.scenarios import initial_motor_angles, static_zmp
from biped_zmp.model.params import PrototypeParams
from biped_zmp.paper import equations as paper_models

__all__ = ["CLAIMS", "static_zmp_sensitivities"]


def _claim(cid, claim, paper, model, ok, note=""):
    return {
        "id": cid,
        "claim": claim,
        "paper": paper,
        "model": model,
        "verdict": "pass" if ok else "fail",
        "note": note,
    }


def _secs(x):
    """A settling time for the claim text: '1.41 s' or 'never'."""
    return "never" if x is None else f"{x:.3g} s"


def _rhp_zero_rad_per_s() -> float:
    """The right-half-plane zero of eq. 9 [rad/s] (Caballero et al. 2004, sec. 7)."""
    zeros = np.atleast_1d(paper_models.plant_gp().zeros())
    return float(max(z.real for z in zeros))


def _bandwidth_rad_per_s() -> float:
    """Where |S| of eq. 9 with eq. 16 first reaches -3 dB [rad/s]: the loop's bandwidth."""
    S, _, _ = hinf.closed_loop_maps(paper_models.plant_gp(), paper_regulator("eq16"))
    w = np.logspace(-3, 3, 3000)
    mag = np.array([abs(S(1j * x)) for x in w])
    return float(w[np.argmax(mag >= 1 / math.sqrt(2))])


def _trunk_authority(case, loop_metrics) -> tuple[float, float]:
    """ZMP shift [normalised] when the trunk moves from its start to the low and high limits
    of its set point, by eq. 9's DC gain."""
    lo, hi = loop_metrics["trunk_set_point"]["limits_motor_rad"]
    start = initial_motor_angles(case)[1]
    gain = float(np.real(paper_models.plant_gp().dcgain()))
    return gain * (lo - start), gain * (hi - start)


def _authority_text(case, loop_metrics) -> str:
    a, b = _trunk_authority(case, loop_metrics)
    return f"{min(a, b):+.3f} to {max(a, b):+.3f}"


def _ev_name(ev):
    return {"load_placed": "placed", "load_removed": "removed"}.get(ev["kind"], ev["kind"])


def _claims_e1(sset, metrics, runs):
    claims = []
    settle_parts, settle_ok, settle_notes = [], True, []
    peak_parts, peak_ok, peak_notes = [], True, []
    sl_parts, sl_ok = [], True
    for case in sset.cases:
        cm = metrics[case.name]["loops"]
        closed, opened = cm["closed"], cm.get("open")
        log = runs[(case.name, "closed")].log
        t = np.asarray(log.t)
        tr = np.asarray(log["trunk_motor_reference"])[0]
        lo, hi = closed["trunk_set_point"]["limits_motor_rad"]
        for k, ev in enumerate(closed["events"]):
            name = f"{case.name} {_ev_name(ev)}"
            ts = ev["settling_time_s"]
            ok = ts is not None and 1.0 <= ts <= 3.0
            settle_ok &= ok
            settle_parts.append(f"{name}: {_secs(ts)} (band {ev['band']:.4f})")
            if not ok:
                at_lim = M.time_at_limits(t, tr, lo, hi, 1.0, ev["window_s"][0], ev["window_s"][1])
                if ts is None and at_lim > 0:
                    settle_notes.append(
                        f"{name}: the trunk set point sits at its travel limit for {at_lim:.2f} s "
                        f"(anti-windup) and the ZMP stays {ev['final_deviation']:+.4f} from the "
                        f"reference: the open-loop step {ev['open_loop_step']:+.4f} exceeds "
                        "what the trunk can correct (eq. 9's DC gain: the trunk's travel from "
                        f"{initial_motor_angles(case)[1]:g} motor rad to the set point's limits "
                        f"{lo:.1f} / {hi:.1f} moves the ZMP by "
                        f"{_authority_text(case, closed)})"
                    )
                elif ts is None:
                    settle_notes.append(
                        f"{name}: still {ev['final_deviation']:+.4f} from the "
                        "reference at the end of the window"
                    )
                elif ts < 1.0:
                    settle_notes.append(f"{name}: faster than the claim's 1-3 s range")
                else:
                    settle_notes.append(f"{name}: slower than 3 s")
            if opened is not None:
                po = opened["events"][k]["peak_excursion"]
                pc = ev["peak_excursion"]
                ok = pc < po
                peak_ok &= ok
                peak_parts.append(f"{name}: closed {pc:.4f} / open {po:.4f}")
                if not ok:
                    i = int(np.searchsorted(t, ev["peak_time_s"]))
                    moved = float(
                        tr[min(i, tr.size - 1)]
                        - M.pre_event_level(t, tr, ev["time_s"], case.metrics.pre_event_s)
                    )
                    if ev["kind"] == "load_removed" and abs(ev["pre_event_level"]) > ev["band"]:
                        why = (
                            f"the closed loop had not removed the placed load's shift "
                            f"(pre-event level {ev['pre_event_level']:+.4f}), so the removal "
                            "step starts from further away"
                        )
                    else:
                        why = (
                            "the trunk's first motion pushes the ZMP the wrong way (the "
                            f"right-half-plane zero of eq. 9 at {_rhp_zero_rad_per_s():+.2g} "
                            "rad/s)"
                        )
                    peak_notes.append(
                        f"{name}: closed-loop peak {100 * (pc / po - 1):.1f} % "
                        f"above the open loop at t = {ev['peak_time_s']:.3f} s, "
                        f"trunk set point moved {moved:+.1f} motor rad by then: "
                        f"{why}"
                    )
        sl = closed["sliding"]
        ms = case.metrics
        for joint in ("ankle", "trunk"):
            s = sl[joint]
            ok = (
                1.0 - s["fraction_outside"] >= ms.sliding_inside_fraction_min
                and s["longest_exit_s"] <= ms.sliding_exit_max_s
            )
            sl_ok &= ok
            sl_parts.append(
                f"{case.name} {joint}: {100 * (1 - s['fraction_outside']):.1f} % "
                f"inside, {s['exits']} exits, longest {1e3 * s['longest_exit_s']:.1f}"
                f" ms, max |phi| {s['max_abs_phi']:.1f}"
            )
    claims.append(
        _claim(
            "E1.settling",
            "closed loop restores the reference ZMP after each mass is placed or "
            "removed, settling time within 1-3 s",
            "about 2 s",
            "; ".join(settle_parts),
            settle_ok,
            "; ".join(settle_notes),
        )
    )
    claims.append(
        _claim(
            "E1.peak",
            "closed-loop peak ZMP excursion below the open-loop one for every mass and side",
            "always below",
            "; ".join(peak_parts),
            peak_ok,
            "; ".join(peak_notes),
        )
    )
    ms = sset.cases[0].metrics
    s_a = sorted(
        {float(v) for c in sset.cases for v in metrics[c.name]["loops"]["closed"]["sliding"]["s_a"]}
    )
    voltage = PrototypeParams().ankle_motor.voltage_limit_V  # scenarios run the default rig
    claims.append(
        _claim(
            "E1.sliding",
            f"the sliding surfaces phi_i = 0 attract the joint errors: |phi_i| <= s_a "
            f"on >= {100 * ms.sliding_inside_fraction_min:.0f} % of the samples after "
            f"{ms.sliding_start_s} s, and excursions outside the band return within "
            f"{1e3 * ms.sliding_exit_max_s:.0f} ms (Fig. 22)",
            "errors attracted to phi = 0; under a large disturbance one state leaves the "
            "quasi-sliding band and returns quickly",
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


def _claims_e2(sset, metrics, runs):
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
    note = ""
    if not ok:
        lim = closed["trunk_set_point"]["time_at_limit_s"]
        window = ev["window_s"]
        note = (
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
            "about 4 s",
            model,
            ok,
            note,
        )
    ]


def _sensitivity_at(freq_hz: float) -> float:
    """|S(j w)| of eq. 9 with the printed eq. 16 (unscaled reading): the linear loop's
    disturbance attenuation at the platform frequency."""
    S, _, _ = hinf.closed_loop_maps(paper_models.plant_gp(), paper_regulator("eq16"))
    return float(abs(S(2j * math.pi * freq_hz)))


def _claims_e3(sset, metrics, runs):
    claims = []
    case = sset.case("level_mean")
    cm = metrics[case.name]["loops"]
    mc, mo = cm["closed"]["margin"], cm["open"]["margin"]
    ratio = mc / mo
    f = case.disturbances.platform_sinusoids[0].frequency_hz
    s_mag = _sensitivity_at(f)
    ok = 0.35 <= ratio <= 0.65
    note = ""
    if not ok:
        amp_open = cm["open"]["amplitude"]
        a, b = _trunk_authority(case, cm["closed"])
        reach = max(abs(a), abs(b))
        compare = (
            "far below" if reach < 0.5 * amp_open else "below" if reach < amp_open else "above"
        )
        tilt = case.disturbances.platform_sinusoids[0].amplitude_rad
        effect = (
            "amplifies instead of attenuating"
            if s_mag > 1
            else "attenuates by only " + f"{100 * (1 - s_mag):.0f} %"
        )
        note = (
            f"the open-loop ZMP oscillates about its reference (mean "
            f"{cm['open']['mean_deviation']:+.4f}), so there is no mean to reject; at "
            f"{f:g} Hz ({2 * math.pi * f:.2f} rad/s) the loop's sensitivity |S| = "
            f"{s_mag:.2f} (eq. 9 with eq. 16: bandwidth {_bandwidth_rad_per_s():.2g} rad/s, "
            f"limited by the right-half-plane zero at {_rhp_zero_rad_per_s():.2g} rad/s) "
            f"{effect}, and the trunk's travel moves the ZMP by only "
            f"{_authority_text(case, cm['closed'])} (eq. 9's DC gain), {compare} the "
            f"{amp_open:.3f} open-loop ZMP amplitude of the {tilt:g} rad platform sinusoid"
        )
    claims.append(
        _claim(
            "E3.margin",
            "closed/open ZMP stability margin ratio in 0.35-0.65 under a platform "
            "sinusoid whose open-loop margin is about 0.2",
            "0.2 -> 0.1 (ratio 0.5)",
            f"open {mo:.3f}, closed {mc:.3f}, ratio {ratio:.2f} (closed amplitude "
            f"{cm['closed']['amplitude']:.3f}, open {cm['open']['amplitude']:.3f})",
            ok,
            note,
        )
    )
    if any(c.name == "tilted_mean" for c in sset.cases):
        cm = metrics["tilted_mean"]["loops"]
        c, o = cm["closed"], cm["open"]
        rej = abs(c["mean_deviation"]) <= 0.1 * abs(o["mean_deviation"])
        only = c["amplitude"] >= 0.9 * o["amplitude"]
        note = ""
        if not rej:
            lim = c["trunk_set_point"]["time_at_limit_s"]
            tcase = sset.case("tilted_mean")
            note = (
                f"the open-loop mean {o['mean_deviation']:+.3f} against the trunk's "
                f"authority ({_authority_text(tcase, c)} by eq. 9's DC gain): the set "
                f"point sits at its travel limit for {lim:.2f} s of the run"
            )
        claims.append(
            _claim(
                "E3.mean_only",
                "closed loop rejects the mean only (reading: platform oscillating "
                "about a tilted mean, case tilted_mean): |closed mean| <= 10 % of the open-loop "
                "mean, closed amplitude >= 90 % of the open-loop amplitude",
                "mean rejected, oscillation kept; margin 0.2 -> 0.1",
                f"mean open {o['mean_deviation']:+.4f} -> closed {c['mean_deviation']:+.4f}; "
                f"amplitude open {o['amplitude']:.4f} -> closed {c['amplitude']:.4f}; margin "
                f"open {o['margin']:.3f} -> closed {c['margin']:.3f} (ratio "
                f"{c['margin'] / o['margin']:.2f})",
                rej and only,
                note,
            )
        )
    return claims


def _claims_e4(sset, metrics, runs):
    case = sset.cases[0]
    cm = metrics[case.name]["loops"]
    mc = cm["closed"]["margin"]
    model = f"closed-loop margin {mc:.4f}"
    note = ""
    if "open" in cm:
        mo = cm["open"]["margin"]
        model += f" (open loop {mo:.4f})"
        if mo <= 0.1:
            note = (
                f"the open loop also stays within 0.1 with these disturbances (margin "
                f"{mo:.4f}), so the bound alone does not show the closed loop's effect"
            )
    if mc > 0.1:
        lim = cm["closed"]["trunk_set_point"]["time_at_limit_s"]
        note = "; ".join(
            filter(
                None,
                [
                    note,
                    f"closed-loop margin {mc:.4f} above 0.1"
                    + (
                        f"; the trunk set point sits at its travel limit for {lim:.2f} s"
                        if lim > 0
                        else ""
                    ),
                ],
            )
        )
    return [
        _claim(
            "E4.margin",
            "ZMP stability margin at most 0.1 under platform rotation plus 1 kg masses",
            "below 0.1",
            model,
            mc <= 0.1,
            note,
        )
    ]


def static_zmp_sensitivities(step_motor_rad: float = 5.0) -> dict:
    """Static d(ZMP)/d(gamma) of the ankle and trunk motors at the SMART centres [ZMP units
    per motor rad] (central differences of :func:`biped_zmp.experiments.scenarios.static_zmp`) and the
    feedforward gain that would cancel an ankle motion statically, ``-dz/dg1 / dz/dg2``."""
    p = PrototypeParams()
    g1, g2 = p.ankle_smart.motor_angle_centre_rad, p.trunk_smart.motor_angle_centre_rad
    h = step_motor_rad
    d1 = (static_zmp(p, g1 + h, g2) - static_zmp(p, g1 - h, g2)) / (2 * h)
    d2 = (static_zmp(p, g1, g2 + h) - static_zmp(p, g1, g2 - h)) / (2 * h)
    return {"ankle_per_motor_rad": d1, "trunk_per_motor_rad": d2, "compensating_k_ff": -d1 / d2}


def _claims_e5(sset, metrics, runs):
    m0 = metrics["no_ff"]["loops"]["closed"]["margin"]
    mf = metrics["ff"]["loops"]["closed"]["margin"]
    factor = m0 / mf
    ok = factor >= 2.0
    kff = sset.case("ff").k_ff
    model = f"margin without FF {m0:.4f}, with K_FF = {kff:g} {mf:.4f}: factor {factor:.2f}"
    if "open" in metrics["no_ff"]["loops"]:
        model += f" (open loop {metrics['no_ff']['loops']['open']['margin']:.4f})"
    note = ""
    if any(c.name == "ff_opposite_sign" for c in sset.cases):
        mm = metrics["ff_opposite_sign"]["loops"]["closed"]["margin"]
        model += (
            f"; sign check K_FF = {sset.case('ff_opposite_sign').k_ff:g}: "
            f"{mm:.4f} (factor {m0 / mm:.2f})"
        )
    if not ok:
        s = static_zmp_sensitivities()
        opposite = ""
        if any(c.name == "ff_opposite_sign" for c in sset.cases):
            opposite = (
                f", and even K_FF = {sset.case('ff_opposite_sign').k_ff:+g} cancels "
                "only a fraction of it"
            )
        f = sset.case("no_ff").disturbances.ankle_sinusoid.frequency_hz
        open_m = metrics["no_ff"]["loops"].get("open", {}).get("margin")
        if open_m is not None and open_m < m0:
            note = (
                f"without feedforward the closed loop is worse than the open loop "
                f"({m0:.4f} against {open_m:.4f}): at {f:g} Hz "
                f"({2 * math.pi * f:.2f} rad/s) |S| = {_sensitivity_at(f):.2f} (eq. 9 with "
                "eq. 16).  "
            )
        note += (
            f"Static ZMP sensitivities at the SMART centres: ankle "
            f"{s['ankle_per_motor_rad']:+.3e}, trunk {s['trunk_per_motor_rad']:+.3e} per "
            f"motor rad: both motors move the ZMP the same way, so in this model's sign "
            f"conventions a compensating feedforward needs K_FF < 0 (static cancellation at "
            f"K_FF = {s['compensating_k_ff']:+.2f}); K_FF = {kff:+g} adds to the "
            f"disturbance{opposite}.  The paper's "
            "ankle/trunk sign convention is not printed (the model's comes from eq. 9 and "
            "Delta_hat, README)"
        )
    return [
        _claim(
            "E5.feedforward",
            "feedforward K_FF = 1.25 improves the ZMP margin under an "
            "ankle sinusoid by a factor of at least 2",
            "0.1 -> 0.04 (factor 2.5)",
            model,
            ok,
            note,
        )
    ]


def _claims_e6(sset, metrics, runs):
    case = sset.case("scheduled")
    c = metrics[case.name]["loops"]["closed"]
    ms = case.metrics
    sw = c["switching"]
    to_c = sum(1 for e in sw if e["to"] == 0)
    to_e = sum(1 for e in sw if e["to"] == 1)
    jp = c["set_point_jumps"]
    worst_pos = max((j["ratio"] for j in jp["position"]), default=0.0)
    worst_speed = max((j["ratio"] for j in jp["speed"]), default=0.0)
    settle = [e["settling_time_s"] for e in c["events"]]
    stable = (
        all(s is not None for s in settle)
        and c["time_outside_support_s"] == 0.0
        and np.isfinite(c["margin"])
    )
    no_jump = worst_pos <= ms.jump_ratio_max and worst_speed <= ms.jump_ratio_max
    switched = to_c >= 1 and to_e >= 1
    ok = switched and no_jump and stable
    model = (
        f"{len(sw)} switches ({to_c} to C_red_C, {to_e} to C_red_E) at "
        f"{[round(e['time_s'], 3) for e in sw]} s; set-point increment at a switch / "
        f"largest nearby: position {worst_pos:.2f}, speed {worst_speed:.2f} (jump above "
        f"{ms.jump_ratio_max:g}); settling after each event "
        f"{', '.join(_secs(s) for s in settle)} "
        f"(bands {[round(e['band'], 4) for e in c['events']]}); margin {c['margin']:.4f}"
    )
    notes = []
    if not switched:
        notes.append("the scenario did not make the loop switch both ways")
    if not no_jump:
        log = runs[(case.name, "closed")].log
        t = np.asarray(log.t)
        tr = np.asarray(log["trunk_motor_reference"])
        lim = (c.get("trunk_set_point") or {}).get("max_abs_speed_motor_rad_per_s")
        for e, jpos, jspd in zip(sw, jp["position"], jp["speed"]):
            if max(jpos["ratio"], jspd["ratio"]) <= ms.jump_ratio_max:
                continue
            k = e["index"]
            names = {0: "C_red_C", 1: "C_red_E"}
            notes.append(
                f"switch {names[e['from']]} -> {names[e['to']]} at {e['time_s']:.3f} s: speed "
                f"set point {tr[1][k - 1]:+.1f} -> {tr[1][k]:+.1f} -> "
                f"{tr[1][min(k + 1, t.size - 1)]:+.1f} motor rad/s over two "
                f"{1e3 * (t[1] - t[0]):.1f} ms log samples (increment {jspd['step']:.1f} "
                f"against {jspd['typical']:.1f} nearby), position continuous (ratio "
                f"{jpos['ratio']:.2f}).  The position set point integrates the speed, so it "
                "cannot jump; the speed (eq. 17's output) does: the incoming regulator is "
                "conditioned to the outgoing one's output at the switch sample only "
                "(zmp_controller, 'bumpless transfer'), after which its own, different "
                "dynamics take over"
            )
        if lim is not None:
            op = runs[(case.name, "closed")].metadata.get("outer_loop_params") or {}
            vlim = op.get("speed_limit_motor_rad_per_s")
            notes.append(
                f"largest |speed set point| in the run {lim:.1f} motor rad/s"
                + ("" if vlim is None else f" (limit {vlim:g})")
            )
    if not stable:
        notes.append("an event did not settle within its window")
    if any(x.name == "centre_only" for x in sset.cases):
        cc = metrics["centre_only"]["loops"]["closed"]
        notes.append(
            "comparison, eq. 16 everywhere: settling "
            f"{', '.join(_secs(e['settling_time_s']) for e in cc['events'])}, margin "
            f"{cc['margin']:.4f}"
        )
    return [
        _claim(
            "E6.switching",
            "switching between the centre and end regulators keeps the "
            "loop stable (every event settles, ZMP inside the support) with no jump in "
            "the trunk set point",
            "switching is reliable (Fig. 27)",
            model,
            ok,
            "; ".join(notes),
        )
    ]


#: Claim functions by ScenarioSet.experiment.
CLAIMS = {
    "E1": _claims_e1,
    "E2": _claims_e2,
    "E3": _claims_e3,
    "E4": _claims_e4,
    "E5": _claims_e5,
    "E6": _claims_e6,
}
