"""The report's authority and calibration tables, and the README's claim table, from a
metrics dictionary shaped as ``reproduce`` writes it."""

import pytest

from biped_zmp.experiments import results as R
from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.report.fidelity_report import authority_table, calibrations_table
from biped_zmp.report.readme_claims import BEGIN, END, claims_markdown, replace_claims_table
from biped_zmp.report.report_tables import DASH

CLAIMS = R.to_json(
    [
        R.Claim(
            id="E1.settling",
            claim="settles | within 1-3 s",
            paper_words='"restore the reference ZMP value in approximately 2 s" (sec. 8.1)',
            paper_value="about 2 s",
            reading="",
            values=(R.Value("longest", 3.06, "s"),),
            evidence=(
                R.Evidence(
                    "m1_rear", "placed", (R.Value("settling", 3.06, "s"),), False, "3.06 s > 3 s"
                ),
            ),
            verdict="fail",
            experiment="e1_load_steps",
        ),
        R.Claim(
            id="E3.margin",
            claim="ratio 0.35-0.65",
            paper_words='"before it was 0.2 and now it is 0.1" (sec. 8.3)',
            paper_value="0.2 -> 0.1 (ratio 0.5)",
            reading="",
            values=(R.Value("ratio", 0.86, digits=2),),
            evidence=(),
            verdict="infeasible",
            experiment="e3_platform_sinusoid",
            bound=R.Bound("ZMP correction", 0.07, 0.03),
        ),
    ]
)


def _metrics():
    a = trunk_authority().to_dict()
    return {
        "claims": CLAIMS,
        "calibration": "printed_ratio",
        "authority": a,
        "calibrations": {
            "ankle_coefficient": {
                "default": False,
                "backend": "kernel",
                "description": "keeps 20.84 N m",
                "static_gains": {"ankle_over_trunk": 4.5},
                "authority": a,
                "claims": [dict(CLAIMS[0], verdict="pass")],
            },
            "printed_ratio": {
                "default": True,
                "description": "keeps the ratio",
                "static_gains": {"ankle_over_trunk": 0.85},
                "authority": a,
                "claims": CLAIMS,
            },
        },
    }


def test_readme_table_has_one_row_per_claim_and_the_counts():
    text = claims_markdown(_metrics())
    lines = text.splitlines()
    assert lines[0] == "2 claims (printed_ratio calibration): 1 fail, 1 infeasible."
    assert lines[-2].startswith("| E1.settling | settles \\| within 1-3 s | about 2 s |")
    assert lines[-2].endswith("longest 3.06 s \u2014 fails: m1_rear placed: 3.06 s > 3 s | fail |")
    assert lines[-1].endswith("| infeasible |")


def test_readme_block_is_replaced_between_the_markers():
    readme = f"head\n{BEGIN}\nold table\n{END}\ntail\n"
    out = replace_claims_table(readme, _metrics())
    assert out.startswith("head\n") and out.endswith(f"{END}\ntail\n")
    assert "old table" not in out and "E3.margin" in out
    with pytest.raises(ValueError, match="README"):
        replace_claims_table("no markers here", _metrics())


def test_authority_table_reports_each_side():
    t = authority_table(_metrics())
    assert t.columns == ["quantity", "toward the heel", "toward the toes"]
    assert len(t.rows) == 5 and "static_reach_zmp" in t.note


def test_calibrations_table_puts_the_default_first():
    t = calibrations_table(_metrics())
    assert t.columns == ["claim", "printed_ratio (default, drake)", "ankle_coefficient (kernel)"]
    assert t.rows[0] == ["E1.settling", "fail", "pass"]
    assert t.rows[1] == ["E3.margin", "infeasible", DASH]  # not run under that calibration
    assert t.rows[2] == ["ankle:trunk static ZMP gain ratio", "0.850", "4.50"]
