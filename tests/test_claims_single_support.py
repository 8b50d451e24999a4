"""The sec. 4 claims (quasi-static pushes on one foot) from the impulse study's typed rows and
the re-planning check: their values are the fields', their verdicts follow the checks, and
the report and the README table show them. The rows are the study's numbers of a reproduce
run (thresholds, first failing impulses and LP bounds, N s) built as typed results: no
simulation here (the check's own counterfactual test is tests/test_push_replan.py's)."""

import dataclasses
import math

import numpy as np
import pytest

from biped_zmp.experiments.claims_single_support import (
    SINGLE_SUPPORT,
    quasi_static_push_claim,
    single_support_claims,
    zmp_loop_quasi_static_push_claim,
)
from biped_zmp.experiments.impulse_study import ImpulseThreshold, PushDurationRow
from biped_zmp.experiments.push_bound import PushBound
from biped_zmp.experiments.push_replan_study import ReplanCheck
from biped_zmp.experiments.results import claims_from_json, to_json
from biped_zmp.report.markdown_report import write_report_md
from biped_zmp.report.readme_claims import claims_markdown

# (duration s, inner loop survives, inner loop tips at, ZMP loop survives, LP bound): the
# impulse study's numbers of a reproduce run (metrics.json single_support.durations).
STUDY = (
    (0.1, 3.004, 3.064, 2.706, 9.699),
    (0.3, 9.012, 9.191, 8.206, 23.09),
    (1.0, 31.23, 31.83, 29.15, 56.54),
    (4.0, 124.9, 127.3, 177.5, 210.2),
)


def _bound(d, value):
    z = np.zeros(1)
    return PushBound(d, False, value, 0.01, z, z, z, z, z, z)


def _rows(study=STUDY):
    return [
        PushDurationRow(
            d,
            ImpulseThreshold(False, o, f, ()),
            ImpulseThreshold(True, c, c * 1.02, ()),
            0.3,
            0.3 + d + 2.0,
            _bound(d, b),
        )
        for d, o, f, c, b in study
    ]


def _checks(rows, tipped=()):
    return [
        ReplanCheck(
            "floor_lead",
            r.push_duration_s,
            r.run_duration_s,
            r.open_loop.first_failing_N_s,
            r.open_loop.largest_survived_N_s,
            r.push_duration_s in tipped,
            1.7 if r.push_duration_s in tipped else math.nan,
            184,
        )
        for r in rows
        if r.push_duration_s >= 1.0
    ]


def test_the_replanning_claim_passes_when_every_quasi_static_push_keeps_the_foot_flat():
    rows = _rows()
    claim = quasi_static_push_claim(rows, _checks(rows))
    assert claim.id == "S4.quasi_static_push" and claim.verdict == "pass"
    assert claim.experiment == SINGLE_SUPPORT
    assert "sec. 4" in claim.paper_words and "momentarily off the foot support" in (
        claim.paper_words
    )
    assert claim.value("quasi-static pushes held by floor_lead").value == 2
    assert claim.value("of").value == 2
    # The values are the fields': the 4 s push's first failing impulse, as its row has it.
    assert claim.value("4 s push: foot flat at").value == 127.3
    judged = [e for e in claim.evidence if e.ok is not None]
    assert [e.case for e in judged] == ["1 s push", "4 s push"]
    # Every duration's thresholds are reported (not judged), the short pushes too.
    reported = [e for e in claim.evidence if e.ok is None]
    assert [e.case for e in reported] == ["0.1 s push", "0.3 s push", "1 s push", "4 s push"]
    one = next(e for e in reported if e.case == "1 s push")
    by = {v.name: v.value for v in one.values}
    assert by["ZMP loop survives"] == 29.15 and by["inner loop alone survives"] == 31.23
    assert by["any trunk motion, LP bound"] == 56.54
    # The LP bound: the push whose needed impulse comes nearest it (4 s: 127.3 / 210.2).
    assert claim.bound.needed == 127.3 and claim.bound.available == 210.2
    assert not claim.bound.exceeded


@pytest.mark.parametrize("tipped", [(1.0,), (4.0,), (1.0, 4.0)])
def test_the_replanning_claim_fails_when_the_check_tipped_at_either_duration(tipped):
    rows = _rows()
    claim = quasi_static_push_claim(rows, _checks(rows, tipped))
    assert claim.verdict == "fail"
    assert [e.case for e in claim.failing] == [f"{d:g} s push" for d in tipped]
    assert claim.value("quasi-static pushes held by floor_lead").value == 2 - len(tipped)
    assert "the foot tips at 1.70 s" in claim.reason


def test_a_missed_push_beyond_the_lp_bound_is_infeasible_and_a_missing_check_untested():
    study = STUDY[:3] + ((4.0, 124.9, 230.0, 177.5, 210.2),)  # needs 230 > 210 available
    rows = _rows(study)
    claim = quasi_static_push_claim(rows, _checks(rows, (4.0,)))
    assert claim.verdict == "infeasible" and claim.bound.exceeded
    claim = quasi_static_push_claim(rows, _checks(rows)[:1])  # no check at 4 s
    assert claim.verdict == "untested" and "4 s push" in claim.reason
    short = _rows(STUDY[:2])
    assert quasi_static_push_claim(short, []).verdict == "untested"


def test_the_zmp_loop_claim_fails_at_one_second_where_it_takes_less_than_the_inner_loop():
    claim = zmp_loop_quasi_static_push_claim(_rows())
    assert claim.id == "S4.quasi_static_push_zmp_loop" and claim.verdict == "fail"
    assert [e.case for e in claim.failing] == ["1 s push"]
    assert claim.value("1 s push: ZMP loop").value == 29.15
    assert "29.1 N s < 31.8 N s" in claim.reason
    better = [(d, o, f, max(c, 1.1 * f), b) for d, o, f, c, b in STUDY]
    assert zmp_loop_quasi_static_push_claim(_rows(better)).verdict == "pass"


def test_the_claims_are_in_the_report_and_the_readme_table(tmp_path):
    rows = _rows()
    claims = single_support_claims(rows, _checks(rows))
    metrics = to_json({"claims": claims, "calibration": "printed_ratio"})
    back = claims_from_json(metrics["claims"])
    assert [c.id for c in back] == ["S4.quasi_static_push", "S4.quasi_static_push_zmp_loop"]
    assert back[0].evidence == claims[0].evidence
    readme = claims_markdown(metrics)
    assert readme.startswith("2 claims (printed_ratio calibration): 1 pass, 1 fail.")
    assert "| S4.quasi_static_push |" in readme and "| fail |" in readme
    text = write_report_md(tmp_path, metrics).read_text()
    assert "| S4.quasi_static_push |" in text
    # Shown with sec. 4, not as an experiment of secs. 8-10.
    assert "### single_support" not in text
    assert text.count("momentarily off the foot support") >= 2


def test_the_claim_follows_the_checks_fields_not_its_variant_name():
    rows = _rows()
    checks = [dataclasses.replace(c, variant="held_terminal") for c in _checks(rows)]
    claim = quasi_static_push_claim(rows, checks)
    assert claim.value("quasi-static pushes held by held_terminal").value == 2
