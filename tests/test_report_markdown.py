"""report.md (biped_zmp.report.markdown_report) from a small synthetic reproduction."""

import re

import pytest
from test_report_tables import sample_metrics, write_sample_figures

from biped_zmp.pipeline.reproduce import write_report_md as reexported
from biped_zmp.report.markdown_report import md_cell, md_table, write_report_md
from biped_zmp.report.report_tables import Table

_PIPE = re.compile(r"(?<!\\)\|")


@pytest.fixture(scope="module")
def report_md(tmp_path_factory):
    out = tmp_path_factory.mktemp("md")
    write_sample_figures(out)
    return write_report_md(out, sample_metrics()).read_text()


def _tables(text):
    """Blocks of consecutive table lines."""
    blocks, current = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            current.append(line)
        elif current:
            blocks.append(current)
            current = []
    return blocks


def test_cells_escape_pipes():
    assert md_cell("|phi_i| <= s_a\nnext") == "\\|phi_i\\| <= s_a next"
    assert md_cell("<b>") == "&lt;b>"
    lines = md_table(Table("T", ["a", "b"], [["x|y", "1"]], numeric={1}, note="n"))
    assert lines == ["**T**", "", "| a | b |", "|---|---:|", "| x\\|y | 1 |", "", "*n*", ""]


def test_every_table_row_has_its_header_columns(report_md):
    blocks = _tables(report_md)
    assert len(blocks) >= 12
    for block in blocks:
        n = len(_PIPE.findall(block[0]))
        assert all(len(_PIPE.findall(row)) == n for row in block), block


def test_claims_first_and_compact(report_md):
    head = report_md.split("## Experiments")[0]
    assert "**3 claims: 1 pass, 1 fail, 1 infeasible.**" in head
    claims = _tables(head)[0]
    assert claims[0] == "| claim | the paper says | the model gives | verdict | see |"
    row = next(r for r in claims if r.startswith("| E1.settling"))
    assert row == (
        "| E1.settling | closed loop restores the reference ZMP after each mass is "
        "placed or removed, settling time within 1-3 s (paper: about 2 s) | events settled "
        "within 1-3 s 1 of 3; longest 3.09 s \u2014 fails: m1 removed: not settled into "
        "\u00b10.002; m2 placed: 3.09 s > 3 s | **fail** | Fig. 21 |"
    )
    assert "| E1.sliding |" in head and "Fig. 22 |" in head
    assert "note" not in claims[0]


def test_details_sit_under_their_experiment(report_md):
    e1 = report_md.split("### E1")[1].split("### E3")[0]
    assert "#### Per-case details" in e1 and "**Events**" in e1
    assert "| m1 | m1 removed | 5.00 | not reached |" in e1
    assert "![E1: load steps](figures/fig21_load_steps.png)" in e1
    assert "*E1: load steps (cf. Caballero et al. 2004, Fig. 21).*" in e1 and "Look for:" in e1
    e3 = report_md.split("### E3")[1].split("## Frequency")[0]
    details = e3.split("#### Per-case details")[1]
    assert "settling [s]" not in details and "2.50" not in details  # a sinusoid: no settling
    assert "**infeasible: E3.mean_only.**" in e3


def test_the_other_sections_are_there(report_md):
    for heading in (
        "## Frequency domain (Caballero et al. 2004, sec. 7)",
        "### Linearized prototype against eq. 9",
        "### Identification and uncertainty cover",
        "## Small gain and our synthesis",
        "## Reduction (Caballero et al. 2004, sec. 7.2.4)",
        "## Monte Carlo campaign",
        "## The model",
        "## Other figures",
        "## Reproduction",
    ):
        assert heading in report_md, heading
    assert "| inside the eq. 10 band, 0.1-30 rad/s | yes | \u2013 |" in report_md
    assert "| eq. 16 (printed, reduced) | eq. 9 | eq. 10 | 2.44 | 31.8 | fail |" in report_md
    assert "| poles [rad/s] | -100 \u00b1 101j, -2.90 |" in report_md


def test_no_raw_keys_reprs_or_bookkeeping(report_md):
    for raw in ("inside_eq10_band_0p1_30", "max_db_gap", "_rad_s |", "levy_fit"):
        assert raw not in report_md, raw
    for pattern in (r"\bNone\b", r"\bTrue\b", r"\bFalse\b", r"\bnan\b", r"\['"):
        assert not re.search(pattern, report_md), pattern
    assert not re.search(r"issue \d|item \d", report_md, re.I)


def test_reproduce_reexports_the_writer():
    assert reexported is write_report_md
