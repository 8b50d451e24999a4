"""Frequency-domain figures (Caballero et al. 2004, Figs. 13, 14, 15, 18, 19) and the
calibration Bode of the linearized prototype.

Every function draws one figure, writes it as PNG and SVG with
:func:`biped_zmp.report.figures.save_figure` and returns the paths.  Backend Agg; nothing is
shown.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window: pick the backend before pyplot loads
import control as ct  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from biped_zmp.paper import equations as pm  # noqa: E402
from biped_zmp.report.figures import save_figure  # noqa: E402
from biped_zmp.sysid.identification import frd_response  # noqa: E402

__all__ = [
    "plot_bode_linearized",
    "plot_family_magnitude",
    "plot_family_phase",
    "plot_identification_quality",
    "plot_example_traces",
    "plot_uncertainty_cover",
    "plot_controller_bode",
    "plot_nyquist_families",
]


def _resp(sys, omega):
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


def _db(x):
    return 20 * np.log10(np.abs(x))


def _deg(x, ref=None):
    """Phase in degrees, unwrapped, continuing from 180 deg at low frequency when ref=180."""
    ph = np.unwrap(np.angle(x))
    deg = np.degrees(ph)
    if ref is not None and deg.size:
        deg = deg - 360.0 * np.round((deg[0] - ref) / 360.0)
    return deg


def plot_bode_linearized(
    models: dict, out_dir, stem="bode_linearized", *, omega=None, weight=None
) -> list[Path]:
    """Linearized trunk-set-point -> ZMP responses against eq. 9 and G_P(1 +- |W_G|).

    ``models``: label -> SISO LTI (e.g. the centre and points along the travel).
    Bottom panel: ``|G/G_P - 1|`` against ``|W_G|`` (inside the band iff below it).
    """
    omega = np.logspace(-1, math.log10(30), 400) if omega is None else omega
    weight = pm.uncertainty_weight_wg() if weight is None else weight
    gp = _resp(pm.plant_gp(), omega)
    wg = np.abs(_resp(weight, omega))
    fig, ax = plt.subplots(3, 1, figsize=(8, 10), sharex=True)
    ax[0].semilogx(omega, _db(gp), "k", lw=2, label="eq. 9 G_P")
    ax[0].fill_between(
        omega,
        _db(np.abs(gp) * np.maximum(1 - wg, 1e-3)),
        _db(np.abs(gp) * (1 + wg)),
        color="0.85",
        label="|G_P| (1 +- |W_G|), eq. 10",
    )
    ax[1].semilogx(omega, _deg(gp, 180), "k", lw=2, label="eq. 9 G_P")
    ax[2].loglog(omega, wg, "k", lw=2, label="|W_G| (eq. 10)")
    for label, sys in models.items():
        g = _resp(sys, omega)
        ax[0].semilogx(omega, _db(g), label=label)
        ax[1].semilogx(omega, _deg(g, 180), label=label)
        ax[2].loglog(omega, np.abs(g / gp - 1), label=f"|G/G_P - 1|: {label}")
    ax[0].set_ylabel("|G| [dB] (normalised ZMP per motor rad)")
    ax[1].set_ylabel("phase [deg]")
    ax[2].set_ylabel("relative deviation [-]")
    ax[2].set_xlabel("frequency [rad/s]")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(
        "Linearized true prototype (ideal inner-loop servo), trunk set point -> ZMP,\n"
        "against eq. 9 and the eq. 10 uncertainty band"
    )
    return save_figure(fig, out_dir, stem)


def _family_items(result):
    return [(a, result.families[a]) for a in result.amplitudes]


def plot_family_magnitude(
    result, out_dir, stem="fig13_family_magnitude", *, nominal=None, linearized=None
) -> list[Path]:
    """Fig. 13: |G_Ai(jw)| of the identified families, with eq. 9 (and fits)."""
    omega_d = np.logspace(-1, math.log10(30), 400)
    fig, ax = plt.subplots(figsize=(8, 5))
    for a, frd in _family_items(result):
        w, g = frd_response(frd)
        ax.semilogx(w, _db(g), "o-", ms=4, label=f"identified, A = {a:g} motor rad")
    ax.semilogx(omega_d, _db(_resp(pm.plant_gp(), omega_d)), "k", lw=2, label="eq. 9 G_P")
    if nominal is not None:
        ax.semilogx(omega_d, _db(_resp(nominal, omega_d)), "k--", label="identified nominal fit")
    if linearized is not None:
        ax.semilogx(
            omega_d,
            _db(_resp(linearized, omega_d)),
            ":",
            color="C7",
            label="linearized prototype (ideal servo)",
        )
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("|ZMP / trunk set point| [dB] (normalised ZMP per motor rad)")
    ax.set_title("Identified families, magnitude (cf. paper Fig. 13)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, out_dir, stem)


def plot_family_phase(
    result, out_dir, stem="fig14_family_phase", *, nominal=None, linearized=None
) -> list[Path]:
    """Fig. 14: angle G_Ai(jw) of the identified families, with eq. 9."""
    omega_d = np.logspace(-1, math.log10(30), 400)
    fig, ax = plt.subplots(figsize=(8, 5))
    for a, frd in _family_items(result):
        w, g = frd_response(frd)
        ax.semilogx(w, _deg(g, 180), "o-", ms=4, label=f"identified, A = {a:g} motor rad")
    ax.semilogx(omega_d, _deg(_resp(pm.plant_gp(), omega_d), 180), "k", lw=2, label="eq. 9 G_P")
    if nominal is not None:
        ax.semilogx(
            omega_d, _deg(_resp(nominal, omega_d), 180), "k--", label="identified nominal fit"
        )
    if linearized is not None:
        ax.semilogx(
            omega_d,
            _deg(_resp(linearized, omega_d), 180),
            ":",
            color="C7",
            label="linearized prototype (ideal servo)",
        )
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("phase [deg]")
    ax.set_title("Identified families, phase (cf. paper Fig. 14)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, out_dir, stem)


def plot_identification_quality(result, out_dir, stem="identification_quality") -> list[Path]:
    """Per point: fundamental fraction (coherence-like), residual fraction, servo gain."""
    fig, ax = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for i, a in enumerate(result.amplitudes):
        ax[0].semilogx(
            result.omega, result.fundamental_fraction[i], "o-", ms=4, label=f"A = {a:g} motor rad"
        )
        ax[1].loglog(
            result.omega,
            np.maximum(result.residual_fraction[i], 1e-6),
            "o-",
            ms=4,
            label=f"A = {a:g}",
        )
        w, s = frd_response(result.servo[a])
        ax[2].semilogx(w, np.abs(s), "o-", ms=4, label=f"A = {a:g}")
    ax[0].set_ylabel("fundamental fraction [-]\n(ZMP AC power at w)")
    ax[1].set_ylabel("harmonic-fit residual\n/ ZMP AC rms [-]")
    ax[2].set_ylabel("|trunk motor / set point| [-]")
    ax[2].set_xlabel("excitation frequency [rad/s]")
    for x in ax:
        x.grid(True, which="both", alpha=0.3)
        x.legend(fontsize=8)
    fig.suptitle("Identification quality per point (Caballero et al. 2004, sec. 7.1)")
    return save_figure(fig, out_dir, stem)


def plot_example_traces(points, out_dir, stem="identification_traces") -> list[Path]:
    """Analysis windows of a few points: ZMP and its fundamental fit; trunk motor and set point."""
    points = [p for p in points if p.trace and p.trace.get("t")]
    if not points:
        fig, ax = plt.subplots()
        ax.text(0.5, 0.5, "no traces", ha="center")
        return save_figure(fig, out_dir, stem)
    fig, axes = plt.subplots(len(points), 2, figsize=(11, 2.6 * len(points)), squeeze=False)
    for row, p in zip(axes, points):
        t = np.asarray(p.trace["t"])
        row[0].plot(t, p.trace["zmp"], lw=0.8, label="estimated ZMP")
        row[0].plot(t, p.trace["zmp_fit"], "--", lw=1, label="offset + fundamental")
        row[0].set_ylabel("ZMP [normalised]")
        row[0].set_title(
            f"A = {p.amplitude_motor_rad:g} motor rad, w = {p.frequency_rad_s:.3g} "
            f"rad/s (fundamental fraction {p.zmp.fundamental_fraction:.3f})",
            fontsize=9,
        )
        row[1].plot(t, p.trace["trunk_motor_reference"], lw=1, label="trunk set point")
        row[1].plot(t, p.trace["trunk_motor"], "--", lw=1, label="trunk motor")
        row[1].set_ylabel("trunk motor [motor rad]")
        for a in row:
            a.grid(True, alpha=0.3)
            a.legend(fontsize=7)
            a.set_xlabel("time [s]")
    fig.suptitle("Identification analysis windows (Caballero et al. 2004, sec. 7.1)")
    return save_figure(fig, out_dir, stem)


def plot_uncertainty_cover(
    cover, out_dir, stem="fig15_uncertainty_cover", *, labels=None, reference=None
) -> list[Path]:
    """Fig. 15: |G_Ai/G_P - 1| per member, their envelope, our W_G and eq. 10's."""
    reference = pm.uncertainty_weight_wg() if reference is None else reference
    omega_d = np.logspace(
        math.log10(cover.omega.min()) - 0.3, math.log10(cover.omega.max()) + 0.3, 400
    )
    fig, ax = plt.subplots(figsize=(8, 5))
    labels = labels or [f"member {i}" for i in range(cover.deviations.shape[0])]
    for dev, lab in zip(cover.deviations, labels):
        ax.loglog(cover.omega, dev, "o", ms=4, label=f"|G/G_P - 1|, {lab}")
    ax.loglog(cover.omega, cover.bound, "k.", ms=3)
    ax.loglog(
        omega_d,
        np.abs(_resp(cover.weight, omega_d)),
        "C3",
        lw=2,
        label=f"|W_G| fitted cover (order {cover.info.get('order', '?')}, sb10yd)",
    )
    ax.loglog(omega_d, np.abs(_resp(reference, omega_d)), "k--", lw=1.5, label="|W_G| eq. 10")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("relative deviation / weight magnitude [-]")
    ax.set_title("Multiplicative uncertainty cover (cf. paper Fig. 15)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, out_dir, stem)


def plot_controller_bode(
    pairs: dict, out_dir, stem="fig18_controller_bode", *, omega=None, title=None
) -> list[Path]:
    """Fig. 18: Bode of full against reduced controllers.

    ``pairs``: label -> LTI (all drawn on the same axes).
    """
    omega = np.logspace(-2, 3, 500) if omega is None else omega
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    styles = ["-", "--", "-", "--", "-", "--"]
    for k, (label, sys) in enumerate(pairs.items()):
        c = _resp(sys, omega)
        ax[0].semilogx(omega, _db(c), styles[k % len(styles)], color=f"C{k // 2}", label=label)
        ax[1].semilogx(omega, _deg(c), styles[k % len(styles)], color=f"C{k // 2}", label=label)
    ax[0].set_ylabel("|C| [dB] (motor rad per normalised ZMP)")
    ax[1].set_ylabel("phase [deg]")
    ax[1].set_xlabel("frequency [rad/s]")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(title or "Full against reduced H-infinity controller (cf. paper Fig. 18)")
    return save_figure(fig, out_dir, stem)


def plot_nyquist_families(
    loops: dict,
    nominal_loops: dict,
    out_dir,
    stem="fig19_nyquist_families",
    *,
    zoom: float = 3.0,
    nominal_label: str = "eq. 9 nominal",
    title: str | None = None,
) -> list[Path]:
    """Fig. 19: Nyquist of the loop for every identified (or measured) member, one panel per
    controller.

    ``loops``: controller label -> {member label -> (omega, L samples)};
    ``nominal_loops``: controller label -> (omega, L) dense curve on the nominal model
    (``nominal_label``: eq. 9, or a fitted G_P).
    """
    n = len(loops)
    fig, axes = plt.subplots(1, n, figsize=(6 * n, 5.5), squeeze=False)
    for ax, (clabel, members) in zip(axes[0], loops.items()):
        if clabel in nominal_loops:
            w, L = nominal_loops[clabel]
            ax.plot(L.real, L.imag, "k", lw=1.2, label=nominal_label)
            ax.plot(L.real, -L.imag, "k:", lw=0.6)
        for k, (mlabel, (_w, L)) in enumerate(members.items()):
            ax.plot(L.real, L.imag, "o-", ms=3.5, lw=0.8, color=f"C{k}", label=mlabel)
        ax.plot([-1], [0], "r+", ms=14, mew=2, label="-1")
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(-1 + 0.5 * np.cos(th), 0.5 * np.sin(th), "r:", lw=0.6, label="|1 + L| = 0.5")
        ax.set_xlim(-zoom, zoom)
        ax.set_ylim(-zoom, zoom)
        ax.set_aspect("equal")
        ax.set_xlabel("Re L(jw) [-]")
        ax.set_ylabel("Im L(jw) [-]")
        ax.set_title(clabel, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(title or "Loop L = -G C for the identified families (cf. paper Fig. 19)")
    return save_figure(fig, out_dir, stem)
