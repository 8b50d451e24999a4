"""``report.html``: the claims first, then each experiment, the frequency domain, small gain,
reduction, campaign, the model and the animations.

One plain HTML file with a little inline CSS and no external resources (no CDN, no web fonts,
no scripts), written next to the figures it shows.  Figures are ``<img>`` tags with paths
relative to the report (or data URIs with ``embed_png=True``, for a report that can be moved
alone); the cascade diagram is embedded inline.  Tables wrap their text and fit the window;
per-case details are folded in ``<details>``.  The content comes from
:mod:`biped_zmp.report.claim_tables`, :mod:`biped_zmp.report.experiment_tables` and
:mod:`biped_zmp.report.figure_captions`, shared with
``report.md``.

Examples
--------
>>> write_report_html("out", metrics)                      # doctest: +SKIP
>>> write_report_bundle("out", metrics, logs={"E1": log})  # doctest: +SKIP
"""

from __future__ import annotations

import base64
import os
import re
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
from biped_zmp.report.diagram_svg import GraphvizNotFound, diagram_svg, inline_svg
from biped_zmp.report.figure_captions import ReportFigure, report_figures
from biped_zmp.report.html_pieces import (
    claim_block_html,
    claims_table_html,
    details_html,
    esc,
    slug,
    table_html,
    verdict_class,
)
from biped_zmp.report.visualization import animate_log

__all__ = [
    "verdict_class",
    "animation_links",
    "write_report_html",
    "write_report_bundle",
]

_CSS = """
*, *::before, *::after { box-sizing: border-box; }
html { -webkit-text-size-adjust: 100%; }
body { font-family: -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif;
       margin: 0 auto; max-width: 1180px; padding: 1em 1.4em 3em; color: #1d232b;
       background: #fbfbfa; line-height: 1.45; overflow-wrap: anywhere; }
h1 { font-size: 1.6em; margin: 0.1em 0 0.2em; }
h2 { border-bottom: 2px solid #c9d2dc; padding-bottom: 0.15em; margin-top: 1.8em; }
h3 { margin: 1.4em 0 0.3em; }
h4 { margin: 1em 0 0.3em; font-size: 1em; }
p { margin: 0.4em 0 0.7em; max-width: 62em; }
p.sub { color: #4b5563; margin-top: 0; }
nav { margin: 0.4em 0 0; }
h2#claims { margin-top: 0.7em; }
nav a { margin-right: 1em; display: inline-block; }
.scroll { max-width: 100%; overflow-x: auto; }
table { border-collapse: collapse; width: 100%; font-size: 0.9em; margin: 0.4em 0 0.3em; }
table.claims { table-layout: fixed; }
th, td { border: 1px solid #d5dbe1; padding: 0.3em 0.5em; vertical-align: top;
         text-align: left; overflow-wrap: anywhere; }
th { background: #e8edf2; font-weight: 600; overflow-wrap: normal; }
tr:nth-child(even) td { background: #f3f5f7; }
td.num { text-align: right; font-variant-numeric: tabular-nums; overflow-wrap: normal; }
caption { text-align: left; font-weight: 600; padding: 0.2em 0; }
p.tnote { color: #4b5563; font-size: 0.85em; margin: 0 0 1em; }
.paper { display: block; color: #4b5563; font-size: 0.92em; }
.verdict { font-weight: 700; padding: 0.05em 0.55em; border-radius: 0.7em;
           display: inline-block; }
.v-pass { background: #d6f5dc; color: #176a2b; }
.v-fail { background: #fbdada; color: #9b1c1c; }
.v-infeasible { background: #e4e1f7; color: #44337a; }
.v-untested { background: #fdf3d0; color: #6b4e00; }
.v-partial { background: #fdf0c8; color: #7a5800; }
.v-other { background: #e5e7eb; color: #374151; }
.summary .verdict { margin-right: 0.5em; }
.claim { border-left: 4px solid #d5dbe1; padding: 0.1em 0 0.1em 0.8em; margin: 0.9em 0; }
.claim.v-pass-box { border-color: #7fcf91; }
.claim.v-fail-box { border-color: #e79a9a; }
.claim.v-infeasible-box { border-color: #a99be0; }
.claim.v-untested-box { border-color: #e6cf7a; }
.claim p { margin: 0.25em 0; }
figure { margin: 0.8em 0 1.4em; background: #fff; border: 1px solid #dde3e9; padding: 0.6em; }
figure img { max-width: 100%; max-height: 760px; width: auto; height: auto; display: block;
             margin: 0 auto; }
figcaption { color: #374151; font-size: 0.9em; margin-top: 0.4em; }
figcaption b { color: #1d232b; }
details { margin: 0.6em 0 1em; border: 1px solid #dde3e9; background: #fff;
          padding: 0.3em 0.7em; }
details > summary { cursor: pointer; font-weight: 600; padding: 0.2em 0; }
.diagram { overflow-x: auto; background: #fff; border: 1px solid #dde3e9; padding: 0.5em; }
.diagram svg { width: 100%; height: auto; display: block; }
ul.anim li { margin: 0.3em 0; }
.note { color: #4b5563; font-size: 0.9em; }
pre { white-space: pre-wrap; overflow-wrap: anywhere; font-size: 0.85em; }
footer { margin-top: 3em; color: #6b7280; font-size: 0.85em; }
@media (max-width: 900px) {
  body { padding: 0.6em 0.7em 2em; font-size: 15px; }
  table { font-size: 0.82em; }
  th, td { padding: 0.25em 0.3em; }
  .verdict { font-size: 0.85em; padding: 0.05em 0.4em; }
}
"""


def _experiment_info(metrics) -> dict:
    """``{name: typed summary}`` of the experiments of ``metrics.json``."""
    if not isinstance(metrics, dict):
        return {}
    return {k: et.as_summary(v) for k, v in (metrics.get("experiments") or {}).items()}


def _rel(path, out_dir: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), out_dir.resolve())).as_posix()


def animation_links(animations, experiments) -> dict:
    """``{experiment: [(label, path)]}`` for the animations, matched to experiments by name
    (``e1_load_steps_m05_front`` or ``E1 ...``); unmatched ones under ``None``."""
    out: dict = {}
    if not animations:
        return out
    items = (
        animations.items()
        if isinstance(animations, dict)
        else ((Path(p).stem, p) for p in animations)
    )
    for name, path in items:
        key = str(name).lower()
        match = None
        for exp, entry in experiments.items():
            short = str(entry.experiment or "").lower()
            rest = key[len(short) : len(short) + 1]
            if key.startswith(str(exp).lower()) or (
                short and key.startswith(short) and not (rest.isalnum() or rest == "_")
            ):
                match = exp
                break
        out.setdefault(match, []).append((str(name), path))
    return out


# --- pieces -----------------------------------------------------------------------------------


def _image_src(path: Path, out_dir: Path, embed: bool) -> str:
    suffix = path.suffix.lower()
    if embed and suffix != ".svg":
        mime = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg", ".gif": "gif"}.get(suffix, "png")
        return f"data:image/{mime};base64," + base64.b64encode(path.read_bytes()).decode()
    return _rel(path, out_dir)


def _figure_html(fig: ReportFigure, out_dir: Path, embed_png: bool) -> str:
    cap = fig.caption
    if not fig.path.exists():
        return f"<figure id='{fig.anchor}'><p class='note'>missing figure: {esc(fig.path)}</p></figure>"
    src = _image_src(fig.path, out_dir, embed_png)
    paper = f" (cf. Caballero et al. 2004, {esc(cap.paper)})" if cap.paper else ""
    look = f" <i>Look for:</i> {esc(rt.pretty(cap.look_for))}." if cap.look_for else ""
    links = f" <a href='{esc(_rel(fig.path, out_dir))}'>open</a>"
    if fig.png is not None and fig.png != fig.path:
        links += f" \u00b7 <a href='{esc(_rel(fig.png, out_dir))}'>PNG</a>"
    return (
        f"<figure id='{fig.anchor}'><img src='{esc(src)}' alt='{esc(cap.title)}'>"
        f"<figcaption><b>{esc(cap.title)}</b>{paper}. {esc(rt.pretty(cap.shows))}.{look}"
        f"<span class='note'>{links}</span></figcaption></figure>"
    )


def _figures_html(figs, out_dir, embed_png) -> str:
    main = [f for f in figs if not f.caption.diagnostic]
    diag = [f for f in figs if f.caption.diagnostic]
    parts = [_figure_html(f, out_dir, embed_png) for f in main]
    if diag:
        parts.append(
            "<details><summary>Checks of the method "
            f"({len(diag)} figure{'s' if len(diag) > 1 else ''})</summary>"
        )
        parts += [_figure_html(f, out_dir, embed_png) for f in diag]
        parts.append("</details>")
    return "\n".join(parts)


def _section(title, anchor, body, level=2) -> str:
    body = [b for b in body if b]
    if not body:
        return ""
    return f"<h{level} id='{anchor}'>{esc(title)}</h{level}>\n" + "\n".join(body)


def _para(text) -> str:
    return f"<p>{esc(text)}</p>" if text else ""


def _footer(metrics) -> str:
    footer = []
    if isinstance(metrics, dict):
        if metrics.get("model_fingerprint"):
            footer.append(f"model fingerprint {esc(metrics['model_fingerprint'])}")
        if isinstance(metrics.get("versions"), dict):
            footer.append(", ".join(f"{esc(k)} {esc(v)}" for k, v in metrics["versions"].items()))
        if isinstance(metrics.get("wall_s"), (int, float)):
            footer.append(f"computed in {metrics['wall_s']:.0f} s")
    return ("<footer>" + " &middot; ".join(footer) + "</footer>") if footer else ""


def write_report_html(
    out_dir,
    metrics,
    figures=None,
    diagram_svg_path=None,
    animations=None,
    *,
    title: str = "biped_zmp: reproduction report",
    subtitle: str | None = (
        "Caballero, Armada and Akinfiev, Robust Cascade "
        "Controller for Nonlinearly Actuated Biped Robots "
        "(IJRR 2004): the paper's claims against the "
        "simulated prototype"
    ),
    filename: str = "report.html",
    embed_png: bool = False,
) -> Path:
    """Write ``out_dir/report.html`` and return its path.

    Parameters
    ----------
    out_dir : path
        Where the report goes; figure and animation links are made relative to it.
    metrics : dict or list
        The ``metrics.json`` dictionary of ``biped-zmp reproduce`` (claims, experiments,
        frequency, reduction, campaign, versions), or just claims in any form
        a list of typed claims.
    figures : list or dict, optional
        Paths (or ``(caption, path)`` pairs, or ``{experiment: paths}``) of SVG or PNG figures.
        None: the figures named in ``metrics`` and those under ``out_dir``.  A figure present as
        SVG and PNG is shown once, as SVG.
    diagram_svg_path : path, optional
        The cascade diagram (:func:`biped_zmp.report.diagram_svg.diagram_svg`), embedded inline.
    animations : list or dict, optional
        HTML animations (:func:`biped_zmp.report.visualization.animate_log`), linked.
    embed_png : bool
        Embed PNG figures as data URIs instead of linking them.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    full = metrics if isinstance(metrics, dict) else {}
    claims = ct.claim_list(metrics)
    info = _experiment_info(metrics)
    figs = report_figures(out_dir, full, figures)
    by_section: dict = {}
    for f in figs:
        by_section.setdefault(f.section, []).append(f)
    anim_links = animation_links(animations, info)
    anims = {
        exp: [(label, _rel(path, out_dir)) for label, path in items]
        for exp, items in anim_links.items()
    }
    freq = full.get("frequency") or {}

    order = list(info)
    for c in claims:
        # The single-support claims go with the sec. 4 section's table and figure.
        if c.experiment not in order and c.experiment != SINGLE_SUPPORT:
            order.append(c.experiment)

    parts = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{esc(title)}</h1>",
    ]
    if subtitle:
        parts.append(f"<p class='sub'>{esc(subtitle)}</p>")
    if bc.backend_check_headline(full):
        parts.append(f"<p class='summary'><b>{esc(bc.backend_check_headline(full))}</b></p>")
    counts = ct.verdict_counts(claims)
    if claims:
        parts.append(
            f"<p class='summary'><b>{len(claims)} claim{'s' if len(claims) != 1 else ''}"
            ":</b> "
            + " ".join(
                f"<span class='verdict {verdict_class(v)}'>{n} {esc(v)}</span>" for v, n in counts
            )
            + "</p>"
        )
        parts.append(f"<p class='sub'>{esc(ct.claim_kinds_line(claims))}</p>")

    sections = []  # (anchor, nav label, html)
    claims_html = (
        claims_table_html(claims, by_section, anims)
        if claims
        else "<p class='note'>No claims were evaluated.</p>"
    )
    sections.append(
        (
            "claims",
            "Claims",
            _section(
                "Claims",
                "claims",
                [
                    claims_html,
                    "<p class='note'>ZMP values are normalised: \u00b11 is the foot edge. Each "
                    "claim's reading and its per-case details are under its experiment below.</p>",
                ],
            ),
        )
    )

    check = _section(
        "The kernel against the Drake diagram",
        "backend-check",
        [table_html(bc.backend_check_table(full))],
    )
    if check:
        sections.append(("backend-check", "Kernel vs Drake", check))
    fidelity = _section(
        "Authority and calibrations",
        "authority",
        [
            _para(fr.authority_text(full)),
            table_html(fr.authority_table(full)),
            _para(fr.calibrations_text(full)),
            table_html(fr.calibrations_table(full)),
        ],
    )
    if fidelity:
        sections.append(("authority", "Authority", fidelity))

    exp_html = []
    falls = full.get("experiment_falls")
    if falls is not None:
        exp_html.append(_para(f"Falls in the experiment runs (true ZMP at a foot edge): {falls}."))
    for name in order:
        entry = info.get(name) or et.as_summary({})
        these = [c for c in claims if c.experiment == name]
        body = [_para(rt.pretty(entry.description))]
        body += [claim_block_html(c) for c in these]
        body.append(_figures_html(by_section.pop(name, []), out_dir, embed_png))
        links = anims.get(name, [])
        if links:
            body.append(
                "<p>Animation: "
                + ", ".join(f"<a href='{esc(p)}'>{esc(label)}</a>" for label, p in links)
                + "</p>"
            )
        body.append(details_html(name, entry, these))
        exp_html.append(
            _section(
                et.experiment_title(str(name), entry) if name else "Claims",
                f"exp-{slug(name)}",
                body,
                level=3,
            )
        )
    if order:
        sections.append(
            (
                "experiments",
                "Experiments",
                _section(
                    "Experiments (Caballero et al. 2004, secs. 8-10)", "experiments", exp_html
                ),
            )
        )

    lin = _section(
        "Linearized prototype against eq. 9",
        "linearize",
        [
            table_html(rs.calibration_table(freq)),
            table_html(rs.loop_margin_table(freq)),
            _figures_html(by_section.pop("linearize", []), out_dir, embed_png),
        ],
        level=3,
    )
    ident = _section(
        "Identification and uncertainty cover",
        "identify",
        [
            table_html(rs.identification_table(freq)),
            table_html(rs.nominal_fit_table(freq)),
            table_html(rs.cover_table(freq)),
            _figures_html(by_section.pop("identify", []), out_dir, embed_png),
        ],
        level=3,
    )
    nyq = _section(
        "Nyquist and the printed controllers",
        "nyquist",
        [
            _para(rs.nyquist_text(freq)),
            table_html(rs.nyquist_table(freq)),
            _figures_html(by_section.pop("nyquist", []), out_dir, embed_png),
        ],
        level=3,
    )
    sections.append(
        (
            "frequency",
            "Frequency domain",
            _section(
                "Frequency domain (Caballero et al. 2004, sec. 7)", "frequency", [lin, ident, nyq]
            ),
        )
    )
    sections.append(
        (
            "small-gain",
            "Small gain",
            _section(
                "Small gain and our synthesis (Caballero et al. 2004, sec. 7.2)",
                "small-gain",
                [
                    table_html(rs.small_gain_table(freq)),
                    table_html(rs.design_table(freq)),
                    _figures_html(by_section.pop("small_gain", []), out_dir, embed_png),
                ],
            ),
        )
    )
    rob_table = rob.robustness_table(full)
    rob_figs = rob.take_figures(by_section)
    if rob_table is not None:
        rob_body = [table_html(rob_table)] + [_para(p) for p in rob.robustness_paragraphs(full)]
        rob_body.append(_figures_html(rob_figs, out_dir, embed_png))
        title = "Robustness certificates the paper did not have (mu, disks, switching)"
        sections.append(("robustness", "Robustness", _section(title, "robustness", rob_body)))
    red = rs.reduction_table(full)
    red_text = (full.get("reduction") or {}).get("table")
    sections.append(
        (
            "reduction",
            "Reduction",
            _section(
                "Reduction (Caballero et al. 2004, sec. 7.2.4)",
                "reduction",
                [table_html(red) if red else (f"<pre>{esc(red_text)}</pre>" if red_text else "")],
            ),
        )
    )
    sec4_body = [table_html(table) for table in ror.reduced_order_tables(full)]
    sec4_body.append(_figures_html(by_section.pop("reduced_order", []), out_dir, embed_png))
    sec4_body.append(table_html(ssr.single_support_table(full)))
    single = [c for c in claims if c.experiment == SINGLE_SUPPORT]
    sec4_body += [claim_block_html(c) for c in single]
    sec4_body.append(_figures_html(by_section.pop("single_support", []), out_dir, embed_png))
    if single:
        sec4_body.append(details_html(SINGLE_SUPPORT, et.as_summary({}), single))
    if any(sec4_body):
        sections.append(
            (
                "section-4",
                "Sec. 4 models",
                _section(
                    "The reduced-order models of sec. 4 (eq. 2, single support)",
                    "section-4",
                    sec4_body,
                ),
            )
        )
    sections.append(
        (
            "campaign",
            "Campaign",
            _section(
                "Monte Carlo campaign over the prototype's uncertainty",
                "campaign",
                [
                    _para(rs.campaign_text(full)),
                    table_html(rs.campaign_table(full)),
                    _para(rs.campaign_small_gain_text(full)),
                    _figures_html(by_section.pop("campaign", []), out_dir, embed_png),
                ],
            ),
        )
    )

    model_body = [_figures_html(by_section.pop("model", []), out_dir, embed_png)]
    if diagram_svg_path:
        path = Path(diagram_svg_path)
        if path.exists():
            model_body.append(
                "<h3 id='diagram'>Cascade diagram</h3><p class='note'>Drake's "
                "<code>GetGraphvizString</code> of the closed-loop diagram, laid out by Graphviz "
                f"(<a href='{esc(_rel(path, out_dir))}'>open at full size</a>).</p>"
                f"<div class='diagram'>{inline_svg(path.read_text())}</div>"
            )
        else:
            model_body.append(f"<p class='note'>missing diagram: {esc(path)}</p>")
    sections.append(("model", "Model", _section("The model", "model", model_body)))

    if anim_links:
        items = [(label, _rel(p, out_dir)) for links in anim_links.values() for label, p in links]
        sections.append(
            (
                "animations",
                "Animations",
                _section(
                    "Animations",
                    "animations",
                    [
                        "<p class='note'>Each is a self-contained Meshcat page (the animation plays from "
                        "its Animations control panel). The prototype is seen from the side, toes to the "
                        "right: platform and load cells (orange), foot, leg, trunk, the two SMART linkages "
                        "(crank red, coupler yellow, rocker green), the support segment (red), the measured "
                        "ZMP (magenta) and the true centre of pressure (cyan).</p><ul class='anim'>"
                        + "".join(
                            f"<li><a href='{esc(p)}'>{esc(label)}</a> "
                            f"<span class='note'>({esc(p)})</span></li>"
                            for label, p in items
                        )
                        + "</ul>"
                    ],
                ),
            )
        )

    rest = [f for section in by_section.values() for f in section]
    if rest:
        sections.append(
            (
                "figures",
                "Other figures",
                _section("Other figures", "figures", [_figures_html(rest, out_dir, embed_png)]),
            )
        )
    timing = rs.timing_table(full)
    if timing:
        sections.append(
            ("timing", "Reproduction", _section("Reproduction", "timing", [table_html(timing)]))
        )

    sections = [s for s in sections if s[2]]
    parts.append(
        "<nav>" + "".join(f"<a href='#{a}'>{esc(label)}</a>" for a, label, _ in sections) + "</nav>"
    )
    parts += [s[2] for s in sections]
    parts.append(_footer(metrics))
    parts.append("</body></html>")
    path = out_dir / filename
    path.write_text("\n".join(p for p in parts if p))
    return path


def write_report_bundle(
    out_dir,
    metrics,
    *,
    logs=None,
    diagram=None,
    figures=None,
    params=None,
    animation_seconds: float | None = 5.0,
    progress=None,
) -> dict:
    """The report of ``biped-zmp reproduce`` in one call; returns the paths written.

    * ``out_dir/cascade.svg`` from ``diagram`` (its loggers left out), when Graphviz is there or
      can be installed (otherwise the report says so and the rest goes on);
    * ``out_dir/animations/<name>.html`` for each ``name: log`` in ``logs``
      (:func:`biped_zmp.report.visualization.animate_log`, the first ``animation_seconds``);
    * ``out_dir/report.html`` (:func:`write_report_html`).

    ``progress`` (e.g. ``print``) is called with one line per step.
    """
    out_dir = Path(out_dir)
    say = progress or (lambda *_: None)
    written = {"animations": {}}
    svg = None
    if diagram is not None:
        try:
            svg = diagram_svg(
                diagram,
                out_dir / "cascade.svg",
                max_depth=1,
                title="biped_zmp cascade",
                hide="^log_",
            )
            written["diagram"] = svg
            say(f"wrote {svg}")
        except GraphvizNotFound as error:
            say(f"cascade diagram skipped: {error}")
    if logs:
        for i, (name, log) in enumerate(logs.items(), 1):
            stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("_") or f"run{i}"
            path = animate_log(
                log,
                params,
                out_dir / "animations" / f"{stem}.html",
                max_duration_s=animation_seconds,
            )
            written["animations"][name] = path
            say(f"animation {i}/{len(logs)}: {path}")
    written["report"] = write_report_html(
        out_dir, metrics, figures, svg, written["animations"] or None
    )
    say(f"wrote {written['report']}")
    return written
