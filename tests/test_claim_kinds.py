"""The claim count says what it is made of: the paper's claims at its own conditions, the
rescaled variants and the claims about the project's own additions, each with its verdicts."""

import pytest

from biped_zmp.experiments import results as R
from biped_zmp.report.claim_tables import claim_kinds_line


def _claim(cid, verdict, *, rescaled="", subject="paper"):
    return R.Claim(
        cid,
        "c",
        '"w"',
        "p",
        "r",
        (R.Value("v", 1),),
        (),
        verdict,
        rescaled=rescaled,
        subject=subject,
    )


def test_kinds_line_counts_each_kind_with_its_verdicts():
    claims = [
        _claim("E1.a", "fail"),
        _claim("E2.a", "pass"),
        _claim("E3.a", "infeasible"),
        _claim("E3.b", "pass", rescaled="the open-loop margin is the reach"),
        _claim("E6.b", "pass", subject="project"),
        _claim("S4.a", "untested", subject="project"),
    ]
    assert claim_kinds_line(claims) == (
        "Of these, 3 at the paper's own conditions (1 pass, 1 fail, 1 infeasible); "
        "1 rescaled to this prototype's reach (1 pass); "
        "2 judging this project's additions (not the paper's loop) (1 pass, 1 untested)."
    )


def test_subject_outside_its_range_is_refused_by_name():
    with pytest.raises(ValueError, match="subject 'mine' is outside the allowed range"):
        _claim("E1.a", "pass", subject="mine")


def test_the_project_s_own_claims_are_marked_so():
    """E6.bumpless judges the project's transfer and S4.quasi_static_push the re-planning
    loop; the paper's claims stay ``paper`` (a JSON claim without the field reads as one)."""
    claim = R.claims_from_json([R.to_json(_claim("E1.a", "pass"))])[0]
    assert claim.subject == "paper"
