"""``biped-zmp linearize | identify | nyquist | synthesize``: the frequency domain of
Caballero et al. 2004, sec. 7.

Each command writes its figures and the full ``metrics.json`` under ``OUT/<command>`` and
prints a short summary table.  ``nyquist`` and ``synthesize`` reuse the identification that
``identify --out OUT`` wrote (``OUT/identify``).
"""

from __future__ import annotations

import math
from pathlib import Path

from biped_zmp.cli.args_analysis import EXAMPLES, add_parsers
from biped_zmp.cli.arguments import say
from biped_zmp.pipeline import frequency

__all__ = [
    "EXAMPLES",
    "add_parsers",
    "cmd_linearize",
    "cmd_identify",
    "cmd_nyquist",
    "cmd_synthesize",
    "linearize_summary",
    "identify_summary",
    "nyquist_summary",
    "synthesize_summary",
]


# ------------------------------------------------------------------------------------------
# Number formatting.
# ------------------------------------------------------------------------------------------
def _n(value, spec: str = ".4g") -> str:
    """``value`` formatted, ``n/a`` for None/NaN, ``inf`` for infinities."""
    if value is None or isinstance(value, str):
        return "n/a" if value is None else value
    value = float(value)
    if math.isnan(value):
        return "n/a"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return format(value, spec)


def _yes(flag) -> str:
    return "yes" if flag else "no"


def _table(header, rows) -> list[str]:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    fmt = "  ".join(f"{{:{w}s}}" for w in widths)
    return ["  " + fmt.format(*map(str, r)).rstrip() for r in [header, *rows]]


def _written(out: Path, metrics: dict) -> list[str]:
    figs = metrics.get("figures") or []
    stems = sorted({Path(f).stem for f in figs})
    lines = [f"full results: {out / 'metrics.json'}"]
    if stems:
        lines.append(f"figures (PNG and SVG) in {out}: {', '.join(stems)}")
    return lines


# ------------------------------------------------------------------------------------------
# Summaries.
# ------------------------------------------------------------------------------------------
def linearize_summary(m: dict, out: Path) -> list[str]:
    """The linearization against eq. 9: DC gain, RHP zero, worst deviation, loop margins."""
    eq9 = m["eq9"]
    rows = [("eq. 9", _n(eq9["dc_gain"], ".4e"), _n(eq9["rhp_zero_rad_s"], ".4f"), "4")]
    for g, info in m["models"].items():
        centre = " (centre)" if float(g) == 270.0 else ""
        rows.append(
            (
                f"gamma_2 = {float(g):g}{centre}",
                _n(info["dc_gain"], ".4e"),
                _n(info["rhp_zero_rad_s"], ".4f"),
                str(info["order_minimal"]),
            )
        )
    c, loop = m["calibration"], m["loop"]
    lines = ["Linearized prototype, trunk motor angle -> normalised ZMP, against eq. 9 (sec. 7):"]
    lines += _table(
        ("model / trunk motor [rad]", "DC gain", "RHP zero [rad/s]", "minimal order"), rows
    )
    lines.append(
        f"worst |G_lin/G_P - 1| / |W_G| (eq. 10) over 0.1-30 rad/s: "
        f"{_n(c['max_deviation_over_weight'], '.3f')} at {_n(c['at_rad_s'], '.3g')} "
        f"rad/s (inside the eq. 10 band: {_yes(c['inside_eq10_band_0p1_30'])})"
    )
    lines.append(
        f"largest difference from eq. 9 over 0.1-10 rad/s: gain "
        f"{_n(c['max_gain_difference_dB_0p1_10'], '+.2f')} dB, phase "
        f"{_n(c['max_phase_difference_deg_0p1_10'], '+.2f')} deg"
    )
    for kind in ("continuous", "discrete"):
        d = loop[kind]
        extra = f", sampled at {1e3 * d['sample_period_s']:g} ms" if kind == "discrete" else ""
        lines.append(
            f"loop with {loop['controller']} at the centre ({kind}{extra}): gain "
            f"margin {_n(d.get('gain_margin'), '.3g')}, phase margin "
            f"{_n(d.get('phase_margin_deg'), '.3g')} deg, stable: {_yes(d['stable'])}"
        )
    return lines + _written(out, m)


def identify_summary(m: dict, out: Path) -> list[str]:
    """The identification: fitted nominal against eq. 9, how eq. 10 bounds the families."""
    fit = m["nominal_fit"]
    rows = []
    for key in ("c0/a0 (= -DC gain)", "rhp_zero_rad_s", "c3/a0", "a1/a0 (lag group delay, s)"):
        if key in fit:
            v = fit[key]
            rows.append(
                (
                    key,
                    _n(v["fit"]),
                    _n(v["eq9"]),
                    _n(100 * float(v["relative_difference"]), "+.1f") + " %",
                )
            )
    lines = ["Identified nominal model against eq. 9 (sec. 7.1):"]
    lines += _table(("coefficient", "fit", "eq. 9", "difference"), rows)
    lines.append(
        f"families bounded by eq. 10: {_yes(m['families_bounded_by_eq10'])} (worst "
        f"deviation / |W_G| {_n(m['families_max_deviation_over_eq10'], '.3f')} at "
        f"{_n(m['families_max_deviation_over_eq10_at_rad_s'], '.3g')} rad/s)"
    )
    if m.get("operating_points"):
        lines.append("Per trunk operating point (offset from the SMART centre):")
        lines += _table(
            ("offset [motor rad]", "c3", "c0", "RHP zero [rad/s]", "cover bounds all"),
            [
                (
                    _n(p["trunk_offset_motor_rad"], "+g"),
                    _n(p["c3"]),
                    _n(p["c0"]),
                    _n(p["rhp_zero_rad_s"], ".4g"),
                    _yes(p["cover_bounds_all_points"]),
                )
                for p in m["operating_points"]
            ],
        )
    lines.append(f"wall time of this run: {_n(m.get('wall_s_this_run'), '.0f')} s")
    if m.get("families_csv"):
        lines.append(
            f"families as CSV: {m['families_csv']}   (biped-zmp design --frd "
            f"{m['families_csv']} --out DIR)"
        )
    return lines + _written(out, m)


def nyquist_summary(m: dict, out: Path) -> list[str]:
    """Per controller: the worst family member's distance to -1 and small-gain index."""
    rows = []
    for key, members in m["members"].items():
        worst = min(members.items(), key=lambda kv: kv[1]["min_distance_to_minus_one"])
        index = max(members.items(), key=lambda kv: kv[1]["small_gain_index"])
        rows.append(
            (
                key,
                _n(worst[1]["min_distance_to_minus_one"], ".3f"),
                f"{worst[0]} at {_n(worst[1]['at_rad_s'], '.3g')} rad/s",
                _n(index[1]["small_gain_index"], ".3f"),
            )
        )
    d = m["eq15_vs_eq16_0p1_100"]
    lines = ["Loop of each controller on every identified family member (Fig. 19):"]
    lines += _table(("controller", "min |1 + L|", "where", "max member index"), rows)
    lines.append(
        f"eq. 16 against eq. 15 over 0.1-100 rad/s (Fig. 18): at most "
        f"{_n(d['max_gain_difference_dB'], '.2f')} dB and "
        f"{_n(d['max_phase_difference_deg'], '.1f')} deg apart"
    )
    return lines + _written(out, m)


def synthesize_summary(m: dict, out: Path) -> list[str]:
    """Gamma, costs, peaks, the BST bound and the small-gain table."""
    d = m["design"]
    factor = (d["gamma"] / d["gamma_optimal"]) if d.get("gamma_optimal") else None
    lines = [
        "Our H-infinity design, eq. 14 weights (sec. 7.2):",
        f"  gamma: optimal {_n(d.get('gamma_optimal'), '.4g')}, used {_n(d['gamma'], '.4g')}"
        + (f" ({factor:.3g} x the optimum)" if factor else ""),
    ]
    rows = []
    for label, key in (("ours full", "full"), ("ours BST reduced", "reduced")):
        peaks = d[f"{key}_peaks"]
        rows.append(
            (
                label,
                str(d[f"{key}_order"]),
                _n(d[f"{key}_cost"], ".4g"),
                *(_n(p, ".4g") for p in peaks),
            )
        )
    lines += _table(
        ("controller", "order", "cost (eq. 14)", "||W_G T||", "||W_P S||", "||W_u C S||"), rows
    )
    lines.append(
        f"  BST a-priori error bound (relative, order {d['reduced_order']}): "
        f"{_n(d['bst_error_bound'], '.3g')}; reduced closed loop stable: "
        f"{_yes(d['reduced_stable'])}"
    )
    lines.append("Small gain, ||W_G T||_inf < 1 (robust stability against the weight's set):")
    rows = [
        (
            r["controller"],
            r["weight"],
            _n(r["peak"], ".4g"),
            _n(r["peak_frequency_rad_s"], ".3g"),
            _yes(r["passes"]),
        )
        for r in m["small_gain"]
    ]
    lines += _table(("controller", "plant / weight", "||W_G T||", "at [rad/s]", "passes"), rows)
    for key, path in (m.get("controller_files") or {}).items():
        lines.append(
            f"controller file ({key}): {path}   (biped-zmp simulate NAME --controller {path})"
        )
    return lines + _written(out, m)


# ------------------------------------------------------------------------------------------
# Commands.
# ------------------------------------------------------------------------------------------
def _print(args, lines) -> None:
    p = say(args)
    for line in lines:
        p(line)


def cmd_linearize(args) -> int:
    """``biped-zmp linearize``."""
    out = Path(args.out) / "linearize"
    _print(args, linearize_summary(frequency.linearize_command(out), out))
    return 0


def cmd_identify(args) -> int:
    """``biped-zmp identify``."""
    out = Path(args.out) / "identify"
    if args.operating_points is not None:  # a bad offset: one line, before anything runs
        try:
            frequency.check_operating_points(args.operating_points)
        except ValueError as error:
            raise ValueError(
                f"argument --operating-points (trunk offsets [motor rad]): {error}"
            ) from None
    say(args)(f"identification sweep into {out} (finished points cached in {out / 'points'})")
    m = frequency.identify_command(
        out,
        n_frequencies=args.frequencies,
        max_workers=args.workers,
        operating_points=args.operating_points,
        export_csv=args.export_csv,
        quiet=args.quiet,
    )
    _print(args, identify_summary(m, out))
    return 0


def cmd_nyquist(args) -> int:
    """``biped-zmp nyquist``: reuses ``OUT/identify``."""
    root = Path(args.out)
    out = root / "nyquist"
    m = frequency.nyquist_command(
        out, identify_dir=root / "identify", progress=None if args.quiet else print
    )
    _print(args, nyquist_summary(m, out))
    return 0


def cmd_synthesize(args) -> int:
    """``biped-zmp synthesize``: uses ``OUT/identify`` when it is there."""
    root = Path(args.out)
    out = root / "synthesize"
    m = frequency.synthesize_command(
        out, identify_dir=root / "identify", progress=None if args.quiet else print
    )
    _print(args, synthesize_summary(m, out))
    return 0
