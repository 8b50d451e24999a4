"""The report's content as data: claim rows and per-experiment sub-tables, as named quantities
with units and sensible digits, and the formatting shared with
:mod:`biped_zmp.report.report_sections` (the frequency-domain and campaign tables).

Both writers (:mod:`biped_zmp.report.html_report`, :mod:`biped_zmp.report.markdown_report`)
render the :class:`Table` objects built here; nothing here knows HTML or Markdown.  The input is
the ``metrics.json`` dictionary of ``biped-zmp reproduce``; a part that is missing gives no
table, an unknown key gets a readable label made from its name.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

__all__ = [
    "DASH",
    "NOT_REACHED",
    "LABELS",
    "Table",
    "fmt",
    "fmt_percent",
    "fmt_roots",
    "label",
    "pretty",
    "verdict_counts",
    "claim_list",
    "claim_short",
    "claim_model_short",
    "claim_reading",
    "paper_value",
    "note_parts",
    "claim_figure_stems",
    "is_periodic_event",
    "experiment_title",
    "experiment_tables",
]

#: Shown for a value that does not exist (no open loop, no data).
DASH = "\u2013"
#: Shown for a settling time the run never reached.
NOT_REACHED = "not reached"

#: metrics.json keys -> "name [unit]".  ZMP values are normalised: +-1 is the foot edge.
LABELS = {
    # calibration of the linearized prototype (sec. 7.1)
    "inside_eq10_band_0p1_30": "inside the eq. 10 band, 0.1-30 rad/s",
    "max_deviation_over_weight": "largest |G/G_P - 1| / |W_G| [-]",
    "max_gain_difference_dB_0p1_10": "largest gain difference to eq. 9, 0.1-10 rad/s [dB]",
    "max_phase_difference_deg_0p1_10": "largest phase difference to eq. 9, 0.1-10 rad/s [deg]",
    "within_3dB_20deg_of_eq9_0p1_10": "within 3 dB and 20 deg of eq. 9, 0.1-10 rad/s",
    # loop margins
    "gain_margin": "gain margin [-]",
    "phase_margin_deg": "phase margin [deg]",
    "phase_crossover_rad_s": "phase crossover [rad/s]",
    "gain_crossover_rad_s": "gain crossover [rad/s]",
    "stable": "closed loop stable",
    "sample_period_s": "sample period [s]",
    # identification
    "families_bounded_by_eq10": "identified families inside the eq. 10 band",
    "families_max_deviation_over_eq10": "largest |G/G_P - 1| / |W_G| of the families [-]",
    "nominal_fit_rigid_rms_relative_error": "rms relative error of the rigid fit [-]",
    "nominal_fit_points_used": "identification points used by the fit",
    "rhp_zero_rad_s": "right-half-plane zero [rad/s]",
    "rhp_zero_relative_to_eq9": "right-half-plane zero relative to eq. 9 [-]",
    "min_fundamental_fraction": "smallest share of the fundamental harmonic [-]",
    "max_residual_fraction": "largest residual share [-]",
    # coefficients of eq. 9, G_P = (c3 s^2 - c0) / (s^4 + a3 s^3 + a2 s^2 + a1 s + a0)
    "c3": "c3, numerator s^2 coefficient",
    "c0": "c0, numerator constant (negated)",
    "c3/a0": "c3/a0 [s^2 per motor rad]",
    "c0/a0 (= -DC gain)": "c0/a0 = -DC gain [per motor rad]",
    "a1/a0 (lag group delay, s)": "a1/a0, group delay of the lag [s]",
    "a3 (s^3)": "a3, denominator s^3 coefficient",
    "a2 (s^2)": "a2, denominator s^2 coefficient",
    "a1 (s^1)": "a1, denominator s coefficient",
    "a0 (s^0)": "a0, denominator constant",
    # synthesis (sec. 7.2)
    "gamma_optimal": "optimal H-infinity level gamma_opt [-]",
    "gamma": "synthesis level gamma [-]",
    "full_order": "full controller order",
    "full_cost": "closed-loop cost, full controller [-]",
    "reduced_order": "reduced controller order",
    "reduced_cost": "closed-loop cost, reduced controller [-]",
    "reduced_stable": "reduced controller stable",
    "bst_error_bound": "balanced-truncation relative error bound [-]",
    # reduction (sec. 7.2.4)
    "hankel_singular_values": "stochastic Hankel singular values [-]",
    "error_bound": "relative error bound [-]",
    "reduced_poles": "poles [rad/s]",
    "poles": "poles [rad/s]",
    "reduced_zeros": "zeros [rad/s]",
    "zeros": "zeros [rad/s]",
    "max_db_gap_to_full_0.1_30": "largest gap to its full controller, 0.1-30 rad/s [dB]",
    "max_db_gap_to_eq15_0.1_30": "largest gap to its full controller, 0.1-30 rad/s [dB]",
    "max_db_gap_to_eq16_0.1_30": "largest gap to eq. 16, 0.1-30 rad/s [dB]",
    # experiments
    "margin": "ZMP margin max|zmp - ref| [norm.]",
    "amplitude": "ZMP amplitude [norm.]",
    "mean_deviation": "mean ZMP - ref [norm.]",
    "rms": "rms ZMP - ref [norm.]",
    "settling_time_s": "settling [s]",
    "band": "band [norm.]",
    "peak_excursion": "peak [norm.]",
    # campaign parameter ranges
    "mass_rel": "masses",
    "inertia_rel": "inertias",
    "friction_rel": "friction",
    "mode_frequency_rel": "structural mode frequency",
    "mode_damping_rel": "structural mode damping",
    "backlash_max_rad": "backlash up to",
    "force_noise_max_N": "force-sensor noise up to",
    "smart_length_tol_m": "SMART link lengths",
}

_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


@dataclass
class Table:
    """A table to render: a title, column headings, rows of text cells and a note below."""

    title: str
    columns: list
    rows: list
    note: str = ""
    anchor: str = ""
    #: columns whose cells are numbers (right-aligned, tabular digits)
    numeric: set = field(default_factory=set)


# --- formatting -------------------------------------------------------------------------------


def _num(value) -> float | None:
    """A float from a JSON number or "inf"/"-inf", else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        return float(value)
    if value in ("inf", "-inf"):
        return float(value)
    return None


def fmt(value, digits: int = 3) -> str:
    """A value for a table cell: numbers to ``digits`` significant digits, None as a dash."""
    if value is None:
        return DASH
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    x = _num(value)
    if x is not None:
        if math.isnan(x):
            return DASH
        if math.isinf(x):
            return "\u221e" if x > 0 else "-\u221e"
        if x == 0:
            return "0"
        text = f"{x:#.{digits}g}"  # '#' keeps trailing zeros: 0.0170, not 0.017
        mant, _, exp = text.partition("e")
        mant = mant.rstrip(".")
        return f"{mant}e{int(exp)}" if exp else mant
    if isinstance(value, (list, tuple)):
        return ", ".join(fmt(v, digits) for v in value) if value else DASH
    if isinstance(value, dict):
        return ", ".join(f"{label(k)} {fmt(v, digits)}" for k, v in value.items())
    return pretty(str(value))


def fmt_percent(fraction, digits: int = 1, signed: bool = False) -> str:
    """A fraction as a percentage, ``0.923 -> "92.3 %"``."""
    x = _num(fraction)
    if x is None or math.isnan(x):
        return DASH
    return f"{100 * x:{'+' if signed else ''}.{digits}f}\u00a0%"  # no break before %


def fmt_roots(pairs, digits: int = 3) -> str:
    """Roots as [re, im] pairs, conjugate pairs joined: ``-100 +- 101j, -2.9``."""
    if not isinstance(pairs, (list, tuple)) or not pairs:
        return DASH
    out, skip = [], set()
    roots = []
    for p in pairs:
        if isinstance(p, (list, tuple)) and len(p) == 2 and all(_num(v) is not None for v in p):
            roots.append(complex(float(p[0]), float(p[1])))
        elif _num(p) is not None:
            roots.append(complex(float(p), 0.0))
        else:
            return fmt(pairs, digits)
    for i, r in enumerate(roots):
        if i in skip:
            continue
        if abs(r.imag) <= 1e-9 * max(1.0, abs(r)):
            out.append(fmt(r.real, digits))
            continue
        twin = next(
            (
                j
                for j in range(i + 1, len(roots))
                if j not in skip and abs(roots[j] - r.conjugate()) <= 1e-6 * max(1.0, abs(r))
            ),
            None,
        )
        if twin is not None:
            skip.add(twin)
            out.append(f"{fmt(r.real, digits)} \u00b1 {fmt(abs(r.imag), digits)}j")
        else:
            out.append(
                f"{fmt(r.real, digits)} {'+' if r.imag > 0 else '-'} {fmt(abs(r.imag), digits)}j"
            )
    return ", ".join(out)


_NUMBER_LIST = re.compile(r"\[(\s*[-+]?\d[\d.e+-]*(?:\s*,\s*[-+]?\d[\d.e+-]*)*\s*)\]")


def pretty(text: str) -> str:
    """ASCII notation of the claims in typographic form: ``->`` arrow, ``+-``, ``<=``, ``>=``,
    and a Python list of numbers ``[1.53, 6.33]`` as ``1.53, 6.33``."""
    text = _NUMBER_LIST.sub(lambda m: m.group(1).strip(), str(text))
    return (
        text.replace("->", "\u2192")
        .replace("+-", "\u00b1")
        .replace("<=", "\u2264")
        .replace(">=", "\u2265")
    )


def label(key) -> str:
    """The name of a metrics key for a reader: :data:`LABELS`, else made from the key."""
    key = str(key)
    if key in LABELS:
        return LABELS[key]
    text = re.sub(r"(\d)p(\d)", r"\1.\2", key)
    text = re.sub(r"_rad_s$", " [rad/s]", text)
    text = re.sub(r"_s$", " [s]", text)
    text = re.sub(r"_deg$", " [deg]", text)
    text = re.sub(r"_dB$", " [dB]", text)
    text = re.sub(r"\beq(\d+)\b", r"eq. \1", text.replace("_", " "))
    return re.sub(r"\s+", " ", text).strip()


def _eq(text) -> str:
    """``eq9`` -> ``eq. 9`` in a name."""
    return re.sub(r"\beq\.?\s?(\d+)\b", r"eq. \1", str(text))


_CONTROLLERS = {
    "eq15": "eq. 15 (printed, full)",
    "eq16": "eq. 16 (printed, reduced)",
    "ours_full": "ours, full",
    "ours_reduced": "ours, reduced",
    "ours": "ours, reduced here",
}


def _controller(name) -> str:
    return _CONTROLLERS.get(str(name), _eq(str(name).replace("_", " ")))


# --- claims -----------------------------------------------------------------------------------

_VERDICT_ORDER = ("pass", "fail", "infeasible")


def verdict_counts(claims) -> list[tuple[str, int]]:
    """``[(verdict, count)]``: pass, fail, infeasible first, then any other verdict."""
    counts: dict = {}
    for c in claims:
        v = str(c.get("verdict") or "unknown").strip().lower() or "unknown"
        counts[v] = counts.get(v, 0) + 1
    order = [v for v in _VERDICT_ORDER if v in counts] + sorted(
        v for v in counts if v not in _VERDICT_ORDER
    )
    return [(v, counts[v]) for v in order]


def claim_list(metrics) -> list[dict]:
    """The claims of ``metrics`` (its ``claims`` list, else the experiments' lists), each with
    ``experiment`` set."""
    if not isinstance(metrics, dict):
        return [dict(c) for c in metrics or [] if isinstance(c, dict)]
    claims = metrics.get("claims")
    if isinstance(claims, list) and claims:
        return [dict(c) for c in claims if isinstance(c, dict)]
    rows = []
    for name, entry in (metrics.get("experiments") or {}).items():
        if isinstance(entry, dict):
            rows += [
                dict(c, experiment=c.get("experiment", name))
                for c in entry.get("claims") or []
                if isinstance(c, dict)
            ]
    return rows


def _strip_parens(text: str) -> str:
    while True:
        new = re.sub(r"\s*\([^()]*\)", "", text)
        if new == text:
            return text
        text = new


def _shorten(text: str, limit: int) -> str:
    text = re.sub(r"\s+", " ", str(text)).strip()
    if len(text) <= limit:
        return text
    cut = text[:limit].rsplit(" ", 1)[0].rstrip(",;:")
    return cut + " \u2026"


def paper_value(paper) -> str:
    """The paper's number at the end of a claim's ``paper`` text (after the quoted words and
    the section: ``'"... 2 s" (sec. 8.1): about 2 s'`` gives ``about 2 s``)."""
    if not isinstance(paper, str):
        return fmt(paper)
    return paper.rsplit('": ', 1)[-1].rsplit("): ", 1)[-1].strip()


def claim_short(claim: dict, limit: int = 120) -> str:
    """What the paper says, in short: the claim's statement without its test criterion."""
    text = str(claim.get("claim") or "")
    head = _strip_parens(text).split(": ")[0].strip()
    return pretty(_shorten(head or text, limit))


def _closed_open(entry: dict):
    """(case, closed, open) of each case of an experiment entry."""
    for name, case in (entry.get("cases") or {}).items():
        loops = case.get("loops") or {} if isinstance(case, dict) else {}
        if isinstance(loops.get("closed"), dict):
            yield (
                name,
                loops["closed"],
                loops.get("open") if isinstance(loops.get("open"), dict) else None,
            )


def is_periodic_event(event: dict) -> bool:
    """A sinusoidal disturbance: no settling time, no step."""
    return bool(re.search(r"sinus|sine|periodic", str(event.get("kind", ""))))


def _events(entry: dict):
    for name, closed, opened in _closed_open(entry):
        open_events = (opened or {}).get("events") or []
        for k, ev in enumerate(closed.get("events") or []):
            yield name, ev, (open_events[k] if k < len(open_events) else None)


def _settling_summary(entry: dict) -> str | None:
    steps = [ev for _, ev, _ in _events(entry) if not is_periodic_event(ev)]
    if not steps:
        return None
    times = [ev.get("settling_time_s") for ev in steps]
    done = [t for t in times if _num(t) is not None]
    if len(steps) == 1:
        t, band = times[0], _num(steps[0].get("band"))
        return (f"{fmt(t)} s" if done else NOT_REACHED) + (
            f" (band \u00b1{fmt(band, 2)})" if band is not None else ""
        )
    text = f"settles after {len(done)} of {len(steps)} events"
    if done:
        text += f" ({fmt(min(done))}-{fmt(max(done))} s)"
    return text


def _peak_summary(entry: dict) -> str | None:
    pairs = [
        (_num(ev.get("peak_excursion")), _num((op or {}).get("peak_excursion")))
        for _, ev, op in _events(entry)
        if op is not None
    ]
    pairs = [(c, o) for c, o in pairs if c is not None and o]
    if not pairs:
        return None
    above = [c / o - 1.0 for c, o in pairs if c > o]
    if not above:
        return f"closed below open after all {len(pairs)} events"
    return (
        f"closed above open after {len(above)} of {len(pairs)} events "
        f"(by up to {fmt_percent(max(above))})"
    )


def _sliding_summary(entry: dict) -> str | None:
    inside, longest = [], []
    for _, closed, _ in _closed_open(entry):
        sliding = closed.get("sliding") or {}
        for s in sliding.values():
            if isinstance(s, dict) and _num(s.get("fraction_outside")) is not None:
                inside.append(1.0 - float(s["fraction_outside"]))
                if _num(s.get("longest_exit_s")) is not None:
                    longest.append(float(s["longest_exit_s"]))
    if not inside:
        return None
    text = f"inside the band on \u2265 {fmt_percent(min(inside))} of the samples"
    if longest:
        text += f"; longest exit {fmt(1000 * max(longest), 2)} ms"
    return text


def _switching_summary(entry: dict) -> str | None:
    for _, closed, _ in _closed_open(entry):
        switches = [
            sw for sw in closed.get("switching") or [] if _num(sw.get("time_s")) is not None
        ]
        if not switches:
            continue
        times = " and ".join(fmt(sw["time_s"]) for sw in switches)
        text = f"{len(switches)} switch{'es' if len(switches) > 1 else ''} (at {times} s)"
        ratios = [
            _num(j.get("ratio")) for j in (closed.get("set_point_jumps") or {}).get("speed") or []
        ]
        ratios = [r for r in ratios if r is not None]
        if ratios:
            text += f"; speed set-point step up to {fmt(max(ratios), 2)}\u00d7 the nearby steps"
        return text
    return None


_SUMMARIES = {
    "settling": _settling_summary,
    "peak": _peak_summary,
    "sliding": _sliding_summary,
    "switching": _switching_summary,
}


def claim_model_short(claim: dict, entry: dict | None = None, limit: int = 90) -> str:
    """What the model gives, in short: one or two numbers (from the experiment's per-case data
    where the claim is about settling, peaks or the sliding band)."""
    kind = str(claim.get("id", "")).rsplit(".", 1)[-1].lower()
    if entry and claim.get("cases"):  # the cases the claim was evaluated on
        wanted = set(claim["cases"])
        entry = dict(
            entry, cases={k: v for k, v in (entry.get("cases") or {}).items() if k in wanted}
        )
    if entry and kind in _SUMMARIES:
        try:
            text = _SUMMARIES[kind](entry)
        except (TypeError, ValueError, KeyError, ZeroDivisionError):
            text = None
        if text:
            return text
    model = claim.get("model")
    if not isinstance(model, str):
        return fmt(model)
    first = model.split("; ")[0].strip()
    if len(first) > limit:
        first = _strip_parens(first)
    return pretty(_shorten(first, limit))


_LABEL = re.compile(r"^([^():;|]{1,60}?): ")


def _is_labelled(part: str) -> bool:
    m = _LABEL.match(part)
    return bool(m) and len(m.group(1).split()) <= 7


def note_parts(note) -> list[str]:
    """The parts of a claim's note: split at ``; `` where a labelled part (``m1_front placed:
    ...``) begins; other semicolons stay inside their part."""
    parts = []
    for p in (p.strip() for p in re.split(r";\s+", str(note or ""))):
        if not p:
            continue
        if parts and not _is_labelled(p):
            parts[-1] += "; " + p
        else:
            parts.append(p)
    return parts


def _group_labelled(parts: list[str], case_names: set) -> tuple[list, list]:
    """Split parts into groups of ``"<case> ...: text"`` with the same text up to numbers, and
    the other parts."""
    groups: dict = {}
    other = []
    for p in parts:
        m = re.match(r"^(\S+(?: \S+)?): (.+)$", p)
        if m and m.group(1).split(" ")[0] in case_names:
            key = _NUMBER.sub("#", m.group(2))
            groups.setdefault(key, []).append((m.group(1), m.group(2)))
        else:
            other.append(p)
    return list(groups.values()), other


def _merge_numbers(texts: list[str]) -> str:
    """One text for several that differ only in their numbers: a number that varies becomes
    its range ``lo...hi``."""
    columns = [_NUMBER.findall(t) for t in texts]
    pieces = _NUMBER.split(texts[0])
    out = [pieces[0]]
    for i, piece in enumerate(pieces[1:]):
        values = [c[i] for c in columns]
        if len({float(v) for v in values}) == 1:
            out.append(values[0])
        else:
            lo = min(values, key=float)
            hi = max(values, key=float)
            out.append(f"{lo}\u2026{hi}")
        out.append(piece)
    return "".join(out)


def _join_names(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _drop_repeats(text: str) -> str:
    """Drop a clause (between ``.`` or ``;``) that repeats an earlier one word for word."""
    pieces = re.split(r"(?<=[.;])\s+", text)
    seen, kept = set(), []
    for piece in pieces:
        key = piece.rstrip(".;").strip().lower()
        if key in seen:
            if kept and piece.endswith(".") and kept[-1].endswith(";"):
                kept[-1] = kept[-1][:-1] + "."
            continue
        seen.add(key)
        kept.append(piece)
    return " ".join(kept)


def claim_reading(claim: dict, entry: dict | None = None, limit: int = 700) -> str:
    """The claim's note as one short paragraph: per-case explanations that say the same thing
    are merged (``9 cases (a, b, ...): ...``), and a long note is cut at a sentence."""
    parts = note_parts(claim.get("note"))
    if not parts:
        return ""
    cases = set((entry or {}).get("cases") or {})
    groups, other = _group_labelled(parts, cases)
    sentences = []  # (text, may be capitalised)
    for g in sorted(groups, key=len, reverse=True):
        text = _merge_numbers([t for _, t in g])
        names = [n for n, _ in g]
        if len(g) > 3:
            head = f"{len(g)} cases ({names[0]}, {names[1]}, \u2026)"
        else:
            head = _join_names(names)
        sentences.append((f"{head}: {text}.", len(g) > 3))
    sentences += [(p.rstrip(".") + ".", True) for p in other]
    text = " ".join(s[:1].upper() + s[1:] if cap else s for s, cap in sentences)
    text = pretty(_drop_repeats(re.sub(r"\s+", " ", text).replace(".. ", ". ").strip()))
    if len(text) > limit:
        kept = ""
        for s in re.split(r"(?<=[.!?])\s+(?=[A-Z])", text):
            if len(kept) + len(s) > limit and kept:
                break
            kept = f"{kept} {s}".strip()
        text = _shorten(kept, limit) + " (The full note is under the details.)"
    return text


def claim_figure_stems(claim: dict, entry: dict | None, stems: list[str]) -> list[str]:
    """The figures of a claim among ``stems``: those its text names ("Fig. 22"), else the
    experiment's paper figure, else its first figure."""
    text = " ".join(str(claim.get(k, "")) for k in ("claim", "paper"))
    named = [int(n) for n in re.findall(r"Fig\.\s*(\d+)", text)]
    if not named and entry and entry.get("paper_figure") is not None:
        named = [int(n) for n in re.findall(r"\d+", str(entry["paper_figure"]))[:1]]
    by_number = {}
    for s in stems:
        m = re.match(r"fig(\d+)_", s)
        if m:
            by_number.setdefault(int(m.group(1)), s)
    found = [by_number[n] for n in named if n in by_number]
    return found or stems[:1]


# --- experiments ------------------------------------------------------------------------------


def experiment_title(name: str, entry: dict) -> str:
    """``E1: load steps (Caballero et al. 2004, Fig. 21)``."""
    short = entry.get("experiment") or name
    words = re.sub(r"^e\d+_", "", str(name)).replace("_", " ")
    title = f"{short}: {words}" if short != name else str(name)
    fig = entry.get("paper_figure")
    if fig not in (None, ""):
        fig = f"Fig. {fig}" if str(fig)[:1].isdigit() else str(fig)
        title += f" (Caballero et al. 2004, {fig})"
    return title


def _signed(value, decimals: int = 4) -> str:
    """A ZMP offset with its sign and fixed decimals, ``+0.0025``."""
    x = _num(value)
    return DASH if x is None or math.isnan(x) else f"{x:+.{decimals}f}"


def _cases_table(entry: dict) -> Table | None:
    rows, periodic = [], any(is_periodic_event(ev) for _, ev, _ in _events(entry))
    extra_limit = extra_outside = False
    data = list(_closed_open(entry))
    for _, closed, _ in data:
        extra_limit |= bool(_num((closed.get("trunk_set_point") or {}).get("time_at_limit_s")))
        extra_outside |= bool(_num(closed.get("time_outside_support_s")))
    if not data:
        return None
    cols = ["case", "description", "margin closed [norm.]", "margin open [norm.]"]
    if periodic:
        cols += ["amplitude closed / open [norm.]", "mean closed / open [norm.]"]
    if extra_limit:
        cols.append("trunk set point at its limit [s]")
    if extra_outside:
        cols.append("ZMP outside the support [s]")
    for name, closed, opened in data:
        o = opened or {}
        desc = (entry.get("cases") or {}).get(name, {}).get("description", "")
        row = [name, pretty(desc), fmt(closed.get("margin")), fmt(o.get("margin"))]
        if periodic:
            row += [
                f"{fmt(closed.get('amplitude'))} / {fmt(o.get('amplitude'))}",
                f"{_signed(closed.get('mean_deviation'))} / {_signed(o.get('mean_deviation'))}",
            ]
        if extra_limit:
            row.append(fmt((closed.get("trunk_set_point") or {}).get("time_at_limit_s")))
        if extra_outside:
            row.append(fmt(closed.get("time_outside_support_s")))
        rows.append(row)
    return Table(
        "Cases",
        cols,
        rows,
        numeric=set(range(2, len(cols))),
        note="margin: the largest |ZMP - reference| in the analysis window; ZMP "
        "normalised, \u00b11 is the foot edge.",
    )


def _events_table(entry: dict) -> Table | None:
    events = list(_events(entry))
    if not events:
        return None
    steps = any(not is_periodic_event(ev) for _, ev, _ in events)
    cols = ["case", "event", "at [s]"]
    if steps:
        cols += ["settling [s]", "band [norm.]"]
    cols += ["peak closed [norm.]", "peak open [norm.]"]
    rows = []
    for name, ev, op in events:
        row = [name, pretty(ev.get("label") or label(ev.get("kind", ""))), fmt(ev.get("time_s"))]
        if steps:
            if is_periodic_event(ev):
                row += [DASH, DASH]
            else:
                t = ev.get("settling_time_s")
                row += [
                    fmt(t) if _num(t) is not None else NOT_REACHED,
                    "\u00b1" + fmt(ev.get("band"), 2),
                ]
        row += [fmt(ev.get("peak_excursion")), fmt((op or {}).get("peak_excursion"))]
        rows.append(row)
    note = (
        "settling: time after the event until the ZMP stays inside the band about its final level."
        if steps
        else "Sinusoidal disturbances: no settling time."
    )
    return Table("Events", cols, rows, note=note, numeric=set(range(2, len(cols))))


def _sliding_table(entry: dict) -> Table | None:
    rows, s_a = [], None
    for name, closed, _ in _closed_open(entry):
        sliding = closed.get("sliding") or {}
        s_a = s_a or sliding.get("s_a")
        for joint, s in sliding.items():
            if not isinstance(s, dict):
                continue
            frac = _num(s.get("fraction_outside"))
            longest = _num(s.get("longest_exit_s"))
            rows.append(
                [
                    name,
                    joint,
                    fmt_percent(None if frac is None else 1.0 - frac),
                    fmt(s.get("exits")),
                    DASH if longest is None else fmt(1000 * longest, 2),
                    fmt(s.get("max_abs_phi")),
                ]
            )
    if not rows:
        return None
    if isinstance(s_a, (list, tuple)) and len({str(v) for v in s_a}) == 1:
        s_a = s_a[0]  # the same band for both joints
    band = f" (band |phi| \u2264 s_a = {fmt(s_a)} motor rad/s)" if s_a is not None else ""
    return Table(
        "Sliding-mode inner loop" + band,
        [
            "case",
            "joint",
            "inside the band [%]",
            "exits",
            "longest exit [ms]",
            "max |phi| [motor rad/s]",
        ],
        rows,
        numeric={2, 3, 4, 5},
        note="Closed loop, after the first 0.5 s (Caballero et al. 2004, Fig. 22).",
    )


_REGULATORS = {0: "centre (C_red_C)", 1: "end (C_red_E)"}


def _jump_ratio(jumps: dict, kind: str, t) -> str:
    """Set-point step / typical step of the jump of ``kind`` at time ``t``."""
    hit = [j for j in jumps.get(kind) or [] if _num(j.get("time_s")) == t]
    return fmt(hit[0].get("ratio"), 2) if hit else DASH


def _switching_table(entry: dict) -> Table | None:
    rows = []
    for name, closed, _ in _closed_open(entry):
        jumps = closed.get("set_point_jumps") or {}
        for sw in closed.get("switching") or []:
            t = _num(sw.get("time_s"))
            rows.append(
                [
                    name,
                    fmt(t),
                    f"{_REGULATORS.get(sw.get('from'), sw.get('from'))} "
                    f"\u2192 {_REGULATORS.get(sw.get('to'), sw.get('to'))}",
                    _jump_ratio(jumps, "position", t),
                    _jump_ratio(jumps, "speed", t),
                ]
            )
    if not rows:
        return None
    return Table(
        "Regulator switches",
        [
            "case",
            "at [s]",
            "regulator",
            "position set-point step / typical [-]",
            "speed set-point step / typical [-]",
        ],
        rows,
        numeric={1, 3, 4},
        note="A ratio near 1: the set point moves at the switch as it does nearby; "
        "a large ratio is a jump.",
    )


def experiment_tables(entry: dict) -> list[Table]:
    """Per-case sub-tables of one experiment: cases, events, sliding band, switches (those with
    data)."""
    if not isinstance(entry, dict):
        return []
    tables = [
        _cases_table(entry),
        _events_table(entry),
        _sliding_table(entry),
        _switching_table(entry),
    ]
    return [t for t in tables if t is not None]
