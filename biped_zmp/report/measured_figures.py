"""The figures of a design on measured data (cf. Caballero et al. 2004, Figs. 13-15, 18-19),
one operating point at a time: the families against the fitted model, the cover, full
against reduced regulator, and the loop of each family (the package's one Nyquist figure,
:func:`biped_zmp.report.frequency_figures.plot_nyquist_families`).
"""

from __future__ import annotations

import math
import re

import control as ct
import numpy as np

from biped_zmp.design import chain
from biped_zmp.design.frd import frd_response, operating_point_label
from biped_zmp.design.measured_chain import MeasuredDesign
from biped_zmp.paper import equations as pm
from biped_zmp.report.figures import save_figure
from biped_zmp.report.frequency_figures import plot_nyquist_families

__all__ = ["design_figures"]


def _resp(sys, omega) -> np.ndarray:
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


def _text(value) -> str:
    return operating_point_label(value)


def _slug(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", label).strip("_") or "point"


def _dense(omega) -> np.ndarray:
    return np.logspace(math.log10(omega[0]) - 0.3, math.log10(omega[-1]) + 0.3, 400)


def _new_figure(rows: int, figsize):
    from matplotlib.figure import Figure  # heavy, only for the figures

    fig = Figure(figsize=figsize)
    axes = fig.subplots(rows, 1, sharex=rows > 1, squeeze=False)[:, 0]
    return fig, axes


def _phase_deg(x) -> np.ndarray:
    """Unwrapped phase [deg], shifted to start within (-180, 180]."""
    deg = np.degrees(np.unwrap(np.angle(x)))
    return deg - 360.0 * np.round(deg[0] / 360.0) if deg.size else deg


def _plot_fit(d: MeasuredDesign, out_dir, stem: str) -> list:
    omega = frd_response(next(iter(d.families.values())))[0]
    wd = _dense(omega)
    fig, (ax_m, ax_p) = _new_figure(2, (8, 7))
    for k, (a, frd) in enumerate(d.families.items()):
        w, g = frd_response(frd)
        ax_m.semilogx(
            w,
            20 * np.log10(np.abs(g)),
            "o",
            ms=4,
            color=f"C{k}",
            label=f"measured, A = {_text(a)} motor rad",
        )
        ax_p.semilogx(w, _phase_deg(g), "o", ms=4, color=f"C{k}")
    fit = _resp(d.nominal.model, wd)
    eq9 = _resp(pm.plant_gp(), wd)
    ax_m.semilogx(
        wd,
        20 * np.log10(np.abs(fit)),
        "k",
        lw=2,
        label=f"fitted G_P ({d.config.nominal}), zero {d.nominal.rhp_zero_rad_s:.3g} rad/s",
    )
    ax_m.semilogx(wd, 20 * np.log10(np.abs(eq9)), "k--", lw=1, label="eq. 9 (reference)")
    ax_p.semilogx(wd, _phase_deg(fit), "k", lw=2)
    ax_p.semilogx(wd, _phase_deg(eq9), "k--", lw=1)
    for ax in (ax_m, ax_p):
        ax.axvspan(*d.config.band_rad_s, color="0.93", zorder=0)
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel("|G| [dB] (normalised ZMP per motor rad)")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s] (shaded: fit band)")
    ax_m.legend(fontsize=7)
    fig.suptitle(
        f"Measured families and the fitted nominal model at operating point {d.label}\n"
        "(cf. Caballero et al. 2004, Figs. 13-14)"
    )
    return save_figure(fig, out_dir, stem)


def _plot_cover(d: MeasuredDesign, out_dir, stem: str) -> list:
    c = d.cover
    above = c.info.get("above_data_rad_s")
    wd = _dense(c.omega if above is None else np.concatenate([c.omega, above]))
    fig, (ax,) = _new_figure(1, (8, 5))
    for k, (a, dev) in enumerate(zip(d.families, c.deviations)):
        ax.loglog(
            c.omega,
            np.maximum(dev, 1e-12),
            "o",
            ms=4,
            color=f"C{k}",
            label=f"|G_i/G_P - 1|, A = {_text(a)} motor rad",
        )
    if above is not None:
        ax.loglog(
            above,
            [c.info["above_data_level"]] * len(above),
            "k^",
            ms=6,
            label="required above the data (uncertainty_above_data)",
        )
    ax.loglog(
        wd,
        np.abs(_resp(c.weight, wd)),
        "C3",
        lw=2,
        label=f"|W_G| cover, order {c.info['order']} "
        f"({'bounds' if c.covers() else 'misses'} every point)",
    )
    ax.loglog(
        wd,
        np.abs(_resp(pm.uncertainty_weight_wg(), wd)),
        "k--",
        lw=1,
        label="|W_G| eq. 10 (reference)",
    )
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("relative deviation, weight magnitude [-]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(
        f"Multiplicative uncertainty of the families and its cover W_G, operating point "
        f"{d.label}\n(cf. Caballero et al. 2004, Fig. 15)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, stem)


def _plot_controller(d: MeasuredDesign, out_dir, stem: str) -> list:
    wd = np.logspace(-2, 3, 500)
    fig, (ax_m, ax_p) = _new_figure(2, (8, 7))
    for sys, style, label in (
        (d.full_controller, "-", f"full, order {d.full_controller.nstates}"),
        (d.controller, "--", f"reduced (BST), order {d.controller.nstates}"),
        (chain.paper_regulator("eq16"), ":", "eq. 16 (reference)"),
    ):
        c = _resp(sys, wd)
        ax_m.semilogx(wd, 20 * np.log10(np.abs(c)), style, label=label)
        ax_p.semilogx(wd, _phase_deg(c), style)
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel("|C| [dB] (motor rad per normalised ZMP)")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_m.legend(fontsize=7)
    fig.suptitle(
        f"Full against reduced regulator at operating point {d.label}\n"
        "(cf. Caballero et al. 2004, Fig. 18)"
    )
    return save_figure(fig, out_dir, stem)


def _plot_nyquist(d, out_dir, stem: str, zoom: float = 3.0) -> list:
    """Fig. 19 on measured data: the one Nyquist figure of the package
    (:func:`biped_zmp.report.frequency_figures.plot_nyquist_families`)."""
    omega = frd_response(next(iter(d.families.values())))[0]
    wd = _dense(omega)
    label = f"C_red at operating point {d.label}"
    members = {
        f"{name} (|1 + L| >= {loop['min_distance_to_minus_one']:.2f})": (omega, loop["L"])
        for name, loop in d.member_loops.items()
    }
    nominal = pm.ERROR_SIGN * _resp(d.nominal.model, wd) * _resp(d.controller, wd)
    return plot_nyquist_families(
        {label: members},
        {label: (wd, nominal)},
        out_dir,
        stem,
        zoom=zoom,
        nominal_label="fitted G_P",
        title=f"Loop L = -G_i C_red for each measured family, operating point {d.label}, "
        f"||W_G T|| = {d.small_gain.peak:.3f} (cf. Caballero et al. 2004, Fig. 19)",
    )


def design_figures(d: MeasuredDesign, out_dir) -> list:
    """The four figures of one operating point's design under ``out_dir``; the paths."""
    slug = _slug(d.label)
    return (
        _plot_fit(d, out_dir, f"fig13_14_fit_{slug}")
        + _plot_cover(d, out_dir, f"fig15_cover_{slug}")
        + _plot_controller(d, out_dir, f"fig18_controller_{slug}")
        + _plot_nyquist(d, out_dir, f"fig19_nyquist_{slug}")
    )
