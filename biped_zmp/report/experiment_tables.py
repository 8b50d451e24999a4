"""Per-experiment sub-tables of the report, from the typed summaries
(:class:`biped_zmp.experiments.results.ExperimentSummary`): cases, events (settling times
with their bands, none for a periodic disturbance), the sliding band, the limits hit and the
regulator switches."""

from __future__ import annotations

from biped_zmp.experiments.results import ExperimentSummary, from_json
from biped_zmp.report.report_tables import DASH, NOT_REACHED, Table, fmt, fmt_percent, pretty

__all__ = ["as_summary", "experiment_title", "experiment_tables"]


def as_summary(entry) -> ExperimentSummary:
    """``entry`` typed (a metrics.json dict is read by the one reader)."""
    if isinstance(entry, ExperimentSummary):
        return entry
    return from_json(ExperimentSummary, entry or {})


def experiment_title(name: str, entry) -> str:
    """The experiment's title from its own configuration (written by the run), else its name
    and paper figure."""
    e = as_summary(entry)
    if e.title:
        return e.title
    head, _, rest = str(name).partition("_")
    words = rest.replace("_", " ") if head[1:].isdigit() and rest else str(name)
    title = f"{e.experiment}: {words}" if e.experiment else str(name)
    if e.paper_figure not in (None, ""):
        title += f" (Caballero et al. 2004, Fig. {e.paper_figure})"
    return title


def _signed(value, decimals: int = 4) -> str:
    return DASH if value is None else f"{value:+.{decimals}f}"


def _cases_table(e: ExperimentSummary) -> Table | None:
    data = [
        (n, c, c.loops["closed"], c.loops.get("open"))
        for n, c in e.cases.items()
        if "closed" in c.loops
    ]
    if not data:
        return None
    periodic = any(cl.periodic for _, _, cl, _ in data)
    cols = ["case", "description", "margin closed [norm.]", "margin open [norm.]"]
    if periodic:
        cols += ["amplitude closed / open [norm.]", "mean closed / open [norm.]"]
    cols += ["limits hit (closed loop)"]
    rows = []
    for name, cm, closed, opened in data:
        text = f"{cm.description} Applied: {cm.applied}." if cm.applied else cm.description
        row = [
            name,
            pretty(text),
            fmt(closed.margin),
            fmt(opened.margin if opened else None),
        ]
        if periodic:
            row += [
                f"{fmt(closed.amplitude)} / {fmt(opened.amplitude if opened else None)}",
                f"{_signed(closed.mean_deviation)} / "
                f"{_signed(opened.mean_deviation if opened else None)}",
            ]
        row.append("; ".join(closed.limits.named()) or DASH)
        rows.append(row)
    return Table(
        "Cases",
        cols,
        rows,
        numeric=set(range(2, len(cols) - 1)),
        note="margin: the largest |ZMP - reference| in the analysis window; ZMP normalised, "
        "\u00b11 is the foot edge. Limits: the fraction of the analysis window at the trunk's "
        "travel or speed limit or an amplifier at its voltage rail, and tipping.",
    )


def _events_table(e: ExperimentSummary) -> Table | None:
    events = []
    for name, cm in e.cases.items():
        closed, opened = cm.loops.get("closed"), cm.loops.get("open")
        if closed is None:
            continue
        for k, ev in enumerate(closed.events):
            op = opened.events[k] if opened is not None and k < len(opened.events) else None
            events.append((name, ev, op))
    if not events:
        return None
    steps = any(not ev.periodic for _, ev, _ in events)
    cols = ["case", "event", "at [s]"]
    if steps:
        cols += ["settling [s]", "band [norm.]"]
    cols += ["peak closed [norm.]", "peak open [norm.]"]
    rows = []
    for name, ev, op in events:
        row = [name, pretty(ev.label or ev.kind), fmt(ev.time_s)]
        if steps:
            if ev.periodic:
                row += [DASH, DASH]
            else:
                t = ev.settling_from_down_s if ev.settled_from_s is not None else ev.settling_time_s
                row += [fmt(t) if t is not None else NOT_REACHED, "\u00b1" + fmt(ev.band, 2)]
        row += [fmt(ev.peak_excursion), fmt(op.peak_excursion if op else None)]
        rows.append(row)
    note = (
        "settling: time after the event (after a placed mass is fully down) until the ZMP, "
        "averaged over a centred 0.5 s window, stays inside the band about the reference. Periodic "
        "disturbances have no settling time."
        if steps
        else "Periodic disturbances: no settling time."
    )
    return Table("Events", cols, rows, note=note, numeric=set(range(2, len(cols))))


def _sliding_table(e: ExperimentSummary) -> Table | None:
    rows, s_a = [], None
    for name, cm in e.cases.items():
        closed = cm.loops.get("closed")
        if closed is None:
            continue
        s_a = s_a or closed.sliding.s_a
        for joint, s in closed.sliding.joints().items():
            rows.append(
                [
                    name,
                    joint,
                    fmt_percent(1.0 - s.fraction_outside),
                    fmt(s.exits),
                    fmt(1000 * s.longest_exit_s, 2),
                    fmt(s.max_abs_phi),
                    fmt_percent(s.fraction_at_voltage_limit, 0),
                ]
            )
    if not rows:
        return None
    band = ""
    if s_a:
        band = (
            f" (band |phi| \u2264 s_a = {'/'.join(fmt(v) for v in sorted(set(s_a)))} motor rad/s)"
        )
    return Table(
        "Sliding-mode inner loop" + band,
        [
            "case",
            "joint",
            "inside the band [%]",
            "exits",
            "longest exit [ms]",
            "max |phi| [motor rad/s]",
            "amplifier at its rail [%]",
        ],
        rows,
        numeric={2, 3, 4, 5, 6},
        note="Closed loop, after the first 0.5 s (Caballero et al. 2004, Fig. 22).",
    )


_REGULATORS = {0: "centre (C_red_C)", 1: "end (C_red_E)"}


def _switching_table(e: ExperimentSummary) -> Table | None:
    rows = []
    for name, cm in e.cases.items():
        closed = cm.loops.get("closed")
        if closed is None:
            continue
        jp = closed.set_point_jumps
        for k, sw in enumerate(closed.switching):
            pos = jp.position[k] if k < len(jp.position) else None
            spd = jp.speed[k] if k < len(jp.speed) else None
            rows.append(
                [
                    name,
                    fmt(sw.time_s),
                    f"{_REGULATORS.get(sw.from_, sw.from_)} \u2192 {_REGULATORS.get(sw.to, sw.to)}",
                    fmt(pos.ratio, 2) if pos else DASH,
                    fmt(spd.ratio, 2) if spd else DASH,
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
        note="A ratio near 1: the set point moves at the switch as it does nearby; a large "
        "ratio is a jump.",
    )


def experiment_tables(entry) -> list[Table]:
    """Per-case sub-tables of one experiment (those with data)."""
    e = as_summary(entry)
    tables = [_cases_table(e), _events_table(e), _sliding_table(e), _switching_table(e)]
    return [t for t in tables if t is not None]
