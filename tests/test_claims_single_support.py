"""The sec. 4 claims' verdicts on synthetic inputs whose verdicts are known by hand: typed
impulse rows and re-planning checks with round numbers (N s, V, fractions), not a run's.
The held-out checks decide the re-planning claim, the in-sample ones are reported, and a
check whose actuators did not do what the plan assumed is untested and not counted.  The
checks' own runs are tests/test_push_replan.py's."""

import math

import numpy as np
import pytest

from biped_zmp.experiments.claims_single_support import (
    PLANNED_OVERLOAD_MAX_V,
    QUASI_STATIC_S,
    RAIL_FRACTION_MAX,
    SINGLE_SUPPORT,
    quasi_static_push_claim,
    single_support_claims,
    zmp_loop_quasi_static_push_claim,
)
from biped_zmp.experiments.impulse_study import ImpulseRun, ImpulseThreshold, PushDurationRow
from biped_zmp.experiments.push_bound import PushBound
from biped_zmp.experiments.push_replan_study import (
    HELD_OUT_DURATIONS_S,
    SELECTION_DURATIONS_S,
    ReplanCheck,
)
from biped_zmp.experiments.results import claims_from_json, to_json
from biped_zmp.report.markdown_report import write_report_md
from biped_zmp.report.readme_claims import claims_markdown

# (duration s, inner loop survives, inner loop tips at, ZMP loop survives, LP bound) [N s]:
# round numbers, the ZMP loop below the inner loop's first failing impulse at 1 s (fails)
# and above it at 4 s (holds).
STUDY = (
    (0.1, 3.0, 3.1, 2.0, 10.0),
    (0.3, 9.0, 9.2, 8.0, 20.0),
    (1.0, 30.0, 31.0, 29.0, 50.0),
    (4.0, 120.0, 124.0, 170.0, 150.0),
)


def _bound(d, value):
    z = np.zeros(1)
    return PushBound(d, False, value, 0.01, z, z, z, z, z, z)


def _run(impulse, closed, rotated, rail):
    return ImpulseRun(impulse, closed, rotated, math.nan, 0.5, 0.0, "ok", rail)


def _rows(study=STUDY, zmp_rail=0.0):
    """Rows whose ZMP loop's bisection ran the inner loop's first failing impulse, with the
    trunk amplifier on its rail ``zmp_rail`` of the push there."""
    rows = []
    for d, o, f, c, b in study:
        at = _run(f, True, c < f, zmp_rail)
        rows.append(
            PushDurationRow(
                d,
                ImpulseThreshold(False, o, f, ()),
                ImpulseThreshold(True, c, c + 0.5, (at,)),
                0.3,
                0.3 + d + 2.0,
                _bound(d, b),
            )
        )
    return rows


def _check(d, impulse, survived_alone, *, tipped=False, overload=0.0, rail=0.0, rail_run=0.0):
    return ReplanCheck(
        "floor_lead",
        d,
        0.3 + d + 2.0,
        impulse,
        survived_alone,
        tipped,
        1.7 if tipped else math.nan,
        100,
        0.08,
        overload,
        rail,
        rail_run,
        0.9,
    )


def _checks(**held_out):
    """In-sample checks at 1 and 4 s (clean, flat) and held-out ones at 2 and 3 s (keyword
    ``two`` / ``three``: the check's fields that differ from a clean flat one)."""
    return [
        _check(1.0, 31.0, 30.0),
        _check(4.0, 124.0, 120.0),
        _check(2.0, 62.0, 60.0, **held_out.get("two", {})),
        _check(3.0, 93.0, 90.0, **held_out.get("three", {})),
    ]


def test_the_held_out_durations_are_quasi_static_and_not_the_selections():
    assert HELD_OUT_DURATIONS_S and min(HELD_OUT_DURATIONS_S) >= QUASI_STATIC_S
    assert not set(HELD_OUT_DURATIONS_S) & set(SELECTION_DURATIONS_S)
    assert PLANNED_OVERLOAD_MAX_V >= 0.0 and 0.0 <= RAIL_FRACTION_MAX < 1.0


def test_the_claim_passes_on_clean_flat_held_out_checks_and_reports_the_in_sample_ones():
    claim = quasi_static_push_claim(_rows(), _checks())
    assert claim.id == "S4.quasi_static_push" and claim.verdict == "pass"
    assert claim.experiment == SINGLE_SUPPORT
    assert "momentarily off the foot support" in claim.paper_words
    assert claim.value("held-out pushes held by floor_lead").value == 2
    assert claim.value("of").value == 2
    assert claim.value("held-out pushes untested (actuators)").value == 0
    judged = [e for e in claim.evidence if e.ok is not None]
    assert [e.case for e in judged] == ["2 s push", "3 s push"]
    in_sample = [e for e in claim.evidence if "in-sample" in e.item]
    assert [e.case for e in in_sample] == ["1 s push", "4 s push"]
    assert all(e.ok is None and e.why.startswith("in-sample") for e in in_sample)
    # The margin is the inner loop's bracket: 62 - 60 and 93 - 90 N s, said in the text.
    assert "within one bracket (margins 2 N s, 3 N s)" in claim.claim
    assert "held-out 2 s and 3 s pushes" in claim.claim and "the 1 s and 4 s checks" in claim.claim


@pytest.mark.parametrize("in_sample_tipped", [1.0, 4.0])
def test_an_in_sample_check_does_not_decide_the_verdict(in_sample_tipped):
    checks = [
        _check(c.push_duration_s, c.impulse_N_s, 0.0, tipped=True)
        if c.push_duration_s == in_sample_tipped
        else c
        for c in _checks()
    ]
    assert quasi_static_push_claim(_rows(), checks).verdict == "pass"


def test_a_held_out_check_that_tips_fails_the_claim():
    claim = quasi_static_push_claim(_rows(), _checks(three={"tipped": True}))
    assert claim.verdict == "fail"
    assert [e.case for e in claim.failing] == ["3 s push"]
    assert claim.value("held-out pushes held by floor_lead").value == 1
    assert "3 s push re-planning loop (floor_lead), held out: the foot tips at 1.70 s" in (
        claim.reason
    )


@pytest.mark.parametrize(
    "fields, why",
    [
        ({"overload": 0.01}, "the plans overload by 0.01 V"),
        ({"rail": 0.02}, "the trunk amplifier is on its rail 2 % of the push"),
        ({"overload": math.nan}, "the actuators were not recorded"),
    ],
)
def test_a_held_out_check_off_its_plan_is_untested_and_not_counted(fields, why):
    claim = quasi_static_push_claim(_rows(), _checks(two=fields))
    assert claim.verdict == "pass"  # the 3 s check alone is judged, and holds
    assert claim.value("of").value == 1
    assert claim.value("held-out pushes untested (actuators)").value == 1
    row = next(e for e in claim.evidence if e.case == "2 s push")
    assert row.ok is None and row.why == f"untested: {why}"
    # ... also when it tipped: an untested row is not a fail.
    fields = {**fields, "tipped": True}
    assert quasi_static_push_claim(_rows(), _checks(two=fields)).verdict == "pass"


def test_the_trunk_on_its_rail_after_the_push_only_is_judged():
    claim = quasi_static_push_claim(_rows(), _checks(two={"rail_run": 0.3}))
    assert claim.verdict == "pass" and claim.value("of").value == 2


def test_no_judged_held_out_check_leaves_the_claim_untested():
    checks = _checks(two={"overload": 1.0, "rail": 0.5}, three={"overload": 0.5})
    claim = quasi_static_push_claim(_rows(), checks)
    assert claim.verdict == "untested"
    assert claim.reason == (
        "untested: every held-out check ran with the actuators off the plan: 2 s push: the "
        "plans overload by 1 V and the trunk amplifier is on its rail 50 % of the push; "
        "3 s push: the plans overload by 0.5 V"
    )
    assert "margins" not in claim.claim
    missing = quasi_static_push_claim(_rows(), _checks()[:3])  # no 3 s check
    assert missing.verdict == "untested" and "3 s push" in missing.reason
    assert quasi_static_push_claim(_rows(), _checks(), held_out_s=()).verdict == "untested"


def test_the_zmp_loop_claim_fails_where_it_takes_less_than_the_inner_loop_alone():
    claim = zmp_loop_quasi_static_push_claim(_rows())
    assert claim.id == "S4.quasi_static_push_zmp_loop" and claim.verdict == "fail"
    assert [e.case for e in claim.failing] == ["1 s push"]
    assert claim.value("of").value == 2
    assert claim.reason == (
        "fails: 1 s push thresholds: ZMP loop survives 29.0 N s < 31.0 N s at which the "
        "inner loop alone tips"
    )
    # Shortfall 31 - 29 = 2 N s and margin 170 - 124 = 46 N s, both against 0.5 N s brackets.
    assert "1 s push: shortfall 2 N s, beyond one bracket (0.5)" in claim.claim
    assert "4 s push: margin 46 N s, beyond one bracket (0.5)" in claim.claim
    # The LP bound: the push whose need comes nearest it (4 s: 124 of 150, against 31 of 50 at 1 s).
    assert claim.bound.needed == 124.0 and claim.bound.available == 150.0


def test_a_zmp_loop_margin_inside_its_bracket_is_said_to_be():
    study = [(1.0, 30.0, 31.0, 31.2, 50.0), (4.0, 120.0, 124.0, 170.0, 150.0)]
    claim = zmp_loop_quasi_static_push_claim(_rows(study))
    assert claim.verdict == "pass"
    assert "1 s push: margin 0.2 N s, within one bracket (0.5)" in claim.claim


def test_a_zmp_loop_row_with_the_trunk_on_its_rail_is_untested():
    claim = zmp_loop_quasi_static_push_claim(_rows(zmp_rail=0.1))
    assert claim.verdict == "untested"
    assert claim.value("untested (actuators)").value == 2
    assert "1 s push: at 31.0 N s the trunk amplifier is on its rail 10 % of the push" in (
        claim.reason
    )
    # A row whose ZMP loop never ran at that impulse is judged on the thresholds alone.
    rows = [
        PushDurationRow(
            r.push_duration_s,
            r.open_loop,
            ImpulseThreshold(True, r.closed_loop.largest_survived_N_s, math.inf, ()),
            r.heel_reach,
            r.run_duration_s,
            r.trajectory_bound,
        )
        for r in _rows(zmp_rail=0.1)
    ]
    assert zmp_loop_quasi_static_push_claim(rows).verdict == "fail"


def test_a_zmp_loop_miss_beyond_the_lp_bound_is_infeasible():
    study = STUDY[:2] + ((1.0, 30.0, 60.0, 29.0, 50.0), (4.0, 120.0, 124.0, 170.0, 150.0))
    claim = zmp_loop_quasi_static_push_claim(_rows(study))
    assert claim.verdict == "infeasible" and claim.bound.exceeded
    assert zmp_loop_quasi_static_push_claim(_rows(STUDY[:2])).verdict == "untested"


def test_the_claims_are_in_the_report_and_the_readme_table(tmp_path):
    claims = single_support_claims(_rows(), _checks(two={"overload": 1.0}))
    metrics = to_json({"claims": claims, "calibration": "printed_ratio"})
    back = claims_from_json(metrics["claims"])
    assert [c.id for c in back] == ["S4.quasi_static_push", "S4.quasi_static_push_zmp_loop"]
    assert back[0].evidence == claims[0].evidence
    readme = claims_markdown(metrics)
    assert readme.startswith("2 claims (printed_ratio calibration): 1 pass, 1 fail.")
    assert "| S4.quasi_static_push |" in readme and "| fail |" in readme
    text = write_report_md(tmp_path, metrics).read_text()
    assert "| S4.quasi_static_push |" in text and "untested: the plans overload by 1 V" in text
    # Shown with sec. 4, not as an experiment of secs. 8-10.
    assert "### single_support" not in text
    assert text.count("momentarily off the foot support") >= 2
