"""The report's frequency-domain, small-gain, reduction, campaign and timing tables
(Caballero et al. 2004, sec. 7), as named quantities with units; rendered by both writers like
the claim tables of :mod:`biped_zmp.report.claim_tables`.
"""

from __future__ import annotations

import re

from biped_zmp.report.experiment_tables import as_summary
from biped_zmp.report.report_tables import (
    DASH,
    Table,
    _eq,
    _num,
    controller_name,
    fmt,
    fmt_percent,
    fmt_roots,
    label,
    pretty,
)

__all__ = [
    "calibration_table",
    "loop_margin_table",
    "identification_table",
    "nominal_fit_table",
    "cover_table",
    "nyquist_table",
    "nyquist_text",
    "small_gain_table",
    "design_table",
    "reduction_table",
    "campaign_text",
    "campaign_table",
    "campaign_small_gain_text",
    "timing_table",
]


# --- frequency domain (sec. 7) ----------------------------------------------------------------

_AT = {
    "max_deviation_over_weight": "at_rad_s",
    "max_gain_difference_dB_0p1_10": "gain_difference_at_rad_s",
    "max_phase_difference_deg_0p1_10": "phase_difference_at_rad_s",
    "families_max_deviation_over_eq10": "families_max_deviation_over_eq10_at_rad_s",
}


def _quantity_rows(d: dict, keys=None) -> list:
    at_keys = set(_AT.values())
    rows = []
    for k in keys or d:
        if k not in d or k in at_keys:
            continue
        v = d[k]
        if isinstance(v, (dict, list)) and not (
            isinstance(v, list) and len(v) <= 4 and all(_num(x) is not None for x in v)
        ):
            continue
        at = d.get(_AT.get(k, ""), None)
        rows.append([label(k), fmt(v), fmt(at) if at is not None else DASH])
    return rows


def calibration_table(freq: dict) -> Table | None:
    """The linearized prototype at the centre against eq. 9 and the eq. 10 band."""
    calib = ((freq or {}).get("linearize") or {}).get("calibration") or {}
    rows = _quantity_rows(calib)
    if not rows:
        return None
    return Table(
        "Calibration of the linearized prototype against eq. 9 (Caballero et al. 2004, sec. 7.1)",
        ["quantity", "value", "at [rad/s]"],
        rows,
        numeric={1, 2},
        anchor="calibration",
    )


def loop_margin_table(freq: dict) -> Table | None:
    """Gain and phase margins of the linearized loop with eq. 16."""
    loop = ((freq or {}).get("linearize") or {}).get("loop") or {}
    parts = {k: v for k, v in loop.items() if isinstance(v, dict)}
    if not parts:
        return None
    keys = []
    for v in parts.values():
        keys += [k for k in v if k not in keys and not isinstance(v[k], (dict, list))]
    cols = ["quantity"] + [label(k) for k in parts]
    rows = []
    for k in keys:
        if k == "sample_period_s":  # 0.9 ms reads better than 0.000900 s
            rows.append(
                ["sample period [ms]"]
                + [fmt(None if _num(v.get(k)) is None else 1000 * v[k]) for v in parts.values()]
            )
        else:
            rows.append([label(k)] + [fmt(v.get(k)) for v in parts.values()])
    return Table(
        f"Loop margins, linearized prototype with {controller_name(loop.get('controller'))}"
        if loop.get("controller")
        else "Loop margins",
        cols,
        rows,
        numeric=set(range(1, len(cols))),
    )


def identification_table(freq: dict) -> Table | None:
    """The identification in numbers: families against eq. 10, fit quality."""
    ident = (freq or {}).get("identify") or {}
    keys = [
        "families_bounded_by_eq10",
        "families_max_deviation_over_eq10",
        "rhp_zero_rad_s",
        "rhp_zero_relative_to_eq9",
        "nominal_fit_rigid_rms_relative_error",
        "nominal_fit_points_used",
        "min_fundamental_fraction",
        "max_residual_fraction",
    ]
    rows = _quantity_rows(ident, [k for k in keys if k in ident])
    if not rows:
        return None
    return Table(
        "Identification (Caballero et al. 2004, sec. 7.1, Figs. 13-14)",
        ["quantity", "value", "at [rad/s]"],
        rows,
        numeric={1, 2},
    )


def nominal_fit_table(freq: dict) -> Table | None:
    """The identified nominal model's coefficients against eq. 9."""
    fit = ((freq or {}).get("identify") or {}).get("nominal_fit") or {}
    rows = []
    for k, v in fit.items():
        if not isinstance(v, dict) or _num(v.get("fit")) is None or _num(v.get("eq9")) is None:
            continue
        rel = v.get("relative_difference")
        if rel is None and float(v["eq9"]):
            rel = float(v["fit"]) / float(v["eq9"]) - 1.0
        name = label(k) + (" (kept from eq. 9)" if v.get("source") == "eq9" else "")
        rows.append([name, fmt(v["fit"], 4), fmt(v["eq9"], 4), fmt_percent(rel, signed=True)])
    if not rows:
        return None
    return Table(
        "Identified nominal model against eq. 9, G_P = (c3 s^2 - c0) / (s^4 + a3 s^3 + "
        "a2 s^2 + a1 s + a0)",
        ["coefficient", "identified", "eq. 9", "difference"],
        rows,
        numeric={1, 2, 3},
        anchor="coefficients",
    )


def cover_table(freq: dict) -> Table | None:
    """The fitted uncertainty cover against eq. 10."""
    cover = ((freq or {}).get("identify") or {}).get("cover_relative_to_eq9") or {}
    info, cmp_ = cover.get("info") or {}, cover.get("compare_eq10") or {}
    if not (info or cmp_):
        return None
    rows = []
    if "cover_dc_gain" in cmp_ or "other_dc_gain" in cmp_:
        rows.append(
            [
                "|W_G| at low frequency [-]",
                fmt(cmp_.get("cover_dc_gain")),
                fmt(cmp_.get("other_dc_gain")),
            ]
        )
    if "cover_hf_gain" in cmp_ or "other_hf_gain" in cmp_:
        rows.append(
            [
                "|W_G| at high frequency [-]",
                fmt(cmp_.get("cover_hf_gain")),
                fmt(cmp_.get("other_hf_gain")),
            ]
        )
    if "cover_min_ratio_to_data" in cmp_ or "other_min_ratio_to_data" in cmp_:
        rows.append(
            [
                "smallest |W_G| / |G/G_P - 1| over the data [-]",
                fmt(cmp_.get("cover_min_ratio_to_data"), 4),
                fmt(cmp_.get("other_min_ratio_to_data")),
            ]
        )
    if "order" in info:
        rows.append(["order", fmt(info["order"]), "4"])
    if "stable" in info or "minimum_phase" in info:
        rows.append(
            [
                "stable and minimum phase",
                fmt(bool(info.get("stable")) and bool(info.get("minimum_phase"))),
                "yes",
            ]
        )
    return Table(
        "Uncertainty cover against eq. 10 (Caballero et al. 2004, Fig. 15)",
        ["quantity", "fitted cover", "eq. 10"],
        rows,
        numeric={1, 2},
        anchor="cover",
        note="A cover bounds every identified family's relative deviation from eq. 9; "
        "a ratio of 1 is a cover that touches the data.",
    )


def nyquist_table(freq: dict) -> Table | None:
    """Distance of the loop to -1 for each controller and identified family (Fig. 19)."""
    members = ((freq or {}).get("nyquist") or {}).get("members") or {}
    rows = []
    for ctrl, fams in members.items():
        for fam, d in (fams or {}).items():
            if isinstance(d, dict):
                rows.append(
                    [
                        controller_name(ctrl),
                        pretty(fam),
                        fmt(d.get("min_distance_to_minus_one")),
                        fmt(d.get("at_rad_s")),
                        fmt(d.get("small_gain_index")),
                        fmt(d.get("index_at_rad_s")),
                    ]
                )
    if not rows:
        return None
    return Table(
        "Loop of each identified family (Caballero et al. 2004, Fig. 19)",
        [
            "controller",
            "family",
            "min |1 + L| [-]",
            "at [rad/s]",
            "small-gain index [-]",
            "at [rad/s]",
        ],
        rows,
        numeric={2, 3, 4, 5},
    )


def nyquist_text(freq: dict) -> str:
    """Eq. 15 against eq. 16 in one sentence."""
    d = ((freq or {}).get("nyquist") or {}).get("eq15_vs_eq16_0p1_100") or {}
    if not d:
        return ""
    return (
        f"Eq. 16 against eq. 15 between 0.1 and 100 rad/s: at most "
        f"{fmt(d.get('max_gain_difference_dB'), 2)} dB and "
        f"{fmt(d.get('max_phase_difference_deg'), 2)} deg apart (median relative difference "
        f"{fmt_percent(d.get('median_relative_difference'))})."
    )


def _plant_weight(g: dict) -> tuple[str, str]:
    plant, weight = str(g.get("plant", "")), str(g.get("weight", ""))
    if " / " in plant and (weight == plant or not weight):
        plant, weight = plant.split(" / ", 1)
    weight = re.sub(r"^W_G\s*", "", weight)
    weight = {"cover": "fitted cover", "eq10": "eq. 10"}.get(weight, weight)
    plant = {"identified nominal": "identified nominal"}.get(plant, plant)
    return _eq(plant) or DASH, _eq(weight) or DASH


def small_gain_table(freq: dict) -> Table | None:
    """Robust stability by the small-gain test ``||W_G T||_inf < 1`` for each controller,
    nominal plant and weight."""
    gains = ((freq or {}).get("synthesize") or {}).get("small_gain") or []
    rows = []
    for g in gains:
        if not isinstance(g, dict):
            continue
        plant, weight = _plant_weight(g)
        passes = g.get("passes")
        rows.append(
            [
                controller_name(g.get("controller")),
                plant,
                weight,
                fmt(g.get("peak")),
                fmt(g.get("peak_frequency_rad_s")),
                DASH if passes is None else ("pass" if passes else "fail"),
            ]
        )
    if not rows:
        return None
    return Table(
        "Small-gain test ||W_G T||_inf < 1 (robust stability)",
        ["controller", "nominal plant", "weight W_G", "||W_G T||_inf [-]", "at [rad/s]", "test"],
        rows,
        numeric={3, 4},
        anchor="small-gain-table",
        note="The test is sufficient, not necessary: a failed test does not mean an "
        "unstable member.",
    )


def design_table(freq: dict) -> Table | None:
    """The synthesis of our controller (eq. 14) and its reduction."""
    design = ((freq or {}).get("synthesize") or {}).get("design") or {}
    keys = [
        k
        for k in (
            "gamma_optimal",
            "gamma",
            "full_order",
            "full_cost",
            "reduced_order",
            "reduced_cost",
            "reduced_stable",
            "bst_error_bound",
        )
        if k in design
    ]
    if not keys:
        return None
    rows = [[label(k), fmt(design[k])] for k in keys]
    return Table(
        "Our mixed-sensitivity synthesis (Caballero et al. 2004, sec. 7.2, eq. 14)",
        ["quantity", "value"],
        rows,
        numeric={1},
    )


# --- reduction (sec. 7.2.4) -------------------------------------------------------------------

_REDUCTION_COLUMNS = {
    "eq15": "eq. 15, reduced here",
    "ours": "ours, reduced",
    "eq16": "eq. 16, printed",
}
_REDUCTION_ROWS = (
    ("hankel_singular_values",),
    ("error_bound",),
    ("reduced_poles", "poles"),
    ("reduced_zeros", "zeros"),
    ("max_db_gap_to_full_0.1_30", "max_db_gap_to_eq15_0.1_30"),
    ("max_db_gap_to_eq16_0.1_30",),
)


def reduction_table(metrics: dict) -> Table | None:
    """Stochastic balanced truncation of eq. 15 and of ours, against the printed eq. 16."""
    red = (metrics or {}).get("reduction") or {}
    rows_in = {k: v for k, v in (red.get("rows") or {}).items() if isinstance(v, dict)}
    if not rows_in:
        return None
    names = list(rows_in)
    quantities = [q for q in _REDUCTION_ROWS if any(k in rows_in[n] for n in names for k in q)]
    known = {k for q in _REDUCTION_ROWS for k in q}
    for n in names:
        quantities += [(k,) for k in rows_in[n] if k not in known and (k,) not in quantities]
    rows = []
    for q in quantities:
        cells = []
        for n in names:
            key = next((k for k in q if k in rows_in[n]), None)
            v = rows_in[n].get(key) if key else None
            if key and ("poles" in key or "zeros" in key):
                cells.append(fmt_roots(v))
            else:
                cells.append(fmt(v))
        rows.append([label(q[0])] + cells)
    cols = ["quantity"] + [_REDUCTION_COLUMNS.get(n, controller_name(n)) for n in names]
    return Table(
        "Stochastic balanced truncation of eq. 15 and of ours to sixth order, against "
        "the printed eq. 16",
        cols,
        rows,
        anchor="reduction-table",
        note="Poles and zeros in rad/s; eq. 16's full controller is eq. 15.",
    )


# --- campaign ---------------------------------------------------------------------------------


def _range_text(key: str, value) -> str:
    x = _num(value)
    name = label(key)
    if x is None:
        return f"{name} {fmt(value)}"
    if key.endswith("_rel"):
        return f"{name} \u00b1{100 * x:.3g}\u00a0%"
    if key == "force_noise_max_N":
        return "no force-sensor noise" if x == 0 else f"{name} {x:.3g} N"
    if key.endswith("_rad"):
        return f"{name} {1000 * x:.3g} mrad"
    if key.endswith("_m"):
        return f"{name} \u00b1{1000 * x:.3g} mm"
    return f"{name} {x:.3g}"


def campaign_text(metrics: dict) -> str:
    """What the campaign sampled, in one sentence."""
    camp = (metrics or {}).get("campaign") or {}
    spec = camp.get("spec") or {}
    if not spec:
        return ""
    n, seed = spec.get("n_samples"), spec.get("seed")
    ranges = ", ".join(_range_text(k, v) for k, v in (spec.get("ranges") or {}).items())
    scen = ", ".join(str(s) for s in spec.get("scenarios") or [])
    text = f"{fmt(n)} prototypes sampled (seed {fmt(seed)})"
    if ranges:
        text += f": {ranges}"
    if scen:
        text += f"; each runs {scen} in closed loop"
    return text + "."


def _scenario_periodic(metrics: dict, scenario: dict, name: str) -> bool:
    lab = str(scenario.get("label") or name)
    exp_name, _, case = lab.partition(":")
    entry = ((metrics or {}).get("experiments") or {}).get(exp_name)
    if entry:
        e = as_summary(entry)
        events = [
            ev
            for c, cm in e.cases.items()
            if not case or c == case
            for ev in (cm.loops["closed"].events if "closed" in cm.loops else ())
        ]
        if events:
            return all(ev.periodic for ev in events)
    return bool(re.search(r"sinus|sine", lab))


def _quantiles(d, keys, digits=3) -> str:
    d = d or {}
    if not any(_num(d.get(k)) is not None for k in keys):
        return DASH
    return " / ".join(fmt(d.get(k), digits) for k in keys)


def campaign_table(metrics: dict) -> Table | None:
    """One row per scenario: runs, stable fraction, falls, settling and margin quantiles."""
    scenarios = ((metrics or {}).get("campaign") or {}).get("scenarios") or {}
    rows, any_periodic = [], False
    for name, c in scenarios.items():
        if not isinstance(c, dict):
            continue
        periodic = _scenario_periodic(metrics, c, name)
        any_periodic |= periodic
        lab = str(c.get("label") or "").replace(":", ", ")
        rows.append(
            [
                str(name),
                lab or DASH,
                fmt(c.get("n_runs")),
                fmt_percent(c.get("fraction_stable")),
                fmt(c.get("falls")),
                fmt(c.get("numerical_failures")),
                DASH
                if periodic
                else _quantiles(c.get("settling_time_s"), ("p05", "median", "p95")),
                _quantiles(c.get("margin"), ("median", "p95", "max")),
            ]
        )
    if not rows:
        return None
    note = "Margin: the largest |ZMP - reference| [norm.] of each run."
    if any_periodic:
        note += " A sinusoidal scenario has no settling time."
    return Table(
        "Campaign results",
        [
            "scenario",
            "case",
            "runs",
            "stable",
            "falls",
            "numerical failures",
            "settling p05 / median / p95 [s]",
            "margin median / p95 / max [norm.]",
        ],
        rows,
        numeric={2, 3, 4, 5, 6, 7},
        note=note,
        anchor="campaign-table",
    )


def campaign_small_gain_text(metrics: dict) -> str:
    """The small-gain prediction for the campaign, in one sentence."""
    sg = ((metrics or {}).get("campaign") or {}).get("small_gain") or {}
    test = sg.get("test") or {}
    if not test:
        return ""
    passes = test.get("passes")
    text = (
        f"Small-gain prediction ({controller_name(test.get('controller'))} on "
        f"{_eq(test.get('plant', 'eq9'))}, weight {_eq(test.get('weight', 'eq10'))}): "
        f"||W_G T||_inf = {fmt(test.get('peak'))} at {fmt(test.get('peak_frequency_rad_s'))} "
        f"rad/s, the test {'passes' if passes else 'fails'}"
    )
    if sg.get("fraction_index_below_1") is not None:
        text += (
            f"; the per-sample index is below 1 for "
            f"{fmt_percent(sg.get('fraction_index_below_1'))} of the samples"
        )
    return text + ". The condition is only sufficient: compare the stable fraction above."


def timing_table(metrics: dict) -> Table | None:
    """Wall time of each step of the reproduction."""
    timing = (metrics or {}).get("timing_s") or {}
    rows = [[str(k), fmt(v, 3)] for k, v in timing.items() if _num(v) is not None]
    if not rows:
        return None
    return Table("Wall time", ["step", "wall [s]"], rows, numeric={1})
