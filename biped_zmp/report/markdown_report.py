"""``report.md``: the reproduction report in Markdown, with the structure of ``report.html``.

A compact claim table first, then each experiment with its claims' readings, figures and
per-case sub-tables, then the frequency domain, small gain, reduction, campaign and the model.
Cells escape ``|`` so that claims such as ``|phi_i| <= s_a`` do not split a row.  The content
comes from :mod:`biped_zmp.report.claim_tables`, :mod:`biped_zmp.report.experiment_tables` and :mod:`biped_zmp.report.figure_captions`.
"""

from __future__ import annotations

import os
from pathlib import Path

from biped_zmp.experiments.claims_single_support import SINGLE_SUPPORT
from biped_zmp.report import backend_check as bc
from biped_zmp.report import claim_tables as ct
from biped_zmp.report import experiment_tables as et
from biped_zmp.report import fidelity_report as fr
from biped_zmp.report import reduced_order_report as ror
from biped_zmp.report import report_sections as rs
from biped_zmp.report import report_tables as rt
from biped_zmp.report import robustness_report as rob
from biped_zmp.report import single_support_report as ssr
from biped_zmp.report.figure_captions import ReportFigure, report_figures

__all__ = ["md_cell", "md_text", "md_table", "write_report_md"]

_INTRO = (
    "Caballero, Armada, Akinfiev, *Robust Cascade Controller for Nonlinearly Actuated Biped "
    "Robots*, IJRR 2004, reproduced on the simulated prototype of this package (README: "
    "model, calibration, readings of the paper)."
)


def md_text(text) -> str:
    """Running text for Markdown: one line, no tag-like ``<``."""
    text = "" if text is None else str(text)
    for ch in "\t\r\n":
        text = text.replace(ch, " ")
    text = " ".join(p for p in text.split(" ") if p)  # keeps nbsp
    out = []
    for i, ch in enumerate(text):
        nxt = text[i + 1 : i + 2]
        out.append("&lt;" if ch == "<" and (nxt.isalpha() or nxt in "/!") and nxt else ch)
    return "".join(out)


def md_cell(text) -> str:
    """A table cell: running text with ``|`` escaped."""
    return md_text(text).replace("|", "\\|")


def md_table(table: rt.Table | None) -> list[str]:
    """A :class:`~biped_zmp.report.report_tables.Table` as Markdown lines (title, table,
    note)."""
    if table is None or not table.rows:
        return []
    align = ["---:" if i in table.numeric else "---" for i in range(len(table.columns))]
    lines = [f"**{md_text(table.title)}**", ""] if table.title else []
    lines += [
        "| " + " | ".join(md_cell(c) for c in table.columns) + " |",
        "|" + "|".join(align) + "|",
    ]
    lines += ["| " + " | ".join(md_cell(c) for c in row) + " |" for row in table.rows]
    if table.note:
        lines += ["", f"*{md_text(table.note)}*"]
    return lines + [""]


def _rel(path, out_dir: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), out_dir.resolve())).as_posix()


def _figure(fig: ReportFigure, out_dir: Path) -> list[str]:
    cap = fig.caption
    path = fig.png or fig.path
    paper = f" (cf. Caballero et al. 2004, {cap.paper})" if cap.paper else ""
    look = f" Look for: {md_text(rt.pretty(cap.look_for))}." if cap.look_for else ""
    return [
        f"![{md_text(cap.title)}]({_rel(path, out_dir)})",
        "",
        f"*{md_text(cap.title)}{paper}.* {md_text(rt.pretty(cap.shows))}.{look}",
        "",
    ]


def _figures(figs, out_dir) -> list[str]:
    lines = []
    for f in sorted(figs, key=lambda f: f.caption.diagnostic):
        lines += _figure(f, out_dir)
    return lines


def _claims_table(claims, info, by_section) -> list[str]:
    lines = [
        "| claim | the paper says | the model gives | verdict | see |",
        "|---|---|---|---|---|",
    ]
    for c in claims:
        figs = by_section.get(c.experiment, [])
        stems = ct.claim_figure_stems(c, None, [f.stem for f in figs])
        see = ", ".join(f.caption.paper or f.caption.title for f in figs if f.stem in stems)
        says = ct.claim_short(c) + f" (paper: {ct.paper_value(c)})"
        lines.append(
            f"| {md_cell(c.id)} | {md_cell(says)} | {md_cell(ct.claim_model_short(c))} | "
            f"**{md_cell(c.verdict)}** | {md_cell(see or rt.DASH)} |"
        )
    return lines + [""]


def _claim(c) -> list[str]:
    text = f"*Paper:* {c.paper_words}: {c.paper_value}."
    if c.reading:
        text += f" *Reading:* {rt.pretty(c.reading)}"
    text += f" *Model:* {ct.claim_model_short(c)}."
    reading = ct.claim_reading(c)
    if reading:
        text += " " + reading
    return [
        f"**{md_text(c.verdict)}: {md_text(c.id)}.** {md_text(rt.pretty(c.claim))}",
        "",
        md_text(text),
        "",
    ]


def _details(entry, claims) -> list[str]:
    lines = []
    for t in et.experiment_tables(entry):
        lines += md_table(t)
    for c in claims:
        lines += md_table(ct.evidence_table(c))
        parts = ct.note_parts(c)
        if len(parts) > 1:
            lines += [f"**{md_text(c.id)}, the notes in full:**", ""]
            lines += [f"- {md_text(p)}" for p in parts] + [""]
    return (["#### Per-case details", ""] + lines) if lines else []


def write_report_md(out_dir, metrics: dict) -> Path:
    """Write ``out_dir/report.md`` from the ``metrics.json`` dictionary; return its path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics = metrics if isinstance(metrics, dict) else {"claims": list(metrics or [])}
    claims = ct.claim_list(metrics)
    info = {k: et.as_summary(v) for k, v in (metrics.get("experiments") or {}).items()}
    by_section: dict = {}
    for f in report_figures(out_dir, metrics):
        by_section.setdefault(f.section, []).append(f)
    freq = metrics.get("frequency") or {}

    lines = ["# biped_zmp reproduction report", "", _INTRO, ""]
    if bc.backend_check_headline(metrics):
        lines += [f"**{md_text(bc.backend_check_headline(metrics))}**", ""]
    if claims:
        lines += [
            f"**{len(claims)} claim{'s' if len(claims) != 1 else ''}: "
            f"{ct.verdict_count_text(claims)}.** {ct.claim_kinds_line(claims)} ZMP "
            "values are normalised: \u00b11 is the foot edge.",
            "",
        ]
    lines += ["## Claims of the paper against the model", ""]
    lines += (
        _claims_table(claims, info, by_section) if claims else ["No claims were evaluated.", ""]
    )

    check = md_table(bc.backend_check_table(metrics))
    if check:
        lines += ["## The kernel against the Drake diagram", ""] + check
    fidelity = md_table(fr.authority_table(metrics)) + md_table(fr.calibrations_table(metrics))
    if fidelity:
        lines += ["## Authority and calibrations", ""]
        for text in (fr.authority_text(metrics), fr.calibrations_text(metrics)):
            if text:
                lines += [md_text(text), ""]
        lines += fidelity

    # The single-support claims go with the sec. 4 section's table and figure below.
    order = list(info) + [c.experiment for c in claims if c.experiment not in info]
    order = [n for n in dict.fromkeys(order) if n != SINGLE_SUPPORT]
    if order:
        lines += ["## Experiments (Caballero et al. 2004, secs. 8-10)", ""]
        falls = metrics.get("experiment_falls")
        if falls is not None:
            lines += [f"Falls in the experiment runs (true ZMP at a foot edge): {falls}.", ""]
    for name in order:
        entry = info.get(name) or et.as_summary({})
        these = [c for c in claims if c.experiment == name]
        lines += [f"### {md_text(et.experiment_title(str(name), entry))}", ""]
        if entry.description:
            lines += [md_text(rt.pretty(entry.description)), ""]
        for c in these:
            lines += _claim(c)
        lines += _figures(by_section.pop(name, []), out_dir)
        lines += _details(entry, these)

    freq_lines = []
    for title, tables, section in (
        (
            "Linearized prototype against eq. 9",
            [rs.calibration_table(freq), rs.loop_margin_table(freq)],
            "linearize",
        ),
        (
            "Identification and uncertainty cover",
            [rs.identification_table(freq), rs.nominal_fit_table(freq), rs.cover_table(freq)],
            "identify",
        ),
        ("Nyquist and the printed controllers", [rs.nyquist_table(freq)], "nyquist"),
    ):
        body = []
        if section == "nyquist" and rs.nyquist_text(freq):
            body += [rs.nyquist_text(freq), ""]
        for t in tables:
            body += md_table(t)
        body += _figures(by_section.pop(section, []), out_dir)
        if body:
            freq_lines += [f"### {title}", ""] + body
    if freq_lines:
        lines += ["## Frequency domain (Caballero et al. 2004, sec. 7)", ""] + freq_lines

    sg = md_table(rs.small_gain_table(freq)) + md_table(rs.design_table(freq))
    sg += _figures(by_section.pop("small_gain", []), out_dir)
    if sg:
        lines += ["## Small gain and our synthesis (Caballero et al. 2004, sec. 7.2)", ""] + sg

    rob_figs = rob.take_figures(by_section)
    rob_body = md_table(rob.robustness_table(metrics))
    if rob_body:
        rob_body += [line for p in rob.robustness_paragraphs(metrics) for line in (md_text(p), "")]
        rob_body += _figures(rob_figs, out_dir)
        lines += ["## Robustness certificates the paper did not have (mu, disks, switching)", ""]
        lines += rob_body

    red = md_table(rs.reduction_table(metrics))
    if not red and (metrics.get("reduction") or {}).get("table"):
        red = ["```", metrics["reduction"]["table"], "```", ""]
    if red:
        lines += ["## Reduction (Caballero et al. 2004, sec. 7.2.4)", ""] + red

    sec4 = []
    for table in ror.reduced_order_tables(metrics):
        sec4 += md_table(table)
    sec4 += _figures(by_section.pop("reduced_order", []), out_dir)
    sec4 += md_table(ssr.single_support_table(metrics))
    single = [c for c in claims if c.experiment == SINGLE_SUPPORT]
    for c in single:
        sec4 += _claim(c)
    sec4 += _figures(by_section.pop("single_support", []), out_dir)
    sec4 += _details(et.as_summary({}), single)
    if sec4:
        lines += ["## The reduced-order models of sec. 4 (eq. 2, single support)", ""] + sec4

    camp = []
    if rs.campaign_text(metrics):
        camp += [md_text(rs.campaign_text(metrics)), ""]
    camp += md_table(rs.campaign_table(metrics))
    if rs.campaign_small_gain_text(metrics):
        camp += [md_text(rs.campaign_small_gain_text(metrics)), ""]
    camp += _figures(by_section.pop("campaign", []), out_dir)
    if camp:
        lines += ["## Monte Carlo campaign over the prototype's uncertainty", ""] + camp

    model = _figures(by_section.pop("model", []), out_dir)
    if (out_dir / "cascade.svg").exists():
        model += [
            "The cascade diagram (Drake's `GetGraphvizString`, laid out by Graphviz): "
            "[cascade.svg](cascade.svg).",
            "",
        ]
    if model:
        lines += ["## The model", ""] + model

    rest = [f for figs in by_section.values() for f in figs]
    if rest:
        lines += ["## Other figures", ""] + _figures(rest, out_dir)

    timing = md_table(rs.timing_table(metrics))
    if timing:
        lines += ["## Reproduction", ""] + timing
    if metrics.get("model_fingerprint") or metrics.get("versions"):
        versions = ", ".join(f"{k} {v}" for k, v in (metrics.get("versions") or {}).items())
        fp = metrics.get("model_fingerprint")
        lines += [
            md_text("; ".join(x for x in (f"model fingerprint {fp}" if fp else "", versions) if x)),
            "",
        ]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
