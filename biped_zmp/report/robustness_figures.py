"""Figures of the robustness certificates: mu over frequency with both bounds, disk margins,
and the switching dwell-time bound (Caballero et al. 2004, secs. 7.2 and 10; the paper has no
such figure, its Fig. 19 is the closest: the Nyquist of the loop)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from biped_zmp.report.figures import save_figure

__all__ = ["FIGURE_STEMS", "plot_mu", "plot_disk_margins", "plot_dwell_times", "robustness_figures"]

#: Stems of the files written (the report finds them by these).
FIGURE_STEMS = ("robustness_mu", "robustness_disk_margins", "robustness_dwell_time")


def _grid(n: int):
    cols = min(3, n)
    rows = int(math.ceil(n / cols))
    return rows, cols


def plot_mu(certificates, out_dir, title_suffix: str = "") -> list:
    """Per regulator: the AB13MD upper bound and the worst-case lower bound of mu for robust
    stability and robust performance, against 1."""
    regs = [r for res in certificates for r in res.regulators]
    rows, cols = _grid(len(regs))
    fig = Figure(figsize=(4.2 * cols, 3.2 * rows))
    for k, r in enumerate(regs):
        ax = fig.add_subplot(rows, cols, k + 1)
        for mu, colour, label in (
            (r.robust_stability, "C0", "RS"),
            (r.robust_performance, "C3", "RP"),
        ):
            if not mu.nominal_stable:
                continue
            ax.loglog(mu.omega_rad_s, mu.upper, colour, lw=1.3, label=f"{label} upper (AB13MD)")
            ax.loglog(
                mu.lower_omega_rad_s,
                np.maximum(mu.lower, 1e-6),
                colour + "o",
                ms=3,
                mfc="none",
                label=f"{label} lower (worst case)",
            )
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.set_title(f"{r.name} ({r.schedule})", fontsize=9)
        ax.set_xlabel("frequency [rad/s]")
        ax.set_ylabel("mu [-]")
        ax.grid(True, which="both", alpha=0.3)
        if k == 0:
            ax.legend(fontsize=6)
    fig.suptitle(
        "Structured singular value: eq. 10's W_G, the SMART gain over the region, the loop\n"
        "delay; RP adds eq. 13's W_P and eq. 12's W_u" + title_suffix,
        fontsize=10,
    )
    return save_figure(fig, out_dir, FIGURE_STEMS[0])


def plot_disk_margins(certificates, out_dir, title_suffix: str = "") -> list:
    """The balanced disk margin alpha(w) of each loop, and its worst value as the disk-based
    gain and phase margins."""
    regs = [r for res in certificates for r in res.regulators]
    fig = Figure(figsize=(8.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    seen = set()
    for r in regs:
        key = (r.name,)
        if key in seen:
            continue
        seen.add(key)
        d = r.disk["input"]
        ax.semilogx(
            r.disk["omega_rad_s"],
            r.disk["disk_margin_over_frequency"],
            lw=1.1,
            label=f"{r.name}: {d.disk_gain_margin:.2f}x, {d.disk_phase_margin_deg:.1f} deg",
        )
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("disk margin alpha(w) [-]")
    ax.set_ylim(0, 2.0)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, title="disk gain, phase margin", title_fontsize=7)
    ax.set_title(
        "Balanced disk margins of L = -G C at the plant input (python-control "
        "disk_margins)" + title_suffix,
        fontsize=9,
    )
    return save_figure(fig, out_dir, FIGURE_STEMS[1])


def plot_dwell_times(certificates, out_dir, switch_times=None, title_suffix: str = "") -> list:
    """Per schedule: the proven dwell time beside the shortest time between switches seen in
    the runs (``switch_times``: {label: seconds})."""
    names, values, colours = [], [], []
    for res in certificates:
        c = res.switching
        names.append(f"{res.schedule.name}\n({c.certificate})")
        values.append(c.dwell_time_s if c.dwell_time_s is not None else np.nan)
        colours.append(
            "C2"
            if c.certificate == "common_lyapunov"
            else "C1"
            if c.certificate == "dwell_time"
            else "C7"
        )
    for label, t in (switch_times or {}).items():
        if t is not None and math.isfinite(t):
            names.append(f"{label}\n(shortest gap)")
            values.append(t)
            colours.append("C0")
    fig = Figure(figsize=(max(6.0, 1.3 * len(names)), 4.2))
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(names))
    heights = np.nan_to_num(np.asarray(values, float), nan=0.0)
    ax.bar(x, np.maximum(heights, 1e-4), color=colours)
    for xi, v in zip(x, values):
        ax.text(
            xi,
            max(v if np.isfinite(v) else 1e-4, 1e-4),
            "none" if not np.isfinite(v) else f"{v:.3g} s",
            ha="center",
            va="bottom",
            fontsize=7,
        )
    ax.set_yscale("log")
    ax.set_xticks(x)
    ax.set_xticklabels(names, fontsize=7)
    ax.set_ylabel("time [s]")
    ax.set_title(
        "Dwell time proven under switching (sampled loop at 0.9 ms) and the runs' "
        "shortest time between switches (cf. Fig. 27)" + title_suffix,
        fontsize=9,
    )
    return save_figure(fig, out_dir, FIGURE_STEMS[2])


def robustness_figures(certificates, out_dir, switch_times=None) -> list:
    """All three figures; returns the paths written."""
    return (
        plot_mu(certificates, out_dir)
        + plot_disk_margins(certificates, out_dir)
        + plot_dwell_times(certificates, out_dir, switch_times)
    )
