"""The report's robustness section: the certificate table from ``metrics.json``'s
``robustness`` entry, what each certificate means in two sentences, and the verdicts
(Caballero et al. 2004, secs. 7.2 and 10)."""

from __future__ import annotations

import math

from biped_zmp.report.report_tables import Table, fmt
from biped_zmp.report.robustness_figures import FIGURE_STEMS

__all__ = [
    "EXPLANATIONS",
    "robustness_table",
    "robustness_verdicts",
    "robustness_paragraphs",
    "robustness_figure_stems",
    "take_figures",
]

#: Each certificate in two sentences, for a reader who knows H-infinity but not mu.
EXPLANATIONS = (
    (
        "Disk margins",
        "The loop survives any gain-and-phase factor f applied at the plant input with "
        "|(f - 1)/(f + 1)| < alpha/2, alpha = 1/||(S - T)/2||_inf: a disk of simultaneous gain "
        "and phase change, read off as a gain range [1/k, k] and a phase +-phi. It is never "
        "larger than the classical margins, which move gain or phase one at a time.",
    ),
    (
        "mu for robust stability",
        "Small gain ||W_G T||_inf < 1 treats all uncertainty as one full complex block; mu "
        "knows it is three separate scalars (eq. 10's dynamic W_G, the real SMART gain over the "
        "region, the sampled loop's delay) and asks for the smallest common size of the three "
        "that destabilises, so 1/mu is the factor by which every bound can grow with the loop "
        "still stable. The upper bound (AB13MD: the H-infinity-like norm after the best "
        "diagonal D-G rescaling) proves stability when below 1, and the lower bound is an "
        "actual destabilising perturbation of that size, so the true mu lies between.",
    ),
    (
        "mu for robust performance",
        "Adding a full complex block from the weighted outputs [W_P S; W_u C S] back to the "
        "reference turns a performance bound into a stability question, so mu_RP < 1 proves "
        "||[W_P S; W_u C S]||_inf < 1 for every plant of the set at once. It is at least the "
        "nominal performance (the H-infinity norm of the performance channel alone) and the "
        "robust-stability mu.",
    ),
    (
        "Stability under switching",
        "A common quadratic Lyapunov function, feasible as an LMI, proves the scheduled "
        "sampled loop, linear with no set-point limit active, stable however fast it switches; when switching at every sample already "
        "diverges none exists, and per-region Lyapunov functions prove stability instead for "
        "every switching that stays at least the dwell time in each region (a sufficient "
        "bound: faster switching may be harmless, but is not proven so).",
    ),
)


def _section(metrics: dict) -> dict | None:
    sec = metrics.get("robustness") if isinstance(metrics, dict) else None
    return sec if isinstance(sec, dict) and sec.get("regulators") else None


def robustness_figure_stems() -> tuple:
    """The stems of the section's figures (:mod:`biped_zmp.report.robustness_figures`)."""
    return FIGURE_STEMS


def _sw(entry: dict) -> str:
    sw = entry.get("switching") or {}
    cert = sw.get("certificate", "–")
    if cert == "dwell_time":
        return f"dwell time {fmt(sw.get('dwell_time_s'))} s"
    if cert == "common_lyapunov":
        return "common Lyapunov (any switching)"
    return "none"


def robustness_table(metrics: dict) -> Table | None:
    """Per regulator: mu_RS peak and frequency, mu_RP, NP, disk margins, switching."""
    sec = _section(metrics)
    if sec is None:
        return None
    rows = []
    for name, e in sec["regulators"].items():
        cover = e.get("cover") or {}
        rows.append(
            [
                name,
                e.get("schedule", ""),
                fmt(e.get("small_gain_eq10")),
                f"{fmt(e.get('mu_rs_peak'))} ({fmt(e.get('mu_rs_lower_peak'))})",
                fmt(e.get("mu_rs_peak_rad_s")),
                fmt(e.get("mu_rp_peak")),
                fmt(e.get("nominal_performance_peak")),
                fmt(cover.get("mu_rs_peak")) if cover else "–",
                fmt(e.get("disk_gain_margin")),
                fmt(e.get("disk_phase_margin_deg")),
                _sw(e),
            ]
        )
    ib = sec.get("interpolation_bound") or {}
    syn = sec.get("synthesis") or {}
    note = (
        f"mu_RS: upper bound (AB13MD) with the worst-case lower bound in brackets; blocks: "
        f"eq. 10's W_G, the SMART gain's range over the region (real, from the exact four-bar), "
        f"a delay of {fmt(1e3 * (sec.get('delay_s') or math.nan))} ms (complex, under its "
        "weight). ||W_G T|| is the one-block small-gain index at the design point. Disk margins "
        "at the plant input (the output's are the same for this SISO loop)."
    )
    if ib:
        note += (
            f" Eq. 9's right-half-plane zero at {fmt(ib.get('rhp_zero_rad_s'))} rad/s forces "
            f"||W_P S|| >= |W_P(z)| = {fmt(ib.get('w_p_at_zero'))} for every stabilising "
            "controller: no controller reaches nominal, hence robust, performance with eq. 13."
        )
    wp = (syn or {}).get("w_p") or {}
    if wp and wp.get("scaling") is not None and math.isfinite(wp.get("scaling") or math.nan):
        note += (
            f" The design chain passes robust stability against eq. 10 only with W_P scaled to "
            f"{fmt(wp.get('scaling'))} of eq. 13 (||W_G T|| = {fmt(wp.get('w_g_t_eq10'))}, "
            f"||W_P S|| = {fmt(wp.get('w_p_s'))}, crossover {fmt(wp.get('crossover_rad_s'))} "
            f"rad/s against {fmt(wp.get('crossover_rad_s_paper_design'))})."
        )
    # The switching certificates hold for the linear loop only; the report says so beside them.
    scopes = {(e.get("switching") or {}).get("scope") for e in sec["regulators"].values()}
    scopes.discard(None)
    if scopes:
        note += " Switching certificates: " + " ".join(sorted(scopes))
    return Table(
        "Robustness certificates (mu, disk margins, switching) of every regulator",
        [
            "regulator",
            "schedule",
            "||W_G T||",
            "mu_RS (lower)",
            "at [rad/s]",
            "mu_RP",
            "NP",
            "mu_RS cover",
            "disk GM [x]",
            "disk PM [deg]",
            "switching",
        ],
        rows,
        note=note,
        anchor="robustness",
        numeric={2, 4, 5, 6, 7, 8, 9},
    )


def robustness_verdicts(metrics: dict) -> list[str]:
    """Plain sentences: which regulator passes which test, against eq. 10 and the cover."""
    sec = _section(metrics)
    if sec is None:
        return []
    out = []
    for name, e in sec["regulators"].items():
        rs, rp = e.get("mu_rs_peak"), e.get("mu_rp_peak")
        cover = e.get("cover") or {}
        parts = [
            f"{name}: robust stability against eq. 10 {'passes' if rs < 1 else 'fails'} "
            f"(mu {fmt(rs)})",
            f"robust performance {'passes' if rp < 1 else 'fails'} (mu {fmt(rp)})",
        ]
        if cover:
            parts.append(
                f"against the package's own cover robust stability "
                f"{'passes' if cover.get('passes_rs') else 'fails'} (mu "
                f"{fmt(cover.get('mu_rs_peak'))}), robust performance "
                f"{'passes' if cover.get('passes_rp') else 'fails'} (mu "
                f"{fmt(cover.get('mu_rp_peak'))})"
            )
        parts.append(f"switching: {_sw(e)}")
        out.append("; ".join(parts) + ".")
    times = sec.get("switch_times") or {}
    if times:
        out.append(
            "Shortest time between switches in the runs: "
            + ", ".join(f"{k} {fmt(v)} s" for k, v in times.items())
            + "."
        )
    return out


def robustness_paragraphs(metrics: dict) -> list[str]:
    """The section's text: each certificate explained, then the verdicts (empty without the
    section)."""
    if _section(metrics) is None:
        return []
    return [f"**{title}.** {text}" for title, text in EXPLANATIONS] + robustness_verdicts(metrics)


def take_figures(by_section: dict) -> list:
    """Remove the section's figures from the report's figure groups and return them."""
    stems = set(FIGURE_STEMS)
    taken = []
    for key in list(by_section):
        keep = []
        for f in by_section[key]:
            (taken if f.stem in stems else keep).append(f)
        by_section[key] = keep
    return sorted(taken, key=lambda f: FIGURE_STEMS.index(f.stem))
