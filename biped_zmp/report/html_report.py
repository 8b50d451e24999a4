"""``report.html``: the claim table, the figures, the cascade diagram and links to the animations.

One plain HTML file with a little inline CSS and no external resources (no CDN, no web fonts,
no scripts), written next to the figures it shows.  SVG figures and the diagram are embedded
inline; PNG figures are ``<img>`` tags with paths relative to the report (or embedded as data
URIs with ``embed_png=True``, for a report that can be moved alone).

Examples
--------
>>> write_report_html("out", metrics, ["out/load_step.svg"], "out/cascade.svg",
...                   {"load step": "out/load_step.html"})    # doctest: +SKIP
"""

from __future__ import annotations

import base64
import html
import math
import os
import re
from pathlib import Path

from biped_zmp.report.diagram_svg import GraphvizNotFound, diagram_svg, inline_svg
from biped_zmp.report.visualization import animate_log

__all__ = ["verdict_class", "claim_rows", "write_report_html", "write_report_bundle"]

_CSS = """
body { font-family: -apple-system, "Segoe UI", "DejaVu Sans", Helvetica, Arial, sans-serif;
       margin: 0 auto; max-width: 1180px; padding: 1.2em 1.6em 3em; color: #1d232b;
       background: #fbfbfa; line-height: 1.45; }
h1 { font-size: 1.7em; margin-bottom: 0.2em; }
h2 { border-bottom: 2px solid #c9d2dc; padding-bottom: 0.2em; margin-top: 1.8em; }
h3 { margin-bottom: 0.3em; }
p.sub { color: #4b5563; margin-top: 0; }
nav a { margin-right: 1.2em; }
table { border-collapse: collapse; width: 100%; font-size: 0.92em; margin: 0.5em 0 1em; }
th, td { border: 1px solid #d5dbe1; padding: 0.35em 0.55em; vertical-align: top; text-align: left; }
th { background: #e8edf2; }
tr:nth-child(even) td { background: #f3f5f7; }
td.num { font-variant-numeric: tabular-nums; white-space: nowrap; }
.verdict { font-weight: bold; padding: 0.1em 0.5em; border-radius: 0.7em; white-space: nowrap; }
.v-pass { background: #d6f5dc; color: #176a2b; }
.v-fail { background: #fbdada; color: #9b1c1c; }
.v-partial { background: #fdf0c8; color: #7a5800; }
.v-other { background: #e5e7eb; color: #374151; }
.summary span { margin-right: 1em; }
figure { margin: 1em 0 2em; background: #fff; border: 1px solid #dde3e9; padding: 0.6em; }
figure svg, figure img { max-width: 100%; height: auto; display: block; margin: 0 auto; }
figcaption { color: #4b5563; font-size: 0.9em; margin-top: 0.4em; }
.diagram { overflow-x: auto; background: #fff; border: 1px solid #dde3e9; padding: 0.5em; }
.diagram svg { width: 100%; height: auto; display: block; }
ul.anim li { margin: 0.3em 0; }
.note { color: #4b5563; font-size: 0.9em; }
footer { margin-top: 3em; color: #6b7280; font-size: 0.85em; }
"""


def _esc(x) -> str:
    return html.escape("" if x is None else str(x))


def _fmt(value) -> str:
    """Numbers to 4 significant digits; lists element-wise; None as an em dash."""
    if value is None:
        return "\u2014"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "\u221e" if value > 0 else "-\u221e"
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(_fmt(v) for v in value)
    if isinstance(value, dict):
        return ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items())
    return str(value)


def verdict_class(verdict) -> str:
    """CSS class of a verdict: pass / fail / partial / other."""
    v = str(verdict or "").strip().lower()
    if re.search(r"\b(not|fail|failed|no|mismatch|wrong)\b", v):
        return "v-fail"
    if re.search(r"part|approx|qualitative|mixed|close", v):
        return "v-partial"
    if re.search(r"\b(pass|passed|yes|ok|reproduced|match|matches|agree|agrees)\b", v):
        return "v-pass"
    return "v-other"


def claim_rows(metrics) -> list[dict]:
    """Flatten ``metrics`` into claim rows (each a dict with ``experiment`` set).

    Accepts the ``metrics.json`` dictionary of :func:`biped_zmp.experiments.runs.run_all`
    (``{"experiments": {name: {"claims": [...]}}, ...}``), a mapping ``{experiment: {"claims":
    [...]}}``, or a plain list of row dicts (``claim``, ``paper``, ``model``, ``verdict``,
    ``note``, optional ``experiment`` and ``id``).
    """
    if metrics is None:
        return []
    if isinstance(metrics, (list, tuple)):
        return [dict(r) for r in metrics]
    experiments = metrics.get("experiments", metrics) if isinstance(metrics, dict) else {}
    rows = []
    for name, entry in experiments.items():
        if isinstance(entry, dict) and isinstance(entry.get("claims"), list):
            for claim in entry["claims"]:
                rows.append(dict(claim, experiment=claim.get("experiment", name)))
    if not rows and isinstance(metrics, dict) and isinstance(metrics.get("claims"), list):
        rows = [dict(r) for r in metrics["claims"]]
    return rows


def _experiment_info(metrics) -> dict:
    if not isinstance(metrics, dict):
        return {}
    experiments = metrics.get("experiments", metrics)
    return {k: v for k, v in experiments.items() if isinstance(v, dict)}


def _paper_figure(value) -> str:
    """``21`` or ``"21"`` -> ``"Fig. 21"``; a text that names its figure already is kept."""
    text = str(value).strip()
    return f"Fig. {text}" if text[:1].isdigit() else text


def _claims_html(rows, info) -> str:
    if not rows:
        return "<p class='note'>No claims were evaluated.</p>"
    order = []
    for r in rows:
        if r.get("experiment") not in order:
            order.append(r.get("experiment"))
    out = []
    for exp in order:
        entry = info.get(exp, {})
        title = exp if exp is not None else "claims"
        extra = []
        if entry.get("experiment") and entry.get("experiment") != exp:
            extra.append(_esc(entry["experiment"]))
        if entry.get("paper_figure"):
            extra.append("paper " + _esc(_paper_figure(entry["paper_figure"])))
        out.append(f"<h3 id='exp-{_esc(title)}'>{_esc(title)}"
                   + (f" <small>({'; '.join(extra)})</small>" if extra else "") + "</h3>")
        if entry.get("description"):
            out.append(f"<p class='note'>{_esc(entry['description'])}</p>")
        out.append("<table><thead><tr><th>claim</th><th>paper</th><th>model</th>"
                   "<th>verdict</th><th>note</th></tr></thead><tbody>")
        for r in (r for r in rows if r.get("experiment") == exp):
            cid = f"<br><small class='note'>{_esc(r['id'])}</small>" if r.get("id") else ""
            verdict = r.get("verdict")
            out.append(
                f"<tr><td>{_esc(r.get('claim'))}{cid}</td>"
                f"<td class='num'>{_esc(_fmt(r.get('paper')))}</td>"
                f"<td class='num'>{_esc(_fmt(r.get('model')))}</td>"
                f"<td><span class='verdict {verdict_class(verdict)}'>{_esc(verdict)}</span></td>"
                f"<td>{_esc(r.get('note'))}</td></tr>")
        out.append("</tbody></table>")
    return "\n".join(out)


def _as_items(things):
    """[(caption or None, path)] from a list of paths / (caption, path) pairs or a dict."""
    if things is None:
        return []
    if isinstance(things, dict):
        items = []
        for key, value in things.items():
            if isinstance(value, (list, tuple)):
                items.extend((f"{key}: {Path(v).stem}", v) for v in value)
            else:
                items.append((key, value))
        return items
    items = []
    for thing in things:
        if isinstance(thing, (list, tuple)) and len(thing) == 2:
            items.append((thing[0], thing[1]))
        else:
            items.append((None, thing))
    return items


def _prefer_svg(items):
    """Drop a PNG when the SVG of the same figure is also listed."""
    svgs = {str(Path(p).with_suffix("")) for _, p in items if str(p).lower().endswith(".svg")}
    return [(c, p) for c, p in items
            if not (str(p).lower().endswith(".png") and str(Path(p).with_suffix("")) in svgs)]


def _rel(path, out_dir: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), out_dir.resolve())).as_posix()


def _figure_html(caption, path, out_dir: Path, embed_png: bool) -> str:
    path = Path(path)
    cap = _esc(caption if caption is not None else path.name)
    if not path.exists():
        return f"<figure><p class='note'>missing figure: {_esc(path)}</p></figure>"
    suffix = path.suffix.lower()
    if suffix == ".svg":
        body = inline_svg(path.read_text())
    elif suffix in (".png", ".jpg", ".jpeg", ".gif"):
        if embed_png:
            mime = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg", ".gif": "gif"}[suffix]
            src = f"data:image/{mime};base64," + base64.b64encode(path.read_bytes()).decode()
        else:
            src = _esc(_rel(path, out_dir))
        body = f"<img src='{src}' alt='{cap}'>"
    else:
        body = f"<a href='{_esc(_rel(path, out_dir))}'>{_esc(path.name)}</a>"
    return f"<figure>{body}<figcaption>{cap}</figcaption></figure>"


def write_report_html(out_dir, metrics, figures=None, diagram_svg_path=None, animations=None, *,
                      title: str = "biped_zmp: reproduction report",
                      subtitle: str | None = ("Caballero, Armada and Akinfiev, Robust Cascade "
                                              "Controller for Nonlinearly Actuated Biped Robots "
                                              "(IJRR 2004): the claims against the model"),
                      filename: str = "report.html", embed_png: bool = False) -> Path:
    """Write ``out_dir/report.html`` and return its path.

    Parameters
    ----------
    out_dir : path
        Where the report goes; figure and animation links are made relative to it.
    metrics : dict or list
        Claims, in any form :func:`claim_rows` accepts.  ``versions`` and ``model_fingerprint``
        of a :func:`biped_zmp.experiments.runs.run_all` dictionary go to the footer.
    figures : list or dict, optional
        Paths (or ``(caption, path)`` pairs, or ``{caption: path}``) of SVG or PNG figures.
        None: the ``figures`` lists of the experiments in ``metrics``, if any.  When a figure
        is listed as both SVG and PNG, the SVG is shown.
    diagram_svg_path : path, optional
        The cascade diagram (:func:`biped_zmp.report.diagram_svg.diagram_svg`), embedded inline.
    animations : list or dict, optional
        HTML animations (:func:`biped_zmp.report.visualization.animate_log`), linked.
    embed_png : bool
        Embed PNG figures as data URIs instead of linking them.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = claim_rows(metrics)
    info = _experiment_info(metrics)
    if figures is None:
        figures = {name: entry["figures"] for name, entry in info.items()
                   if isinstance(entry.get("figures"), list)}
    fig_items = _prefer_svg(_as_items(figures))
    anim_items = _as_items(animations)

    counts = {}
    for r in rows:
        cls = verdict_class(r.get("verdict"))
        counts[cls] = counts.get(cls, 0) + 1
    labels = {"v-pass": "pass", "v-fail": "fail", "v-partial": "partial", "v-other": "other"}
    summary = " ".join(f"<span class='verdict {cls}'>{counts[cls]} {labels[cls]}</span>"
                       for cls in labels if counts.get(cls))

    parts = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
             "<meta name='viewport' content='width=device-width, initial-scale=1'>",
             f"<title>{_esc(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{_esc(title)}</h1>"]
    if subtitle:
        parts.append(f"<p class='sub'>{_esc(subtitle)}</p>")
    nav = [("claims", "Claims")]
    if fig_items:
        nav.append(("figures", "Figures"))
    if diagram_svg_path:
        nav.append(("diagram", "Cascade diagram"))
    if anim_items:
        nav.append(("animations", "Animations"))
    parts.append("<nav>" + "".join(f"<a href='#{k}'>{v}</a>" for k, v in nav) + "</nav>")

    parts.append("<h2 id='claims'>Claims</h2>")
    if rows:
        parts.append(f"<p class='summary'>{len(rows)} claims: {summary}</p>")
    parts.append(_claims_html(rows, info))

    if fig_items:
        parts.append("<h2 id='figures'>Figures</h2>")
        parts.extend(_figure_html(c, p, out_dir, embed_png) for c, p in fig_items)

    if diagram_svg_path:
        parts.append("<h2 id='diagram'>Cascade diagram</h2>")
        path = Path(diagram_svg_path)
        if path.exists():
            parts.append("<p class='note'>Drake's <code>GetGraphvizString</code> of the "
                         "closed-loop diagram, laid out by Graphviz "
                         f"(<a href='{_esc(_rel(path, out_dir))}'>open at full size</a>).</p>")
            parts.append(f"<div class='diagram'>{inline_svg(path.read_text())}</div>")
        else:
            parts.append(f"<p class='note'>missing diagram: {_esc(path)}</p>")

    if anim_items:
        parts.append("<h2 id='animations'>Animations</h2>")
        parts.append("<p class='note'>Each is a self-contained Meshcat page (open it in a "
                     "browser; the animation plays from the Animations control panel). The "
                     "prototype is seen from the side, toes to the right: platform and load "
                     "cells (orange), foot, leg, trunk, the two SMART linkages (crank red, "
                     "coupler yellow, rocker green), the support segment (red), the measured "
                     "ZMP (magenta) and the true centre of pressure (cyan).</p><ul class='anim'>")
        for caption, path in anim_items:
            rel = _rel(path, out_dir)
            label = caption if caption is not None else Path(path).stem
            parts.append(f"<li><a href='{_esc(rel)}'>{_esc(label)}</a> "
                         f"<span class='note'>({_esc(rel)})</span></li>")
        parts.append("</ul>")

    footer = []
    if isinstance(metrics, dict):
        if metrics.get("model_fingerprint"):
            footer.append(f"model fingerprint {_esc(metrics['model_fingerprint'])}")
        if isinstance(metrics.get("versions"), dict):
            footer.append(", ".join(f"{_esc(k)} {_esc(v)}" for k, v in metrics["versions"].items()))
        if isinstance(metrics.get("wall_s"), (int, float)):
            footer.append(f"computed in {metrics['wall_s']:.0f} s")
    if footer:
        parts.append("<footer>" + " &middot; ".join(footer) + "</footer>")
    parts.append("</body></html>")
    path = out_dir / filename
    path.write_text("\n".join(parts))
    return path


def write_report_bundle(out_dir, metrics, *, logs=None, diagram=None, figures=None,
                        params=None, animation_seconds: float | None = 5.0,
                        progress=None) -> dict:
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
            svg = diagram_svg(diagram, out_dir / "cascade.svg", max_depth=1,
                              title="biped_zmp cascade", hide="^log_")
            written["diagram"] = svg
            say(f"wrote {svg}")
        except GraphvizNotFound as error:
            say(f"cascade diagram skipped: {error}")
    if logs:
        for i, (name, log) in enumerate(logs.items(), 1):
            slug = re.sub(r"[^A-Za-z0-9_.-]+", "_", str(name)).strip("_") or f"run{i}"
            path = animate_log(log, params, out_dir / "animations" / f"{slug}.html",
                               max_duration_s=animation_seconds)
            written["animations"][name] = path
            say(f"animation {i}/{len(logs)}: {path}")
    written["report"] = write_report_html(out_dir, metrics, figures, svg,
                                          written["animations"] or None)
    say(f"wrote {written['report']}")
    return written
