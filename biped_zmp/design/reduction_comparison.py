"""Eq. 15 and our controllers, each reduced to sixth order by stochastic balanced truncation,
set beside the printed eq. 16 (Caballero et al. 2004, sec. 7.2.4, eqs. 15-16): poles, zeros,
Bode gap, cost of eq. 14 on G_Pe and high-frequency gain, computed here
(:func:`reduction_comparison`) and rendered by :mod:`biped_zmp.report.reduction_report`."""

import control as ct
import numpy as np

from biped_zmp.design.chain import KEEP_POLES_ABOVE, design_reduced_regulator
from biped_zmp.design.hinf import unscaled_controller
from biped_zmp.design.reduction import stochastic_balanced_truncation
from biped_zmp.design.robustness import controller_comparison
from biped_zmp.paper import equations as paper_models

__all__ = ["BAND_RAD_S", "TABLE_KEYS", "reduction_comparison"]

#: Where the gaps are measured [rad/s]: where the loop acts (crossover ~1 rad/s).
BAND_RAD_S = np.logspace(-1, np.log10(30.0), 400)

#: Keys of the one-line-per-controller table at the head of :func:`format_comparison`.
TABLE_KEYS = (
    "cost_eq14",
    "high_frequency_gain",
    "high_frequency_gain_over_eq16",
    "gain_at_nyquist",
    "fastest_pole_rad_s",
)


def _max_db_gap(a, b, w=BAND_RAD_S) -> float:
    ga = np.abs(np.squeeze(ct.frequency_response(a, w).magnitude))
    gb = np.abs(np.squeeze(ct.frequency_response(b, w).magnitude))
    return float(np.max(np.abs(20 * np.log10(ga / gb))))


def reduction_comparison() -> dict:
    """Per controller (``eq15``, ``ours`` with the W_u roll-off, ``ours_constant_w_u`` with
    eq. 12's constant W_u, ``eq16``): Hankel singular values, error bound, reduced poles and
    zeros, the largest Bode gaps [dB] over :data:`BAND_RAD_S`, and from
    :func:`~biped_zmp.design.robustness.controller_comparison` the cost of eq. 14 on G_Pe,
    the unscaled high-frequency gain (leading coefficient k of C ~ k/s) and its ratio to
    eq. 16's, |C| at the 0.9 ms loop's Nyquist frequency and the fastest pole."""
    eq15 = paper_models.controller_eq15()
    eq16 = paper_models.controller_eq16()
    eq15_red = stochastic_balanced_truncation(eq15, 6, alpha=KEEP_POLES_ABOVE, marginal="factor")
    ours = design_reduced_regulator(6)
    plain = design_reduced_regulator(6, None)
    compared = controller_comparison(
        {
            "eq15": unscaled_controller(eq15_red.reduced),
            "ours": ours.reduced_unscaled,
            "ours_constant_w_u": plain.reduced_unscaled,
            "eq16": unscaled_controller(eq16),
        },
        gammas={"ours": ours, "ours_constant_w_u": plain},
    )
    rows = {}
    for name, full, red in (
        ("eq15", eq15, eq15_red),
        ("ours", ours.full.controller, ours.reduction),
        ("ours_constant_w_u", plain.full.controller, plain.reduction),
    ):
        rows[name] = {
            "hankel_singular_values": red.hankel_singular_values.tolist(),
            "error_bound": float(red.error_bound),
            "reduced_poles": [complex(p) for p in np.sort_complex(ct.poles(red.reduced))],
            "reduced_zeros": [complex(z) for z in np.sort_complex(ct.zeros(red.reduced))],
            "max_db_gap_to_full_0.1_30": _max_db_gap(red.reduced, full),
            "max_db_gap_to_eq16_0.1_30": _max_db_gap(red.reduced, eq16),
        }
    rows["eq16"] = {
        "poles": [complex(p) for p in np.sort_complex(ct.poles(eq16))],
        "zeros": [complex(z) for z in np.sort_complex(ct.zeros(eq16))],
        "max_db_gap_to_eq15_0.1_30": _max_db_gap(eq16, eq15),
    }
    for name, row in rows.items():
        c = compared[name]
        row.update({key: c[key] for key in TABLE_KEYS})
        row["gamma_optimal"], row["gamma"] = c["gamma_optimal"], c["gamma"]
        row["high_frequency_gain"] = c["high_frequency_gain"]["leading_coefficient"]
        row["gain_margin"] = c["margins"]["gain_margin"]
        row["phase_margin_deg"] = c["margins"]["phase_margin_deg"]
    return rows
