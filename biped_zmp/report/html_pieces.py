"""Pieces of ``report.html``: escaping, verdict badges, a :class:`Table` as HTML, and the
claims (table, per-claim block, per-case details with the evidence rows), rendered from the
typed claims' fields."""

from __future__ import annotations

import html

from biped_zmp.experiments.results import VERDICTS
from biped_zmp.report import claim_tables as ct
from biped_zmp.report import experiment_tables as et
from biped_zmp.report import report_tables as rt

__all__ = [
    "esc",
    "slug",
    "verdict_class",
    "badge",
    "table_html",
    "claims_table_html",
    "claim_block_html",
    "details_html",
]


def esc(x) -> str:
    return html.escape("" if x is None else str(x))


def slug(text) -> str:
    """An HTML id from ``text``: letters, digits and ``_.-`` kept, the rest ``-``."""
    out = "".join(ch if (ch.isascii() and ch.isalnum()) or ch in "_.-" else "-" for ch in str(text))
    while "--" in out:
        out = out.replace("--", "-")
    return out.strip("-") or "x"


def verdict_class(verdict) -> str:
    """CSS class of a verdict of :data:`~biped_zmp.experiments.results.VERDICTS` (``v-pass``,
    ``v-fail``, ``v-infeasible``, ``v-untested``); anything else ``v-other``."""
    v = str(verdict or "").strip().lower()
    return f"v-{v}" if v in VERDICTS else "v-other"


def badge(verdict) -> str:
    return f"<span class='verdict {verdict_class(verdict)}'>{esc(verdict or 'unknown')}</span>"


def table_html(table: rt.Table | None, *, cls: str = "", colgroup: str = "") -> str:
    if table is None:
        return ""
    head = "".join(f"<th>{esc(c)}</th>" for c in table.columns)
    body = []
    for row in table.rows:
        cells = []
        for i, cell in enumerate(row):
            num = " class='num'" if i in table.numeric else ""
            text = esc(cell)
            if table.columns[i] == "test" and cell in ("pass", "fail"):
                text = badge(cell)
            cells.append(f"<td{num}>{text}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    anchor = f" id='{esc(slug(table.anchor))}'" if table.anchor else ""
    cls_attr = f" class='{cls}'" if cls else ""
    parts = [
        f"<div class='scroll'{anchor}><table{cls_attr}>",
        f"<caption>{esc(table.title)}</caption>" if table.title else "",
        colgroup,
        f"<thead><tr>{head}</tr></thead><tbody>",
        *body,
        "</tbody></table></div>",
    ]
    if table.note:
        parts.append(f"<p class='tnote'>{esc(table.note)}</p>")
    return "\n".join(p for p in parts if p)


def claims_table_html(claims, figs_by_section, anims) -> str:
    """The claim table: id, what the paper says (and its number), what the model gives (with
    the reason where it does not pass), the verdict and links to the figures."""
    colgroup = (
        "<colgroup><col style='width:8.5em'><col style='width:37%'><col>"
        "<col style='width:6.8em'><col style='width:6.8em'></colgroup>"
    )
    rows = []
    for c in claims:
        figs = figs_by_section.get(c.experiment, [])
        stems = ct.claim_figure_stems(c, None, [f.stem for f in figs])
        see = [
            f"<a href='#{f.anchor}'>{esc(f.caption.paper or f.caption.title)}</a>"
            for f in figs
            if f.stem in stems
        ]
        for _label, path in anims.get(c.experiment, [])[:1]:
            see.append(f"<a href='{esc(path)}'>animation</a>")
        rows.append(
            f"<tr><td><a href='#claim-{slug(c.id)}'>{esc(c.id).replace('.', '.<wbr>')}</a></td>"
            f"<td>{esc(ct.claim_short(c))}"
            f"<span class='paper'>paper: {esc(ct.paper_value(c))}</span></td>"
            f"<td>{esc(ct.claim_model_short(c))}</td>"
            f"<td>{badge(c.verdict)}</td><td>{' &middot; '.join(see) or '&ndash;'}</td>"
            "</tr>"
        )
    return (
        "<div class='scroll'><table class='claims'>"
        + colgroup
        + "<thead><tr><th>claim</th><th>the paper says</th><th>the model gives</th>"
        "<th>verdict</th><th>see</th></tr></thead><tbody>"
        + "\n".join(rows)
        + "</tbody></table></div>"
    )


def claim_block_html(c) -> str:
    para = f"<i>Paper:</i> {esc(rt.pretty(c.paper_words))}: {esc(c.paper_value)}."
    if c.reading:
        para += f" <i>Reading:</i> {esc(rt.pretty(c.reading))}"
    para += f" <i>Model:</i> {esc(ct.claim_model_short(c))}."
    reading = ct.claim_reading(c)
    if reading:
        para += " " + esc(reading)
    return (
        f"<div class='claim {verdict_class(c.verdict)}-box' id='claim-{slug(c.id)}'>"
        f"<p>{badge(c.verdict)} <b>{esc(c.id)}</b>: {esc(rt.pretty(c.claim))}"
        f"</p><p>{para}</p></div>"
    )


def details_html(name, entry, claims) -> str:
    """The folded per-case details: the experiment's tables, each claim's evidence rows and
    its notes in full."""
    e = et.as_summary(entry)
    tables = et.experiment_tables(e)
    evidence = [ct.evidence_table(c) for c in claims]
    notes = [(c.id, ct.note_parts(c)) for c in claims]
    notes = [(cid, parts) for cid, parts in notes if parts]
    if not tables and not notes and not any(evidence):
        return ""
    events = sum(len(cm.loops["closed"].events) for cm in e.cases.values() if "closed" in cm.loops)
    cases = len(e.cases)
    what = f"{cases} case{'s' if cases != 1 else ''}" + (
        f", {events} event{'s' if events != 1 else ''}" if events else ""
    )
    if not cases:  # claims with no experiment summary (sec. 4's): their evidence rows
        what = f"the evidence of {len(claims)} claim{'s' if len(claims) != 1 else ''}"
    parts = [f"<details id='details-{slug(name)}'><summary>Per-case details ({what})</summary>"]
    parts += [table_html(t) for t in tables]
    parts += [table_html(t) for t in evidence if t is not None]
    if notes:
        parts.append("<h4>The claims' notes in full</h4>")
        for cid, items in notes:
            parts.append(
                f"<p><b>{esc(cid)}</b></p><ul>"
                + "".join(f"<li>{esc(p)}</li>" for p in items)
                + "</ul>"
            )
    parts.append("</details>")
    return "\n".join(parts)
