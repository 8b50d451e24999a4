"""The report's table model and formatting: :class:`Table`, numbers to sensible digits, and
readable labels for metrics keys, shared by the claim tables
(:mod:`biped_zmp.report.claim_tables`), the experiment tables
(:mod:`biped_zmp.report.experiment_tables`) and :mod:`biped_zmp.report.report_sections`.
Both writers (HTML and Markdown) render the :class:`Table` objects; nothing here knows HTML
or Markdown.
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
    "controller_name",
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


def pretty(text) -> str:
    """ASCII notation in typographic form: ``->`` arrow, ``+-``, ``<=``, ``>=``."""
    return (
        str(text)
        .replace("->", "\u2192")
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


def controller_name(name) -> str:
    return _CONTROLLERS.get(str(name), _eq(str(name).replace("_", " ")))
