"""The report's authority and calibration tables (Caballero et al. 2004, secs. 7-10): the
trunk's static reach over the ZMP, and the claims under each named calibration of the
prototype, rendered by both writers like the other tables.
"""

from __future__ import annotations

from biped_zmp.report.report_tables import DASH, Table, fmt

__all__ = ["authority_table", "authority_text", "calibrations_table", "calibrations_text"]

_SIDES = (("toward_heel", "toward the heel"), ("toward_toes", "toward the toes"))
_AUTHORITY_ROWS = (
    ("static_reach_by_side", "static reach at the end stops (exact SMART map)"),
    ("set_point_reach_by_side", "static reach at the set point's limits"),
    ("linear_estimate_by_side", "linear estimate |G_P(0)| x motor travel"),
    ("eq9_bound_by_side", "the nominal plant's (k x eq. 9) DC gain on the exact SMART map"),
    ("uncertainty_bound_by_side", "any plant inside eq. 10's set: x (1 + |W_G(0)|)"),
)


def authority_table(metrics: dict) -> Table | None:
    """How far the trunk can move the static ZMP, each side (normalised ZMP units)."""
    a = (metrics or {}).get("authority")
    if not isinstance(a, dict):
        return None
    rows = []
    for key, text in _AUTHORITY_ROWS:
        d = a.get(key) or {}
        rows.append([text] + [fmt(d.get(side)) for side, _ in _SIDES])
    return Table(
        f"The trunk's static authority over the ZMP ({a.get('calibration', DASH)} calibration)",
        ["quantity"] + [label for _, label in _SIDES],
        rows,
        anchor="authority-table",
        note=(
            f"authority.static_reach_zmp = {fmt(a.get('static_reach_zmp'))} (the smaller side). "
            f"|W_G(0)| = {fmt(a.get('w_g_dc'))} (eq. 10). A claim whose number needs more than "
            "the last row is infeasible for every plant consistent with eq. 9 and eq. 10."
        ),
        numeric={1, 2},
    )


def authority_text(metrics: dict) -> str:
    a = (metrics or {}).get("authority")
    if not isinstance(a, dict):
        return ""
    return (
        "The trunk's whole travel moves the static ZMP by at most "
        f"{fmt(a.get('static_reach_zmp'))} (the smaller side, on the exact SMART map): the "
        "SMART gain falls toward the end stops, so the linear estimate overstates it."
    )


def calibrations_table(metrics: dict) -> Table | None:
    """Each claim's verdict under each calibration (the default first)."""
    cal = (metrics or {}).get("calibrations")
    if not isinstance(cal, dict) or not cal:
        return None
    names = sorted(cal, key=lambda n: (not cal[n].get("default"), n))
    ids = []
    for n in names:
        for c in cal[n].get("claims") or []:
            if c.get("id") not in ids:
                ids.append(c.get("id"))
    verdicts = {
        n: {c.get("id"): c.get("verdict") for c in cal[n].get("claims") or []} for n in names
    }
    rows = [[cid] + [verdicts[n].get(cid) or DASH for n in names] for cid in ids]
    rows.append(
        ["ankle:trunk static ZMP gain ratio"]
        + [fmt((cal[n].get("static_gains") or {}).get("ankle_over_trunk")) for n in names]
    )
    rows.append(
        ["static reach (authority.static_reach_zmp)"]
        + [fmt((cal[n].get("authority") or {}).get("static_reach_zmp")) for n in names]
    )
    rows.append(
        ["eq. 10 bound on its own plant, smaller side (authority.uncertainty_bound_by_side)"]
        + [
            _smaller((cal[n].get("authority") or {}).get("uncertainty_bound_by_side"))
            for n in names
        ]
    )
    cols = ["claim"] + [
        f"{n} (default, {cal[n].get('backend', 'drake')})"
        if cal[n].get("default")
        else f"{n} (SENSITIVITY, k = {fmt(cal[n].get('gain_factor_k'))}, "
        f"{cal[n].get('backend', 'drake')})"
        if cal[n].get("sensitivity")
        else f"{n} ({cal[n].get('backend', 'drake')})"
        for n in names
    ]
    return Table(
        "The claims under each calibration of the prototype",
        cols,
        rows,
        anchor="calibrations-table",
        note="; ".join(f"{n}: {cal[n].get('description', '')}" for n in names)
        + ". In brackets: where the runs were simulated (the Drake diagram, or the compiled "
        "kernel, which gives the diagram's metrics within the relay loop's roundoff).",
    )


def _smaller(by_side) -> str:
    if not isinstance(by_side, dict) or not by_side:
        return DASH
    return fmt(min(by_side.values()))


def calibrations_text(metrics: dict) -> str:
    cal = (metrics or {}).get("calibrations")
    if not isinstance(cal, dict) or not cal:
        return ""
    default = next((n for n in cal if cal[n].get("default")), None)
    return (
        "The calibrations to eq. 9 reproduce its DC gain, zero and poles and differ in the leg; "
        "realistic_body (where run) is a sensitivity body, a real prototype's mass "
        "distribution with eq. 9's zero and poles and k times its gain, its regulators divided "
        "by k: what fails only there fails for the trunk's authority, what fails in every "
        "column for the loop's dynamics. "
        f"The default, {default}, keeps the ankle:trunk static ZMP gain ratio that the printed "
        "estimate fixes (Delta_hat, sec. 8), which decides whether K_FF = 1.25 can compensate an "
        "ankle motion (sec. 9); the absolute ankle gravity coefficient it gives up enters only the "
        "inner loop's feedforward (docs/calibration.md)."
    )
