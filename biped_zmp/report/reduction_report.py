"""Eq. 15 and our ninth-order controller, each reduced to sixth order by stochastic balanced
truncation, set beside the printed eq. 16 (Caballero et al. 2004, sec. 7.2.4, eqs. 15-16):
poles, zeros, Bode gap."""

import control as ct
import numpy as np

from biped_zmp.design.chain import KEEP_POLES_ABOVE, design_reduced_regulator
from biped_zmp.design.reduction import stochastic_balanced_truncation
from biped_zmp.paper import equations as paper_models

__all__ = ["BAND_RAD_S", "reduction_comparison", "format_comparison"]

#: Where the gaps are measured [rad/s]: where the loop acts (crossover ~1 rad/s).
BAND_RAD_S = np.logspace(-1, np.log10(30.0), 400)


def _max_db_gap(a, b, w=BAND_RAD_S) -> float:
    ga = np.abs(np.squeeze(ct.frequency_response(a, w).magnitude))
    gb = np.abs(np.squeeze(ct.frequency_response(b, w).magnitude))
    return float(np.max(np.abs(20 * np.log10(ga / gb))))


def reduction_comparison() -> dict:
    """Per controller (``eq15``, ``ours``, ``eq16``): Hankel singular values, error bound,
    reduced poles and zeros, and the largest Bode gaps [dB] over :data:`BAND_RAD_S`."""
    eq15 = paper_models.controller_eq15()
    eq16 = paper_models.controller_eq16()
    eq15_red = stochastic_balanced_truncation(eq15, 6, alpha=KEEP_POLES_ABOVE, marginal="factor")
    ours = design_reduced_regulator(6)
    rows = {}
    for name, full, red in (
        ("eq15", eq15, eq15_red),
        ("ours", ours.full.controller, ours.reduction),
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
    return rows


def format_comparison(rows: dict) -> str:
    """:func:`reduction_comparison` as indented plain text (one value per line)."""

    def c(z):
        return f"{z.real:.3g}{z.imag:+.3g}j" if abs(z.imag) > 1e-9 else f"{z.real:.3g}"

    lines = []
    for name, r in rows.items():
        lines.append(f"== {name}")
        for key, value in r.items():
            if isinstance(value, list) and value and isinstance(value[0], complex):
                value = ", ".join(c(z) for z in value)
            elif isinstance(value, list):
                value = ", ".join(f"{v:.4g}" for v in value)
            elif isinstance(value, float):
                value = f"{value:.4g}"
            lines.append(f"  {key}: {value}")
    return "\n".join(lines)
