"""The README's claim table, written from ``metrics.json`` so that the two cannot drift: one
row per claim of the paper's experiments (Caballero et al. 2004, secs. 8-10)."""

from __future__ import annotations

from pathlib import Path

from biped_zmp.report.claim_tables import (
    claim_kinds_line,
    claim_list,
    claim_model_short,
    paper_value,
    verdict_count_text,
)
from biped_zmp.util.validation import fail

__all__ = [
    "BEGIN",
    "END",
    "claims_markdown",
    "paper_value",
    "replace_claims_table",
    "readme_claims_block",
]

BEGIN = "<!-- claims table: written by analysis/update_readme_claims.py from metrics.json -->"
END = "<!-- end of claims table -->"


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def claims_markdown(metrics: dict) -> str:
    """The table (with its verdict count line) for ``metrics``."""
    claims = claim_list(metrics)
    lines = [
        f"{len(claims)} claims ({metrics.get('calibration', 'default')} calibration): "
        f"{verdict_count_text(claims)}.",
        "",
        claim_kinds_line(claims),
        "",
        "| claim | what is claimed | the paper | the model | verdict |",
        "|---|---|---|---|---|",
    ]
    for c in claims:
        lines.append(
            f"| {_cell(c.id)} | {_cell(c.claim)} | {_cell(paper_value(c))}"
            f" | {_cell(claim_model_short(c))} | {_cell(c.verdict)} |"
        )
    return "\n".join(lines)


def replace_claims_table(readme_text: str, metrics: dict) -> str:
    """``readme_text`` with the block between :data:`BEGIN` and :data:`END` rewritten."""
    if BEGIN not in readme_text or END not in readme_text:
        fail("README", f"a text holding the markers {BEGIN!r} and {END!r}", "no markers")
    head, rest = readme_text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{claims_markdown(metrics)}\n{END}{tail}"


def readme_claims_block(readme: Path) -> str:
    """The current block between the markers of the README at ``readme``."""
    text = Path(readme).read_text()
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()
