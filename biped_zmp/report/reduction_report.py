"""The reduction comparison (Caballero et al. 2004, sec. 7.2.4, eqs. 15-16) as text: what
:func:`biped_zmp.design.reduction_comparison.reduction_comparison` computed, rendered only."""

__all__ = ["format_comparison"]


def _table(rows: dict) -> list[str]:
    head = (
        "controller (reduced, order 6) | cost eq. 14 on G_Pe | HF gain k [motor rad/s] | "
        "k / k_eq16 | |C(j 3491)| [motor rad] | fastest pole [rad/s] | GM | PM [deg]"
    )
    lines = [head]
    for name, r in rows.items():
        lines.append(
            f"{name} | {r['cost_eq14']:.4g} | {r['high_frequency_gain']:+.4g} | "
            f"{r['high_frequency_gain_over_eq16']:+.3g} | {r['gain_at_nyquist']:.3g} | "
            f"{r['fastest_pole_rad_s']:.4g} | {r['gain_margin']:.3g} | "
            f"{r['phase_margin_deg']:.3g}"
        )
    return lines


def format_comparison(rows: dict) -> str:
    """:func:`~biped_zmp.design.reduction_comparison.reduction_comparison` as plain text: one line per controller (cost, high-frequency
    gain, margins on eq. 9), then every value indented, one a line."""

    def c(z):
        return f"{z.real:.3g}{z.imag:+.3g}j" if abs(z.imag) > 1e-9 else f"{z.real:.3g}"

    lines = _table(rows) + [""]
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
