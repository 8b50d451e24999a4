"""The claims of the paper's switched outer loop (Caballero et al. 2004, sec. 10, Fig. 27): the
centre/end schedule is reliable, and the transfer between the regulators is bumpless."""

from __future__ import annotations

import math

from biped_zmp.experiments.results import Claim, Evidence, Value, seconds, zmp_value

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
    ms = case.metrics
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
    # Bumpless: the set point's increment across a switch against its increments nearby, at
    # the controller's own 0.9 ms; switches where the speed set point rides its limit are
    # excluded (the limit, not the transfer, shapes those increments).
    jp = c.set_point_jumps
    bump_rows = []
    for e, jpos, jspd in zip(sw, jp.position, jp.speed):
        ok = None if jspd.at_speed_limit else max(jpos.ratio, jspd.ratio) <= ms.jump_ratio_max
        bump_rows.append(
            Evidence(
                case.name,
                f"{_name(e.from_)} \u2192 {_name(e.to)} at {e.time_s:.2f} s",
                (
                    Value("position ratio", jpos.ratio, decimals=1),
                    Value("speed ratio", jspd.ratio, decimals=1),
                    Value("speed increment", jspd.step, "motor rad/s", digits=2),
                    Value("largest nearby", jspd.typical, "motor rad/s", digits=2),
                ),
                ok,
                ""
                if ok is not False
                else (
                    f"speed increment {jspd.step:.2f} against {jspd.typical:.2f} nearby "
                    f"(ratio {jspd.ratio:.2f} > {ms.jump_ratio_max:g})"
                ),
            )
        )
    judged = [r for r in bump_rows if r.ok is not None]
    worst_pos = max((r.values[0].value for r in judged), default=0.0)
    worst_speed = max((r.values[1].value for r in judged), default=0.0)
    bump_ok = switched and all(r.ok for r in judged)
    claims.append(
        Claim(
            id="E6.bumpless",
            claim="no jump in the trunk set point (position and speed) at a switch",
            paper_words="not printed: this project's criterion for a smooth transfer",
            paper_value="not printed",
            reading=f"Set-point increment at a switch / the largest within "
            f"\u00b1{ms.jump_window_s:g} s, at the controller's 0.9 ms sample; a jump above "
            f"{ms.jump_ratio_max:g}; switches where the speed set point is at its limit are "
            "excluded.",
            values=(
                Value("position ratio", worst_pos, decimals=1),
                Value("speed ratio", worst_speed, decimals=1),
                Value(
                    "switches excluded (speed set point at its limit)",
                    len(bump_rows) - len(judged),
                    digits=2,
                ),
                Value("of", len(bump_rows), digits=2),
            ),
            evidence=tuple(bump_rows),
            verdict=bump_ok,
            figures=("fig27_switching",),
            cases=(case.name,),
            fail_text="" if switched else "the scenario did not make the loop switch both ways",
        )
    )
    return claims
