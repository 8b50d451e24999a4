"""The claims of the paper's experiments E1-E6 (Caballero et al. 2004, secs. 8-10, Figs. 21-27)
judged against the model's metrics.

Each claim is a :class:`biped_zmp.experiments.results.Claim`: the paper's quoted words, the
reading, named measured values with units, per-case evidence rows and a verdict: ``pass``,
``fail``, ``infeasible`` (no plant consistent with eq. 9 and eq. 10, or no actuator within
its limits, could meet the paper's number: the bound is the claim's ``bound``) or
``untested`` (the run never showed what the claim is about: no switch for E6).  All claim
logic is here (:data:`CLAIMS`, applied by :func:`biped_zmp.experiments.runs.run_experiment`);
the scenario files hold only the situations and the documented metric bands.
"""

from __future__ import annotations

import dataclasses

from biped_zmp.experiments.claim_bounds import (
    feasibility_bound,
    loop_numbers,
    uncertainty_bound_at,
)
from biped_zmp.experiments.claims_periodic import claims_e3, claims_e4, claims_e5
from biped_zmp.experiments.claims_sliding import sliding_claim
from biped_zmp.experiments.claims_switching import claims_e6
from biped_zmp.experiments.results import Claim, Evidence, Value, seconds, zmp_value
from biped_zmp.experiments.run_metrics import SETTLING_AVERAGE_S
from biped_zmp.model.calibrations import calibrated_prototype

__all__ = ["CLAIMS", "loop_numbers", "uncertainty_bound_at", "reach_text", "settling_value"]


def settling_value(ev, name: str = "settling") -> Value:
    """An event's settling time as a value that names its band."""
    return seconds(f"{name} into \u00b1{ev.band:.2g}", ev.settling_time_s)


def reach_text(authority) -> str:
    r = authority.static_reach_by_side
    u = authority.uncertainty_bound_by_side
    return (
        f"the trunk's static reach on the exact SMART map is {r['toward_heel']:.4f} toward the "
        f"heel and {r['toward_toes']:.4f} toward the toes ({authority.calibration} "
        f"calibration); any plant inside eq. 10's set could reach at most "
        f"{u['toward_heel']:.4f} / {u['toward_toes']:.4f}"
    )


def _load_shift(case, params) -> tuple[float, float]:
    """Static shift of the normalised ZMP by a case's foot loads, m x / ((M + m) L/2), and
    its denominator (M + m) L/2 [kg m]: the unprinted mass on the cells times the half-foot."""
    loads = case.disturbances.foot_loads
    m = sum(ld.mass_kg for ld in loads)
    moment = sum(ld.mass_kg * ld.position_m for ld in loads)
    lever_kg_m = (params.total_mass_kg + m) * 0.5 * params.foot.length_m
    return moment / lever_kg_m, lever_kg_m


def _ev_name(ev) -> str:
    return {"load_placed": "placed", "load_removed": "removed"}.get(ev.kind, ev.kind)


_E1_PAPER = (
    '"To enter a step disturbance to the ZMP it suffices to place or withdraw single masses on '
    'the foot front/rear" (sec. 8.1), from "a number of calibrated weights (0.5, 1, and 2 kg)" '
    '(sec. 8); "In both cases it can be seen that the controller has the capability to restore '
    'the reference ZMP value in approximately 2 s"'
)

_E1_LO_S, _E1_HI_S = 1.0, 3.0


def _settling_row(case_name, ev, ratio):
    """One E1 settling row: timed from when the mass is fully down (a placement over a ramp)
    or from the event, with the other timing reported beside it."""
    down = ev.settled_from_s is not None
    ts = ev.settling_from_down_s if down else ev.settling_time_s
    band = f"\u00b1{ev.band:.2g}"
    vals = [seconds(f"settling into {band}" + (" from fully down" if down else ""), ts)]
    if down:
        vals.append(seconds("from the start of the placement", ev.settling_time_s))
    ok = ts is not None and _E1_LO_S <= ts <= _E1_HI_S
    if ts is None:
        why = f"not settled into {band} by the end of its window"
    elif ts < _E1_LO_S:
        why = f"{vals[0].number()} < {_E1_LO_S:g} s"
    elif ts > _E1_HI_S:
        why = f"{vals[0].number()} > {_E1_HI_S:g} s"
    else:
        why = ""
    return Evidence(case_name, _ev_name(ev), tuple(vals), ok, why), ts


def _claims_e1(sset, metrics, runs, ctx):
    params = calibrated_prototype(ctx.calibration)
    auth = ctx.authority
    settle_rows, peak_rows, findings, in_reach, times = [], [], [], [], []
    peak_lags = []
    for case in sset.cases:
        cm = metrics[case.name]
        closed, opened = cm.closed, cm.open
        shift, have = _load_shift(case, params)
        reach = auth.reach(-shift)
        ratio = abs(shift) / reach
        if ratio < 1.0:
            in_reach.append(case.name)
        else:
            needed = ratio * have  # the (M + m) L/2 that would bring the shift inside
            findings.append(
                f"{case.name}: static shift {shift:+.4f} is {ratio:.2f} x the reach "
                f"{reach:.4f} on its side; the ratio scales as 1 / ((M + m) L/2), the unprinted "
                f"mass on the cells times the half-foot, {have:.2f} kg m here: it would be inside "
                f"the reach from {needed:.2f} kg m ({needed / have:.2f} x)"
            )
        for k, ev in enumerate(closed.steps):
            row, ts = _settling_row(case.name, ev, ratio)
            if ratio < 1.0:
                settle_rows.append(row)
                times.append(ts)
            else:
                # Outside the reach: kept as a row, not judged (no trunk posture can hold
                # the shift), with the reach bound as its verdict.
                settle_rows.append(
                    dataclasses.replace(
                        row,
                        ok=None,
                        status="infeasible",
                        why=f"infeasible: static shift {shift:+.4f} is {ratio:.2f} x the "
                        f"trunk's static reach {reach:.4f} on its side",
                    )
                )
            if opened is not None:
                po, pc = opened.steps[k].peak_excursion, ev.peak_excursion
                ok = pc < po
                if not ok:
                    peak_lags.append(ev.peak_time_s - ev.time_s)
                peak_rows.append(
                    Evidence(
                        case.name,
                        _ev_name(ev),
                        (
                            zmp_value("closed", pc),
                            zmp_value("open", po),
                            Value("closed/open", pc / po, step=0.02),
                        ),
                        ok,
                        "" if ok else ("closed-loop peak above the open loop's"),
                    )
                )
    done = [t for t in times if t is not None]
    bands = sorted({r.values[0].name for r in settle_rows})
    judged = [r for r in settle_rows if r.ok is not None]
    settle_values = (
        Value("events settled within 1-3 s", sum(r.ok is True for r in settle_rows), digits=2),
        Value("of", len(settle_rows), digits=2),
        Value("judged (inside the reach)", len(judged), digits=2),
        Value("infeasible (outside it)", len(settle_rows) - len(judged), digits=2),
        seconds("shortest", min(done, default=None)),
        seconds("longest", max(done, default=None)),
    )
    claims = [
        Claim(
            id="E1.settling",
            claim="closed loop restores the reference ZMP after each mass inside the trunk's "
            "static reach is placed or removed, settling time within 1-3 s",
            paper_words=_E1_PAPER,
            paper_value="about 2 s",
            reading="The paper does not say every mass was corrected; the claim is read on the "
            "cases whose static shift m x / ((M + m) L/2) lies inside the trunk's static reach ("
            + reach_text(auth)
            + f"): {', '.join(in_reach) or 'none'}. The events of the cases outside it are "
            "rows too, counted and not judged: their verdict is infeasible (no trunk posture "
            "holds the shift). 'After each mass is placed': a placement "
            "that sets the mass down along a half cosine over 0.3 s or 1.5 s is timed from when "
            "the mass is fully down; the time from the start of the placement is reported beside "
            f"it. Settling times are taken on the ZMP averaged over {SETTLING_AVERAGE_S:g} s (bands: "
            + ", ".join(b.split(" ")[-1] for b in bands)
            + ").",
            values=settle_values,
            evidence=tuple(settle_rows),
            verdict=bool(judged) and all(r.ok for r in judged),
            figures=("fig21_load_steps",),
            notes=tuple(
                ["Authority findings (not part of the claim): " + "; ".join(findings)]
                if findings
                else []
            ),
            cases=tuple(in_reach),
            fail_text="" if judged else "no case inside the reach",
        )
    ]
    above = [r for r in peak_rows if not r.ok]
    worst = max((r.values[0].value / r.values[1].value - 1 for r in above), default=None)
    peak_notes = []
    if above:
        lags = sorted(peak_lags)
        peak_notes.append(
            f"{loop_numbers().text()}; the closed-loop peaks above the open loop come "
            f"{lags[0]:.2f}-{lags[-1]:.2f} s after their event, where the closed "
            "loop's first trunk motion (the right-half-plane zero's inverse response) adds to "
            "the load's excursion"
        )
    claims.append(
        Claim(
            id="E1.peak",
            claim="closed-loop peak ZMP excursion below the open-loop one for every mass and side",
            paper_words='"in closed loop, the ZMP maximum error is always a lower amount of the '
            'value it reaches in open loop" (sec. 8.1)',
            paper_value="always below",
            reading="Read literally, on every case, inside the reach or not.",
            values=(
                Value("events with the closed-loop peak above the open loop", len(above), digits=2),
                Value("of", len(peak_rows), digits=2),
                # The largest excess is a maximum over chatter-borne peaks: a roundoff
                # ensemble moves it over 10.2-11.7 %, so it prints to the nearest 5 %.
                Value("by up to", worst, "%", step=5, none_text="0"),
            ),
            evidence=tuple(peak_rows),
            verdict=not above,
            figures=("fig21_load_steps",),
            notes=tuple(peak_notes),
            cases=tuple(c.name for c in sset.cases),
        )
    )
    claims.append(sliding_claim(sset, metrics, runs, params.ankle_motor.voltage_limit_V))
    return claims


def _claims_e2(sset, metrics, runs, ctx):
    case = sset.cases[0]
    cm = metrics[case.name]
    closed, opened = cm.closed, cm.open
    ev = closed.steps[0]
    ts = ev.settling_time_s
    ok = ts is not None and 2.0 <= ts <= 6.0
    ms = case.metrics
    step = ev.open_loop_step
    if step is not None and ev.band > ms.settling_band_min:
        band_why = f"{100 * ms.settling_band_fraction:.0f} % of the open-loop step {step:+.4f}"
    elif step is not None:
        band_why = f"the band floor settling_band_min; the open-loop step is {step:+.4f}"
    else:
        band_why = "the band floor settling_band_min; no open-loop counterpart"
    tilt = case.disturbances.platform_steps[0].amplitude_rad
    values = [
        Value("platform tilt", tilt, "rad", decimals=4),  # a configured amplitude: exact
        settling_value(ev, "closed-loop settling"),
        zmp_value("closed-loop peak", ev.peak_excursion),
    ]
    if opened is not None:
        values.append(zmp_value("open-loop peak", opened.steps[0].peak_excursion))
    notes = [f"band: {band_why}"]
    verdict = "pass" if ok else "fail"
    bound = None
    if step is not None:
        bound = feasibility_bound(ctx.authority, -step)
        if bound.exceeded and not ok:
            verdict = "infeasible"
    if "fixed_tilt" in {c.name for c in sset.cases}:
        fx = metrics["fixed_tilt"].closed.steps[0]
        amp = sset.case("fixed_tilt").disturbances.platform_steps[0].amplitude_rad
        notes.append(
            f"sensitivity case fixed_tilt ({amp:g} rad under every calibration): "
            + settling_value(fx).text()
        )
    if ts is None:
        why = f"not settled into \u00b1{ev.band:.2g} by {ev.window_s[1]:g} s"
    elif ts < 2.0:
        why = f"{values[1].number()} < 2 s"
    elif ts > 6.0:
        why = f"{values[1].number()} > 6 s"
    else:
        why = ""
    lim = closed.limits.named()
    if lim:
        notes.append("limits hit (closed loop): " + ", ".join(lim))
    return [
        Claim(
            id="E2.settling",
            claim="closed loop stabilises the ZMP after a platform step within 2-6 s",
            paper_words='"It can be noticed that the controller is able to stabilize the robot '
            'in about 4 s" (sec. 8.2, Fig. 23)',
            paper_value="about 4 s",
            reading=f"A {tilt:.4f} rad tilt step with a 0.2 s cosine ramp: the paper prints no "
            "size, so the tilt is the one whose static ZMP shift is the 1 kg rear mass's "
            f"(0.026); settled when the ZMP, averaged over {SETTLING_AVERAGE_S:g} s, stays within "
            "10 % of the "
            "open-loop step.",
            values=tuple(values),
            evidence=(Evidence(case.name, _ev_name(ev), tuple(values[1:]), ok, why),),
            verdict=verdict,
            figures=("fig23_platform_step",),
            bound=bound,
            notes=tuple(notes),
            cases=(case.name,),
        )
    ]


#: Claim functions by ScenarioSet.experiment.
CLAIMS = {
    "E1": _claims_e1,
    "E2": _claims_e2,
    "E3": claims_e3,
    "E4": claims_e4,
    "E5": claims_e5,
    "E6": claims_e6,
}
