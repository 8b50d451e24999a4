"""The single-support claim of Caballero et al. 2004, sec. 4, judged on the impulse study's
own typed results (:class:`~biped_zmp.experiments.impulse_study.PushDurationRow`,
:class:`~biped_zmp.experiments.push_replan_study.ReplanCheck`): a quasi-static push (>= 1 s)
survived better with an outer loop than with the inner loop alone, for the re-planning loop
and, separately, for the paper's H-infinity ZMP loop.
"""

from __future__ import annotations

import math

from biped_zmp.experiments.results import Bound, Claim, Evidence, Value

__all__ = [
    "SINGLE_SUPPORT",
    "QUASI_STATIC_S",
    "PAPER_WORDS",
    "quasi_static_push_claim",
    "zmp_loop_quasi_static_push_claim",
    "single_support_claims",
]

#: The ``experiment`` of the single-support claims (the report shows them in its sec. 4
#: section, beside the impulse table and figure).
SINGLE_SUPPORT = "single_support"
#: Pushes this long or longer are quasi-static: the claim is judged on every one of them.
QUASI_STATIC_S = 1.0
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


def _threshold_row(row, judged_closed: bool) -> Evidence:
    """Both loops' largest survived impulse, the inner loop's first failing one and the LP
    bound for one push duration; judged (the ZMP loop survives where the inner loop alone
    tips) only when ``judged_closed``."""
    o, c = row.open_loop, row.closed_loop
    values = (
        _impulse("inner loop alone survives", o.largest_survived_N_s),
        _impulse("inner loop alone tips at", o.first_failing_N_s),
        _impulse("ZMP loop survives", c.largest_survived_N_s),
        Value("ZMP loop / inner loop", float(row.closed_over_open), digits=3),
        _impulse("any trunk motion, LP bound", row.trajectory_bound_N_s),
    )
    ok = why = None
    if judged_closed:
        ok = bool(c.largest_survived_N_s >= o.first_failing_N_s)
        why = (
            ""
            if ok
            else f"ZMP loop survives {values[2].number()} < {values[1].number()} at which "
            "the inner loop alone tips"
        )
    return Evidence(_label(row.push_duration_s), "thresholds", values, ok, why or "")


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


def quasi_static_push_claim(rows, checks, variant: str = "") -> Claim:
    """``S4.quasi_static_push``: at every quasi-static push of ``rows`` (the impulse study's
    :class:`PushDurationRow` list) the re-planning loop's ``checks`` (one
    :class:`ReplanCheck` per such push, at the inner loop alone's first failing impulse)
    keep the foot flat. A push with no check (the inner loop alone never tipped on the
    study's grid) leaves the claim ``untested``; a missed push is ``infeasible`` where the
    LP bound says no trunk motion takes it, else ``fail``."""
    quasi = _quasi_static(rows)
    by_duration = {c.push_duration_s: c for c in checks}
    variant = variant or (checks[0].variant if checks else "re-planning")
    evidence, values, missing = [], [], []
    for r in quasi:
        c = by_duration.get(r.push_duration_s)
        if c is None:
            missing.append(_label(r.push_duration_s))
            continue
        impulse = _impulse("at the inner loop alone's first failing impulse", c.impulse_N_s)
        flat = Value("foot flat", c.survived)
        evidence.append(
            Evidence(
                _label(r.push_duration_s),
                f"re-planning loop ({c.variant})",
                (
                    impulse,
                    _impulse("inner loop alone survives", c.inner_loop_largest_survived_N_s),
                    flat,
                    Value("re-plans", c.replans),
                ),
                c.survived,
                ""
                if c.survived
                else f"the foot tips at {c.rotation_time_s:.2f} s under {impulse.number()}",
            )
        )
        values.append(
            _impulse(
                f"{_label(r.push_duration_s)}: {'foot flat' if c.survived else 'tips'} at",
                c.impulse_N_s,
            )
        )
    judged = [e for e in evidence if e.ok is not None]
    held = sum(bool(e.ok) for e in judged)
    values = [
        Value(f"quasi-static pushes held by {variant}", held),
        Value("of", len(quasi)),
    ] + values
    evidence += [_threshold_row(r, False) for r in rows]
    bound = _bound(quasi)
    fail_text = ""
    if not quasi:
        verdict, fail_text = "untested", "the study ran no push of 1 s or longer"
    elif missing:
        verdict = "untested"
        fail_text = "the inner loop alone never tipped on the study's grid at " + ", ".join(missing)
    else:
        verdict = _verdict(len(quasi), held, bound)
    return _s4_claim(
        id="S4.quasi_static_push",
        claim=(
            "Quasi-static pushes (>= 1 s) on one foot are survived better with the outer loop "
            f"than without: at each, the re-planning loop ({variant}) keeps the foot flat at "
            "the impulse the inner loop alone tips at, by the same run's bisection"
        ),
        values=values,
        evidence=evidence,
        verdict=verdict,
        bound=bound,
        notes=(
            "The re-planning loop is this package's single-support outer loop (a trunk "
            "program re-planned on a force estimate, docs/single_support.md), not the "
            "paper's H-infinity ZMP loop: that one is judged in S4.quasi_static_push_zmp_loop.",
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
    inner loop alone tips (its bisection's first failing impulse)."""
    quasi = _quasi_static(rows)
    evidence = [_threshold_row(r, r.push_duration_s >= QUASI_STATIC_S) for r in rows]
    judged = [e for e in evidence if e.ok is not None]
    held = sum(bool(e.ok) for e in judged)
    values = [Value("quasi-static pushes survived better", held), Value("of", len(quasi))]
    for r in quasi:
        values.append(
            _impulse(f"{_label(r.push_duration_s)}: ZMP loop", r.closed_loop.largest_survived_N_s)
        )
        values.append(_impulse("against inner loop alone", r.open_loop.largest_survived_N_s))
    bound = _bound(quasi)
    verdict = _verdict(len(quasi), held, bound)
    return _s4_claim(
        id="S4.quasi_static_push_zmp_loop",
        claim=(
            "Quasi-static pushes (>= 1 s) on one foot are survived better with the paper's "
            "H-infinity ZMP loop than without: at each, it survives the impulse the inner loop "
            "alone tips at, by the same run's bisections"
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
        ),
        fail_text="" if quasi else "the study ran no push of 1 s or longer",
    )


def single_support_claims(rows, checks) -> list[Claim]:
    """Both claims, the re-planning loop's first (the order of the report's tables)."""
    return [quasi_static_push_claim(rows, checks), zmp_loop_quasi_static_push_claim(rows)]
