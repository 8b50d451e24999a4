"""The single-support claim of Caballero et al. 2004, sec. 4, judged on the impulse study's
own typed results (:class:`~biped_zmp.experiments.impulse_study.PushDurationRow`,
:class:`~biped_zmp.experiments.push_replan_study.ReplanCheck`): a quasi-static push (>= 1 s)
survived better with an outer loop than with the inner loop alone, for the re-planning loop
and, separately, for the paper's H-infinity ZMP loop.
"""

from __future__ import annotations

import math

from biped_zmp.experiments.push_replan_study import HELD_OUT_DURATIONS_S
from biped_zmp.experiments.results import Bound, Claim, Evidence, Value

__all__ = [
    "SINGLE_SUPPORT",
    "QUASI_STATIC_S",
    "PAPER_WORDS",
    "PLANNED_OVERLOAD_MAX_V",
    "RAIL_FRACTION_MAX",
    "quasi_static_push_claim",
    "zmp_loop_quasi_static_push_claim",
    "single_support_claims",
]

#: The ``experiment`` of the single-support claims (the report shows them in its sec. 4
#: section, beside the impulse table and figure).
SINGLE_SUPPORT = "single_support"
#: Pushes this long or longer are quasi-static: the claim is judged on every one of them.
QUASI_STATIC_S = 1.0
#: A check is untested when its plans go above the amplifier's soft 12 V by more than this
#: [V]: the plan then assumes a voltage the amplifier does not give.
PLANNED_OVERLOAD_MAX_V = 0.0
#: ... or when the trunk amplifier is on its rail for more than this fraction of the push
#: window's samples: none, because the check runs one bisection bracket (2 %) above the inner
#: loop alone's threshold, with no margin for a trunk that falls behind its plan or its loop.
RAIL_FRACTION_MAX = 0.0
#: Caballero et al. 2004, sec. 4, quoted.
PAPER_WORDS = (
    'Caballero et al. 2004, sec. 4: "However, if the control system is robust enough, the '
    "existing joint tracking errors can be damped very fast and the robot will tend to "
    'stabilize, although the disturbances take it momentarily off the foot support."'
)
_PAPER_VALUE = "no number printed; better with the cascade than without"
_READING = (
    "A push the inner loop alone tips at (its own bisection's first failing impulse) is "
    "survived, the foot flat, with the outer loop; judged on every push of 1 s or longer "
    "(a shorter push is over before any outer loop can act, and is reported only)."
)


def _impulse(name: str, value: float) -> Value:
    # Bisection brackets on a fixed grid (2 %): three digits are well inside a bracket.
    return Value(name, float(value), "N s", digits=3)


def _label(duration_s: float) -> str:
    return f"{duration_s:g} s push"


def _zmp_loop_run_at(row):
    """The ZMP loop's own bisection run at the inner loop alone's first failing impulse (the
    two share the grid, so it ran there when the inner loop tipped on a grid point), or None."""
    target = row.open_loop.first_failing_N_s
    return next((r for r in row.closed_loop.runs if r.impulse_N_s == target), None)


def _threshold_row(row, judged_closed: bool) -> Evidence:
    """Both loops' largest survived impulse, the inner loop's first failing one and the LP
    bound for one push duration; judged (the ZMP loop survives where the inner loop alone
    tips) only when ``judged_closed``, and then untested when the ZMP loop's run at that
    impulse had the trunk amplifier on its rail in the push window (where it ran there)."""
    o, c = row.open_loop, row.closed_loop
    at = _zmp_loop_run_at(row)
    rail = math.nan if at is None else at.trunk_on_rail_fraction
    values = (
        _impulse("inner loop alone survives", o.largest_survived_N_s),
        _impulse("inner loop alone tips at", o.first_failing_N_s),
        _impulse("ZMP loop survives", c.largest_survived_N_s),
        Value("ZMP loop / inner loop", float(row.closed_over_open), digits=3),
        _impulse("any trunk motion, LP bound", row.trajectory_bound_N_s),
        Value(
            "ZMP loop's trunk on its rail, push", float(rail), "%", digits=2, none_text="not run"
        ),
    )
    ok, why = None, ""
    if judged_closed and math.isfinite(rail) and rail > RAIL_FRACTION_MAX:
        why = (
            f"untested: at {values[1].number()} the trunk amplifier is on its rail "
            f"{100 * rail:.3g} % of the push"
        )
    elif judged_closed:
        ok = bool(c.largest_survived_N_s >= o.first_failing_N_s)
        why = (
            ""
            if ok
            else f"ZMP loop survives {values[2].number()} < {values[1].number()} at which "
            "the inner loop alone tips"
        )
    return Evidence(_label(row.push_duration_s), "thresholds", values, ok, why)


def _bound(rows) -> Bound | None:
    """The quasi-static push whose needed impulse (the inner loop alone's first failing one)
    comes nearest the largest push any trunk motion takes (the LP bound): beyond it no outer
    loop could survive it."""
    rows = [r for r in rows if math.isfinite(r.trajectory_bound_N_s)]
    if not rows:
        return None
    r = max(rows, key=lambda r: r.open_loop.first_failing_N_s / r.trajectory_bound_N_s)
    return Bound(
        f"impulse of a {r.push_duration_s:g} s push",
        needed=float(r.open_loop.first_failing_N_s),
        available=float(r.trajectory_bound_N_s),
        unit="N s",
        source="the largest push some trunk trajectory takes on eq. 2 from rest, the LP bound",
    )


def _quasi_static(rows):
    return [r for r in rows if r.push_duration_s >= QUASI_STATIC_S]


def _actuator_gap(overload_V: float, rail_fraction: float) -> str:
    """Why a run's actuators did not do what the claim assumes ("" when they did): a plan
    above the amplifier's soft limit, or the trunk amplifier on its rail in the push window."""
    if not (math.isfinite(overload_V) and math.isfinite(rail_fraction)):
        return "the actuators were not recorded"
    gaps = []
    if overload_V > PLANNED_OVERLOAD_MAX_V:
        gaps.append(f"the plans overload by {overload_V:.3g} V")
    if rail_fraction > RAIL_FRACTION_MAX:
        gaps.append(f"the trunk amplifier is on its rail {100 * rail_fraction:.3g} % of the push")
    return " and ".join(gaps)


def _check_row(c, held_out: bool) -> Evidence:
    """One re-planning check: judged (foot flat) when ``held_out`` and its actuators did what
    the plan assumed (:func:`_actuator_gap`), else reported with why not."""
    impulse = _impulse("at the inner loop alone's first failing impulse", c.impulse_N_s)
    values = (
        impulse,
        _impulse("inner loop alone survives", c.inner_loop_largest_survived_N_s),
        Value("foot flat", c.survived),
        Value("re-plans", c.replans),
        Value("planned overload", float(c.planned_overload_max_V), "V", digits=2),
        Value("trunk on its rail, push", float(c.trunk_on_rail_fraction), "%", digits=2),
        Value("trunk on its rail, run", float(c.trunk_on_rail_fraction_run), "%", digits=2),
        Value("peak true ZMP", float(c.peak_true_zmp), digits=3),
    )
    gap = _actuator_gap(c.planned_overload_max_V, c.trunk_on_rail_fraction)
    status = ""
    if not held_out:
        why = "in-sample: the variant was chosen on this duration" + (f"; {gap}" if gap else "")
        ok = None
    elif gap:
        ok, why, status = None, f"untested: {gap}", "untested"
    else:
        ok = c.survived
        why = "" if ok else f"the foot tips at {c.rotation_time_s:.2f} s under {impulse.number()}"
    item = f"re-planning loop ({c.variant}), {'held out' if held_out else 'in-sample'}"
    return Evidence(_label(c.push_duration_s), item, values, ok, why, status)


def quasi_static_push_claim(
    rows, checks, variant: str = "", held_out_s=HELD_OUT_DURATIONS_S
) -> Claim:
    """``S4.quasi_static_push``: at every held-out quasi-static push (``held_out_s``, durations
    no variant was chosen on) the re-planning loop's check (a :class:`ReplanCheck` at the inner
    loop alone's first failing impulse of the same bisection as the study's table) keeps the
    foot flat.  Only the held-out checks decide; the checks at the study's quasi-static
    durations (``rows``, the durations the variant was chosen on) are in-sample rows, reported.
    A held-out check is ``untested`` (reported, not counted) when the actuators did not do
    what the plan assumed (:func:`_actuator_gap`); with no judged check the claim is
    ``untested``, with one that tipped ``fail`` (no LP bound is computed at a held-out
    duration, so no miss is ``infeasible``)."""
    held = [float(d) for d in held_out_s]
    by_duration = {c.push_duration_s: c for c in checks}
    variant = variant or (checks[0].variant if checks else "re-planning")
    quasi = _quasi_static(rows)
    in_sample = [
        by_duration[r.push_duration_s]
        for r in quasi
        if r.push_duration_s in by_duration and r.push_duration_s not in held
    ]
    held_checks = [by_duration[d] for d in held if d in by_duration]
    missing = [_label(d) for d in held if d not in by_duration]
    evidence = [_check_row(c, True) for c in held_checks]
    judged = [(c, e) for c, e in zip(held_checks, evidence) if e.ok is not None]
    n_held = sum(bool(e.ok) for _, e in judged)
    untested = [e for e in evidence if e.ok is None]
    evidence += [_check_row(c, False) for c in in_sample]
    evidence += [_threshold_row(r, False) for r in rows]
    values = [
        Value(f"held-out pushes held by {variant}", n_held),
        Value("of", len(judged)),
        Value("held-out pushes untested (actuators)", len(untested)),
    ]
    for c in held_checks + in_sample:
        tag = "held out" if c.push_duration_s in held else "in-sample"
        state = "foot flat" if c.survived else "tips"
        values.append(_impulse(f"{_label(c.push_duration_s)} ({tag}): {state} at", c.impulse_N_s))
    # The check's impulse is the inner loop alone's first failing one: its margin over what
    # the inner loop alone survives is that bisection's bracket, by construction.
    gaps = [c.impulse_N_s - c.inner_loop_largest_survived_N_s for c, e in judged if e.ok]
    margin = ("margins " + ", ".join(f"{g:.3g} N s" for g in gaps)) if gaps else ""
    fail_text = ""
    if not held:
        verdict, fail_text = "untested", "no held-out push duration was given"
    elif missing:
        verdict = "untested"
        fail_text = "no check at the held-out " + ", ".join(missing)
    elif not judged:
        verdict = "untested"
        fail_text = "every held-out check ran with the actuators off the plan: " + "; ".join(
            f"{e.case}: {e.why.removeprefix('untested: ')}" for e in untested
        )
    else:
        verdict = "pass" if n_held == len(judged) else "fail"
    held_text = " and ".join(f"{d:g} s" for d in held) or "no"
    sample_text = " and ".join(f"{c.push_duration_s:g} s" for c in in_sample) or "no"
    return _s4_claim(
        id="S4.quasi_static_push",
        subject="project",  # the re-planning loop, not the paper's H-infinity ZMP loop
        claim=(
            "Quasi-static pushes (>= 1 s) on one foot are survived better with the outer loop "
            f"than without: at the held-out {held_text} pushes (no variant was chosen on "
            f"them) the re-planning loop ({variant}) keeps the foot flat at the impulse the "
            "inner loop alone tips at (the study's bisection), one 2 % bracket above the "
            "largest it survives, so a pass is a margin within one bracket"
            + (f" ({margin})" if margin else "")
            + f"; the {sample_text} checks (durations it was chosen on) are reported, not "
            "judged; a check whose plans overload or whose trunk amplifier is on its rail in "
            "the push is untested"
        ),
        values=values,
        evidence=evidence,
        verdict=verdict,
        bound=_bound(quasi),
        notes=(
            "The re-planning loop is this package's single-support outer loop (a trunk "
            "program re-planned on a force estimate, docs/single_support.md), not the "
            "paper's H-infinity ZMP loop: that one is judged in S4.quasi_static_push_zmp_loop.",
            "Untested: planned overload above "
            f"{PLANNED_OVERLOAD_MAX_V:g} V or the trunk amplifier on its rail for more than "
            f"{100 * RAIL_FRACTION_MAX:g} % of the push window. The plan's model has no "
            "saturation, and the check runs one bracket above the inner loop alone's "
            "threshold, so any sample where the trunk cannot follow its plan can decide it.",
        ),
        fail_text=fail_text,
    )


def _s4_claim(*, values, evidence, **fields) -> Claim:
    """A sec. 4 claim: the paper's words, reading and figure the two claims share."""
    return Claim(
        paper_words=PAPER_WORDS,
        paper_value=_PAPER_VALUE,
        reading=_READING,
        values=tuple(values),
        evidence=tuple(evidence),
        experiment=SINGLE_SUPPORT,
        figures=("single_support_impulse",),
        **fields,
    )


def _verdict(n_quasi: int, held: int, bound) -> str:
    """untested with no quasi-static push; pass when every one held; infeasible when one
    failed beyond the LP bound; fail otherwise."""
    if not n_quasi:
        return "untested"
    if held == n_quasi:
        return "pass"
    if bound is not None and bound.exceeded:
        return "infeasible"
    return "fail"


def zmp_loop_quasi_static_push_claim(rows) -> Claim:
    """``S4.quasi_static_push_zmp_loop``: the paper's cascade (the H-infinity ZMP loop on the
    inner loop) survives, at every quasi-static push of ``rows``, the impulse at which the
    inner loop alone tips (its bisection's first failing impulse).  The loop was not chosen
    on these durations (it is the paper's design), so all of them decide; a row whose ZMP
    loop run at that impulse had the trunk amplifier on its rail is untested, not counted."""
    quasi = _quasi_static(rows)
    evidence = [_threshold_row(r, r.push_duration_s >= QUASI_STATIC_S) for r in rows]
    judged = [(r, e) for r, e in zip(rows, evidence) if e.ok is not None]
    untested = [e for r, e in zip(rows, evidence) if r in quasi and e.ok is None]
    held = sum(bool(e.ok) for _, e in judged)
    values = [
        Value("quasi-static pushes survived better", held),
        Value("of", len(judged)),
        Value("untested (actuators)", len(untested)),
    ]
    for r in quasi:
        values.append(
            _impulse(f"{_label(r.push_duration_s)}: ZMP loop", r.closed_loop.largest_survived_N_s)
        )
        values.append(_impulse("against inner loop alone", r.open_loop.largest_survived_N_s))
    # The margin (or shortfall) against the ZMP loop's own bracket: the threshold is known
    # to that bracket, so a margin inside it is a verdict the bisection cannot separate.
    gaps = [
        abs(r.closed_loop.largest_survived_N_s - r.open_loop.first_failing_N_s) for r, _ in judged
    ]
    brackets = [
        r.closed_loop.first_failing_N_s - r.closed_loop.largest_survived_N_s for r, _ in judged
    ]
    per_row = [
        f"{_label(r.push_duration_s)}: {'margin' if e.ok else 'shortfall'} {g:.3g} N s, "
        f"{'within' if g <= b * (1.0 + 1e-9) else 'beyond'} one bracket ({b:.3g})"
        for (r, e), g, b in zip(judged, gaps, brackets)
    ]
    bound = _bound(quasi)
    fail_text = ""
    if not quasi:
        verdict, fail_text = "untested", "the study ran no push of 1 s or longer"
    elif not judged:
        verdict = "untested"
        fail_text = "every quasi-static row ran with the trunk on its rail: " + "; ".join(
            f"{e.case}: {e.why.removeprefix('untested: ')}" for e in untested
        )
    else:
        verdict = _verdict(len(judged), held, bound)
    return _s4_claim(
        id="S4.quasi_static_push_zmp_loop",
        claim=(
            "Quasi-static pushes (>= 1 s) on one foot are survived better with the paper's "
            "H-infinity ZMP loop than without: at each, it survives the impulse the inner loop "
            "alone tips at, by the same run's bisections"
            + (f" ({'; '.join(per_row)})" if per_row else "")
        ),
        values=values,
        evidence=evidence,
        verdict=verdict,
        bound=bound,
        notes=(
            "Where the ZMP loop takes less than the inner loop alone, the LP bound shows that "
            "some trunk motion takes more: the shortfall is the loop's (its right-half-plane "
            "zero and the late force it sees), not the trunk's authority "
            "(docs/single_support.md).",
            "Untested: the ZMP loop's run at the inner loop alone's first failing impulse with "
            f"the trunk amplifier on its rail for more than {100 * RAIL_FRACTION_MAX:g} % of "
            "the push window (the loop's design is linear); where its bisection did not run "
            "that impulse, the row is judged on the thresholds alone.",
        ),
        fail_text=fail_text,
    )


def single_support_claims(rows, checks) -> list[Claim]:
    """Both claims, the re-planning loop's first (the order of the report's tables)."""
    return [quasi_static_push_claim(rows, checks), zmp_loop_quasi_static_push_claim(rows)]
