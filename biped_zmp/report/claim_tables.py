"""The report's claim content, rendered from the typed claims
(:class:`biped_zmp.experiments.results.Claim`): short statements, the values the model gives,
the reason a claim does not pass, its reading and its evidence rows as a :class:`Table`.
Nothing here parses text: every number is a field's."""

from __future__ import annotations

from biped_zmp.experiments.results import VERDICTS, Claim, claims_from_json
from biped_zmp.report.report_tables import DASH, Table, pretty

__all__ = [
    "verdict_counts",
    "verdict_count_text",
    "claim_kinds_line",
    "claim_list",
    "claim_short",
    "claim_model_short",
    "claim_reading",
    "paper_value",
    "note_parts",
    "claim_figure_stems",
    "evidence_table",
]


def verdict_counts(claims) -> list[tuple[str, int]]:
    """``[(verdict, count)]`` in the order pass, fail, infeasible, untested (those present)."""
    verdicts = [c.verdict if isinstance(c, Claim) else c["verdict"] for c in claims or []]
    counts = {v: verdicts.count(v) for v in VERDICTS}
    return [(v, n) for v, n in counts.items() if n]


def verdict_count_text(claims) -> str:
    """``8 pass, 3 fail, 3 infeasible``."""
    return ", ".join(f"{n} {v}" for v, n in verdict_counts(claims))


def claim_kinds_line(claims) -> str:
    """What the count is made of: the paper's claims at its own conditions, those rescaled to
    this prototype's reach, and those judging the project's own additions."""
    kinds = (
        (
            "at the paper's own conditions",
            [c for c in claims if c.subject == "paper" and not c.rescaled],
        ),
        ("rescaled to this prototype's reach", [c for c in claims if c.rescaled]),
        (
            "judging this project's additions (not the paper's loop)",
            [c for c in claims if c.subject == "project" and not c.rescaled],
        ),
    )
    parts = []
    for what, group in kinds:
        if group:
            parts.append(f"{len(group)} {what} ({verdict_count_text(group)})")
    return "Of these, " + "; ".join(parts) + "."


def claim_list(metrics) -> list[Claim]:
    """The typed claims of ``metrics`` (its ``claims`` list, else the experiments' lists)."""
    if not isinstance(metrics, dict):
        return claims_from_json(metrics)
    if metrics.get("claims"):
        return claims_from_json(metrics["claims"])
    rows = []
    for entry in (metrics.get("experiments") or {}).values():
        claims = entry.claims if hasattr(entry, "claims") else (entry or {}).get("claims")
        rows += claims_from_json(claims)
    return rows


def _shorten(text: str, limit: int) -> str:
    text = " ".join(str(text).split())
    if len(text) <= limit:
        return text
    return text[:limit].rsplit(" ", 1)[0].rstrip(",;:") + " \u2026"


def claim_short(claim: Claim, limit: int = 160) -> str:
    """What the model checks of the paper's claim, in short."""
    return pretty(_shorten(claim.claim, limit))


def paper_value(claim: Claim) -> str:
    """The paper's number in short (``about 2 s``)."""
    return claim.paper_value


def claim_model_short(claim: Claim, entry=None) -> str:
    """What the model gives: the headline values; a claim that does not pass also says why
    (its failing rows against the criterion, or its bound); a rescaled variant says so."""
    text = claim.summary or DASH
    if claim.reason:
        text += f" \u2014 {claim.reason}"
    if claim.rescaled:
        text = f"[{claim.rescaled}] {text}"
    return pretty(text)


def note_parts(claim: Claim) -> list[str]:
    """The claim's explanations, one per item (the bound first where there is one)."""
    parts = [claim.bound.text()] if claim.bound is not None else []
    return parts + [pretty(n) for n in claim.notes]


def claim_reading(claim: Claim, entry=None, limit: int = 700) -> str:
    """The claim's notes as one paragraph (cut at ``limit`` characters: the evidence table
    and the full notes are under the details)."""
    parts = [p.rstrip(".") + "." for p in note_parts(claim)]
    text = " ".join(p[:1].upper() + p[1:] for p in parts)
    if len(text) > limit:
        text = _shorten(text, limit) + " (The full notes are under the details.)"
    return text


def claim_figure_stems(claim: Claim, entry, stems: list[str]) -> list[str]:
    """The claim's figures among ``stems`` (its ``figures`` ids), else the first figure."""
    found = [s for s in stems if s in claim.figures]
    return found or list(stems[:1])


def evidence_table(claim: Claim) -> Table | None:
    """The claim's per-case evidence rows: case, item, each value, the row's status (meets,
    misses, or for a row not judged untested, infeasible or reported) and why."""
    if not claim.evidence:
        return None
    names = []
    for e in claim.evidence:
        for v in e.values:
            if v.name not in names:
                names.append(v.name)
    rows = []
    for e in claim.evidence:
        by = {v.name: v.number() for v in e.values}
        rows.append(
            [e.case, pretty(e.item)] + [by.get(n, DASH) for n in names] + [e.status, pretty(e.why)]
        )
    return Table(
        f"{claim.id}: evidence",
        ["case", "item"] + [pretty(n) for n in names] + ["status", "why"],
        rows,
        numeric=set(range(2, 2 + len(names))),
        anchor=f"evidence-{claim.id}",
    )
